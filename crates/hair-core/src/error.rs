//! Errors for malformed grooms, naming the strand and vertex at fault.

use thiserror::Error;

/// Why a groom was rejected. Indices are zero-based.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GroomError {
    /// The strand offsets do not describe the vertex arrays.
    #[error("strand offsets are inconsistent: {reason}")]
    BadOffsets {
        /// What is wrong with the offsets.
        reason: String,
    },
    /// A per-vertex or per-strand array has the wrong length.
    #[error("{array} has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Name of the array.
        array: &'static str,
        /// Entries present.
        got: usize,
        /// Entries required.
        expected: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("strand {strand}, vertex {vertex}: non-finite coordinate {value:?}")]
    NonFinite {
        /// Strand index.
        strand: usize,
        /// Vertex index within the strand.
        vertex: usize,
        /// The offending position.
        value: [f32; 3],
    },
    /// A strand has fewer than two vertices, so it has no segment.
    #[error("strand {strand} has {count} vertices; a strand needs at least 2")]
    TooFewVertices {
        /// Strand index.
        strand: usize,
        /// Number of vertices found.
        count: usize,
    },
    /// A segment is shorter than the tolerance (coincident vertices).
    #[error(
        "strand {strand}, segment {vertex}-{next}: length {length:e} is below the tolerance {tolerance:e}",
        next = vertex + 1
    )]
    ShortSegment {
        /// Strand index.
        strand: usize,
        /// Index (within the strand) of the segment's first vertex.
        vertex: usize,
        /// The segment's length.
        length: f32,
        /// The minimum length accepted.
        tolerance: f32,
    },
    /// A per-strand thickness is not finite and positive.
    #[error("strand {strand}: thickness {value} is not finite and positive")]
    BadThickness {
        /// Strand index.
        strand: usize,
        /// The offending thickness.
        value: f32,
    },
}
