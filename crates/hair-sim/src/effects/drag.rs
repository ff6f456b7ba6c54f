//! Air drag: `f_i = -γ m_i v_i`, treated implicitly (`C = γ m_i I`), so any
//! rate is stable.

use super::{Effect, StepContext, StrandView};
use crate::system::StrandSystem;

/// Linear air drag, per unit mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drag {
    /// Drag rate γ, 1/s.
    pub rate_per_s: f64,
}

impl Effect for Drag {
    fn name(&self) -> &'static str {
        "drag"
    }

    fn add_forces(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        for i in 0..s.x.len() {
            let c = self.rate_per_s * s.mass[i];
            sys.force[i] -= s.v[i] * c;
            sys.add_diagonal_damping(i, c);
        }
    }
}
