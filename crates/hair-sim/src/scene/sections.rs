//! The sections of a scene other than its effects: the groom, the strands'
//! masses, the solver, the colliders, the head motion, events and limits,
//! each with the checks of its values.

use nalgebra::{Quaternion, UnitQuaternion};
use serde::Deserialize;

use super::{Invalid, KeyPath, MeshAnimationSpec};

/// Most steps a frame may be cut into.
pub const MAX_SUBSTEPS: u64 = 65_536;
/// Longest frame, seconds.
pub const MAX_FRAME_S: f64 = 10.0;
/// Most kinematic vertices at a strand's root.
pub const MAX_KINEMATIC_VERTICES: u64 = 1024;
use crate::model::StrandParams;
use crate::solver::SolverKind;
use crate::transform::{HeadMotion, Keyframe, RigidTransform, V3};

/// The groom: a file (loaded by the caller) or a procedural spec.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GroomSpec {
    /// Path of a groom file (TressFX, cyHair...), relative to the scene file.
    pub path: Option<String>,
    /// A minimal procedural groom (strands on a spherical scalp,
    /// [`hair_core::sphere_groom`]).
    pub procedural: Option<hair_core::SphereGroomParams>,
    /// A groom from hair-core's generator ([`hair_core::GroomParams`]).
    pub generator: Option<hair_core::GroomParams>,
}

/// Masses and kinematic vertices.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrandSettings {
    /// Hair density, kg/m³.
    pub density_kg_m3: f64,
    /// Strand diameter when the groom has no thickness, metres.
    pub thickness_m: f64,
    /// Fixed mass per vertex, kg (overrides density and thickness).
    pub vertex_mass_kg: Option<f64>,
    /// Kinematic vertices at the root of each strand (2 = root + first segment).
    pub kinematic_vertices: usize,
    /// Strands shorter than this are kinematic as a whole, metres.
    pub min_dynamic_length_m: f64,
}

impl Default for StrandSettings {
    fn default() -> Self {
        let p = StrandParams::default();
        Self {
            density_kg_m3: p.density_kg_m3,
            thickness_m: p.default_thickness_m,
            vertex_mass_kg: p.vertex_mass_kg,
            kinematic_vertices: p.kinematic_vertices,
            min_dynamic_length_m: p.min_dynamic_length_m,
        }
    }
}

/// Time integration.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Frame duration, seconds.
    pub dt_s: f64,
    /// Steps per frame.
    pub substeps: u32,
    /// `"implicit"` (backward Euler) or `"explicit"` (symplectic Euler).
    pub integrator: Integrator,
    /// Linear solver of the implicit integrator.
    pub linear_solver: LinearSolver,
    /// Globalise the implicit step so undriven strands never gain energy
    /// (line search on the incremental potential, a second Newton iteration,
    /// a kinetic-energy guard as last resort; see
    /// [`crate::solver`]). Off by default: strands that settle under
    /// gravity with the head still need the second Newton iteration on most
    /// steps, which is where its cost goes (the README gives the figures).
    pub energy_guard: bool,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 24.0,
            substeps: 8,
            integrator: Integrator::Implicit,
            linear_solver: LinearSolver::Banded,
            energy_guard: false,
        }
    }
}

/// Integrator choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Backward Euler.
    #[default]
    Implicit,
    /// Symplectic Euler.
    Explicit,
}

/// Linear solver choice for the implicit integrator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LinearSolver {
    /// Per-strand banded Cholesky.
    #[default]
    Banded,
    /// Global faer sparse Cholesky.
    Sparse,
}

impl SolverSettings {
    /// The solver these settings select.
    pub fn kind(&self) -> SolverKind {
        match (self.integrator, self.linear_solver) {
            (Integrator::Explicit, _) => SolverKind::Explicit,
            (Integrator::Implicit, LinearSolver::Banded) => SolverKind::Banded,
            (Integrator::Implicit, LinearSolver::Sparse) => SolverKind::Sparse,
        }
    }

    /// Step length, seconds.
    pub fn step_s(&self) -> f64 {
        self.dt_s / f64::from(self.substeps.max(1))
    }
}

/// A collider, in head-local coordinates.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ColliderSpec {
    /// A ball.
    Sphere {
        /// Centre, metres.
        center: [f64; 3],
        /// Radius, metres.
        radius_m: f64,
    },
    /// A capsule from `a` to `b`.
    Capsule {
        /// First axis end.
        a: [f64; 3],
        /// Second axis end.
        b: [f64; 3],
        /// Radius, metres.
        radius_m: f64,
    },
    /// A closed triangle mesh (OBJ...), loaded by the caller.
    Mesh {
        /// Mesh file, relative to the scene file.
        path: String,
        /// Cells of the baked signed distance field along the longest side.
        #[serde(default = "default_sdf_resolution")]
        sdf_resolution: usize,
        /// Query parry3d exactly instead of the baked field.
        #[serde(default)]
        exact: bool,
        /// How the mesh deforms (none: a rigid body moved by the head
        /// keyframes).
        #[serde(default)]
        animation: Option<MeshAnimationSpec>,
    },
}

fn default_sdf_resolution() -> usize {
    64
}

/// Head motion.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct HeadSpec {
    /// Rotation centre, metres.
    pub pivot: [f64; 3],
    /// Keys in increasing time.
    pub keyframes: Vec<KeyframeSpec>,
}

/// One head keyframe.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KeyframeSpec {
    /// Time, seconds.
    pub time_s: f64,
    /// Translation, metres.
    #[serde(default)]
    pub translation: [f64; 3],
    /// Rotation quaternion `[w, x, y, z]` (normalised on load).
    #[serde(default = "identity_quaternion")]
    pub rotation: [f64; 4],
}

fn identity_quaternion() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

/// Something that happens at the start of a frame (`[[events]] kind =
/// "teleport"` or `"reset"`; `action =` is read as `kind =`, the key of
/// earlier scene files).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(remote = "Self", tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EventSpec {
    /// Jump the head to a pose, keeping each strand's shape relative to the
    /// head and zeroing velocities (no bounce).
    Teleport {
        /// Frame at whose start it happens.
        frame: u64,
        /// Head translation, metres.
        #[serde(default)]
        translation: [f64; 3],
        /// Head rotation `[w, x, y, z]`.
        #[serde(default = "identity_quaternion")]
        rotation: [f64; 4],
    },
    /// Put the strands back in their rest shape on the head, at rest.
    Reset {
        /// Frame at whose start it happens.
        frame: u64,
    },
}

impl<'de> Deserialize<'de> for EventSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        if let Some(action) = table.remove("action") {
            if table.contains_key("kind") {
                return Err(D::Error::custom(
                    "give the event's `kind`, not both `kind` and `action`",
                ));
            }
            table.insert("kind".into(), action);
        }
        EventSpec::deserialize(toml::Value::Table(table)).map_err(|e| D::Error::custom(e.message().trim()))
    }
}

impl EventSpec {
    /// The frame at whose start the event happens.
    pub fn frame(&self) -> u64 {
        match self {
            Self::Teleport { frame, .. } | Self::Reset { frame } => *frame,
        }
    }
}

/// Blow-up detection: a step that passes any limit aborts with
/// [`crate::SimError::BlowUp`] naming frame, step, strand and vertex.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Largest particle speed, m/s.
    pub max_speed_m_s: f64,
    /// Largest edge strain magnitude `|l - L| / L` (stretch or
    /// compression, as [`crate::FrameStats::max_strain`]) before a step is a blow-up.
    pub max_strain: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_speed_m_s: 1000.0,
            max_strain: 10.0,
        }
    }
}

impl EventSpec {
    /// The head transform of a teleport.
    pub fn teleport_transform(&self, pivot: V3) -> Option<RigidTransform> {
        match self {
            Self::Teleport {
                translation,
                rotation,
                ..
            } => Some(RigidTransform::about_pivot(
                quaternion(rotation),
                V3::from(*translation),
                pivot,
            )),
            Self::Reset { .. } => None,
        }
    }
}

fn quaternion(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

impl GroomSpec {
    /// Exactly one source, and its values.
    pub(crate) fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        let sources = [
            self.path.is_some(),
            self.procedural.is_some(),
            self.generator.is_some(),
        ];
        match sources.iter().filter(|&&x| x).count() {
            0 => return Err(at.refuse("needs one of `path`, `procedural` or `generator`")),
            1 => {}
            _ => return Err(at.refuse("give only one of `path`, `procedural` or `generator`, not both")),
        }
        if let Some(p) = &self.path {
            at.path("path", p)?;
        }
        if let Some(p) = &self.generator {
            p.check().map_err(|e| refuse_param(&at.key("generator"), &e))?;
        }
        if let Some(p) = &self.procedural {
            p.check().map_err(|e| refuse_param(&at.key("procedural"), &e))?;
        }
        Ok(())
    }
}

/// A generator parameter hair-core refused, at its key under `at`.
fn refuse_param(at: &KeyPath, e: &hair_core::ParamsError) -> Invalid {
    let mut key = at.clone();
    for part in e.field.split('.') {
        key = key.key(part);
    }
    key.refuse(format!("{} ({})", e.reason, e.value))
}

impl StrandSettings {
    pub(crate) fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.positive("density_kg_m3", self.density_kg_m3)?;
        at.positive("thickness_m", self.thickness_m)?;
        if let Some(m) = self.vertex_mass_kg {
            at.positive("vertex_mass_kg", m)?;
        }
        at.non_negative("min_dynamic_length_m", self.min_dynamic_length_m)?;
        at.count(
            "kinematic_vertices",
            self.kinematic_vertices as u64,
            1,
            MAX_KINEMATIC_VERTICES,
        )
    }

    /// The settings as model parameters.
    pub fn strand_params(&self) -> StrandParams {
        StrandParams {
            density_kg_m3: self.density_kg_m3,
            default_thickness_m: self.thickness_m,
            vertex_mass_kg: self.vertex_mass_kg,
            kinematic_vertices: self.kinematic_vertices,
            min_dynamic_length_m: self.min_dynamic_length_m,
        }
    }
}

impl SolverSettings {
    pub(crate) fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.positive("dt_s", self.dt_s)?;
        at.ensure(self.dt_s <= MAX_FRAME_S, "dt_s", || {
            format!("must be at most {MAX_FRAME_S} s, got {}", self.dt_s)
        })?;
        at.count("substeps", u64::from(self.substeps), 1, MAX_SUBSTEPS)
    }
}

impl ColliderSpec {
    pub(crate) fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        match self {
            Self::Sphere { center, radius_m } => {
                at.coordinates("center", center)?;
                at.positive("radius_m", *radius_m)
            }
            Self::Capsule { a, b, radius_m } => {
                at.coordinates("a", a)?;
                at.coordinates("b", b)?;
                at.positive("radius_m", *radius_m)
            }
            Self::Mesh {
                path,
                sdf_resolution,
                animation,
                ..
            } => {
                at.path("path", path)?;
                at.ensure((4..=512).contains(sdf_resolution), "sdf_resolution", || {
                    format!("must be in 4..=512, got {sdf_resolution}")
                })?;
                match animation {
                    Some(a) => a.check(&at.key("animation"), path),
                    None => Ok(()),
                }
            }
        }
    }
}

impl HeadSpec {
    pub(crate) fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.coordinates("pivot", &self.pivot)?;
        let keys = at.key("keyframes");
        for (i, k) in self.keyframes.iter().enumerate() {
            let at = keys.index(i);
            at.ensure(k.time_s.is_finite(), "time_s", || {
                format!("must be finite, got {}", k.time_s)
            })?;
            if i > 0 {
                let prev = self.keyframes[i - 1].time_s;
                at.ensure(k.time_s > prev, "time_s", || {
                    format!("keyframe times must increase ({} after {prev})", k.time_s)
                })?;
            }
            at.coordinates("translation", &k.translation)?;
            at.quaternion("rotation", &k.rotation)?;
        }
        Ok(())
    }

    /// The head motion.
    pub fn motion(&self) -> HeadMotion {
        HeadMotion {
            pivot: V3::from(self.pivot),
            keys: self
                .keyframes
                .iter()
                .map(|k| Keyframe {
                    time_s: k.time_s,
                    translation: V3::from(k.translation),
                    rotation: quaternion(&k.rotation),
                })
                .collect(),
        }
    }
}

impl EventSpec {
    /// The values, and a frame the run reaches: events happen at the start
    /// of frames `1..frames` (frame 0 is the rest pose the run starts from).
    pub(crate) fn check(&self, at: &KeyPath, frames: u64) -> Result<(), Invalid> {
        let frame = self.frame();
        at.ensure((1..frames).contains(&frame), "frame", || {
            format!(
                "must be in 1..={}: an event happens at the start of a frame the run steps, after the rest pose (frame 0) of a scene of {frames} frames; got {frame}",
                frames.saturating_sub(1)
            )
        })?;
        match self {
            Self::Teleport {
                translation,
                rotation,
                ..
            } => {
                at.coordinates("translation", translation)?;
                at.quaternion("rotation", rotation)
            }
            Self::Reset { .. } => Ok(()),
        }
    }
}

impl Limits {
    pub(crate) fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.positive("max_speed_m_s", self.max_speed_m_s)?;
        at.positive("max_strain", self.max_strain)
    }
}
