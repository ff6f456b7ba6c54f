//! Air drag: `f_i = -γ m_i v_i`, treated implicitly (`C = γ m_i I`), so any
//! rate is stable.

use serde::Deserialize;

use super::{Effect, EffectParams, EffectSetup, StepContext, StrandView};
use crate::SimError;
use crate::scene::{Invalid, KeyPath};
use crate::system::StrandSystem;

/// Linear air drag, per unit mass (`kind = "drag"`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Drag {
    /// Drag rate γ, 1/s (1).
    pub rate_per_s: f64,
}

impl Default for Drag {
    fn default() -> Self {
        Self { rate_per_s: 1.0 }
    }
}

impl EffectParams for Drag {
    const KIND: &'static str = "drag";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.non_negative("rate_per_s", self.rate_per_s)
    }

    fn build(&self, _: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(*self))
    }
}

impl Effect for Drag {
    fn name(&self) -> &'static str {
        Self::KIND
    }

    fn add_forces(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        for i in 0..s.x.len() {
            let c = self.rate_per_s * s.mass[i];
            sys.force[i] -= s.v[i] * c;
            sys.add_diagonal_damping(i, c);
        }
    }
}
