//! Density targets, the directing tool of the paper's section 5.2 (eq. 3,
//! DESIGN 1.3): `F_i = m_i k (-dE/dP_i)` with `E = 1/2 sum_v (Ds - Dt)^2`.
//!
//! `Ds` is the particles' density and `Dt` the target's (another groom, or
//! frame N of an earlier run: the caller loads the point set and hands it to
//! [`crate::Simulation::set_density_target`]). The stepper computes `-dE/dP`
//! once per step ([`crate::volume`]); this effect scales it by the particle
//! mass and the strength `k` (m²/s²: acceleration per unit gradient of `E`;
//! `E` counts points², so a particle one point of excess density over a cell
//! `h` from its target feels about `k / h` m/s²).
//!
//! The force is explicit, with the Gauss-Newton self-stiffness of the
//! particle's own splat scaled by the local density in the step's matrix.
//! Limits: the coupling between particles of different strands stays
//! explicit, so very large `k h² / h_cell²` can still ring; pair the target
//! with drag (it is a directing force: the paper's runs are damped).

use super::{Effect, StepContext, StepNeeds, StrandView};
use crate::system::{M3, StrandSystem};
use crate::volume::VolumeUse;

/// Force toward a target density.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DensityTarget {
    /// Strength `k`, m²/s².
    pub strength: f64,
    /// Finest grid cell size, metres.
    pub cell_size_m: f64,
    /// Start on a grid `2^(levels-1)` times coarser and halve the cell when `E` stops falling.
    pub coarse_to_fine: bool,
    /// Levels of the coarse-to-fine schedule (ignored without it).
    pub levels: usize,
}

impl Effect for DensityTarget {
    fn name(&self) -> &'static str {
        "density_target"
    }

    fn needs(&self) -> StepNeeds {
        StepNeeds {
            density_grid: true,
            velocity_grid: false,
            collider_sdf: false,
        }
    }

    fn volume_use(&self) -> Option<VolumeUse> {
        Some(VolumeUse::DensityTarget {
            cell_size_m: self.cell_size_m,
            levels: self.levels,
            coarse_to_fine: self.coarse_to_fine,
        })
    }

    fn add_forces(&self, ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        let Some(vol) = ctx.volume else {
            return;
        };
        let r = s.first_vertex..s.first_vertex + s.x.len();
        let (Some(g), Some(k)) = (vol.target_gradient.get(r.clone()), vol.target_stiffness.get(r)) else {
            return;
        };
        let zero = M3::zeros();
        for i in 0..s.x.len() {
            let c = self.strength * s.mass[i];
            sys.force[i] += g[i] * c;
            sys.add_diagonal(i, &(k[i] * c), &zero, &s.v[i]);
        }
    }
}
