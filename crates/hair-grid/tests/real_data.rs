//! Checks on the real Sintel groom (../shared/data): the block hash on its
//! real key patterns, and splat invariants at the benchmark's cell size.

use hair_core::Vec3;
use hair_grid::hash::{HashSpread, hash_spread, mix_block_key};
use hair_grid::*;
use hair_testkit::data;
use hair_testkit::threads::with_threads;

fn sintel() -> Option<Vec<Vec3>> {
    Some(data::groom(data::SINTEL_GROOM)?.positions().to_vec())
}

#[test]
fn block_hash_spreads_real_sintel_block_keys() {
    let Some(points) = sintel() else { return };
    assert_eq!(points.len(), 182_400);
    for cell in [0.0005f32, 0.001, 0.002, 0.004] {
        let g = GridGeometry::new(Vec3::zeros(), cell).unwrap();
        let mut s = SparseGrid::new(g);
        splat_density(&mut s, &points).unwrap();
        let keys = s.active_blocks();
        let HashSpread { groups, tags } = hash_spread(&keys, mix_block_key);
        assert!(
            groups < 3.0 && tags < 3.0,
            "cell {cell}: {} keys, groups {groups}, tags {tags}",
            keys.len()
        );
        // The identity on packed keys clumps every tag: the failure the check guards against.
        assert!(hash_spread(&keys, |k| k).tags > 50.0);
    }
}

#[test]
fn sintel_density_at_2mm_sums_to_the_vertex_count_on_both_backends() {
    let Some(points) = sintel() else { return };
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let mut s = SparseGrid::new(g);
    let mut d = DenseGrid::covering(g, &points, 1).unwrap();
    splat_density(&mut s, &points).unwrap();
    splat_density(&mut d, &points).unwrap();
    assert_eq!(s.active_blocks(), d.active_blocks());
    for b in s.active_blocks() {
        assert_eq!(
            s.block(b).map(|x| x.map(f32::to_bits)),
            d.block(b).map(|x| x.map(f32::to_bits))
        );
    }
    let n = points.len() as f64;
    assert!((s.total() - n).abs() / n < 1e-6);
    let diag = diagnose(&s);
    assert_eq!(diag.non_finite, 0);
    assert!(diag.min >= 0.0);
    // Sparse memory is a fraction of the dense box.
    assert!(s.memory_bytes() < d.memory_bytes());
}

/// Every active block's values as bits, in canonical order.
fn block_bits<G: Grid>(g: &G) -> Vec<(BlockCoord, Vec<u32>)> {
    g.active_blocks()
        .into_iter()
        .map(|b| {
            (
                b,
                g.block(b).map_or_else(Vec::new, |x| x.map(f32::to_bits).to_vec()),
            )
        })
        .collect()
}

#[test]
fn sintel_splats_are_bit_identical_on_1_and_2_threads_with_reused_scratch_and_grids() {
    let Some(points) = sintel() else { return };
    let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
    let vel: Vec<Vec3> = points
        .iter()
        .map(|p| Vec3::new(p.y.sin(), p.z.cos(), 0.5 * p.x))
        .collect();
    let run = |threads| {
        with_threads(threads, || {
            // Each grid and the splatter are used twice: the second splat
            // runs on recycled blocks and scratch memory, as in a simulation.
            let mut splatter = Splatter::new();
            let mut vg = VelocityGrid::new(SparseGrid::new(g));
            vg.splat_with(&mut splatter, &points[..50_000], &vel[..50_000])
                .unwrap();
            vg.splat_with(&mut splatter, &points, &vel).unwrap();
            let mut d = DenseGrid::covering(g, &points, 1).unwrap();
            splatter.density(&mut d, &points[1000..]).unwrap();
            d.clear();
            splatter.density(&mut d, &points).unwrap();
            let mut s = SparseGrid::new(g);
            splat_density(&mut s, &points).unwrap();
            let mut out = vec![block_bits(&vg.density), block_bits(&d), block_bits(&s)];
            out.extend(vg.momentum.iter().map(block_bits));
            out
        })
    };
    let one = run(1);
    assert_eq!(one, run(2));
    // Density alone, density with momentum, sparse and dense: one result.
    assert_eq!(one[0], one[1]);
    assert_eq!(one[0], one[2]);
}
