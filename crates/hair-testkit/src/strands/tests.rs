use super::*;

#[test]
fn straight_strand_hangs_straight_down() {
    let g = straight_strand(11, 0.2).unwrap();
    g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
    let s = g.strand(0);
    assert_eq!(s.len(), 11);
    assert!((s.positions[10] - Vec3::new(0.0, -0.2, 0.0)).norm() < 1e-6);
    assert!(s.segment_lengths().all(|l| (l - 0.02).abs() < 1e-6));
    assert_eq!(g.pinned_count(), 2);
    assert!(s.pinned[0] && s.pinned[1]);
}

#[test]
fn hanging_chain_is_vertical_with_even_segments() {
    let points = hanging_chain(V3::new(0.1, 1.0, -0.2), 5, 0.1);
    assert_eq!(points.len(), 5);
    assert!(points.iter().all(|p| p.x == 0.1 && p.z == -0.2));
    for (k, p) in points.iter().enumerate() {
        assert!((p.y - (1.0 - 0.1 * k as f32)).abs() < 1e-6, "{k}: {p}");
    }
}

#[test]
fn curly_strand_has_the_analytic_radius_and_length() {
    let (r, length, turns) = (0.01f64, 0.06f64, 2.0f64);
    let root = V3::new(0.0, 1.5, 0.0);
    let points = curly_strand(root, 400, length, r, turns);
    let axis = root - V3::x() * r;
    for p in &points {
        let d = p.cast::<f64>() - axis;
        assert!(((d.x * d.x + d.z * d.z).sqrt() - r).abs() < 1e-6);
    }
    let g = Groom::from_strands([points]).unwrap();
    g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
    // Arc length of a helix: turns * sqrt((2 pi r)^2 + pitch^2).
    let pitch = length / turns;
    let exact = turns * ((std::f64::consts::TAU * r).powi(2) + pitch * pitch).sqrt();
    let l = f64::from(g.strand(0).length());
    assert!((l - exact).abs() / exact < 1e-4, "{l} vs {exact}");
    assert!((f64::from(g.positions()[399].y) - (1.5 - length)).abs() < 1e-5);
}

#[test]
fn parallel_locks_are_two_separate_bundles() {
    let p = LocksParams::default();
    let locks = parallel_locks(&p).unwrap();
    let g = &locks.groom;
    g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
    assert_eq!(g.strand_count(), 64);
    assert_eq!(g.pinned_count(), 128);
    for (range, centre) in [(locks.lock_a.clone(), -0.02f32), (locks.lock_b.clone(), 0.02)] {
        assert_eq!(range.len(), 32);
        for i in range {
            let root = g.strand(i).positions[0];
            let d = ((root.x - centre).powi(2) + root.z.powi(2)).sqrt();
            assert!(d <= p.lock_radius_m + 1e-6, "strand {i} outside its lock");
        }
    }
    // Roots are distinct.
    let roots: Vec<Vec3> = g.strands().map(|s| s.positions[0]).collect();
    for i in 0..roots.len() {
        for j in i + 1..roots.len() {
            assert!((roots[i] - roots[j]).norm() > 1e-4);
        }
    }
}

#[test]
fn fixtures_reject_bad_parameters() {
    assert_eq!(straight_strand(1, 0.1).unwrap_err().field, "vertices");
    assert_eq!(straight_strand(4, -1.0).unwrap_err().field, "length_m");
    let bad = LocksParams {
        separation_m: f32::INFINITY,
        ..Default::default()
    };
    assert_eq!(parallel_locks(&bad).unwrap_err().field, "separation_m");
    let huge = LocksParams {
        strands_per_lock: 1 << 40,
        ..Default::default()
    };
    assert_eq!(parallel_locks(&huge).unwrap_err().field, "strands_per_lock");
}

#[test]
fn falling_groom_stays_outside_its_head() {
    let g = falling_groom(Vec3::zeros(), 0.1, 200, 12, 4).unwrap();
    assert_eq!(g.strand_count(), 200);
    assert!(g.positions().iter().all(|p| p.norm() >= 0.1));
}
