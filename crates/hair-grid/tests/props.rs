//! Property tests: splat invariants and backend parity on arbitrary inputs,
//! including points snapped onto grid vertices and planes.

use hair_core::Vec3;
use hair_grid::*;
use hair_testkit::grids::*;
use hair_testkit::threads::with_threads;
use proptest::prelude::*;

/// A coordinate in grid units: anywhere, or snapped to a plane.
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -40.0f64..40.0,
        1 => (-40i32..40).prop_map(f64::from),
        1 => (-5i32..5).prop_map(|b| f64::from(b * 8 - 1) + 0.999_999),
    ]
}

fn cloud() -> impl Strategy<Value = (Vec<[f64; 3]>, f32, [f32; 3], [f64; 3])> {
    (
        prop::collection::vec([coord(), coord(), coord()], 1..200),
        prop_oneof![Just(0.002f32), Just(0.25), Just(1.0), 0.001f32..3.0],
        [-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0],
        // Offset of the cloud from the origin, up to 1e4 cells.
        prop_oneof![
            Just([0.0; 3]),
            [-1.0e4f64..1.0e4, -1.0e4f64..1.0e4, -1.0e4f64..1.0e4]
        ],
    )
}

fn world(g: &GridGeometry, grid_pts: &[[f64; 3]], offset: [f64; 3]) -> Vec<Vec3> {
    grid_pts
        .iter()
        .map(|p| {
            g.to_world([
                p[0] + offset[0].round(),
                p[1] + offset[1].round(),
                p[2] + offset[2].round(),
            ])
        })
        .collect()
}

struct DensityBits<'a>(&'a [Vec3]);

impl Case for DensityBits<'_> {
    type Out = (Bits, Vec<BlockCoord>);
    fn run<G: Grid>(&self, mut g: G) -> Self::Out {
        splat_density(&mut g, self.0).unwrap();
        (bits(&g), g.active_blocks())
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn splat_sums_to_point_count_on_both_backends((pts, h, origin, offset) in cloud()) {
        let g = GridGeometry::new(Vec3::from(origin), h).unwrap();
        let points = world(&g, &pts, offset);
        let (b, _) = on_both_backends(&DensityBits(&points), g, &points, 1);
        let total: f64 = b.data.iter().map(|&x| f64::from(f32::from_bits(x))).sum();
        let n = points.len() as f64;
        prop_assert!(((total - n) / n).abs() < 1e-6, "total {} for {}", total, n);
        prop_assert!(b.data.iter().all(|&x| f32::from_bits(x) >= 0.0));
    }

    #[test]
    fn splat_keeps_the_first_moment((pts, h, origin, offset) in cloud()) {
        let g = GridGeometry::new(Vec3::from(origin), h).unwrap();
        let points = world(&g, &pts, offset);
        let mut s = SparseGrid::new(g);
        splat_density(&mut s, &points).unwrap();
        let c = g.locate(&points[0]).unwrap().lower;
        let m = first_moment(&s, c);
        for k in 0..3 {
            let want: f64 = points.iter().map(|p| g.to_grid(p)[k] - f64::from(c[k])).sum();
            let scale = want.abs().max(points.len() as f64);
            prop_assert!((m[k] - want).abs() / scale < 1e-6, "axis {}: {} vs {}", k, m[k], want);
        }
    }

    #[test]
    fn fast_splat_matches_direct_splat((pts, h, origin, offset) in cloud()) {
        let g = GridGeometry::new(Vec3::from(origin), h).unwrap();
        let points = world(&g, &pts, offset);
        let mut fast = SparseGrid::new(g);
        let mut direct = SparseGrid::new(g);
        splat_density(&mut fast, &points).unwrap();
        splat_density_direct(&mut direct, &points).unwrap();
        for b in fast.active_blocks().into_iter().chain(direct.active_blocks()) {
            for i in 0..BLOCK_LEN {
                let v = block_vertex(b, i);
                prop_assert!((fast.get(v) - direct.get(v)).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn splat_is_independent_of_thread_count((pts, h, origin, offset) in cloud()) {
        let g = GridGeometry::new(Vec3::from(origin), h).unwrap();
        let points = world(&g, &pts, offset);
        let one = with_threads(1, || on_both_backends(&DensityBits(&points), g, &points, 1));
        let two = with_threads(2, || on_both_backends(&DensityBits(&points), g, &points, 1));
        prop_assert_eq!(one, two);
    }

    #[test]
    fn located_fractions_are_in_unit_interval(p in [-1.0e4f32..1.0e4, -1.0e4f32..1.0e4, -1.0e4f32..1.0e4], h in 1e-4f32..10.0) {
        let g = GridGeometry::new(Vec3::new(0.3, -0.7, 0.1), h).unwrap();
        if let Some(c) = g.locate(&Vec3::from(p)) {
            for k in 0..3 {
                prop_assert!((0.0..1.0).contains(&c.frac[k]));
            }
            let w = c.weights();
            prop_assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        }
    }
}
