//! Shared helpers for the integration tests.
#![allow(
    dead_code,
    reason = "each test binary uses its own part of the shared helpers"
)]

use hair_sim::effects::{CollisionsParams, Drag, Gravity, Springs};
use hair_sim::scene::{EffectSpec, GroomSpec, Integrator, LinearSolver, SolverSettings};
use hair_sim::{Scene, V3};

/// A scene whose groom is supplied by the test, with the given effects.
pub fn scene(effects: Vec<EffectSpec>, dt_s: f64, substeps: u32, integrator: Integrator) -> Scene {
    let mut s = Scene::generated(hair_core::GroomParams::default());
    s.groom = GroomSpec {
        path: Some("supplied-by-test".into()),
        procedural: None,
        generator: None,
    };
    s.effects = effects;
    s.solver = SolverSettings {
        dt_s,
        substeps,
        integrator,
        linear_solver: LinearSolver::Banded,
        energy_guard: false,
    };
    s
}

pub fn gravity() -> EffectSpec {
    EffectSpec::new(Gravity::default())
}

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

pub fn drag(rate_per_s: f64) -> EffectSpec {
    EffectSpec::new(Drag { rate_per_s })
}

pub fn collisions() -> EffectSpec {
    EffectSpec::new(CollisionsParams::default())
}

pub fn max_abs_diff(a: &[V3], b: &[V3]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
}

pub fn bits(a: &[V3]) -> Vec<u64> {
    a.iter()
        .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
        .collect()
}

pub fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}
