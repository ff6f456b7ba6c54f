//! Density targets, the directing tool of the paper's section 5.2 (eq. 3):
//! `F_i = m_i k (-dE/dP_i)` with `E = 1/2 sum_v (Ds - Dt)^2`.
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

use serde::Deserialize;

use super::{Effect, EffectParams, EffectSetup, Needs, StepContext, StrandView};
use crate::SimError;
use crate::scene::{Invalid, KeyPath};
use crate::system::{M3, StrandSystem};
use crate::volume::VolumeUse;

/// Where a density target comes from; the caller loads it and hands the
/// points to [`crate::Simulation::set_density_target`].
///
/// ```toml
/// source = { groom = "styled.tfx" }            # another groom's vertices
/// source = { log = "windy.mcap", frame = 40 }  # frame 40 of an earlier run
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSource {
    /// A groom file, relative to the scene file.
    pub groom: Option<String>,
    /// An MCAP frame log of an earlier run, relative to the scene file.
    pub log: Option<String>,
    /// Frame of the log.
    pub frame: Option<u64>,
}

impl TargetSource {
    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        match (&self.groom, &self.log) {
            (Some(g), None) => {
                at.path("groom", g)?;
                at.ensure(self.frame.is_none(), "frame", || "only goes with `log`".into())
            }
            (None, Some(l)) => {
                at.path("log", l)?;
                at.ensure(self.frame.is_some(), "frame", || {
                    "is needed with `log` (which frame of the run)".into()
                })
            }
            _ => Err(at.refuse("needs exactly one of `groom` or `log`")),
        }
    }
}

/// Force toward a target density (`kind = "density_target"`).
///
/// ```toml
/// [[effects]]
/// kind = "density_target"
/// source = { log = "windy.mcap", frame = 40 }
/// strength = 0.05        # m²/s²: F = m k (-dE/dP)
/// cell_size_m = 0.005    # finest cell
/// coarse_to_fine = true
/// levels = 3             # 20 mm, 10 mm, 5 mm
/// ```
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DensityTarget {
    /// Where the target density comes from.
    pub source: TargetSource,
    /// Strength `k`, m²/s² (0.05).
    #[serde(default = "default_strength")]
    pub strength: f64,
    /// Finest grid cell size, metres (0.005).
    #[serde(default = "default_cell")]
    pub cell_size_m: f64,
    /// Start on a grid `2^(levels-1)` times coarser and halve the cell when
    /// `E` stops falling (false).
    #[serde(default)]
    pub coarse_to_fine: bool,
    /// Levels of the coarse-to-fine schedule (3; ignored without it).
    #[serde(default = "default_levels")]
    pub levels: usize,
}

fn default_strength() -> f64 {
    0.05
}
fn default_cell() -> f64 {
    0.005
}
fn default_levels() -> usize {
    3
}

impl DensityTarget {
    /// A target from `source` with the default strength and grids.
    pub fn from_source(source: TargetSource) -> Self {
        Self {
            source,
            strength: default_strength(),
            cell_size_m: default_cell(),
            coarse_to_fine: false,
            levels: default_levels(),
        }
    }
}

impl EffectParams for DensityTarget {
    const KIND: &'static str = "density_target";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        self.source.check(&at.key("source"))?;
        at.non_negative("strength", self.strength)?;
        at.within("cell_size_m", self.cell_size_m, 1e-4, 1.0, " m")?;
        at.ensure((1..=8).contains(&self.levels), "levels", || {
            format!("must be in 1..=8, got {}", self.levels)
        })
    }

    fn needs(&self) -> Needs {
        Needs {
            colliders: false,
            grid: Some(VolumeUse::DensityTarget {
                cell_size_m: self.cell_size_m,
                levels: self.levels,
                coarse_to_fine: self.coarse_to_fine,
            }),
        }
    }

    fn build(&self, _: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(self.clone()))
    }
}

impl Effect for DensityTarget {
    fn name(&self) -> &'static str {
        Self::KIND
    }

    fn add_forces(&self, ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        let Some(vol) = ctx.volume else {
            return;
        };
        let r = s.first_vertex..s.first_vertex + s.x.len();
        let (Some(g), Some(cells)) = (vol.target_gradient.get(r.clone()), vol.target_cells.get(r)) else {
            return;
        };
        let zero = M3::zeros();
        for i in 0..s.x.len() {
            let c = self.strength * s.mass[i];
            sys.force[i] += g[i] * c;
            let k = cells[i].stiffness(vol.target_grid_cell);
            sys.add_diagonal(i, &(k * c), &zero, &s.v[i]);
        }
    }
}
