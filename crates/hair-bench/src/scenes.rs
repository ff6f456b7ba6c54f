//! Scenes built in code for the volumetric knobs and the per-effect costs:
//! a groom handed to the simulation directly and a list of effects.

use hair_sim::Scene;
use hair_sim::effects::{Drag, Springs};
use hair_sim::scene::{EffectSpec, GroomSpec, Integrator, LinearSolver, SolverSettings};

/// A scene of `effects` only (implicit, banded, 4 steps per 1/24 s frame);
/// the groom is handed to the simulation directly.
pub(crate) fn scene(effects: Vec<EffectSpec>) -> Scene {
    let mut s = Scene::generated(hair_core::GroomParams::default());
    s.groom = GroomSpec {
        path: Some("<bench locks>".into()),
        procedural: None,
        generator: None,
    };
    s.effects = effects;
    s.solver = SolverSettings {
        dt_s: 1.0 / 24.0,
        substeps: 4,
        integrator: Integrator::Implicit,
        linear_solver: LinearSolver::Banded,
        energy_guard: false,
    };
    s
}

/// Springs of stretch stiffness 5 with the given bend and twist, lightly damped.
#[cfg(feature = "volumetric")]
pub(crate) fn springs(bend: f64, twist: f64) -> EffectSpec {
    EffectSpec::new(Springs {
        stretch: 5.0,
        bend,
        twist,
        stretch_damping: 1e-4,
        bend_damping: 1e-4,
        twist_damping: 1e-4,
    })
}

/// Drag toward rest air at `rate_per_s`.
pub(crate) fn drag(rate_per_s: f64) -> EffectSpec {
    EffectSpec::new(Drag { rate_per_s })
}
