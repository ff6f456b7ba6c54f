//! Velocity smoothing, the hair-hair interaction of the paper's section 5.1
//! (DESIGN 1.2): drag of every particle toward the smoothed grid velocity
//! at its position, `f_i = m_i r (U_i - v_i)`.
//!
//! The stepper splats density and momentum on a grid of `cell_size_m`,
//! smooths both with `passes` rounds of the momentum-conserving `[1, 2, 1] / 4`
//! filter and samples `U_i` ([`crate::volume`]). For the step `U` is fixed,
//! so the force is diagonal in `v` and treated implicitly (`C = m_i r I`):
//! `v⁺` blends `v` and `U` with weight `h r / (1 + h r) < 1`, so any rate is
//! stable (with the implicit integrators; the explicit baseline needs
//! `h r < 2`).

use super::{Effect, StepContext, StepNeeds, StrandView};
use crate::system::StrandSystem;
use crate::volume::VolumeUse;

/// Drag toward the smoothed hair velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothing {
    /// Grid cell size, metres.
    pub cell_size_m: f64,
    /// Drag rate `r`, 1/s (force per unit mass per unit velocity difference).
    pub rate_per_s: f64,
    /// Passes of the `[1, 2, 1] / 4` filter along x, y and z.
    pub passes: usize,
}

impl Effect for Smoothing {
    fn name(&self) -> &'static str {
        "smoothing"
    }

    fn needs(&self) -> StepNeeds {
        StepNeeds {
            density_grid: true,
            velocity_grid: true,
            collider_sdf: false,
        }
    }

    fn volume_use(&self) -> Option<VolumeUse> {
        Some(VolumeUse::Smoothing {
            cell_size_m: self.cell_size_m,
            passes: self.passes,
        })
    }

    fn add_forces(&self, ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        let Some(u) = ctx.volume.and_then(|vol| {
            vol.smoothing_target
                .get(s.first_vertex..s.first_vertex + s.x.len())
        }) else {
            return;
        };
        for (i, u) in u.iter().enumerate() {
            let c = self.rate_per_s * s.mass[i];
            sys.force[i] += (u - s.v[i]) * c;
            sys.add_diagonal_damping(i, c);
        }
    }
}
