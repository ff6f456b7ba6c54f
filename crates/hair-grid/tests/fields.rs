//! Sampling, smoothing, density targets and export; every case on both backends.

use hair_core::Vec3;
use hair_grid::*;
use hair_testkit::grids::*;
use hair_testkit::strands::random_walks;
use hair_testkit::threads::with_threads;

/// Fills `g` with the linear field `a . v + c` on vertices in the box `lo..=hi`.
fn fill_linear<G: Grid>(g: &mut G, a: [f32; 3], c: f32, lo: i32, hi: i32) {
    for z in lo..=hi {
        for y in lo..=hi {
            for x in lo..=hi {
                let v = [x, y, z];
                g.set(v, a[0] * x as f32 + a[1] * y as f32 + a[2] * z as f32 + c)
                    .unwrap();
            }
        }
    }
}

struct Linear<'a> {
    points: &'a [Vec3],
}

impl Case for Linear<'_> {
    type Out = Vec<(u32, [u32; 3])>;
    fn run<G: Grid>(&self, mut g: G) -> Self::Out {
        fill_linear(&mut g, [0.5, -1.25, 2.0], 3.0, -12, 12);
        let vals = sample_many(&g, self.points).unwrap();
        let grads = sample_gradient_many(&g, self.points).unwrap();
        vals.iter()
            .zip(&grads)
            .map(|(v, gr)| (v.to_bits(), gr.map(f32::to_bits).into()))
            .collect()
    }
}

#[test]
fn trilinear_sampling_reproduces_linear_fields_and_their_gradient() {
    let h = 0.5f32;
    let g = GridGeometry::new(Vec3::new(0.25, 0.0, -0.5), h).unwrap();
    let points: Vec<Vec3> = random_points(500, -4.0, 4.0, 20);
    let out = on_both_backends(&Linear { points: &points }, g, &points, 16);
    for (p, (v, gr)) in points.iter().zip(out) {
        let q = g.to_grid(p);
        let want = 0.5 * q[0] - 1.25 * q[1] + 2.0 * q[2] + 3.0;
        assert!((f64::from(f32::from_bits(v)) - want).abs() < 1e-4, "{p:?}");
        let grad = Vec3::from(gr.map(f32::from_bits));
        let want_g = Vec3::new(0.5, -1.25, 2.0) / h;
        assert!((grad - want_g).norm() < 1e-4, "{grad:?}");
    }
}

#[test]
fn sampling_a_non_finite_point_is_an_error() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let s = SparseGrid::new(g);
    assert_eq!(sample(&s, &Vec3::new(f32::NAN, 0.0, 0.0)), None);
    assert_eq!(sample(&s, &Vec3::new(0.5, 0.5, 0.5)), Some(0.0));
    let pts = [Vec3::zeros(), Vec3::new(0.0, f32::INFINITY, 0.0)];
    assert!(matches!(
        sample_many(&s, &pts),
        Err(GridError::NonFinite { index: 1, .. })
    ));
}

#[test]
fn cell_values_match_get_across_block_faces() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut s = SparseGrid::new(g);
    let mut r = rng(21);
    for z in -9..10 {
        for y in -9..10 {
            for x in -9..10 {
                use rand::RngExt;
                s.set([x, y, z], r.random_range(-1.0f32..1.0)).unwrap();
            }
        }
    }
    let mut reader = BlockReader::new(&s);
    for z in -10..10 {
        for y in -10..10 {
            for x in -10..10 {
                let c = s.cell_values([x, y, z]);
                assert_eq!(reader.cell_values([x, y, z]), c);
                for (k, ck) in c.iter().enumerate() {
                    let k = k as i32;
                    assert_eq!(*ck, s.get([x + (k & 1), y + ((k >> 1) & 1), z + (k >> 2)]));
                }
            }
        }
    }
}

/// Smoothing of a momentum grid: totals, kinetic energy and output bits.
struct Smoothing<'a> {
    points: &'a [Vec3],
    velocities: &'a [Vec3],
    passes: usize,
}

#[derive(PartialEq, Debug)]
struct SmoothingOut {
    before: ([f64; 3], f64, f64),
    after: ([f64; 3], f64, f64),
    grids: [Bits; 4],
}

impl Case for Smoothing<'_> {
    type Out = SmoothingOut;
    fn run<G: Grid>(&self, g: G) -> SmoothingOut {
        let mut vg = VelocityGrid::new(g);
        vg.splat(self.points, self.velocities).unwrap();
        let s = vg.smoothed(self.passes).unwrap();
        SmoothingOut {
            before: (vg.total_momentum(), vg.total_density(), vg.kinetic_energy()),
            after: (s.total_momentum(), s.total_density(), s.kinetic_energy()),
            grids: [
                bits(&s.density),
                bits(&s.momentum[0]),
                bits(&s.momentum[1]),
                bits(&s.momentum[2]),
            ],
        }
    }
}

fn check_smoothing(points: &[Vec3], velocities: &[Vec3], passes: usize) -> SmoothingOut {
    let g = GridGeometry::new(Vec3::new(0.0007, -0.0003, 0.0), 0.002).unwrap();
    let out = on_both_backends(
        &Smoothing {
            points,
            velocities,
            passes,
        },
        g,
        points,
        4 * passes as i32 + 8,
    );
    let ((m0, d0, e0), (m1, d1, e1)) = (out.before, out.after);
    // Relative to the momentum magnitude present (net momentum may be 0).
    let gross: f64 = velocities.iter().map(|v| f64::from(v.norm())).sum();
    let mnorm = m0.iter().map(|m| m * m).sum::<f64>().sqrt().max(gross);
    for k in 0..3 {
        assert!(
            (m1[k] - m0[k]).abs() / mnorm < 1e-6,
            "momentum {k}: {} -> {}",
            m0[k],
            m1[k]
        );
    }
    assert!((d1 - d0).abs() / d0 < 1e-6, "density {d0} -> {d1}");
    assert!(e1 <= e0 * (1.0 + 1e-6), "kinetic energy rose: {e0} -> {e1}");
    out
}

#[test]
fn smoothing_conserves_momentum_and_never_raises_kinetic_energy() {
    let points = random_walks(400, 16, 0.002, 22);
    let vel = random_points(points.len(), -1.0, 1.0, 23);
    for passes in [1, 3] {
        let out = check_smoothing(&points, &vel, passes);
        // Random velocities: the filter must actually dissipate.
        assert!(
            out.after.2 < 0.9 * out.before.2,
            "{:?} -> {:?}",
            out.before.2,
            out.after.2
        );
    }
}

#[test]
fn smoothing_two_opposing_locks_keeps_zero_net_momentum() {
    // Two interpenetrating locks moving through each other (paper Fig. 4).
    let a = random_walks(100, 16, 0.001, 24);
    let b: Vec<Vec3> = a.iter().map(|p| p + Vec3::new(0.001, 0.0005, 0.0)).collect();
    let points: Vec<Vec3> = a.iter().chain(&b).copied().collect();
    let vel: Vec<Vec3> = (0..points.len())
        .map(|i| if i < a.len() { Vec3::x() } else { -Vec3::x() })
        .collect();
    let out = check_smoothing(&points, &vel, 2);
    assert!(
        out.after.2 < 0.5 * out.before.2,
        "{:?} -> {:?}",
        out.before.2,
        out.after.2
    );
}

#[test]
fn smoothing_a_uniform_velocity_leaves_it_unchanged() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let points = random_walks(200, 16, 0.002, 25);
    let u = Vec3::new(0.5, 0.25, -1.0);
    let mut vg = VelocityGrid::new(SparseGrid::new(g));
    vg.splat(&points, &vec![u; points.len()]).unwrap();
    let s = vg.smoothed(2).unwrap();
    for b in s.density.active_blocks() {
        for i in 0..BLOCK_LEN {
            let v = block_vertex(b, i);
            if s.density.get(v) > 0.0 {
                assert_eq!(s.velocity(v), u);
            }
        }
    }
    let e0 = vg.kinetic_energy();
    let e1 = s.kinetic_energy();
    assert!((e1 - e0).abs() <= 1e-6 * e0, "{e0} {e1}");
}

#[test]
fn smoothing_spreads_a_spike_across_block_faces() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut s = SparseGrid::new(g);
    s.set([7, 0, -1], 64.0).unwrap();
    let f = smooth(&s, 1).unwrap();
    // One pass of the separable [1,2,1]/4 kernel: outer product of 1-D kernels.
    assert_eq!(f.get([7, 0, -1]), 8.0);
    assert_eq!(f.get([8, 0, -1]), 4.0);
    assert_eq!(f.get([8, 1, 0]), 1.0);
    assert_eq!(f.get([6, -1, -2]), 1.0);
    assert_eq!(f.get([9, 0, -1]), 0.0);
    assert!((f.total() - 64.0).abs() < 1e-9);
    assert_eq!(smooth(&s, 0).unwrap().get([7, 0, -1]), 64.0);
}

#[test]
fn dense_smoothing_without_room_is_an_error_not_a_loss() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut d = DenseGrid::new(g, [0; 3], [7; 3]).unwrap();
    d.set([7, 3, 3], 1.0).unwrap();
    assert!(matches!(smooth(&d, 1), Err(GridError::OutOfBounds { .. })));
}

#[test]
fn passes_for_radius_grows_with_radius() {
    assert_eq!(passes_for_radius(0.0), 0);
    assert_eq!(passes_for_radius(1.0), 2);
    assert_eq!(passes_for_radius(2.0), 8);
    assert_eq!(passes_for_radius(f32::NAN), 0);
}

/// Density target: energy and forces of `points` against a target density.
struct Target<'a> {
    points: &'a [Vec3],
    target_points: &'a [Vec3],
}

#[derive(PartialEq, Debug)]
struct TargetOut {
    energy: u64,
    forces: Vec<[u32; 3]>,
}

impl Case for Target<'_> {
    type Out = TargetOut;
    fn run<G: Grid>(&self, g: G) -> TargetOut {
        let mut ds = g.empty_like();
        let mut dt = g.empty_like();
        splat_density(&mut ds, self.points).unwrap();
        splat_density(&mut dt, self.target_points).unwrap();
        let e = density_target_energy(&ds, &dt).unwrap();
        let f = density_target_forces(&ds, &dt, self.points).unwrap();
        TargetOut {
            energy: e.to_bits(),
            forces: f.iter().map(|v| v.map(f32::to_bits).into()).collect(),
        }
    }
}

fn energy_of(g: GridGeometry, points: &[Vec3], target: &SparseGrid) -> f64 {
    let mut ds = SparseGrid::new(g);
    splat_density(&mut ds, points).unwrap();
    density_target_energy(&ds, target).unwrap()
}

#[test]
fn target_force_is_minus_the_finite_difference_gradient_of_e() {
    let h = 0.004f32;
    let g = GridGeometry::new(Vec3::new(0.001, 0.002, -0.001), h).unwrap();
    let points = points_off_planes(&g, 60, 5, 0.1, 26);
    let target_points = points_off_planes(&g, 80, 5, 0.0, 27);
    let out = on_both_backends(
        &Target {
            points: &points,
            target_points: &target_points,
        },
        g,
        &points,
        8,
    );
    let mut dt = SparseGrid::new(g);
    splat_density(&mut dt, &target_points).unwrap();
    // E is quadratic in one coordinate within a cell, so a central difference
    // staying inside the cell (fractions >= 0.1) is exact up to rounding.
    let eps_grid = 0.05f64;
    let mut checked = 0;
    for (i, f) in out.forces.iter().enumerate() {
        let f = Vec3::from(f.map(f32::from_bits));
        for k in 0..3 {
            let mut q = g.to_grid(&points[i]);
            let mut plus = points.clone();
            let mut minus = points.clone();
            q[k] += eps_grid;
            plus[i] = g.to_world(q);
            q[k] -= 2.0 * eps_grid;
            minus[i] = g.to_world(q);
            let de = energy_of(g, &plus, &dt) - energy_of(g, &minus, &dt);
            // Use the actual displacement (world rounding) in the difference.
            let dx = f64::from(plus[i][k]) - f64::from(minus[i][k]);
            let fd = -de / dx;
            let scale = fd.abs().max(f64::from(f.norm())).max(1e-3 / f64::from(h));
            assert!(
                (f64::from(f[k]) - fd).abs() / scale < 1e-3,
                "point {i} axis {k}: force {} vs -dE/dx {fd}",
                f[k]
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 180);
    assert!(
        out.forces
            .iter()
            .any(|f| f.iter().any(|&c| f32::from_bits(c).abs() > 1.0))
    );
}

#[test]
fn target_force_is_exactly_zero_across_grid_planes() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    // A point on the x = 3 plane and on the y = -8 plane; z inside a cell.
    let p = Vec3::new(3.0, -8.0, 0.3);
    let mut ds = SparseGrid::new(g);
    let mut dt = SparseGrid::new(g);
    splat_density(&mut ds, &[p, Vec3::new(2.2, -7.5, 0.9)]).unwrap();
    splat_density(&mut dt, &[Vec3::new(4.5, -9.5, 1.5)]).unwrap();
    let f = density_target_forces(&ds, &dt, &[p]).unwrap()[0];
    assert_eq!(f.x, 0.0);
    assert_eq!(f.y, 0.0);
    assert_ne!(f.z, 0.0);
}

#[test]
fn target_force_toward_own_density_is_zero() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let points = random_walks(100, 16, 0.002, 28);
    let out = on_both_backends(
        &Target {
            points: &points,
            target_points: &points,
        },
        g,
        &points,
        2,
    );
    assert_eq!(f64::from_bits(out.energy), 0.0);
    assert!(
        out.forces
            .iter()
            .all(|f| f.iter().all(|&c| f32::from_bits(c) == 0.0))
    );
}

#[test]
fn density_target_energy_counts_vertices_active_in_either_grid() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut a = SparseGrid::new(g);
    let mut b = SparseGrid::new(g);
    a.set([0, 0, 0], 2.0).unwrap();
    b.set([100, 0, 0], 3.0).unwrap();
    assert_eq!(density_target_energy(&a, &b).unwrap(), 0.5 * (4.0 + 9.0));
    let other = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 2.0).unwrap());
    assert!(matches!(
        density_target_energy(&a, &other),
        Err(GridError::GeometryMismatch(_))
    ));
}

#[test]
fn forces_and_smoothing_are_thread_independent() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let points = random_walks(500, 16, 0.002, 29);
    let target = random_walks(500, 16, 0.002, 30);
    let vel = random_points(points.len(), -1.0, 1.0, 31);
    let run = |t| {
        with_threads(t, || {
            let tg = on_both_backends(
                &Target {
                    points: &points,
                    target_points: &target,
                },
                g,
                &points,
                40,
            );
            let sm = on_both_backends(
                &Smoothing {
                    points: &points,
                    velocities: &vel,
                    passes: 2,
                },
                g,
                &points,
                16,
            );
            (tg, sm)
        })
    };
    assert_eq!(run(1), run(2));
}

/// Parses a `.npy` written by `DenseArray::write_npy` (test-side reader).
fn read_npy(bytes: &[u8]) -> (String, Vec<f32>) {
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + hlen) % 64, 0, "data must start 64-byte aligned");
    let header = String::from_utf8(bytes[10..10 + hlen].to_vec()).unwrap();
    assert!(header.ends_with('\n'));
    let data = bytes[10 + hlen..]
        .chunks(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    (header, data)
}

#[test]
fn npy_export_is_c_order_z_y_x_with_origin() {
    let g = GridGeometry::new(Vec3::new(1.0, 2.0, 3.0), 0.5).unwrap();
    let mut s = SparseGrid::new(g);
    s.set([-1, 0, 0], 1.0).unwrap();
    s.set([9, 0, 0], 2.0).unwrap();
    s.set([0, 17, 0], 3.0).unwrap();
    s.set([0, 0, 8], 4.0).unwrap();
    let a = to_dense(&s).unwrap();
    // Blocks x -1..=1, y 0..=2, z 0..=1.
    assert_eq!(a.shape, [16, 24, 24]);
    assert_eq!(a.vertex_min, [-8, 0, 0]);
    assert_eq!(a.origin_world, [-3.0, 2.0, 3.0]);
    let mut buf = Vec::new();
    a.write_npy(&mut buf).unwrap();
    let (header, data) = read_npy(&buf);
    assert!(header.contains("'descr': '<f4'"), "{header}");
    assert!(header.contains("'fortran_order': False"), "{header}");
    assert!(header.contains("'shape': (16, 24, 24)"), "{header}");
    assert_eq!(data.len(), 16 * 24 * 24);
    let at = |x: i32, y: i32, z: i32| data[((z * 24 + y) * 24 + (x + 8)) as usize];
    assert_eq!(at(-1, 0, 0), 1.0);
    assert_eq!(at(9, 0, 0), 2.0);
    assert_eq!(at(0, 17, 0), 3.0);
    assert_eq!(at(0, 0, 8), 4.0);
    assert_eq!(data.iter().sum::<f32>(), 10.0);
    assert_eq!(a.get([0, 17, 0]), Some(3.0));
    assert_eq!(a.get([100, 0, 0]), None);
}

#[test]
fn npy_export_of_an_empty_grid_is_shape_zero() {
    let s = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 1.0).unwrap());
    let mut buf = Vec::new();
    to_dense(&s).unwrap().write_npy(&mut buf).unwrap();
    let (header, data) = read_npy(&buf);
    assert!(header.contains("'shape': (0, 0, 0)"));
    assert!(data.is_empty());
}

#[test]
fn npy_save_names_the_file_on_failure() {
    let s = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 1.0).unwrap());
    let path = std::path::Path::new("/nonexistent-dir/x.npy");
    match to_dense(&s).unwrap().save_npy(path) {
        Err(GridError::Io { what, .. }) => assert!(what.contains("x.npy")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn active_blocks_are_the_written_blocks_in_canonical_order() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut s = SparseGrid::new(g);
    let mut d = DenseGrid::new(g, [-16; 3], [15; 3]).unwrap();
    for v in [[5, -9, 0], [-16, 3, 3], [0, 0, -1], [15, 15, 15], [5, -9, 1]] {
        s.set(v, 1.0).unwrap();
        d.set(v, 1.0).unwrap();
    }
    let want = vec![[0, 0, -1], [0, -2, 0], [-2, 0, 0], [1, 1, 1]];
    assert_eq!(s.active_blocks(), want);
    assert_eq!(d.active_blocks(), want);
    assert_eq!(s.active_block_count(), 4);
    assert_eq!(d.active_block_count(), 4);
    s.clear();
    d.clear();
    assert_eq!(s.active_block_count() + d.active_block_count(), 0);
    assert_eq!(d.get([5, -9, 0]), 0.0);
}

#[test]
fn blocks_mut_rejects_repeated_keys() {
    let mut s = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 1.0).unwrap());
    assert!(matches!(
        s.blocks_mut(&[[0, 0, 0], [1, 0, 0], [0, 0, 0]]),
        Err(GridError::DuplicateBlock(_))
    ));
}

#[test]
fn sparse_memory_follows_occupied_blocks_not_the_bounding_box() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let points = random_walks(300, 16, 0.002, 32);
    let mut a = SparseGrid::new(g);
    splat_density(&mut a, &points).unwrap();
    // The same points plus two markers stretching the box 10x per axis.
    let bounds = hair_core::Aabb::from_points(&points);
    let ext = bounds.extent();
    let mut wide = points.clone();
    wide.push(bounds.min - 4.5 * ext);
    wide.push(bounds.max + 4.5 * ext);
    let mut b = SparseGrid::new(g);
    splat_density(&mut b, &wide).unwrap();
    let ratio = b.memory_bytes() as f64 / a.memory_bytes() as f64;
    assert!(ratio < 1.2, "memory ratio {ratio}");
    let (lo, hi) = g.vertex_bounds(&wide, 0).unwrap().unwrap();
    assert!(DenseGrid::bytes_for_box(lo, hi) as f64 > 100.0 * b.memory_bytes() as f64);
}

/// Clear, then reuse: splat A, clear, probe the old blocks through every
/// activation path (including failing ones), clear, splat B. Blocks are
/// kept (dense) or recycled (sparse) without zeroing when cleared, so the
/// case checks that no old value is ever visible.
struct ReuseCase {
    a: Vec<Vec3>,
    b: Vec<Vec3>,
}

#[derive(PartialEq, Debug)]
struct ReuseOut {
    reused: Bits,
    fresh: Bits,
    momentum: Vec<Bits>,
}

impl Case for ReuseCase {
    type Out = ReuseOut;
    fn run<G: Grid>(&self, g: G) -> ReuseOut {
        let mut g = g;
        splat_density(&mut g, &self.a).unwrap();
        let old = g.active_blocks();
        let v = hair_grid::block_origin(old[0]);
        assert!(g.get(v) != 0.0 || g.block(old[0]).unwrap().iter().any(|&x| x != 0.0));
        g.clear();
        assert_eq!(g.get(v), 0.0);
        // A single activation reads as the background.
        g.add(v, 0.5).unwrap();
        assert!(g.block(old[0]).unwrap()[1..].iter().all(|&x| x == 0.0));
        assert_eq!(g.get(v), 0.5);
        g.clear();
        // A failed batch activation leaves no old values behind.
        assert!(matches!(
            g.blocks_mut(&[old[1], old[2], old[1]]),
            Err(GridError::DuplicateBlock(_))
        ));
        for &b in &old[1..3] {
            assert!(g.block(b).is_none_or(|x| x.iter().all(|&v| v == 0.0)), "{b:?}");
        }
        // Batch activation fills with the background; the raw variant says
        // which blocks are fresh.
        g.clear();
        assert!(
            g.blocks_mut(&old[3..5])
                .unwrap()
                .iter()
                .all(|b| b.iter().all(|&x| x == 0.0))
        );
        let flags: Vec<bool> = g
            .activate_blocks(&old[4..6])
            .unwrap()
            .into_iter()
            .map(|(_, f)| f)
            .collect();
        assert_eq!(flags, [false, true]);
        g.clear();
        splat_density(&mut g, &self.b).unwrap();
        let mut fresh = g.empty_like();
        splat_density(&mut fresh, &self.b).unwrap();
        // Momentum through a velocity grid reused across two splats.
        let mut vg = VelocityGrid::new(g.empty_like());
        let va = vec![Vec3::new(1.0, -2.0, 0.5); self.a.len()];
        let vb: Vec<Vec3> = self.b.iter().map(|p| Vec3::new(p.y, -p.x, 3.0)).collect();
        vg.splat(&self.a, &va).unwrap();
        vg.splat(&self.b, &vb).unwrap();
        let mut vf = VelocityGrid::new(g.empty_like());
        vf.splat(&self.b, &vb).unwrap();
        for k in 0..3 {
            assert_eq!(bits(&vg.momentum[k]), bits(&vf.momentum[k]));
        }
        assert_eq!(bits(&vg.density), bits(&vf.density));
        ReuseOut {
            reused: bits(&g),
            fresh: bits(&fresh),
            momentum: vg.momentum.iter().map(bits).collect(),
        }
    }
}

#[test]
fn cleared_grids_reused_match_fresh_grids_and_never_show_old_values() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let a = random_walks(200, 16, 0.002, 60);
    // B overlaps A's region but is sparser, so many of A's blocks are not rewritten.
    let b = random_walks(30, 16, 0.002, 61);
    let all: Vec<Vec3> = a.iter().chain(&b).copied().collect();
    let out = on_both_backends(&ReuseCase { a, b }, g, &all, 2);
    assert_eq!(out.reused, out.fresh);
}

#[test]
fn a_clone_of_a_cleared_and_refilled_sparse_grid_holds_only_its_blocks() {
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let (a, b) = (random_walks(200, 16, 0.002, 62), random_walks(20, 16, 0.002, 63));
    let mut s = SparseGrid::new(g);
    splat_density(&mut s, &a).unwrap();
    s.clear();
    splat_density(&mut s, &b).unwrap();
    let c = s.clone();
    assert_eq!(bits(&c), bits(&s));
    assert_eq!(c.active_blocks(), s.active_blocks());
    // The clone does not copy the spare blocks kept for reuse.
    assert!(c.memory_bytes() < s.memory_bytes());
}

#[test]
fn dense_activation_outside_the_box_leaves_no_old_values() {
    let g = GridGeometry::new(Vec3::zeros(), 1.0).unwrap();
    let mut d = DenseGrid::new(g, [0; 3], [15; 3]).unwrap();
    d.set([1, 1, 1], 7.0).unwrap();
    d.clear();
    assert!(matches!(
        d.blocks_mut(&[[0, 0, 0], [5, 0, 0]]),
        Err(GridError::OutOfBounds { .. })
    ));
    assert!(d.block([0, 0, 0]).is_none_or(|b| b.iter().all(|&x| x == 0.0)));
    assert_eq!(d.get([1, 1, 1]), 0.0);
}
