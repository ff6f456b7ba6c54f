//! Velocity smoothing, the hair-hair interaction of the paper's section 5.1:
//! drag of every particle toward the smoothed grid velocity
//! at its position, `f_i = m_i r (U_i - v_i)`.
//!
//! The stepper splats density and momentum on a grid of `cell_size_m`,
//! smooths both with `passes` rounds of the momentum-conserving `[1, 2, 1] / 4`
//! filter and samples `U_i` ([`crate::volume`]). For the step `U` is fixed,
//! so the force is diagonal in `v` and treated implicitly (`C = m_i r I`):
//! `v⁺` blends `v` and `U` with weight `h r / (1 + h r) < 1`, so any rate is
//! stable (with the implicit integrators; the explicit baseline needs
//! `h r < 2`).

use serde::Deserialize;

use super::{Effect, EffectParams, EffectSetup, Needs, StepContext, StrandView};
use crate::SimError;
use crate::scene::{Invalid, KeyPath};
use crate::system::StrandSystem;
use crate::volume::VolumeUse;

/// Drag toward the smoothed hair velocity (`kind = "smoothing"`).
///
/// ```toml
/// [[effects]]
/// kind = "smoothing"
/// cell_size_m = 0.01   # grid cell
/// rate_per_s = 20.0    # drag toward the smoothed velocity, 1/s
/// passes = 2           # or radius_cells = 1.0 (passes = ceil(2 r²))
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Smoothing {
    /// Grid cell size, metres (0.01).
    pub cell_size_m: f64,
    /// Drag rate `r`, 1/s (force per unit mass per unit velocity
    /// difference; 10).
    pub rate_per_s: f64,
    /// Passes of the `[1, 2, 1] / 4` filter along x, y and z (1).
    pub passes: usize,
    /// Filter radius in cells instead of `passes` (`passes = ceil(2 r²)`).
    pub radius_cells: Option<f64>,
}

impl Default for Smoothing {
    fn default() -> Self {
        Self {
            cell_size_m: 0.01,
            rate_per_s: 10.0,
            passes: 1,
            radius_cells: None,
        }
    }
}

impl Smoothing {
    /// Filter passes (from `radius_cells` when given).
    pub fn filter_passes(&self) -> usize {
        self.radius_cells
            .map_or(self.passes, |r| hair_grid::passes_for_radius(r as f32))
    }
}

impl EffectParams for Smoothing {
    const KIND: &'static str = "smoothing";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.within("cell_size_m", self.cell_size_m, 1e-4, 1.0, " m")?;
        at.non_negative("rate_per_s", self.rate_per_s)?;
        at.ensure(self.passes <= 64, "passes", || {
            format!("must be at most 64, got {}", self.passes)
        })?;
        match self.radius_cells {
            Some(r) => at.within("radius_cells", r, 0.0, 5.0, " cells"),
            None => Ok(()),
        }
    }

    fn needs(&self) -> Needs {
        Needs {
            colliders: false,
            grid: Some(VolumeUse::Smoothing {
                cell_size_m: self.cell_size_m,
                passes: self.filter_passes(),
            }),
        }
    }

    fn build(&self, _: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(*self))
    }
}

impl Effect for Smoothing {
    fn name(&self) -> &'static str {
        Self::KIND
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
