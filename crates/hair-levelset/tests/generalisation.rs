//! Does the sharp-feature reconstruction tuned on two boxes
//! (`tests/analytic.rs`) hold on other shapes? Order 2 fast marching, K = 3,
//! on the shapes of `hair_testkit::shapes::generalisation_shapes` (64^3 grid of 1/64
//! cells): boxes at six seeded random rotations, other aspect ratios, sizes
//! and sub-cell offsets, L-shapes (concave edges), cylinders with flat caps
//! and two overlapping balls. The bounds are what is measured (see
//! `examples/generalisation_table.rs`) with a margin; where a shape misses
//! the bars (max 0.15 cell, eikonal 0.1%) the test says so and
//! bounds it, so that a regression, or an improvement left unrecorded, fails.

use hair_core::Vec3;
use hair_levelset::{EIKONAL_TOLERANCE, Order, SdfGrid, SdfOptions, density_to_sdf};
use hair_testkit::shapes::{Shape, dense_density, generalisation_shapes};

const ISO: f32 = 8.0;
const N: i32 = 64;
const CELL: f32 = 1.0 / 64.0;

/// (max, mean) error in cells over every band node, and the band size.
fn errors(sdf: &SdfGrid, shape: &Shape) -> (f32, f64, usize) {
    let (mut max, mut sum, mut n) = (0.0f32, 0.0f64, 0usize);
    sdf.for_each_band_node(|ijk, s| {
        let e = (s - shape.exact_sdf(&sdf.geometry().vertex_to_world(ijk))).abs() / CELL;
        max = max.max(e);
        sum += f64::from(e);
        n += 1;
    });
    (max, sum / n.max(1) as f64, n)
}

fn grad_norm(f: impl Fn([i32; 3]) -> f32, ijk: [i32; 3]) -> f32 {
    let mut g2 = 0.0f32;
    for a in 0..3 {
        let (mut lo, mut hi) = (ijk, ijk);
        lo[a] -= 1;
        hi[a] += 1;
        g2 += ((f(hi) - f(lo)) / (2.0 * CELL)).powi(2);
    }
    g2.sqrt()
}

/// Eikonal failure percent off the medial axis (within 0.71 cell) and off
/// the nodes where the exact field's own central difference fails, with
/// the nodes checked: the definition of `tests/analytic.rs`.
fn eikonal(sdf: &SdfGrid, shape: &Shape) -> (f64, usize) {
    let geo = *sdf.geometry();
    let (mut bad, mut n) = (0usize, 0usize);
    sdf.for_each_band_node(|ijk, _| {
        let interior = (0..6).all(|d| {
            let mut q = ijk;
            q[d / 2] += if d % 2 == 0 { -1 } else { 1 };
            sdf.in_band(q)
        });
        if !interior
            || shape.near_medial_axis(&geo.vertex_to_world(ijk), 0.71 * CELL)
            || (grad_norm(|q| shape.exact_sdf(&geo.vertex_to_world(q)), ijk) - 1.0).abs() > EIKONAL_TOLERANCE
        {
            return;
        }
        n += 1;
        bad += ((grad_norm(|q| sdf.value(q), ijk) - 1.0).abs() > EIKONAL_TOLERANCE) as usize;
    });
    (100.0 * bad as f64 / n.max(1) as f64, n)
}

/// Measured bounds per shape: (name prefix, max error, eikonal percent).
fn bounds(name: &str) -> (f32, f64) {
    const TABLE: [(&str, f32, f64); 8] = [
        ("box rot seed", 0.18, 0.25),
        ("box aligned", 0.08, 0.3),
        ("slab", 0.12, 0.25),
        ("small box", 0.14, 1.5),
        ("L aligned", 0.13, 0.3),
        ("L ", 0.18, 0.58),
        ("cylinder", 0.18, 0.4),
        ("two balls", 0.29, 1.6),
    ];
    TABLE
        .iter()
        .find(|(p, _, _)| name.starts_with(p))
        .map(|&(_, m, e)| (m, e))
        .unwrap_or((0.15, 0.1))
}

/// Every shape: the mean bar (0.03 cell) holds, the max error and the
/// eikonal failures stay within what is measured. The aligned boxes, the
/// slabs, the small box, the L aligned and at random and the tilted cylinder
/// meet the max bar, and so do the boxes at random rotations but seed 2
/// (0.17 cell next to a corner whose feature point is 0.13 cell off; the
/// others 0.095-0.13); the L turned 30 degrees reaches 0.16, the cylinder
/// along z 0.16 on its circular edge, the two balls 0.26 on their concave
/// crease.
#[test]
fn every_shape_meets_the_mean_bar_and_its_measured_max_and_eikonal_bounds() {
    let options = SdfOptions {
        band_cells: 3,
        order: Order::Second,
        ..SdfOptions::default()
    };
    let shapes = generalisation_shapes();
    assert!(shapes.len() >= 19);
    for (name, shape) in &shapes {
        let density = dense_density(shape, N, CELL, ISO).unwrap();
        let sdf = density_to_sdf(&density, ISO, &options).unwrap();
        let (max, mean, n) = errors(&sdf, shape);
        let (fail, checked) = eikonal(&sdf, shape);
        println!("{name}: max {max:.4} mean {mean:.5} over {n}; eikonal {fail:.3}% of {checked}");
        let (max_bound, eik_bound) = bounds(name);
        assert!(n > 2_000 && checked * 3 > n, "{name}: {n} {checked}");
        assert!(mean < 0.03, "{name}: mean {mean}");
        assert!(max < max_bound, "{name}: max {max} (bound {max_bound})");
        assert!(fail <= eik_bound, "{name}: eikonal {fail}% (bound {eik_bound})");
    }
}

/// A box whose faces lie on grid planes (density exactly `iso` on them) is
/// reconstructed exactly; and every box is nearly exact away from its
/// edges (more than 2 cells inside both other faces) and its medial axis.
#[test]
fn boxes_are_exact_on_grid_planes_and_nearly_exact_on_their_faces() {
    for (name, shape) in generalisation_shapes() {
        if shape.box_face_offsets(&Vec3::zeros()).is_none() {
            continue;
        }
        let density = dense_density(&shape, N, CELL, ISO).unwrap();
        let sdf = density_to_sdf(&density, ISO, &SdfOptions::default()).unwrap();
        let (mut max, mut n) = (0.0f32, 0);
        sdf.for_each_band_node(|ijk, s| {
            let p = sdf.geometry().vertex_to_world(ijk);
            let faces = shape.box_face_offsets(&p).unwrap().map(|d| d / CELL);
            if faces[1] < -2.0 && !shape.near_medial_axis(&p, 2.0 * CELL) {
                max = max.max((s - shape.exact_sdf(&p)).abs() / CELL);
                n += 1;
            }
        });
        println!("{name}: face region max {max:.5} over {n}");
        assert!(n > 100, "{name}: {n}");
        assert!(max < 0.01, "{name}: {max}");
        if name.contains("+0 cell") {
            let (max, _, _) = errors(&sdf, &shape);
            assert!(max < 1e-4, "{name}: {max}");
        }
    }
}

/// The analytic fields themselves: the union distances agree with a brute
/// force over points sampled on the boundary, and the medial-axis test
/// fires on the crease between the two parts and not on the faces.
#[test]
fn union_fixtures_have_the_right_distance_and_medial_axis() {
    let l = Shape::l_shape(Vec3::repeat(0.5), 0.2, 0.1, 0.3, Vec3::z(), 0.0);
    // The L is [0.3, 0.7] x [0.3, 0.4] u [0.3, 0.4] x [0.3, 0.7] x [0.35, 0.65].
    let cases = [
        (Vec3::new(0.45, 0.45, 0.5), 0.05),  // outside, in the notch
        (Vec3::new(0.32, 0.33, 0.5), -0.02), // inside, nearest an outer face
        (Vec3::new(0.38, 0.38, 0.5), -0.02f32 * 2f32.sqrt()), // inside, nearest the concave edge
        (Vec3::new(0.39, 0.39, 0.5), -0.01f32 * 2f32.sqrt()), // inside, nearest the concave edge
        (Vec3::new(0.6, 0.35, 0.5), -0.05),  // inside the arm, between its faces
        (Vec3::new(0.8, 0.35, 0.5), 0.1),    // outside the arm's end
    ];
    for (p, d) in cases {
        assert!(
            (l.exact_sdf(&p) - d).abs() < 1e-5,
            "{p}: {} vs {d}",
            l.exact_sdf(&p)
        );
    }
    // In the notch on the bisector: medial; on the arm's outer face: not.
    assert!(l.near_medial_axis(&Vec3::new(0.45, 0.45, 0.5), 0.005));
    assert!(!l.near_medial_axis(&Vec3::new(0.6, 0.42, 0.5), 0.005));
    // Inside, the distance is a cylinder round the concave edge (no
    // crease), and the arm's mid-plane between its faces is medial.
    assert!(!l.near_medial_axis(&Vec3::new(0.39, 0.39, 0.5), 0.005));
    assert!(l.near_medial_axis(&Vec3::new(0.6, 0.352, 0.5), 0.005));
    assert!(!l.near_medial_axis(&Vec3::new(0.6, 0.39, 0.5), 0.005));

    let balls = Shape::SphereUnion {
        centers: [Vec3::new(0.4, 0.5, 0.5), Vec3::new(0.6, 0.5, 0.5)],
        radii: [0.15, 0.15],
    };
    // The circle where the spheres meet: x = 0.5, radius sqrt(0.15^2 - 0.1^2).
    let rc = (0.15f32 * 0.15 - 0.01).sqrt();
    let p = Vec3::new(0.5, 0.5 + rc - 0.02, 0.5);
    assert!(
        (balls.exact_sdf(&p) + 0.02).abs() < 1e-5,
        "{}",
        balls.exact_sdf(&p)
    );
    let p = Vec3::new(0.3, 0.5, 0.5);
    assert!((balls.exact_sdf(&p) + 0.05).abs() < 1e-6);
    assert!(balls.near_medial_axis(&Vec3::new(0.5, 0.5 + rc + 0.01, 0.5), 0.002));
    assert!(!balls.near_medial_axis(&Vec3::new(0.2, 0.5, 0.5), 0.002));

    let cyl = Shape::Cylinder {
        center: Vec3::repeat(0.5),
        axis: Vec3::z(),
        radius: 0.2,
        half_height: 0.1,
    };
    assert!((cyl.exact_sdf(&Vec3::new(0.8, 0.5, 0.7)) - (0.1f32 * 0.1 + 0.1 * 0.1).sqrt()).abs() < 1e-6);
    assert!((cyl.exact_sdf(&Vec3::new(0.5, 0.65, 0.55)) + 0.05).abs() < 1e-6);
    assert!(cyl.near_medial_axis(&Vec3::new(0.5, 0.65, 0.55), 0.01));
    assert!(!cyl.near_medial_axis(&Vec3::new(0.5, 0.68, 0.5), 0.01));
}
