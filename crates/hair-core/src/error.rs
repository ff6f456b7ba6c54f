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

/// Why a B-spline could not be built or resampled.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SplineError {
    /// A control hull needs at least two points to span a curve.
    #[error("strand {strand}: a B-spline hull needs at least 2 control points, got {count}")]
    TooFewControlPoints {
        /// Strand index (0 for a hull given without a groom).
        strand: usize,
        /// Number of control points found.
        count: usize,
    },
    /// Resampling needs at least the root and the tip.
    #[error("cannot resample to {requested} points; need at least 2 (root and tip)")]
    TooFewSamples {
        /// The number of points asked for.
        requested: usize,
    },
    /// The resampled strands do not fit in a groom.
    #[error(transparent)]
    Groom(#[from] GroomError),
}

/// A generator or fixture parameter out of its valid range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("parameter `{field}` = {value}: {reason}")]
pub struct ParamsError {
    /// The parameter's name, as spelled in a scene file.
    pub field: &'static str,
    /// The rejected value, formatted.
    pub value: String,
    /// What the value must satisfy.
    pub reason: &'static str,
}
