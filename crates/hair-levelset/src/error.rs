//! Why a signed distance field could not be built or written.

use std::path::PathBuf;

use thiserror::Error;

/// Errors of [`density_to_sdf`](crate::density_to_sdf) and of writing its `.npy` exports.
#[derive(Debug, Error)]
pub enum LevelSetError {
    /// The density grid holds no positive value, so there is no hair.
    #[error("the density grid is empty (no node holds a positive density)")]
    EmptyGrid,
    /// No node exceeds the iso value, so the shell `D = iso` does not exist.
    #[error("iso value {iso} is not below the maximum density {max_density}: there is no shell")]
    NoShell {
        /// The requested iso value.
        iso: f32,
        /// The largest density in the grid.
        max_density: f32,
    },
    /// The iso value is negative or not finite (empty space, density 0, must be outside).
    #[error("iso value {iso} must be finite and non-negative")]
    InvalidIso {
        /// The requested iso value.
        iso: f32,
    },
    /// A band of zero cells holds no distance at all.
    #[error("the narrow band must be at least 1 cell wide, got {band_cells}")]
    ZeroBand {
        /// The requested band width in cells.
        band_cells: u32,
    },
    /// Inactive grid vertices read as a density above the iso value, so
    /// all of unbounded space would be inside the hair.
    #[error("the grid background {background} is above the iso value {iso}")]
    InsideBackground {
        /// The grid's background value.
        background: f32,
        /// The requested iso value.
        iso: f32,
    },
    /// A grid operation failed (a non-positive cell size is reported here,
    /// by [`hair_grid::GridGeometry::new`]).
    #[error(transparent)]
    Grid(#[from] hair_grid::GridError),
    /// A density value is NaN or infinite.
    #[error("density at node {index:?} is not finite ({value})")]
    NonFiniteDensity {
        /// Grid index `[x, y, z]` of the node.
        index: [i32; 3],
        /// The value found.
        value: f32,
    },
    /// The band would need more blocks than node ids can address.
    #[error("the narrow band needs more than {blocks} blocks of 8^3 nodes or leaves the addressable range")]
    BandTooLarge {
        /// Blocks allocated when the limit was hit.
        blocks: usize,
    },
    /// The density's active blocks reach beyond `+-2^20` nodes from the grid
    /// origin, past what the packed cell keys can tell apart (1 km at 1 mm).
    #[error("the density grid's active nodes {min:?}..={max:?} reach beyond +-2^20 from the origin")]
    GridTooFar {
        /// Lowest active node.
        min: [i32; 3],
        /// Highest active node.
        max: [i32; 3],
    },
    /// An export region is too large to hold in memory (more than 2^31 values).
    #[error("export region {min:?}..={max:?} is too large")]
    BadRegion {
        /// Lowest node index of the region.
        min: [i32; 3],
        /// Highest node index of the region.
        max: [i32; 3],
    },
    /// Writing an output file failed.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}
