//! Scene files (TOML): groom, colliders, head motion, effects, solver,
//! frames, output, events.
//!
//! The groom is a file (`[groom] path`), a minimal spherical-scalp spec
//! (`[groom.procedural]`, [`ProceduralGroom`]) or hair-core's generator
//! (`[groom.generator]`, [`hair_core::GroomParams`]); see [`Scene::generate_groom`].
//!
//! Parsing is strict: unknown keys, wrong types and out-of-range values are
//! errors naming the key and its line. The scene never reads other files:
//! the groom path and mesh paths are handed to the caller (hair-io loads
//! them), who passes the loaded data to [`crate::Simulation::new`].
//!
//! ```toml
//! frames = 48
//! output = "run.mcap"
//!
//! [groom]
//! path = "../shared/data/sintel/SintelHairOriginal-sintel_hair.16points.tfx"
//!
//! [solver]
//! dt_s = 0.041666667   # one frame
//! substeps = 8
//! integrator = "implicit"  # or "explicit"
//! linear_solver = "banded" # or "sparse"
//! energy_guard = false     # true: undriven strands never gain energy (slower)
//!
//! [[colliders]]
//! kind = "mesh"
//! path = "../shared/data/sintel/sintel-collider.obj"
//!
//! [[effects]]
//! kind = "gravity"
//! [[effects]]
//! kind = "springs"
//! stretch = 5.0
//! [[effects]]
//! kind = "collisions"
//!
//! [[head.keyframes]]
//! time_s = 0.0
//! [[head.keyframes]]
//! time_s = 1.0
//! translation = [0.05, 0.0, 0.0]
//! rotation = [0.9659258, 0.0, 0.258819, 0.0]   # w, x, y, z
//! ```

use nalgebra::{Quaternion, UnitQuaternion};
use serde::Deserialize;

use crate::effects::{Collisions, Drag, Effect, Gravity, Springs, StrainLimit, Wind};
use crate::model::StrandParams;
use crate::solver::SolverKind;
use crate::transform::{HeadMotion, Keyframe, RigidTransform, V3};
use crate::{SceneError, SimError};

/// A whole scene.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Where the groom comes from.
    pub groom: GroomSpec,
    /// Mass and kinematic settings.
    #[serde(default)]
    pub strands: StrandSettings,
    /// Time stepping.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Frames to simulate.
    #[serde(default = "default_frames")]
    pub frames: u64,
    /// Where the run is logged (the caller writes it).
    #[serde(default)]
    pub output: Option<String>,
    /// Colliders, in head-local (rest) coordinates.
    #[serde(default)]
    pub colliders: Vec<ColliderSpec>,
    /// Head motion.
    #[serde(default)]
    pub head: HeadSpec,
    /// Effects, in order. Missing: gravity, springs, strain limit and collisions with defaults.
    #[serde(default = "default_effects")]
    pub effects: Vec<EffectSpec>,
    /// Teleports and resets at given frames.
    #[serde(default)]
    pub events: Vec<EventSpec>,
    /// Blow-up detection thresholds.
    #[serde(default)]
    pub limits: Limits,
}

fn default_frames() -> u64 {
    24
}

fn default_effects() -> Vec<EffectSpec> {
    vec![
        EffectSpec::Gravity(GravitySpec::default()),
        EffectSpec::Springs(SpringsSpec::default()),
        EffectSpec::StrainLimit(StrainLimitSpec::default()),
        EffectSpec::Collisions(CollisionsSpec::default()),
    ]
}

/// The groom: a file (loaded by the caller) or a procedural spec.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct GroomSpec {
    /// Path of a groom file (TressFX, cyHair...), relative to the scene file.
    pub path: Option<String>,
    /// A minimal procedural groom (strands on a spherical scalp).
    pub procedural: Option<ProceduralGroom>,
    /// A groom from hair-core's generator ([`hair_core::GroomParams`]).
    pub generator: Option<hair_core::GroomParams>,
}

/// Strands grown from a spherical scalp: the minimal procedural spec
/// (`[groom.procedural]`; built by [`crate::fixtures::procedural_groom`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProceduralGroom {
    /// Number of strands.
    pub strands: usize,
    /// Vertices per strand (at least 2).
    #[serde(default = "default_vertices")]
    pub vertices: usize,
    /// Strand length, metres.
    #[serde(default = "default_length")]
    pub length_m: f64,
    /// Scalp sphere centre, metres.
    #[serde(default = "default_center")]
    pub center: [f64; 3],
    /// Scalp sphere radius, metres.
    #[serde(default = "default_radius")]
    pub radius_m: f64,
    /// Curl radius, metres (0 = straight strands).
    #[serde(default)]
    pub curl_radius_m: f64,
    /// Curl turns along the strand.
    #[serde(default)]
    pub curl_turns: f64,
    /// Seed of the root placement.
    #[serde(default)]
    pub seed: u64,
}

fn default_vertices() -> usize {
    16
}
fn default_length() -> f64 {
    0.25
}
fn default_center() -> [f64; 3] {
    [0.0, 1.5, 0.0]
}
fn default_radius() -> f64 {
    0.09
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
    /// [`crate::solver`]). Off by default: on Sintel it costs +17-28% per
    /// step with the head turning and 2.1x with it still (two thirds of the
    /// strand-steps then need the second Newton iteration).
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

/// An effect and its parameters.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum EffectSpec {
    /// Uniform gravity.
    Gravity(GravitySpec),
    /// Edge, bending and torsion springs.
    Springs(SpringsSpec),
    /// Linear air drag.
    Drag(DragSpec),
    /// Wind with turbulence.
    Wind(WindSpec),
    /// Collisions with the colliders.
    Collisions(CollisionsSpec),
    /// Edge strain limiting after the solve.
    StrainLimit(StrainLimitSpec),
    /// Velocity smoothing: drag toward the smoothed grid velocity (paper 5.1).
    Smoothing(SmoothingSpec),
    /// Force toward a target density (paper 5.2).
    DensityTarget(DensityTargetSpec),
}

/// Velocity smoothing parameters (see [`Smoothing`]).
///
/// ```toml
/// [[effects]]
/// kind = "smoothing"
/// cell_size_m = 0.01   # grid cell
/// rate_per_s = 20.0    # drag toward the smoothed velocity, 1/s
/// passes = 2           # or radius_cells = 1.0 (passes = ceil(2 r²))
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SmoothingSpec {
    /// Grid cell size, metres.
    pub cell_size_m: f64,
    /// Drag rate toward the smoothed velocity, 1/s (mass-weighted: `f = m r (V - v)`).
    pub rate_per_s: f64,
    /// Passes of the `[1, 2, 1] / 4` filter.
    pub passes: usize,
    /// Filter radius in cells instead of `passes` (`passes = ceil(2 r²)`).
    pub radius_cells: Option<f64>,
}

impl Default for SmoothingSpec {
    fn default() -> Self {
        Self {
            cell_size_m: 0.01,
            rate_per_s: 10.0,
            passes: 1,
            radius_cells: None,
        }
    }
}

impl SmoothingSpec {
    /// Filter passes (from `radius_cells` when given).
    pub fn filter_passes(&self) -> usize {
        self.radius_cells
            .map_or(self.passes, |r| hair_grid::passes_for_radius(r as f32))
    }
}

/// Where a density target comes from; the caller loads it and hands the
/// points to [`crate::Simulation::set_density_target`].
///
/// ```toml
/// source = { groom = "styled.tfx" }            # another groom's vertices
/// source = { log = "windy.mcap", frame = 40 }  # frame 40 of an earlier run
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSourceSpec {
    /// A groom file, relative to the scene file.
    pub groom: Option<String>,
    /// An MCAP frame log of an earlier run, relative to the scene file.
    pub log: Option<String>,
    /// Frame of the log.
    pub frame: Option<u64>,
}

/// Density target parameters (see [`DensityTarget`]).
///
/// ```toml
/// [[effects]]
/// kind = "density_target"
/// source = { log = "windy.mcap", frame = 40 }
/// strength = 0.05        # m²/s²: F = m k (-dE/dP)
/// cell_size_m = 0.005    # finest cell
/// coarse_to_fine = true
/// levels = 3             # 20 mm, 10 mm, 5 mm
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityTargetSpec {
    /// Where the target density comes from.
    pub source: TargetSourceSpec,
    /// Strength `k`, m²/s².
    #[serde(default = "default_target_strength")]
    pub strength: f64,
    /// Finest grid cell size, metres.
    #[serde(default = "default_target_cell")]
    pub cell_size_m: f64,
    /// Start coarse and halve the cell when `E` stops falling.
    #[serde(default)]
    pub coarse_to_fine: bool,
    /// Levels of the coarse-to-fine schedule.
    #[serde(default = "default_target_levels")]
    pub levels: usize,
}

fn default_target_strength() -> f64 {
    0.05
}
fn default_target_cell() -> f64 {
    0.005
}
fn default_target_levels() -> usize {
    3
}

/// Strain limit parameters.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrainLimitSpec {
    /// Largest edge stretch `(l - L) / L` left after a step (compression is
    /// not limited).
    pub max_strain: f64,
}

impl Default for StrainLimitSpec {
    fn default() -> Self {
        Self { max_strain: 0.1 }
    }
}

/// Gravity parameters.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GravitySpec {
    /// Acceleration, m/s².
    pub acceleration: [f64; 3],
}

impl Default for GravitySpec {
    fn default() -> Self {
        Self {
            acceleration: [0.0, -9.81, 0.0],
        }
    }
}

/// Spring parameters (see [`Springs`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpringsSpec {
    /// Edge spring stiffness, N per unit strain.
    pub stretch: f64,
    /// Bending spring stiffness.
    pub bend: f64,
    /// Torsion spring stiffness.
    pub twist: f64,
    /// Edge spring damping, N·s.
    pub stretch_damping: f64,
    /// Bending spring damping.
    pub bend_damping: f64,
    /// Torsion spring damping.
    pub twist_damping: f64,
}

impl Default for SpringsSpec {
    fn default() -> Self {
        let s = Springs::default();
        Self {
            stretch: s.stretch,
            bend: s.bend,
            twist: s.twist,
            stretch_damping: s.stretch_damping,
            bend_damping: s.bend_damping,
            twist_damping: s.twist_damping,
        }
    }
}

/// Drag parameters.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DragSpec {
    /// Drag rate, 1/s.
    pub rate_per_s: f64,
}

impl Default for DragSpec {
    fn default() -> Self {
        Self { rate_per_s: 1.0 }
    }
}

/// Wind parameters.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindSpec {
    /// Mean air velocity, m/s.
    pub velocity_m_s: [f64; 3],
    /// Turbulence amplitude relative to the mean speed.
    pub turbulence: f64,
    /// Coupling rate, 1/s.
    pub rate_per_s: f64,
    /// Turbulence length scale, metres.
    pub scale_m: f64,
    /// Turbulence time scale, seconds.
    pub period_s: f64,
    /// Turbulence seed.
    pub seed: u64,
}

impl Default for WindSpec {
    fn default() -> Self {
        Self {
            velocity_m_s: [1.0, 0.0, 0.0],
            turbulence: 0.3,
            rate_per_s: 2.0,
            scale_m: 0.2,
            period_s: 0.5,
            seed: 1,
        }
    }
}

impl WindSpec {
    /// The wind effect these parameters describe.
    pub fn wind(&self) -> Wind {
        Wind::new(
            v3(&self.velocity_m_s),
            self.turbulence,
            self.rate_per_s,
            self.scale_m,
            self.period_s,
            self.seed,
        )
    }
}

/// Collision parameters (see [`Collisions`]).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CollisionsSpec {
    /// Static friction coefficient.
    pub friction_static: f64,
    /// Kinetic friction coefficient (at most the static one).
    pub friction_kinetic: f64,
    /// Contact distance, metres.
    pub thickness_m: f64,
    /// Push-out speed of vertices that start inside, m/s.
    pub depenetration_speed_m_s: f64,
}

impl Default for CollisionsSpec {
    fn default() -> Self {
        let c = Collisions::default();
        Self {
            friction_static: c.friction_static,
            friction_kinetic: c.friction_kinetic,
            thickness_m: c.thickness_m,
            depenetration_speed_m_s: c.depenetration_speed_m_s,
        }
    }
}

/// Something that happens at the start of a frame.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "action", rename_all = "snake_case", deny_unknown_fields)]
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

impl EventSpec {
    /// The frame at whose start the event happens.
    pub fn frame(&self) -> u64 {
        match self {
            Self::Teleport { frame, .. } | Self::Reset { frame } => *frame,
        }
    }
}

/// Blow-up detection: a step that passes any limit aborts with
/// [`SimError::BlowUp`] naming frame, step, strand and vertex.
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

/// A path segment of a scene key, for error messages (`effects[2].rate_per_s`).
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(&'static str),
    Index(usize),
}

fn key_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

struct Invalid {
    path: Vec<Seg>,
    reason: String,
}

fn check(ok: bool, path: Vec<Seg>, reason: impl FnOnce() -> String) -> Result<(), Invalid> {
    if ok {
        Ok(())
    } else {
        Err(Invalid {
            path,
            reason: reason(),
        })
    }
}

/// Volumetric effects exist only in a build with the `volumetric` feature.
fn volumetric_built(path: Vec<Seg>) -> Result<(), Invalid> {
    check(cfg!(feature = "volumetric"), path, || {
        "is a volumetric effect: hair-sim was built without its `volumetric` feature".into()
    })
}

fn positive(v: f64, path: Vec<Seg>) -> Result<(), Invalid> {
    check(v.is_finite() && v > 0.0, path, || {
        format!("must be finite and > 0, got {v}")
    })
}

fn non_negative(v: f64, path: Vec<Seg>) -> Result<(), Invalid> {
    check(v.is_finite() && v >= 0.0, path, || {
        format!("must be finite and >= 0, got {v}")
    })
}

fn finite3(v: &[f64], path: Vec<Seg>) -> Result<(), Invalid> {
    check(v.iter().all(|c| c.is_finite()), path, || {
        format!("must be finite, got {v:?}")
    })
}

fn unit_quaternion(q: &[f64; 4], path: Vec<Seg>) -> Result<(), Invalid> {
    let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    check(q.iter().all(|c| c.is_finite()) && n > 1e-9, path, || {
        format!("must be a non-zero quaternion [w, x, y, z], got {q:?}")
    })
}

fn quaternion(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn v3(a: &[f64; 3]) -> V3 {
    V3::new(a[0], a[1], a[2])
}

impl Scene {
    /// Parses and validates a scene. `origin` names the text in errors (a file name).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| {
            let message = e.message().trim().to_string();
            // Inside tagged tables (effects, colliders, events) toml's span
            // covers the whole table: narrow it to the named key's line.
            let from = e.span().map_or(0, |s| s.start);
            let (line, column) = match locate_quoted_key(text, from, &message) {
                Some(lc) if message.starts_with("unknown field") || e.span().is_none() => lc,
                _ => e.span().map_or((0, 0), |s| line_column(text, s.start)),
            };
            SceneError::Invalid {
                origin: origin.to_string(),
                line,
                column,
                key: String::new(),
                message,
            }
        })?;
        scene.check().map_err(|inv| {
            let (line, column) = locate(text, &inv.path).unwrap_or((0, 0));
            SceneError::Invalid {
                origin: origin.to_string(),
                line,
                column,
                key: format!("{}: ", key_string(&inv.path)),
                message: inv.reason,
            }
        })?;
        Ok(scene)
    }

    /// Validates a scene built in code; the error names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        self.check().map_err(|inv| SimError::Parameter {
            key: key_string(&inv.path),
            reason: inv.reason,
        })
    }

    fn check(&self) -> Result<(), Invalid> {
        use Seg::{Index as I, Key as K};
        let g = &self.groom;
        let sources = [g.path.is_some(), g.procedural.is_some(), g.generator.is_some()];
        match sources.iter().filter(|&&x| x).count() {
            0 => {
                return Err(Invalid {
                    path: vec![K("groom")],
                    reason: "needs one of `path`, `procedural` or `generator`".into(),
                });
            }
            1 => {}
            _ => {
                return Err(Invalid {
                    path: vec![K("groom")],
                    reason: "give only one of `path`, `procedural` or `generator`, not both".into(),
                });
            }
        }
        if let Some(p) = &g.path {
            check(!p.trim().is_empty(), vec![K("groom"), K("path")], || {
                "is empty".into()
            })?;
        }
        if let Some(p) = &g.generator {
            p.check().map_err(|e| Invalid {
                path: [K("groom"), K("generator")]
                    .into_iter()
                    .chain(e.field.split('.').map(K))
                    .collect(),
                reason: format!("{} ({})", e.reason, e.value),
            })?;
        }
        if let Some(p) = &g.procedural {
            let base = || vec![K("groom"), K("procedural")];
            let at = |k| {
                let mut b = base();
                b.push(K(k));
                b
            };
            check(p.strands >= 1, at("strands"), || "must be at least 1".into())?;
            check(p.vertices >= 2, at("vertices"), || {
                format!("must be at least 2, got {}", p.vertices)
            })?;
            positive(p.length_m, at("length_m"))?;
            positive(p.radius_m, at("radius_m"))?;
            non_negative(p.curl_radius_m, at("curl_radius_m"))?;
            non_negative(p.curl_turns, at("curl_turns"))?;
            finite3(&p.center, at("center"))?;
        }
        let st = &self.strands;
        positive(st.density_kg_m3, vec![K("strands"), K("density_kg_m3")])?;
        positive(st.thickness_m, vec![K("strands"), K("thickness_m")])?;
        if let Some(m) = st.vertex_mass_kg {
            positive(m, vec![K("strands"), K("vertex_mass_kg")])?;
        }
        non_negative(
            st.min_dynamic_length_m,
            vec![K("strands"), K("min_dynamic_length_m")],
        )?;
        check(
            st.kinematic_vertices >= 1,
            vec![K("strands"), K("kinematic_vertices")],
            || "must be at least 1 (the root)".into(),
        )?;
        positive(self.solver.dt_s, vec![K("solver"), K("dt_s")])?;
        check(
            self.solver.substeps >= 1,
            vec![K("solver"), K("substeps")],
            || "must be at least 1".into(),
        )?;
        check(self.frames >= 1, vec![K("frames")], || {
            "must be at least 1".into()
        })?;
        for (i, c) in self.colliders.iter().enumerate() {
            let at = |k| vec![K("colliders"), I(i), K(k)];
            match c {
                ColliderSpec::Sphere { center, radius_m } => {
                    finite3(center, at("center"))?;
                    positive(*radius_m, at("radius_m"))?;
                }
                ColliderSpec::Capsule { a, b, radius_m } => {
                    finite3(a, at("a"))?;
                    finite3(b, at("b"))?;
                    positive(*radius_m, at("radius_m"))?;
                }
                ColliderSpec::Mesh {
                    path, sdf_resolution, ..
                } => {
                    check(!path.trim().is_empty(), at("path"), || "is empty".into())?;
                    check((4..=512).contains(sdf_resolution), at("sdf_resolution"), || {
                        format!("must be in 4..=512, got {sdf_resolution}")
                    })?;
                }
            }
        }
        finite3(&self.head.pivot, vec![K("head"), K("pivot")])?;
        for (i, k) in self.head.keyframes.iter().enumerate() {
            let at = |f| vec![K("head"), K("keyframes"), I(i), K(f)];
            check(k.time_s.is_finite(), at("time_s"), || {
                format!("must be finite, got {}", k.time_s)
            })?;
            if i > 0 {
                let prev = self.head.keyframes[i - 1].time_s;
                check(k.time_s > prev, at("time_s"), || {
                    format!("keyframe times must increase ({} after {prev})", k.time_s)
                })?;
            }
            finite3(&k.translation, at("translation"))?;
            unit_quaternion(&k.rotation, at("rotation"))?;
        }
        for (i, e) in self.effects.iter().enumerate() {
            let at = |f| vec![K("effects"), I(i), K(f)];
            match e {
                EffectSpec::Gravity(g) => finite3(&g.acceleration, at("acceleration"))?,
                EffectSpec::Springs(s) => {
                    non_negative(s.stretch, at("stretch"))?;
                    non_negative(s.bend, at("bend"))?;
                    non_negative(s.twist, at("twist"))?;
                    non_negative(s.stretch_damping, at("stretch_damping"))?;
                    non_negative(s.bend_damping, at("bend_damping"))?;
                    non_negative(s.twist_damping, at("twist_damping"))?;
                }
                EffectSpec::Drag(d) => non_negative(d.rate_per_s, at("rate_per_s"))?,
                EffectSpec::Wind(w) => {
                    finite3(&w.velocity_m_s, at("velocity_m_s"))?;
                    non_negative(w.turbulence, at("turbulence"))?;
                    non_negative(w.rate_per_s, at("rate_per_s"))?;
                    positive(w.scale_m, at("scale_m"))?;
                    positive(w.period_s, at("period_s"))?;
                }
                EffectSpec::Collisions(c) => {
                    non_negative(c.friction_static, at("friction_static"))?;
                    non_negative(c.friction_kinetic, at("friction_kinetic"))?;
                    check(
                        c.friction_kinetic <= c.friction_static,
                        at("friction_kinetic"),
                        || {
                            format!(
                                "must not exceed friction_static ({} > {})",
                                c.friction_kinetic, c.friction_static
                            )
                        },
                    )?;
                    non_negative(c.thickness_m, at("thickness_m"))?;
                    positive(c.depenetration_speed_m_s, at("depenetration_speed_m_s"))?;
                }
                EffectSpec::StrainLimit(l) => positive(l.max_strain, at("max_strain"))?,
                EffectSpec::Smoothing(s) => {
                    volumetric_built(at("kind"))?;
                    check(
                        s.cell_size_m.is_finite() && (1e-4..=1.0).contains(&s.cell_size_m),
                        at("cell_size_m"),
                        || format!("must be in 0.0001..=1 m, got {}", s.cell_size_m),
                    )?;
                    non_negative(s.rate_per_s, at("rate_per_s"))?;
                    check(s.passes <= 64, at("passes"), || {
                        format!("must be at most 64, got {}", s.passes)
                    })?;
                    if let Some(r) = s.radius_cells {
                        check(
                            r.is_finite() && (0.0..=5.0).contains(&r),
                            at("radius_cells"),
                            || format!("must be in 0..=5 cells, got {r}"),
                        )?;
                    }
                }
                EffectSpec::DensityTarget(d) => {
                    volumetric_built(at("kind"))?;
                    let src = |f| vec![K("effects"), I(i), K("source"), K(f)];
                    let s = &d.source;
                    match (&s.groom, &s.log) {
                        (Some(g), None) => {
                            check(!g.trim().is_empty(), src("groom"), || "is empty".into())?;
                            check(s.frame.is_none(), src("frame"), || "only goes with `log`".into())?;
                        }
                        (None, Some(l)) => {
                            check(!l.trim().is_empty(), src("log"), || "is empty".into())?;
                            check(s.frame.is_some(), src("frame"), || {
                                "is needed with `log` (which frame of the run)".into()
                            })?;
                        }
                        _ => check(false, at("source"), || {
                            "needs exactly one of `groom` or `log`".into()
                        })?,
                    }
                    non_negative(d.strength, at("strength"))?;
                    check(
                        d.cell_size_m.is_finite() && (1e-4..=1.0).contains(&d.cell_size_m),
                        at("cell_size_m"),
                        || format!("must be in 0.0001..=1 m, got {}", d.cell_size_m),
                    )?;
                    check((1..=8).contains(&d.levels), at("levels"), || {
                        format!("must be in 1..=8, got {}", d.levels)
                    })?;
                }
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            if let EventSpec::Teleport {
                translation,
                rotation,
                ..
            } = e
            {
                finite3(translation, vec![K("events"), I(i), K("translation")])?;
                unit_quaternion(rotation, vec![K("events"), I(i), K("rotation")])?;
            }
        }
        positive(self.limits.max_speed_m_s, vec![K("limits"), K("max_speed_m_s")])?;
        positive(self.limits.max_strain, vec![K("limits"), K("max_strain")])?;
        Ok(())
    }

    /// Builds the groom of a `procedural` or `generator` scene (`None` for a
    /// groom file, which the caller loads).
    pub fn generate_groom(&self) -> Option<Result<hair_core::Groom, SimError>> {
        if let Some(p) = &self.groom.procedural {
            return Some(Ok(crate::fixtures::procedural_groom(p)));
        }
        let p = self.groom.generator.as_ref()?;
        Some(hair_core::generate_groom(p).map_err(SimError::from))
    }

    /// A scene with hair-core's generated groom and the default everything else.
    pub fn generated(groom: hair_core::GroomParams) -> Self {
        Self {
            groom: GroomSpec {
                path: None,
                procedural: None,
                generator: Some(groom),
            },
            strands: StrandSettings::default(),
            solver: SolverSettings::default(),
            frames: default_frames(),
            output: None,
            colliders: Vec::new(),
            head: HeadSpec::default(),
            effects: default_effects(),
            events: Vec::new(),
            limits: Limits::default(),
        }
    }

    /// The sources of the scene's density targets (at most one is allowed by
    /// the stepper), with their effect index: the caller loads the points and
    /// hands them to [`crate::Simulation::set_density_target`].
    pub fn density_target_sources(&self) -> Vec<(usize, &TargetSourceSpec)> {
        self.effects
            .iter()
            .enumerate()
            .filter_map(|(i, e)| match e {
                EffectSpec::DensityTarget(d) => Some((i, &d.source)),
                _ => None,
            })
            .collect()
    }

    /// Paths of the mesh colliders, in the order their meshes must be passed
    /// to [`crate::Simulation::new`].
    pub fn mesh_paths(&self) -> Vec<&str> {
        self.colliders
            .iter()
            .filter_map(|c| match c {
                ColliderSpec::Mesh { path, .. } => Some(path.as_str()),
                _ => None,
            })
            .collect()
    }

    /// Mass and kinematic settings as model parameters.
    pub fn strand_params(&self) -> StrandParams {
        StrandParams {
            density_kg_m3: self.strands.density_kg_m3,
            default_thickness_m: self.strands.thickness_m,
            vertex_mass_kg: self.strands.vertex_mass_kg,
            kinematic_vertices: self.strands.kinematic_vertices,
            min_dynamic_length_m: self.strands.min_dynamic_length_m,
        }
    }

    /// The head motion.
    pub fn head_motion(&self) -> HeadMotion {
        HeadMotion {
            pivot: v3(&self.head.pivot),
            keys: self
                .head
                .keyframes
                .iter()
                .map(|k| Keyframe {
                    time_s: k.time_s,
                    translation: v3(&k.translation),
                    rotation: quaternion(&k.rotation),
                })
                .collect(),
        }
    }

    /// The effects, built from their specs, in scene order (without the
    /// `volumetric` feature, the volumetric ones, which `validate` refuses,
    /// are left out).
    #[cfg_attr(feature = "volumetric", allow(clippy::unnecessary_filter_map))]
    pub fn build_effects(&self) -> Vec<Box<dyn Effect>> {
        self.effects
            .iter()
            .filter_map(|e| -> Option<Box<dyn Effect>> {
                Some(match e {
                    EffectSpec::Gravity(g) => Box::new(Gravity {
                        acceleration: v3(&g.acceleration),
                    }),
                    EffectSpec::Springs(s) => Box::new(Springs {
                        stretch: s.stretch,
                        bend: s.bend,
                        twist: s.twist,
                        stretch_damping: s.stretch_damping,
                        bend_damping: s.bend_damping,
                        twist_damping: s.twist_damping,
                    }),
                    EffectSpec::Drag(d) => Box::new(Drag {
                        rate_per_s: d.rate_per_s,
                    }),
                    EffectSpec::Wind(w) => Box::new(w.wind()),
                    EffectSpec::Collisions(c) => Box::new(Collisions {
                        friction_static: c.friction_static,
                        friction_kinetic: c.friction_kinetic,
                        thickness_m: c.thickness_m,
                        depenetration_speed_m_s: c.depenetration_speed_m_s,
                    }),
                    EffectSpec::StrainLimit(l) => Box::new(StrainLimit {
                        max_strain: l.max_strain,
                    }),
                    #[cfg(feature = "volumetric")]
                    EffectSpec::Smoothing(s) => Box::new(crate::effects::Smoothing {
                        cell_size_m: s.cell_size_m,
                        rate_per_s: s.rate_per_s,
                        passes: s.filter_passes(),
                    }),
                    #[cfg(feature = "volumetric")]
                    EffectSpec::DensityTarget(d) => Box::new(crate::effects::DensityTarget {
                        strength: d.strength,
                        cell_size_m: d.cell_size_m,
                        coarse_to_fine: d.coarse_to_fine,
                        levels: d.levels,
                    }),
                    // Refused by `validate` in this build.
                    #[cfg(not(feature = "volumetric"))]
                    EffectSpec::Smoothing(_) | EffectSpec::DensityTarget(_) => return None,
                })
            })
            .collect()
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
                v3(translation),
                pivot,
            )),
            Self::Reset { .. } => None,
        }
    }
}

fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(before.len(), |p| before.len() - p - 1) + 1;
    (line, column)
}

/// The first line at or after byte `from` that defines the key named in
/// backquotes in `message` (or holds it as a quoted tag value).
fn locate_quoted_key(text: &str, from: usize, message: &str) -> Option<(usize, usize)> {
    let key = message.split('`').nth(1).filter(|k| !k.is_empty())?;
    let first_line = line_column(text, from).0;
    for (i, line) in text.lines().enumerate().skip(first_line.saturating_sub(1)) {
        let t = line.trim_start();
        let defines = t
            .strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='));
        if defines || t.contains(&format!("\"{key}\"")) {
            return Some((i + 1, line.len() - t.len() + 1));
        }
    }
    None
}

/// Line and column of the value at a key path.
fn locate(text: &str, path: &[Seg]) -> Option<(usize, usize)> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let root = toml::de::DeValue::Table(doc.into_inner());
    let mut cur = &root;
    let mut span = None;
    for seg in path {
        let next = match seg {
            Seg::Key(k) => cur.get(*k),
            Seg::Index(i) => cur.get(*i),
        };
        match next {
            Some(v) => {
                span = Some(v.span());
                cur = v.get_ref();
            }
            None => break,
        }
    }
    span.map(|s| line_column(text, s.start))
}
