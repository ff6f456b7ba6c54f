//! # hair-grid: volumetric grids for hair
//!
//! The grids of Petrovic, Henne and Anderson, "Volumetric Methods for
//! Simulation and Rendering of Hair" (Pixar): hair splatted into a density
//! grid (paper eq. 1), the velocity grid and its momentum-conserving
//! smoothing filter that couple hairs to their neighbours (section 5.1), and
//! the density-target energy and force that steer a groom towards a shape
//! (section 5.2, eq. 3). Around them: sampling, strand sample points, dense
//! export and the workspace's `.npy` writer.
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
//! **Density (paper eq. 1).** The tent weight of point `p` at vertex
//! `(x, y, z)`, non-zero only on the 8 corners of `p`'s cell, and the
//! density at a vertex ([`splat_density`], [`Splatter`]):
//!
//! ```text
//! w(p, x,y,z) = (1 - |p.x - x|) (1 - |p.y - y|) (1 - |p.z - z|)
//! D[x,y,z]    = sum_i w(p_i, x,y,z)
//! ```
//!
//! The weights of one point sum to 1, so `sum D = N` for `N` points, and keep
//! its first moment, `sum_v w(p, v) v = p`.
//!
//! **Velocity grid and smoothing (paper section 5.1).** Points with
//! velocities `v_i` also splat momentum; velocity is momentum over density
//! ([`splat_momentum`], [`VelocityGrid`]). The smoothing filter is the
//! separable `K = [1, 2, 1] / 4` along x, then y, then z, applied to
//! momentum and density alike, velocity divided out afterwards
//! ([`VelocityGrid::smoothed`], [`filter_121`], [`smooth`]):
//!
//! ```text
//! M[v] = sum_i w(p_i, v) v_i          V[v] = M[v] / D[v]   where D[v] > 0
//! M' = K * M,   D' = K * D,           V'   = M' / D'
//! ```
//!
//! Each pass hands every value out with weights summing to 1, so total
//! momentum `sum M` and total density are unchanged; as `|m|^2 / d` is
//! jointly convex and 1-homogeneous, the kinetic energy `1/2 sum |M|^2 / D`
//! cannot rise. A drag towards the sampled `V` therefore acts as a viscosity
//! between neighbouring hairs and never adds energy.
//!
//! **Density targets (paper section 5.2, eq. 3).** With `Ds` the simulated
//! and `Dt` the target density, `Dd = Ds - Dt`, `(x, y, z)` the lower corner
//! of `p_i`'s cell, `f` the fraction of `p_i` in it and `a = 1 - f`
//! ([`density_target_energy`], [`density_target_forces`]):
//!
//! ```text
//! E   = 1/2 sum_v (Ds[v] - Dt[v])^2          F_i = -dE/dP_i
//! F_x = ay az (Dd(x,y,z)   - Dd(x+1,y,z))   + fy az (Dd(x,y+1,z)   - Dd(x+1,y+1,z))
//!     + ay fz (Dd(x,y,z+1) - Dd(x+1,y,z+1)) + fy fz (Dd(x,y+1,z+1) - Dd(x+1,y+1,z+1))
//! ```
//!
//! and `F_y`, `F_z` likewise, in grid units (divide by `h` for world units).
//! `E` is not differentiable where a coordinate lies exactly on a grid
//! plane; that component is taken as exactly 0 there.
//!
//! ## Determinism
//! Splatting is parallel (rayon, the caller's pool) and gives bit-identical
//! grids for any thread count: points are bucketed by block, scattered into
//! per-block tiles, and merged in a fixed order ([`Splatter`]).
//!
//! ## Example
//! ```
//! use hair_core::Vec3;
//! use hair_grid::{Grid, GridGeometry, SparseGrid, VelocityGrid, sample, splat_density};
//!
//! let geom = GridGeometry::new(Vec3::zeros(), 0.002).unwrap(); // 2 mm cells
//! let points = [Vec3::new(0.0031, -0.0007, 0.0102), Vec3::new(0.0040, 0.0, 0.0100)];
//!
//! // Density (eq. 1): the tent weights of each point sum to 1.
//! let mut density = SparseGrid::new(geom);
//! splat_density(&mut density, &points).unwrap();
//! assert!((density.total() - 2.0).abs() < 1e-6);
//! assert!(sample(&density, &points[0]).unwrap() > 0.0);
//!
//! // Velocity grid (section 5.1): smoothing keeps a uniform flow uniform.
//! let mut vel = VelocityGrid::new(SparseGrid::new(geom));
//! vel.splat(&points, &[Vec3::x(), Vec3::x()]).unwrap();
//! let smooth = vel.smoothed(1).unwrap();
//! assert_eq!(smooth.sample_velocity(&points[0]), Some(Vec3::x()));
//!
//! // Density target (eq. 3): no force when the density is on target.
//! let forces = hair_grid::density_target_forces(&density, &density, &points).unwrap();
//! assert!(forces.iter().all(|f| f.norm() == 0.0));
//!
//! // Dense export, written as .npy (C order, shape [nz, ny, nx]).
//! let out = hair_grid::to_dense(&smooth.density).unwrap();
//! let mut npy = Vec::new();
//! out.write_npy(&mut npy).unwrap();
//! assert_eq!(&npy[..6], b"\x93NUMPY");
//! ```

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
pub use geometry::{CellPoint, GridGeometry, MAX_BOX_CELLS, MAX_GRID_COORD, Vertex};
pub use grid::{
    BLOCK_DIM, BLOCK_LEN, Block, BlockCoord, BlockReader, Grid, block_of, block_order, block_origin,
    block_vertex, local_index,
};
pub use npy::{save_npy, write_npy};
pub use sample::{collect_located, interpolate, sample, sample_gradient, sample_gradient_many, sample_many};
pub use smooth::{filter_121, filter_121_into, passes_for_radius, smooth};
pub use sparse::SparseGrid;
pub use splat::{SplatPhase, Splatter, splat_density, splat_density_direct, splat_momentum};
pub use strands::strand_samples;
pub use target::{density_target_energy, density_target_forces, target_force_at};
pub use velocity::{VelocityGrid, corner_velocity};
