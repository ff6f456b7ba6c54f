//! Scenes built in code, so that a test says only what it changes:
//! `scenes::procedural(20, 8).with(WindParams::default())`, or
//! `scenes::supplied([gravity(), springs(5.0, 0.05, 0.02, 1e-4)]).substeps(8)`.
//! The settings chain through [`SceneExt`]; [`Scene::with`] appends an
//! effect. Tests of the scene format itself (parsing, error lines, the CLI
//! on scene files) keep their TOML; the scene text several of them share is
//! here too ([`procedural_toml`], [`HEAD_SPHERE_TOML`]).

use hair_core::{GroomParams, ScalpParams};
use hair_sim::Scene;
use hair_sim::effects::{CollisionsParams, Drag, Gravity, Springs, StrainLimit};
#[cfg(feature = "volumetric")]
use hair_sim::effects::{DensityTarget, Smoothing, TargetSource};
use hair_sim::scene::{ColliderSpec, EffectSpec, GroomSpec, Integrator, KeyframeSpec, LinearSolver};

/// Centre of the tests' head sphere (scalp and collider), metres.
pub const HEAD_CENTER: [f64; 3] = [0.0, 1.5, 0.0];
/// Radius of the tests' head sphere, metres.
pub const HEAD_RADIUS_M: f64 = 0.09;

/// Head keyframes `(time_s, rotation [w, x, y, z])` of a head spinning half
/// a turn about `+y` every quarter second (for [`SceneExt::head_keys`]).
pub const HALF_TURNS: [(f64, [f64; 4]); 3] = [
    (0.0, [1.0, 0.0, 0.0, 0.0]),
    (0.25, [0.0, 0.0, 1.0, 0.0]),
    (0.5, [-1.0, 0.0, 0.0, 0.0]),
];

/// The head sphere as a scene's collider table.
pub const HEAD_SPHERE_TOML: &str =
    "[[colliders]]\nkind = \"sphere\"\ncenter = [0.0, 1.5, 0.0]\nradius_m = 0.09\n";

/// The groom path of a scene whose groom the test passes to the simulation
/// itself (the path is never read).
pub const SUPPLIED: &str = "supplied-by-test";

/// `[groom.procedural]` with `strands` strands of `vertices` vertices on the
/// head sphere (the other keys at their defaults), as scene text.
pub fn procedural_toml(strands: usize, vertices: usize) -> String {
    format!("[groom.procedural]\nstrands = {strands}\nvertices = {vertices}\n")
}

/// A scene with a procedural groom ([`hair_core::SphereGroomParams`]:
/// `strands` strands of `vertices` vertices, 0.25 m, on the head sphere)
/// and the default everything else (gravity, springs, strain limit and
/// collisions, 24 frames of 8 implicit steps). Read from
/// [`procedural_toml`], so that the defaults are the scene file's.
pub fn procedural(strands: usize, vertices: usize) -> Scene {
    Scene::from_toml_str(&procedural_toml(strands, vertices), "scenes::procedural")
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A scene with hair-core's generated groom (`strands` strands of
/// `vertices` vertices on a scalp the size of the head sphere) and the
/// default everything else.
pub fn generated(strands: usize, vertices: usize) -> Scene {
    let c = HEAD_CENTER.map(|x| x as f32);
    let r = HEAD_RADIUS_M as f32;
    Scene::generated(GroomParams {
        strand_count: strands,
        vertices_per_strand: vertices,
        scalp: ScalpParams {
            center_m: c,
            radii_m: [r; 3],
            ..ScalpParams::default()
        },
        ..GroomParams::default()
    })
}

/// A scene whose groom the test supplies ([`SUPPLIED`]), with exactly
/// `effects` and the default solver (1/24 s frames of 8 implicit banded steps).
pub fn supplied(effects: impl IntoIterator<Item = EffectSpec>) -> Scene {
    let mut s = Scene::generated(GroomParams::default());
    s.groom = GroomSpec {
        path: Some(SUPPLIED.into()),
        procedural: None,
        generator: None,
    };
    s.effects = effects.into_iter().collect();
    s
}

/// Chainable settings of a [`Scene`] (each returns the changed scene).
pub trait SceneExt: Sized {
    /// Frames to simulate.
    fn frames(self, frames: u64) -> Self;
    /// Frame duration, seconds.
    fn dt(self, dt_s: f64) -> Self;
    /// Steps per frame.
    fn substeps(self, substeps: u32) -> Self;
    /// The integrator.
    fn integrator(self, integrator: Integrator) -> Self;
    /// The implicit integrator's linear solver.
    fn linear_solver(self, linear_solver: LinearSolver) -> Self;
    /// The energy-bounded implicit step on or off.
    fn energy_guard(self, on: bool) -> Self;
    /// Kinematic vertices at each root.
    fn kinematic_vertices(self, n: usize) -> Self;
    /// A fixed mass per vertex, kg.
    fn vertex_mass(self, kg: f64) -> Self;
    /// Strands shorter than this are kinematic as a whole, metres.
    fn min_dynamic_length(self, m: f64) -> Self;
    /// The effects, replacing the scene's.
    fn effects(self, effects: impl IntoIterator<Item = EffectSpec>) -> Self;
    /// A sphere collider added.
    fn sphere_collider(self, center: [f64; 3], radius_m: f64) -> Self;
    /// The head sphere ([`HEAD_CENTER`], [`HEAD_RADIUS_M`]) as a collider.
    fn head_sphere(self) -> Self;
    /// Head keyframes about `pivot`: `(time_s, rotation [w, x, y, z])`.
    fn head_keys(self, pivot: [f64; 3], keys: &[(f64, [f64; 4])]) -> Self;
}

/// Trait methods that set one field of the scene to their argument.
macro_rules! setters {
    ($(fn $name:ident($arg:ident: $ty:ty) => $($field:ident).+ = $value:expr;)*) => {
        $(
            fn $name(mut self, $arg: $ty) -> Self {
                self.$($field).+ = $value;
                self
            }
        )*
    };
}

impl SceneExt for Scene {
    setters! {
        fn frames(frames: u64) => frames = frames;
        fn dt(dt_s: f64) => solver.dt_s = dt_s;
        fn substeps(substeps: u32) => solver.substeps = substeps;
        fn integrator(integrator: Integrator) => solver.integrator = integrator;
        fn linear_solver(linear_solver: LinearSolver) => solver.linear_solver = linear_solver;
        fn energy_guard(on: bool) => solver.energy_guard = on;
        fn kinematic_vertices(n: usize) => strands.kinematic_vertices = n;
        fn vertex_mass(kg: f64) => strands.vertex_mass_kg = Some(kg);
        fn min_dynamic_length(m: f64) => strands.min_dynamic_length_m = m;
    }
    fn effects(mut self, effects: impl IntoIterator<Item = EffectSpec>) -> Self {
        self.effects = effects.into_iter().collect();
        self
    }
    fn sphere_collider(mut self, center: [f64; 3], radius_m: f64) -> Self {
        self.colliders.push(ColliderSpec::Sphere { center, radius_m });
        self
    }
    fn head_sphere(self) -> Self {
        self.sphere_collider(HEAD_CENTER, HEAD_RADIUS_M)
    }
    fn head_keys(mut self, pivot: [f64; 3], keys: &[(f64, [f64; 4])]) -> Self {
        self.head.pivot = pivot;
        self.head.keyframes = keys
            .iter()
            .map(|&(time_s, rotation)| KeyframeSpec {
                time_s,
                translation: [0.0; 3],
                rotation,
            })
            .collect();
        self
    }
}

/// Gravity at its default (9.81 m/s² down).
pub fn gravity() -> EffectSpec {
    EffectSpec::new(Gravity::default())
}

/// Springs of the given stiffnesses, every kind damped by `damping`.
pub fn springs(stretch: f64, bend: f64, twist: f64, damping: f64) -> EffectSpec {
    EffectSpec::new(Springs {
        stretch,
        bend,
        twist,
        stretch_damping: damping,
        bend_damping: damping,
        twist_damping: damping,
    })
}

/// Springs at their defaults.
pub fn default_springs() -> EffectSpec {
    EffectSpec::new(Springs::default())
}

/// Drag toward still air at `rate_per_s`.
pub fn drag(rate_per_s: f64) -> EffectSpec {
    EffectSpec::new(Drag { rate_per_s })
}

/// A strain limit of `max_strain`.
pub fn strain_limit(max_strain: f64) -> EffectSpec {
    EffectSpec::new(StrainLimit { max_strain })
}

/// Collisions at their defaults.
pub fn collisions() -> EffectSpec {
    EffectSpec::new(CollisionsParams::default())
}

#[cfg(feature = "volumetric")]
/// Velocity smoothing on a grid of `cell_size_m` at `rate_per_s`, `passes`
/// filter passes (the default radius).
pub fn smoothing(cell_size_m: f64, rate_per_s: f64, passes: usize) -> EffectSpec {
    EffectSpec::new(Smoothing {
        cell_size_m,
        rate_per_s,
        passes,
        radius_cells: None,
    })
}

#[cfg(feature = "volumetric")]
/// A density target toward the points the test sets
/// ([`hair_sim::Simulation::set_density_target`]; the source groom is [`SUPPLIED`]).
pub fn density_target(strength: f64, cell_size_m: f64, coarse_to_fine: bool, levels: usize) -> EffectSpec {
    EffectSpec::new(DensityTarget {
        source: TargetSource {
            groom: Some(SUPPLIED.into()),
            log: None,
            frame: None,
        },
        strength,
        cell_size_m,
        coarse_to_fine,
        levels,
    })
}
