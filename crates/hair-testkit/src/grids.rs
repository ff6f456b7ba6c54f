//! Grid test helpers: the backend parity harness (a case written once
//! against the [`Grid`] trait, run on the sparse and the dense backend and
//! compared bit for bit), bitwise copies, random points and moments.

use hair_core::Vec3;
use hair_grid::{DenseArray, DenseGrid, Grid, GridGeometry, SparseGrid, to_dense};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// A test case written once against the grid trait, to run on every backend.
pub trait Case {
    /// What the case produces; compared bit for bit between backends.
    type Out: PartialEq + std::fmt::Debug;
    /// Runs the case on `empty`, a grid with nothing splatted yet.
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
    /// Nodes along x, y, z.
    pub shape: [usize; 3],
    /// Index of the first node.
    pub vertex_min: [i32; 3],
    /// Values as bit patterns, x fastest.
    pub data: Vec<u32>,
}

/// The grid exported to a dense array, as bit patterns.
pub fn bits<G: Grid>(g: &G) -> Bits {
    let a: DenseArray = to_dense(g).expect("export");
    Bits {
        shape: a.shape,
        vertex_min: a.vertex_min,
        data: a.data.iter().map(|x| x.to_bits()).collect(),
    }
}

/// The seeded generator of the grid tests.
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
