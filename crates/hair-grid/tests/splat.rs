//! Splatting: partition of unity, first moment, velocity round trip, hard
//! coordinates, thread independence; every case on both backends.

use hair_core::Vec3;
use hair_grid::*;
use hair_testkit::grids::*;
use hair_testkit::strands::random_walks;
use hair_testkit::threads::with_threads;

/// Density of a point set: exported bits, total, first moment, and the
/// largest difference from the direct (8 adds per point) splat.
struct Density<'a> {
    points: &'a [Vec3],
    moment_centre: [i32; 3],
}

#[derive(PartialEq, Debug)]
struct DensityOut {
    bits: Bits,
    total: f64,
    moment: [f64; 3],
    max_diff_direct: f32,
    blocks: Vec<BlockCoord>,
}

impl Case for Density<'_> {
    type Out = DensityOut;
    fn run<G: Grid>(&self, mut g: G) -> DensityOut {
        let mut direct = g.empty_like();
        splat_density(&mut g, self.points).expect("splat");
        splat_density_direct(&mut direct, self.points).expect("direct splat");
        let mut max_diff_direct = 0f32;
        for b in g.active_blocks() {
            for i in 0..BLOCK_LEN {
                let v = block_vertex(b, i);
                max_diff_direct = max_diff_direct.max((g.get(v) - direct.get(v)).abs());
            }
        }
        DensityOut {
            bits: bits(&g),
            total: g.total(),
            moment: first_moment(&g, self.moment_centre),
            max_diff_direct,
            blocks: g.active_blocks(),
        }
    }
}

/// Checks partition of unity and the first moment for `points`.
fn check_density(geometry: GridGeometry, points: &[Vec3]) -> DensityOut {
    let centre = geometry.locate(&points[0]).expect("locate").lower;
    let out = on_both_backends(
        &Density {
            points,
            moment_centre: centre,
        },
        geometry,
        points,
        2,
    );
    let n = points.len() as f64;
    assert!(
        ((out.total - n) / n).abs() < 1e-6,
        "sum D = {} for {} points",
        out.total,
        n
    );
    let mut want = [0f64; 3];
    for p in points {
        let g = geometry.to_grid(p);
        for ((w, gk), ck) in want.iter_mut().zip(g).zip(centre) {
            *w += gk - f64::from(ck);
        }
    }
    for (k, (got, want)) in out.moment.iter().zip(want).enumerate() {
        let scale = want.abs().max(n);
        assert!((got - want).abs() / scale < 1e-6, "moment {k}: {got} vs {want}");
    }
    assert!(
        out.max_diff_direct < 1e-5,
        "fast and direct splats differ by {}",
        out.max_diff_direct
    );
    out
}

#[test]
fn partition_of_unity_and_first_moment_random_points() {
    let g = GridGeometry::new(Vec3::new(0.01, -0.02, 0.003), 0.002).unwrap();
    check_density(g, &random_points(20_000, -0.05, 0.05, 1));
}

#[test]
fn partition_of_unity_strand_ordered_points() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    check_density(g, &random_walks(500, 32, 0.002, 2));
}

#[test]
fn points_on_grid_vertices_put_all_weight_on_the_vertex() {
    let g = GridGeometry::new(Vec3::new(1.0, 2.0, 3.0), 0.25).unwrap();
    // Vertices in several blocks, with negative indices and block faces (7, 8, -1, -8).
    let verts: Vec<Vertex> = vec![[0, 0, 0], [7, 7, 7], [8, -1, -8], [-9, 15, 16], [7, 7, 7]];
    let points: Vec<Vec3> = verts.iter().map(|&v| g.vertex_to_world(v)).collect();
    let out = check_density(g, &points);
    let _ = out;
    let mut s = SparseGrid::new(g);
    splat_density(&mut s, &points).unwrap();
    assert_eq!(s.get([7, 7, 7]), 2.0);
    assert_eq!(s.get([8, -1, -8]), 1.0);
    assert_eq!(s.get([-9, 15, 16]), 1.0);
    assert_eq!(s.get([8, 8, 8]), 0.0);
    assert_eq!(s.get([1, 0, 0]), 0.0);
}

#[test]
fn points_on_grid_planes_split_weight_only_within_the_plane() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    // x exactly on plane 7 (a block face), y and z inside cells.
    let p = Vec3::new(7.0, -0.25, 8.5);
    let mut s = SparseGrid::new(g);
    splat_density(&mut s, &[p]).unwrap();
    assert_eq!(s.get([7, -1, 8]), 0.25 * 0.5);
    assert_eq!(s.get([7, 0, 8]), 0.75 * 0.5);
    assert_eq!(s.get([7, 0, 9]), 0.75 * 0.5);
    assert_eq!(s.get([8, 0, 9]), 0.0);
    check_density(g, &[p, Vec3::new(-8.0, -16.0, 0.5), Vec3::new(0.5, -8.0, -1.0)]);
}

#[test]
fn negative_coordinates_splat_like_positive_ones() {
    let g = GridGeometry::new(Vec3::zeros(), 0.5).unwrap();
    let pos = random_points(2000, 0.0, 8.0, 3);
    let neg: Vec<Vec3> = pos.iter().map(|p| -p).collect();
    check_density(g, &neg);
    // Mirroring through the origin (a vertex) mirrors the density.
    let (mut a, mut b) = (SparseGrid::new(g), SparseGrid::new(g));
    splat_density_direct(&mut a, &pos).unwrap();
    splat_density_direct(&mut b, &neg).unwrap();
    for blk in a.active_blocks() {
        for i in 0..BLOCK_LEN {
            let v = block_vertex(blk, i);
            assert!((a.get(v) - b.get(v.map(|c| -c))).abs() < 1e-5);
        }
    }
}

#[test]
fn coordinates_ten_thousand_cells_from_origin() {
    let h = 0.002f32;
    let g = GridGeometry::new(Vec3::zeros(), h).unwrap();
    let far = Vec3::new(1.0e4 * h, -1.0e4 * h, 2.5e3 * h);
    let local = random_points(5000, -0.02, 0.02, 4);
    let points: Vec<Vec3> = local.iter().map(|p| p + far).collect();
    check_density(g, &points);
    // Same cloud with the origin moved next to it: the same density, shifted.
    let g2 = GridGeometry::new(far, h).unwrap();
    let c = g.locate(&points[0]).unwrap();
    let c2 = g2.locate(&points[0]).unwrap();
    for k in 0..3 {
        assert!((c.frac[k] - c2.frac[k]).abs() < 2e-3, "{:?} vs {:?}", c, c2);
    }
}

#[test]
fn grid_origin_far_away_keeps_cell_fractions_exact() {
    // The world point sits exactly 10000.25 cells from the origin: f64
    // conversion gives frac 0.25 exactly, f32 would not.
    let g = GridGeometry::new(Vec3::new(-2500.0, 0.0, 0.0), 0.25).unwrap();
    let p = Vec3::new(0.0625, 0.0, 0.0);
    let c = g.locate(&p).unwrap();
    assert_eq!(c.lower, [10000, 0, 0]);
    assert_eq!(c.frac, [0.25, 0.0, 0.0]);
    let mut s = SparseGrid::new(g);
    splat_density(&mut s, &[p]).unwrap();
    assert_eq!(s.get([10000, 0, 0]), 0.75);
    assert_eq!(s.get([10001, 0, 0]), 0.25);
}

#[test]
fn bad_points_are_errors_naming_the_point() {
    let g = GridGeometry::new(Vec3::zeros(), 0.01).unwrap();
    let mut s = SparseGrid::new(g);
    let mut pts = random_points(10, -0.1, 0.1, 5);
    pts[7].y = f32::NAN;
    match splat_density(&mut s, &pts) {
        Err(GridError::NonFinite { index: 7, .. }) => {}
        other => panic!("expected NonFinite at 7, got {other:?}"),
    }
    pts[7].y = 0.0;
    pts[3].x = 1.0e6;
    match splat_density(&mut s, &pts) {
        Err(GridError::OutOfRange { index: 3, .. }) => {}
        other => panic!("expected OutOfRange at 3, got {other:?}"),
    }
    let vel = vec![Vec3::zeros(); 3];
    let mut m = [s.empty_like(), s.empty_like(), s.empty_like()];
    assert!(matches!(
        splat_momentum(&mut s, &mut m, &pts, &vel),
        Err(GridError::LengthMismatch { .. })
    ));
}

#[test]
fn dense_grid_refuses_points_outside_its_box() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut d = DenseGrid::new(g, [0, 0, 0], [15, 15, 15]).unwrap();
    assert!(splat_density(&mut d, &[Vec3::new(3.5, 3.5, 3.5)]).is_ok());
    assert!(matches!(
        splat_density(&mut d, &[Vec3::new(15.5, 3.0, 3.0)]),
        Err(GridError::OutOfBounds { .. })
    ));
    assert!(matches!(
        d.set([-1, 0, 0], 1.0),
        Err(GridError::OutOfBounds { .. })
    ));
}

#[test]
fn a_failed_dense_splat_after_a_clear_shows_no_old_values() {
    // Cleared dense blocks keep their old values until reactivated: a splat
    // that fails part way must not leave activated blocks holding them.
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut vg = VelocityGrid::new(DenseGrid::new(g, [0, 0, 0], [15, 15, 15]).unwrap());
    let fill: Vec<Vec3> = (0..200)
        .map(|i| Vec3::new(0.5 + (i % 14) as f32, 7.25, 0.5 + (i / 14) as f32))
        .collect();
    vg.splat(&fill, &vec![Vec3::new(1.0, 2.0, 3.0); fill.len()])
        .unwrap();
    // The first point's blocks are in the box, the second point's are not.
    let bad = [Vec3::new(3.5, 7.5, 3.5), Vec3::new(15.5, 3.0, 3.0)];
    assert!(matches!(
        vg.splat(&bad, &[Vec3::x(); 2]),
        Err(GridError::OutOfBounds { .. })
    ));
    for grid in std::iter::once(&vg.density).chain(&vg.momentum) {
        for b in grid.active_blocks() {
            assert!(grid.block(b).unwrap().iter().all(|&x| x == 0.0), "block {b:?}");
        }
        assert_eq!(grid.get([8, 7, 8]), 0.0);
    }
}

#[test]
fn coarser_geometry_keeps_the_origin() {
    let g = GridGeometry::new(Vec3::new(0.5, -1.0, 2.0), 0.001).unwrap();
    let c = g.with_cell_size(0.004).unwrap();
    assert_eq!(c.origin(), g.origin());
    assert_eq!(c.cell_size(), 0.004);
    assert!(g.with_cell_size(-1.0).is_err());
    // Vertex 4k of the fine grid is vertex k of the coarse one.
    assert_eq!(g.vertex_to_world([8, -4, 12]), c.vertex_to_world([2, -1, 3]));
}

#[test]
fn bad_geometry_is_refused() {
    assert!(matches!(
        GridGeometry::new(Vec3::zeros(), 0.0),
        Err(GridError::BadCellSize(_))
    ));
    assert!(matches!(
        GridGeometry::new(Vec3::zeros(), f32::NAN),
        Err(GridError::BadCellSize(_))
    ));
    assert!(matches!(
        GridGeometry::new(Vec3::new(f32::INFINITY, 0.0, 0.0), 1.0),
        Err(GridError::BadOrigin(_))
    ));
}

/// Momentum splat: exported density and momentum bits.
struct Momentum<'a> {
    points: &'a [Vec3],
    velocities: &'a [Vec3],
}

#[derive(PartialEq, Debug)]
struct MomentumOut {
    grids: [Bits; 4],
    velocities_at_vertices: Vec<[u32; 3]>,
    sampled: Vec<Option<[u32; 3]>>,
}

impl Case for Momentum<'_> {
    type Out = MomentumOut;
    fn run<G: Grid>(&self, g: G) -> MomentumOut {
        let mut vg = VelocityGrid::new(g);
        vg.splat(self.points, self.velocities).expect("splat");
        let mut vel = Vec::new();
        for b in vg.density.active_blocks() {
            for i in 0..BLOCK_LEN {
                let v = block_vertex(b, i);
                if vg.density.get(v) > 0.0 {
                    vel.push(vg.velocity(v).map(f32::to_bits).into());
                }
            }
        }
        let sampled = vg.sample_velocities(self.points).expect("sample");
        MomentumOut {
            grids: [
                bits(&vg.density),
                bits(&vg.momentum[0]),
                bits(&vg.momentum[1]),
                bits(&vg.momentum[2]),
            ],
            velocities_at_vertices: vel,
            sampled: sampled
                .into_iter()
                .map(|s| s.map(|v| v.map(f32::to_bits).into()))
                .collect(),
        }
    }
}

#[test]
fn uniform_velocity_round_trips_exactly() {
    let g = GridGeometry::new(Vec3::new(0.001, 0.0, -0.003), 0.002).unwrap();
    let points = random_walks(300, 24, 0.002, 6);
    // A power-of-two scale times small integers: every product w * u is exact
    // relative to w, so M / D returns u bit for bit.
    let u = Vec3::new(0.5, -2.0, 0.25);
    let vel = vec![u; points.len()];
    let out = on_both_backends(
        &Momentum {
            points: &points,
            velocities: &vel,
        },
        g,
        &points,
        2,
    );
    assert!(!out.velocities_at_vertices.is_empty());
    let ub: [u32; 3] = u.map(f32::to_bits).into();
    assert!(out.velocities_at_vertices.iter().all(|v| *v == ub));
    assert!(out.sampled.iter().all(|s| *s == Some(ub)));
}

#[test]
fn general_uniform_velocity_round_trips_to_rounding() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let points = random_points(5000, -0.03, 0.03, 7);
    let u = Vec3::new(0.3, -1.7, 0.01);
    let mut vg = VelocityGrid::new(SparseGrid::new(g));
    vg.splat(&points, &vec![u; points.len()]).unwrap();
    for p in &points {
        let v = vg.sample_velocity(p).unwrap();
        assert!((v - u).norm() <= 4.0 * f32::EPSILON * u.norm(), "{v:?} vs {u:?}");
    }
    // Total momentum = N u.
    let m = vg.total_momentum();
    for k in 0..3 {
        let want = points.len() as f64 * f64::from(u[k]);
        assert!((m[k] - want).abs() <= 1e-6 * want.abs().max(1.0));
    }
}

#[test]
fn random_velocities_agree_between_backends() {
    let g = GridGeometry::new(Vec3::zeros(), 0.003).unwrap();
    let points = random_walks(200, 16, 0.003, 8);
    let vel = random_points(points.len(), -1.0, 1.0, 9);
    on_both_backends(
        &Momentum {
            points: &points,
            velocities: &vel,
        },
        g,
        &points,
        2,
    );
}

#[test]
fn one_and_two_threads_give_bit_identical_grids() {
    let g = GridGeometry::new(Vec3::new(0.0005, 0.0, 0.0), 0.002).unwrap();
    let points = random_walks(2000, 16, 0.002, 10);
    let vel = random_points(points.len(), -1.0, 1.0, 11);
    let run = |threads| {
        with_threads(threads, || {
            let dens = on_both_backends(
                &Density {
                    points: &points,
                    moment_centre: [0; 3],
                },
                g,
                &points,
                2,
            );
            let mom = on_both_backends(
                &Momentum {
                    points: &points,
                    velocities: &vel,
                },
                g,
                &points,
                2,
            );
            (dens, mom)
        })
    };
    let (d1, m1) = run(1);
    let (d2, m2) = run(2);
    assert_eq!(d1, d2);
    assert_eq!(m1, m2);
}

#[test]
fn splat_adds_to_existing_values() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut s = SparseGrid::new(g);
    s.set([0, 0, 0], 1.0).unwrap();
    splat_density(&mut s, &[Vec3::new(0.5, 0.0, 0.0)]).unwrap();
    assert_eq!(s.get([0, 0, 0]), 1.5);
    assert_eq!(s.get([1, 0, 0]), 0.5);
    assert!((s.total() - 2.0).abs() < 1e-12);
}

#[test]
fn empty_input_leaves_the_grid_empty() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut s = SparseGrid::new(g);
    splat_density(&mut s, &[]).unwrap();
    assert_eq!(s.active_block_count(), 0);
    let a = to_dense(&s).unwrap();
    assert_eq!(a.shape, [0, 0, 0]);
}

#[test]
fn points_at_the_edge_of_the_addressable_range() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let edge = (MAX_GRID_COORD - 0.5) as f32;
    let inside = [Vec3::new(edge, -edge, 0.25), Vec3::new(-edge, edge, edge)];
    let mut s = SparseGrid::new(g);
    splat_density(&mut s, &inside).unwrap();
    assert!((s.total() - 2.0).abs() < 1e-6);
    // The grid can still grow past the points (stencils, smoothing).
    assert!(smooth(&s, 1).is_ok());
    let outside = [Vec3::new((MAX_GRID_COORD + 1.0) as f32, 0.0, 0.0)];
    assert!(matches!(
        splat_density(&mut s, &outside),
        Err(GridError::OutOfRange { index: 0, .. })
    ));
}

#[test]
fn one_splatter_reused_for_growing_and_shrinking_inputs_matches_fresh_splats() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let sets = [
        random_walks(300, 16, 0.002, 40),
        random_walks(20, 8, 0.004, 41),
        random_walks(900, 16, 0.002, 42),
        vec![],
    ];
    let mut splatter = Splatter::new();
    for pts in &sets {
        let vel = random_points(pts.len(), -1.0, 1.0, 43);
        let mut reused = SparseGrid::new(g);
        let mut fresh = SparseGrid::new(g);
        splatter.density(&mut reused, pts).unwrap();
        splat_density(&mut fresh, pts).unwrap();
        assert_eq!(bits(&reused), bits(&fresh));
        let mut vr = VelocityGrid::new(SparseGrid::new(g));
        let mut vf = VelocityGrid::new(SparseGrid::new(g));
        vr.splat_with(&mut splatter, pts, &vel).unwrap();
        vf.splat(pts, &vel).unwrap();
        for k in 0..3 {
            assert_eq!(bits(&vr.momentum[k]), bits(&vf.momentum[k]));
        }
        assert_eq!(bits(&vr.density), bits(&fresh));
    }
    assert!(splatter.memory_bytes() > 0);
}

#[test]
fn a_failed_splat_leaves_the_splatter_usable() {
    let g = GridGeometry::new(Vec3::zeros(), 0.01).unwrap();
    let mut splatter = Splatter::new();
    let mut s = SparseGrid::new(g);
    let mut bad = random_points(100, -0.1, 0.1, 44);
    bad[50] = Vec3::new(f32::NAN, 0.0, 0.0);
    assert!(splatter.density(&mut s, &bad).is_err());
    let good = random_points(100, -0.1, 0.1, 45);
    let mut a = SparseGrid::new(g);
    splatter.density(&mut a, &good).unwrap();
    let mut b = SparseGrid::new(g);
    splat_density(&mut b, &good).unwrap();
    assert_eq!(bits(&a), bits(&b));
}
