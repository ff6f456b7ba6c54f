//! Shared fixtures and the backend parity harness.
#![allow(
    dead_code,
    reason = "each test binary uses its own part of the shared helpers"
)]

use hair_core::Vec3;
use hair_grid::{DenseArray, DenseGrid, Grid, GridGeometry, SparseGrid, to_dense};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// A test case written once against the grid trait (ripgrep-style: run on every backend).
pub trait Case {
    /// What the case produces; compared bit for bit between backends.
    type Out: PartialEq + std::fmt::Debug;
    fn run<G: Grid>(&self, empty: G) -> Self::Out;
}

/// Runs `case` on the sparse backend and on a dense grid covering `points`
/// with `pad` vertices to spare, asserts identical outputs, returns the sparse one.
pub fn on_both_backends<C: Case>(case: &C, geometry: GridGeometry, points: &[Vec3], pad: i32) -> C::Out {
    let sparse = case.run(SparseGrid::new(geometry));
    let dense = case.run(DenseGrid::covering(geometry, points, pad).expect("dense box"));
    assert_eq!(sparse, dense, "sparse and dense backends differ");
    sparse
}

/// Dense copy with values as bit patterns, so equality is bitwise.
#[derive(PartialEq, Debug)]
pub struct Bits {
    pub shape: [usize; 3],
    pub vertex_min: [i32; 3],
    pub data: Vec<u32>,
}

pub fn bits<G: Grid>(g: &G) -> Bits {
    let a: DenseArray = to_dense(g).expect("export");
    Bits {
        shape: a.shape,
        vertex_min: a.vertex_min,
        data: a.data.iter().map(|x| x.to_bits()).collect(),
    }
}

pub fn rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

/// Uniform random points in the box `lo .. hi` (world units).
pub fn random_points(n: usize, lo: f32, hi: f32, seed: u64) -> Vec<Vec3> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| Vec3::from_fn(|_, _| r.random_range(lo..hi)))
        .collect()
}

/// Random points of grid geometry `g` whose cell fractions are in
/// `[margin, 1 - margin]` on every axis (away from grid planes).
pub fn points_off_planes(g: &GridGeometry, n: usize, cells: i32, margin: f32, seed: u64) -> Vec<Vec3> {
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let p: [f64; 3] = std::array::from_fn(|_| {
                f64::from(r.random_range(-cells..cells)) + f64::from(r.random_range(margin..1.0 - margin))
            });
            g.to_world(p)
        })
        .collect()
}

/// Strand-like polylines: `strands` random walks of `per` vertices.
pub fn strands(strands: usize, per: usize, step: f32, seed: u64) -> Vec<Vec3> {
    let mut r = rng(seed);
    let mut out = Vec::new();
    for _ in 0..strands {
        let mut p = Vec3::from_fn(|_, _| r.random_range(-0.05f32..0.05));
        for _ in 0..per {
            out.push(p);
            p += Vec3::from_fn(|_, _| r.random_range(-step..step));
        }
    }
    out
}

/// Sum over active vertices of `D(v) * (v - c)` in grid units (f64).
pub fn first_moment<G: Grid>(g: &G, c: [i32; 3]) -> [f64; 3] {
    let mut m = [0f64; 3];
    for b in g.active_blocks() {
        let blk = g.block(b).expect("active");
        for (i, &d) in blk.iter().enumerate() {
            let v = hair_grid::block_vertex(b, i);
            for k in 0..3 {
                m[k] += f64::from(d) * f64::from(v[k] - c[k]);
            }
        }
    }
    m
}

/// Runs `f` on a rayon pool of `threads` threads.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool")
        .install(f)
}
