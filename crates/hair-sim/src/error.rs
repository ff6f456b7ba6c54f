//! Errors of the simulation: typed, naming the frame, step, strand and vertex
//! (or the scene key and line) at fault.

use thiserror::Error;

/// The quantity that went wrong when a step is aborted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BlowUpQuantity {
    /// A position or velocity became NaN or infinite.
    NonFinite,
    /// A particle's speed passed [`crate::Limits::max_speed_m_s`].
    Speed,
    /// An edge spring's strain passed [`crate::Limits::max_strain`].
    Strain,
    /// A vertex went farther from the origin than
    /// [`crate::scene::MAX_COORDINATE_M`] (its `f32` output would be
    /// meaningless or infinite).
    Position,
}

impl std::fmt::Display for BlowUpQuantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::NonFinite => "non-finite state",
            Self::Speed => "speed",
            Self::Strain => "strain",
            Self::Position => "coordinate",
        })
    }
}

/// Why a simulation could not be built or stepped.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// The step produced a state that cannot be trusted; the state of the
    /// simulation is left at the last good step.
    #[error(
        "simulation blew up at frame {frame}, step {step}, strand {strand}, vertex {vertex}: \
         {quantity} = {value:e} (limit {limit:e})"
    )]
    BlowUp {
        /// Frame being computed (0-based count of frames completed before it).
        frame: u64,
        /// Substep within the frame.
        step: u32,
        /// Strand index.
        strand: usize,
        /// Vertex index within the strand.
        vertex: usize,
        /// What went wrong.
        quantity: BlowUpQuantity,
        /// The offending value.
        value: f64,
        /// The limit it passed.
        limit: f64,
    },
    /// The groom is unusable (fewer than two vertices in a strand, coincident
    /// vertices, non-finite coordinates...).
    #[error("invalid groom: {0}")]
    Groom(#[from] hair_core::GroomError),
    /// The procedural groom parameters are out of range.
    #[error("invalid procedural groom: {0}")]
    GroomParams(#[from] hair_core::ParamsError),
    /// The linear system of a strand was not positive definite.
    #[error("frame {frame}, step {step}, strand {strand}: the implicit system is not positive definite")]
    NotPositiveDefinite {
        /// Frame being computed.
        frame: u64,
        /// Substep within the frame.
        step: u32,
        /// Strand index (for the global solver, the strand holding the failed pivot).
        strand: usize,
    },
    /// A collider mesh is unusable.
    #[error("collider {collider}: {reason}")]
    Collider {
        /// Index of the collider in the scene's list.
        collider: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The meshes handed to [`crate::Simulation::new`] do not match the scene's mesh colliders.
    #[error("the scene lists {expected} mesh collider(s) but {got} mesh(es) were supplied")]
    MeshCount {
        /// Mesh colliders in the scene.
        expected: usize,
        /// Meshes supplied.
        got: usize,
    },
    /// A state handed to [`crate::Simulation::restore`] does not fit this simulation.
    #[error("state does not fit: {reason}")]
    StateMismatch {
        /// What differs.
        reason: String,
    },
    /// A parameter is out of range (for programmatically built scenes).
    #[error("{key}: {reason}")]
    Parameter {
        /// Dotted key path, as in the scene file.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// A volumetric grid could not be built (a particle beyond the grid's range...).
    #[error("{effect}: grid: {reason}")]
    Grid {
        /// The effect whose grid failed (`smoothing`, `density_target`).
        effect: &'static str,
        /// What the grid refused.
        reason: String,
    },
    /// The faer sparse factorisation could not be set up.
    #[error("sparse solver: {0}")]
    Sparse(String),
}

/// Why a scene file was rejected. Lines and columns are 1-based.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SceneError {
    /// The TOML did not parse or did not match the schema (unknown key,
    /// wrong type, missing field, value out of range...).
    #[error("{origin}:{line}:{column}: {key}{message}")]
    Invalid {
        /// Where the text came from (a file name, or `<scene>`).
        origin: String,
        /// Line of the offending key or value, 0 if unknown.
        line: usize,
        /// Column, 0 if unknown.
        column: usize,
        /// Dotted key path when known, followed by ": ", or empty.
        key: String,
        /// What is wrong.
        message: String,
    },
}

impl SceneError {
    /// The 1-based line of the error (0 if unknown).
    pub fn line(&self) -> usize {
        match self {
            Self::Invalid { line, .. } => *line,
        }
    }
}
