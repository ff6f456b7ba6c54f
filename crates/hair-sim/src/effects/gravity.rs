//! Gravity: `f_i = m_i g`, potential `-m_i g · x_i`.

use super::{Effect, StepContext, StrandView};
use crate::system::StrandSystem;
use crate::transform::V3;

/// Uniform gravity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gravity {
    /// Acceleration, m/s².
    pub acceleration: V3,
}

impl Default for Gravity {
    fn default() -> Self {
        Self {
            acceleration: V3::new(0.0, -9.81, 0.0),
        }
    }
}

impl Effect for Gravity {
    fn name(&self) -> &'static str {
        "gravity"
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
