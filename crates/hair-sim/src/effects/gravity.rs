//! Gravity: `f_i = m_i g`, potential `-m_i g · x_i`.

use serde::Deserialize;

use super::{Effect, EffectParams, EffectSetup, StepContext, StrandView};
use crate::SimError;
use crate::scene::{Invalid, KeyPath};
use crate::system::StrandSystem;
use crate::transform::V3;

/// Uniform gravity (`kind = "gravity"`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Gravity {
    /// Acceleration, m/s² (`[0, -9.81, 0]`).
    #[serde(deserialize_with = "crate::scene::vector3::deserialize")]
    pub acceleration: V3,
}

impl Default for Gravity {
    fn default() -> Self {
        Self {
            acceleration: V3::new(0.0, -9.81, 0.0),
        }
    }
}

impl EffectParams for Gravity {
    const KIND: &'static str = "gravity";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.finite("acceleration", self.acceleration.as_slice())
    }

    fn build(&self, _: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(*self))
    }
}

impl Effect for Gravity {
    fn name(&self) -> &'static str {
        Self::KIND
    }

    fn add_forces(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        for (f, m) in sys.force.iter_mut().zip(s.mass) {
            *f += self.acceleration * *m;
        }
    }

    fn add_potential_force(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>, force: &mut [V3]) {
        for (f, m) in force.iter_mut().zip(s.mass) {
            *f += self.acceleration * *m;
        }
    }

    fn potential_energy(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>) -> f64 {
        s.x.iter()
            .zip(s.mass)
            .map(|(x, m)| -m * self.acceleration.dot(x))
            .sum()
    }
}
