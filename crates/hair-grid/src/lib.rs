//! # hair-grid: volumetric grids for hair
//!
//! The grids of Petrovic, Henne and Anderson, "Volumetric Methods for
//! Simulation and Rendering of Hair" (DESIGN 1.1-1.3): density and velocity
//! splatting, sampling, the momentum-conserving smoothing filter and the
//! density-target force, on a hashed sparse-block grid and a dense reference.
//!
//! ## Geometry and storage
//! A [`GridGeometry`] places a Cartesian grid of cell size `h` at origin `o`;
//! a world point `P` has grid coordinates `p = (P - o) / h`, computed in
//! `f64` so points far from the origin keep exact cell fractions. A [`Grid`]
//! is a scalar field on grid vertices ([`Vertex`] = `[i32; 3]`) stored in
//! 8^3 blocks. Two backends run the same algorithms bit for bit:
//! [`DenseGrid`] (a fixed box, blocks found by arithmetic) and [`SparseGrid`]
//! (blocks in one arena, found through one hashbrown table keyed by packed
//! block coordinates, see [`hash`]; memory follows the occupied blocks).
//!
//! ## Equations
//! - Density (paper eq. 1), tent weights on the 8 corners of `p`'s cell:
//!   `w(p, x,y,z) = (1 - |p.x - x|)(1 - |p.y - y|)(1 - |p.z - z|)`,
//!   `D[v] = sum_i w(p_i, v)` ([`splat_density`]). The weights of a point
//!   sum to 1, so `sum D = N`, and `sum_v w v = p` (first moment).
//! - Velocity: momentum `M[v] = sum_i w(p_i, v) v_i` and `V = M / D` where
//!   `D > 0` ([`splat_momentum`], [`VelocityGrid`]).
//! - Smoothing (DESIGN 1.2): the separable `[1, 2, 1] / 4` filter on `M` and
//!   `D`, then `V = M / D`; total momentum is unchanged and the kinetic
//!   energy `1/2 sum |M|^2 / D` cannot rise ([`VelocityGrid::smoothed`]).
//! - Density target (paper eq. 3): `E = 1/2 sum_v (Ds - Dt)^2` and
//!   `F_i = -dE/dP_i`; with `Dd = Ds - Dt` and `a = 1 - f` for the fraction
//!   `f` of `p_i` in its cell, `Fx = ay az (Dd(x,y,z) - Dd(x+1,y,z)) + ...`
//!   in grid units, divided by `h` for world units; exactly 0 on grid planes
//!   ([`density_target_forces`], [`density_target_energy`]).
//!
//! Splatting is parallel (rayon, the caller's pool) and gives bit-identical
//! grids for any thread count: points are bucketed by block, scattered into
//! per-block tiles, and merged in a fixed order ([`Splatter`]).
//!
//! ```
//! use hair_core::Vec3;
//! use hair_grid::{Grid, GridGeometry, SparseGrid, VelocityGrid, sample, splat_density};
//!
//! let geom = GridGeometry::new(Vec3::zeros(), 0.002).unwrap(); // 2 mm cells
//! let points = [Vec3::new(0.0031, -0.0007, 0.0102), Vec3::new(0.0040, 0.0, 0.0100)];
//!
//! let mut density = SparseGrid::new(geom);
//! splat_density(&mut density, &points).unwrap();
//! assert!((density.total() - 2.0).abs() < 1e-6); // partition of unity
//! assert!(sample(&density, &points[0]).unwrap() > 0.0);
//!
//! let mut vel = VelocityGrid::new(SparseGrid::new(geom));
//! vel.splat(&points, &[Vec3::x(), Vec3::x()]).unwrap();
//! let smooth = vel.smoothed(1).unwrap();
//! assert_eq!(smooth.sample_velocity(&points[0]), Some(Vec3::x()));
//! let out = hair_grid::to_dense(&smooth.density).unwrap(); // for .npy export
//! assert_eq!(out.shape.len(), 3);
//! ```

pub mod bench;
mod dense;
mod diagnose;
mod error;
mod export;
mod geometry;
mod grid;
pub mod hash;
mod npy;
mod sample;
mod smooth;
mod sparse;
mod splat;
mod strands;
mod target;
mod velocity;

pub use dense::DenseGrid;
pub use diagnose::{GridDiagnosis, diagnose};
pub use error::GridError;
pub use export::{DenseArray, to_dense, to_dense_box};
pub use geometry::{CellPoint, GridGeometry, MAX_GRID_COORD, Vertex};
pub use grid::{
    BLOCK_DIM, BLOCK_LEN, Block, BlockCoord, BlockReader, Grid, block_of, block_order, block_origin,
    block_vertex, local_index,
};
pub use npy::{save_npy, write_npy};
pub use sample::{sample, sample_gradient, sample_gradient_many, sample_many};
pub use smooth::{filter_121, filter_121_into, passes_for_radius, smooth};
pub use sparse::SparseGrid;
pub use splat::{SplatPhase, Splatter, splat_density, splat_density_direct, splat_momentum};
pub use strands::strand_samples;
pub use target::{density_target_energy, density_target_forces};
pub use velocity::{VelocityGrid, corner_velocity};
