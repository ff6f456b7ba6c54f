//! Scene files (TOML): groom, colliders, head motion, effects, solver,
//! frames, output, events.
//!
//! The groom is a file (`[groom] path`), a minimal spherical-scalp spec
//! (`[groom.procedural]`, [`hair_core::SphereGroomParams`]) or hair-core's generator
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

mod animation;
mod keys;
mod sections;

pub use animation::{MAX_MESH_FRAMES, MeshAnimationSpec, ScalpSpec, frame_path};
pub(crate) use keys::vector3;
pub use keys::{Invalid, KeyPath, MAX_COORDINATE_M};
pub use sections::{
    ColliderSpec, EventSpec, GroomSpec, HeadSpec, Integrator, KeyframeSpec, Limits, LinearSolver,
    SolverSettings, StrandSettings,
};

use serde::Deserialize;

pub use crate::effects::EffectSpec;
#[cfg(feature = "volumetric")]
use crate::effects::TargetSource;
use crate::effects::{CollisionsParams, Gravity, Springs, StrainLimit};
use crate::model::StrandParams;
use crate::transform::HeadMotion;
use crate::{SceneError, SimError};
use keys::{line_column, locate, locate_quoted_key};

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
    /// Effects, in order (each kind at most once). Missing: gravity,
    /// springs, strain limit and collisions with defaults.
    #[serde(default = "default_effects")]
    pub effects: Vec<EffectSpec>,
    /// Teleports and resets at given frames.
    #[serde(default)]
    pub events: Vec<EventSpec>,
    /// The mesh the roots ride on (default: the first deforming collider).
    #[serde(default)]
    pub scalp: Option<ScalpSpec>,
    /// Blow-up detection thresholds.
    #[serde(default)]
    pub limits: Limits,
}

/// Most frames a scene may ask for (11.5 hours at 24 frames per second).
pub const MAX_FRAMES: u64 = 1_000_000;

fn default_frames() -> u64 {
    24
}

/// The effects of a scene that lists none.
pub fn default_effects() -> Vec<EffectSpec> {
    vec![
        Gravity::default().into(),
        Springs::default().into(),
        StrainLimit::default().into(),
        CollisionsParams::default().into(),
    ]
}

impl Scene {
    /// Parses and validates a scene. `origin` names the text in errors (a file name).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SceneError> {
        let scene: Scene = toml::from_str(text).map_err(|e| {
            let message = e.message().trim().to_string();
            let from = e.span().map_or(0, |s| s.start);
            let (line, column) = match locate_quoted_key(text, from, &message) {
                Some(lc) if message.starts_with("unknown") || e.span().is_none() => lc,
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
            let (line, column) = locate(text, &inv.at).unwrap_or((0, 0));
            SceneError::Invalid {
                origin: origin.to_string(),
                line,
                column,
                key: format!("{}: ", inv.at),
                message: inv.reason,
            }
        })?;
        Ok(scene)
    }

    /// Validates a scene built in code; the error names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        self.check().map_err(|inv| SimError::Parameter {
            key: inv.at.to_string(),
            reason: inv.reason,
        })
    }

    fn check(&self) -> Result<(), Invalid> {
        let top = KeyPath::root();
        self.groom.check(&top.key("groom"))?;
        self.strands.check(&top.key("strands"))?;
        self.solver.check(&top.key("solver"))?;
        top.count("frames", self.frames, 1, MAX_FRAMES)?;
        for (i, c) in self.colliders.iter().enumerate() {
            c.check(&top.key("colliders").index(i))?;
        }
        self.head.check(&top.key("head"))?;
        self.check_effects(&top.key("effects"))?;
        for (i, e) in self.events.iter().enumerate() {
            e.check(&top.key("events").index(i), self.frames)?;
        }
        self.check_deforming(&top)?;
        self.limits.check(&top.key("limits"))
    }

    /// A deforming character carries its own motion: no head keyframes or
    /// teleports move it, and a reset would put roots back on the rest pose
    /// of a body that has moved on.
    fn check_deforming(&self, top: &KeyPath) -> Result<(), Invalid> {
        let deforming = self.deforming_colliders();
        if let Some(s) = &self.scalp {
            s.check(&top.key("scalp"), &deforming)?;
        }
        if !self.deforms() {
            return Ok(());
        }
        top.key("head").ensure(self.head.keyframes.is_empty(), "keyframes", || {
            "a scene with a deforming collider or scalp moves by its mesh animation: give no head keyframes (bake a rigid motion into the mesh sequence)".into()
        })?;
        top.ensure(self.events.is_empty(), "events", || {
            "teleports and resets are not supported with a deforming collider or scalp".into()
        })
    }

    /// Indices of the mesh colliders that have an `animation`.
    pub fn deforming_colliders(&self) -> Vec<usize> {
        self.colliders
            .iter()
            .enumerate()
            .filter(|(_, c)| {
                matches!(
                    c,
                    ColliderSpec::Mesh {
                        animation: Some(_),
                        ..
                    }
                )
            })
            .map(|(i, _)| i)
            .collect()
    }

    /// Whether the character deforms: a collider has an animation or a
    /// separate scalp is given (the roots are then bound to a surface).
    pub fn deforms(&self) -> bool {
        !self.deforming_colliders().is_empty() || self.scalp.is_some()
    }

    /// The animated meshes the caller loads and passes to
    /// [`crate::Simulation::with_animated`], in order: the deforming mesh
    /// colliders, then a separate scalp. Each is its path pattern and its
    /// animation (`None`: a separate scalp that holds still).
    pub fn animated_mesh_sources(&self) -> Vec<(&str, Option<&MeshAnimationSpec>)> {
        let mut out: Vec<(&str, Option<&MeshAnimationSpec>)> = self
            .colliders
            .iter()
            .filter_map(|c| match c {
                ColliderSpec::Mesh {
                    path,
                    animation: Some(a),
                    ..
                } => Some((path.as_str(), Some(a))),
                _ => None,
            })
            .collect();
        if let Some(ScalpSpec {
            path: Some(p),
            animation,
            ..
        }) = &self.scalp
        {
            out.push((p.as_str(), animation.as_ref()));
        }
        out
    }

    /// Each effect's values, and each kind listed once (two of a kind
    /// would share state, such as the collisions' push-out depths).
    fn check_effects(&self, at: &KeyPath) -> Result<(), Invalid> {
        for (i, e) in self.effects.iter().enumerate() {
            e.check(&at.index(i))?;
            if let Some(first) = self.effects[..i].iter().position(|o| o.kind() == e.kind()) {
                return Err(at.index(i).key("kind").refuse(format!(
                    "`{}` is listed twice (effects[{first}] and effects[{i}]): list each effect once",
                    e.kind()
                )));
            }
        }
        Ok(())
    }

    /// Builds the groom of a `procedural` or `generator` scene (`None` for a
    /// groom file, which the caller loads).
    pub fn generate_groom(&self) -> Option<Result<hair_core::Groom, SimError>> {
        if let Some(p) = &self.groom.procedural {
            return Some(hair_core::sphere_groom(p).map_err(SimError::from));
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
            scalp: None,
            limits: Limits::default(),
        }
    }

    /// The scene with `effect` appended to its effects.
    pub fn with(mut self, effect: impl Into<EffectSpec>) -> Self {
        self.effects.push(effect.into());
        self
    }

    /// The kinds of the scene's effects, in order.
    pub fn effect_kinds(&self) -> Vec<&'static str> {
        self.effects.iter().map(EffectSpec::kind).collect()
    }

    /// The sources of the scene's density targets, with their effect index:
    /// the caller loads the points and hands them to
    /// [`crate::Simulation::set_density_target`].
    #[cfg(feature = "volumetric")]
    pub fn density_target_sources(&self) -> Vec<(usize, &TargetSource)> {
        self.effects
            .iter()
            .enumerate()
            .filter_map(|(i, e)| Some((i, &e.get::<crate::effects::DensityTarget>()?.source)))
            .collect()
    }

    /// Paths of the rigid mesh colliders (those without an animation), in
    /// the order their meshes must be passed to [`crate::Simulation::new`].
    pub fn mesh_paths(&self) -> Vec<&str> {
        self.colliders
            .iter()
            .filter_map(|c| match c {
                ColliderSpec::Mesh {
                    path,
                    animation: None,
                    ..
                } => Some(path.as_str()),
                _ => None,
            })
            .collect()
    }

    /// Mass and kinematic settings as model parameters.
    pub fn strand_params(&self) -> StrandParams {
        self.strands.strand_params()
    }

    /// The head motion.
    pub fn head_motion(&self) -> HeadMotion {
        self.head.motion()
    }
}
