//! Errors of the shading crate, naming the array, strand or file at fault.

use std::path::PathBuf;

use thiserror::Error;

/// Why a shading or rendering call was rejected.
#[derive(Debug, Error)]
pub enum ShadeError {
    /// A per-vertex or per-strand array does not match the groom.
    #[error("{array} has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Name of the array.
        array: &'static str,
        /// Entries present.
        got: usize,
        /// Entries required.
        expected: usize,
    },
    /// Two grooms that should share a topology (rest and deformed) do not.
    #[error("strand {strand} has {got} vertices in the deformed groom but {expected} at rest")]
    TopologyMismatch {
        /// Strand index.
        strand: usize,
        /// Vertices in the deformed strand.
        got: usize,
        /// Vertices in the rest strand.
        expected: usize,
    },
    /// A value supplied by the caller is not finite (or not a unit vector where one is needed).
    #[error("strand {strand}, vertex {vertex}: {what} is not finite")]
    NonFinite {
        /// Strand index.
        strand: usize,
        /// Vertex index within the strand.
        vertex: usize,
        /// Which quantity.
        what: &'static str,
    },
    /// A triangle of the head mesh indexes past its vertices.
    #[error("head mesh triangle {triangle} indexes past its {vertices} vertices")]
    BadMesh {
        /// Triangle index.
        triangle: usize,
        /// Vertex count of the mesh.
        vertices: usize,
    },
    /// A render option is out of range.
    #[error("invalid render option {option}: {reason}")]
    BadOption {
        /// The option's name.
        option: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The groom itself is malformed.
    #[error(transparent)]
    Groom(#[from] hair_core::GroomError),
    /// Building the hair shell (density grid or signed distance) failed.
    #[error("hair shell: {0}")]
    Shell(#[from] hair_levelset::LevelSetError),
    /// The density grid rejected the hair.
    #[error("density grid: {0}")]
    Grid(#[from] hair_grid::GridError),
    /// Writing an image failed.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file being written.
        path: PathBuf,
        /// The underlying I/O or encoder error.
        reason: String,
    },
}
