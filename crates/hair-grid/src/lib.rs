//! # hair-grid: volumetric grids for hair
//!
//! The grids of Petrovic, Henne and Anderson, "Volumetric Methods for
//! Simulation and Rendering of Hair" (DESIGN 1.1-1.3).
//!
//! A [`GridGeometry`] places a Cartesian grid of cell size `h` at origin `o`;
//! a world point `P` has grid coordinates `p = (P - o) / h`. The [`Grid`]
//! trait is a scalar field on the grid vertices, stored in 8^3 blocks, with
//! two backends: [`DenseGrid`] (a fixed box, blocks found by arithmetic; the
//! reference) and [`SparseGrid`] (blocks in an arena found through one
//! hashbrown table keyed by packed block coordinates, see [`hash`]).
//!
//! ```
//! use hair_core::Vec3;
//! use hair_grid::{Grid, GridGeometry, SparseGrid};
//! let geom = GridGeometry::new(Vec3::zeros(), 0.5).unwrap();
//! let mut g = SparseGrid::new(geom);
//! g.set([-3, 4, 9], 2.0).unwrap();
//! assert_eq!(g.get([-3, 4, 9]), 2.0);
//! assert_eq!(g.get([0, 0, 0]), 0.0);
//! assert_eq!(g.active_block_count(), 1);
//! ```

pub mod bench;
mod dense;
mod error;
mod export;
mod geometry;
mod grid;
pub mod hash;
mod sample;
mod smooth;
mod sparse;
mod splat;
mod target;
mod velocity;

pub use dense::DenseGrid;
pub use error::GridError;
pub use export::{DenseArray, to_dense, to_dense_box};
pub use geometry::{CellPoint, GridGeometry, MAX_GRID_COORD, Vertex};
pub use grid::{
    BLOCK_DIM, BLOCK_LEN, Block, BlockCoord, Grid, block_of, block_order, block_origin, block_vertex,
    local_index,
};
pub use sample::{sample, sample_gradient, sample_gradient_many, sample_many};
pub use smooth::{filter_121, passes_for_radius, smooth};
pub use sparse::SparseGrid;
pub use splat::{Splatter, splat_density, splat_density_direct, splat_momentum};
pub use target::{density_target_energy, density_target_forces};
pub use velocity::VelocityGrid;
