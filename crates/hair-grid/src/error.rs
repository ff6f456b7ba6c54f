//! Errors of grid construction, splatting and export.

use thiserror::Error;

use crate::{BlockCoord, Vertex};

/// Why a grid operation was refused.
#[derive(Debug, Error)]
pub enum GridError {
    /// The cell size is not a finite positive number.
    #[error("cell size {0} is not a finite positive number")]
    BadCellSize(f32),
    /// The grid origin has a NaN or infinite coordinate.
    #[error("grid origin {0:?} is not finite")]
    BadOrigin([f32; 3]),
    /// An input point is NaN or infinite.
    #[error("point {index}: non-finite coordinate {value:?}")]
    NonFinite {
        /// Index of the point in the input slice.
        index: usize,
        /// The offending value.
        value: [f32; 3],
    },
    /// An input point lies further from the origin than the grid can address
    /// ([`crate::MAX_GRID_COORD`] cells).
    #[error("point {index} at {value:?} is more than {max} cells from the grid origin")]
    OutOfRange {
        /// Index of the point in the input slice.
        index: usize,
        /// The offending position (world units).
        value: [f32; 3],
        /// The largest grid coordinate accepted, in cells.
        max: f64,
    },
    /// A write touched a block outside a dense grid's fixed box.
    #[error("block {block:?} is outside the dense grid's blocks {min:?}..={max:?}")]
    OutOfBounds {
        /// The block that was written.
        block: BlockCoord,
        /// Lowest block of the box.
        min: BlockCoord,
        /// Highest block of the box.
        max: BlockCoord,
    },
    /// The same block was requested twice in one [`crate::Grid::blocks_mut`] call.
    #[error("block {0:?} requested twice")]
    DuplicateBlock(BlockCoord),
    /// A vertex index is outside the addressable range.
    #[error("vertex {0:?} is outside the addressable range")]
    BadVertex(Vertex),
    /// Two per-point arrays have different lengths.
    #[error("{what} has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Which array.
        what: &'static str,
        /// Entries present.
        got: usize,
        /// Entries required.
        expected: usize,
    },
    /// Two grids that must share a geometry do not.
    #[error("grids have different geometry: {0}")]
    GeometryMismatch(String),
    /// A dense grid would be too large to allocate.
    #[error("dense grid of {blocks} blocks ({bytes} bytes) cannot be allocated")]
    TooLarge {
        /// Number of 8^3 blocks requested.
        blocks: u64,
        /// Bytes requested.
        bytes: u64,
    },
    /// The box around the points holds more cells than a grid may span.
    #[error(
        "the points span {:.4} x {:.4} x {:.4} (their length unit), {:.0} x {:.0} x {:.0} cells of {cell}: \
         {count:.2e} cells, over the limit of {limit:.2e}; {hint}",
        extent[0], extent[1], extent[2], cells[0], cells[1], cells[2]
    )]
    BoxTooLarge {
        /// Extent of the points' box.
        extent: [f32; 3],
        /// Cells along x, y, z, margin included.
        cells: [f64; 3],
        /// The cell size.
        cell: f32,
        /// Cells of the box.
        count: f64,
        /// The largest box allowed ([`crate::MAX_BOX_CELLS`]).
        limit: f64,
        /// What to change: the margin when it is most of the box, else a
        /// cell size giving about 200 cells across the largest side.
        hint: String,
    },
    /// Writing an export failed.
    #[error("writing {what}: {source}")]
    Io {
        /// What was being written (file name or description).
        what: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}
