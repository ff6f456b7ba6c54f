//! Strain limiting after the solve: no edge ends a step longer than
//! `(1 + max_strain) L`.
//!
//! Two stages, both per strand:
//!
//! 1. Up to [`MASS_WEIGHTED_PASSES`] Gauss-Seidel passes, root to tip, of
//!    mass-weighted position projection (Provot 1995; position-based
//!    dynamics, Müller et al. 2007): a stretched edge `d = x_b - x_a` of
//!    length `l` moves its ends by
//!    `Δx_a = w_a/(w_a + w_b) (l - l_max) d/l`, `Δx_b = -w_b/(w_a + w_b) (l - l_max) d/l`
//!    (`w = 1/m`, 0 for kinematic vertices), which keeps the pair's centre of
//!    mass, so gravity's potential is unchanged, and each velocity gets its
//!    move over the step, `v += Δx / h`, so the next step starts from a
//!    consistent state.
//! 2. Whatever stretch the passes leave (they converge like Gauss-Seidel on a
//!    chain) is removed exactly by "follow the leader": the outer vertex is
//!    put back on its parent's sphere, positions only.
//!
//! The plain follow-the-leader rule alone (move only the outer vertex, treat
//! the parent as infinitely heavy) feeds energy into a strand held only by the
//! limit: a 22 cm strand with springs of zero stiffness, released
//! horizontally, reached 62 m/s at its tip at 24 steps per frame, 30 times
//! the energy it started with (`tests/hard_cases.rs::very_soft_springs_stay_bounded`);
//! with the mass-weighted passes it falls at under 3 m/s and never gains
//! energy. It bounds stretch only (`l > (1 + max_strain) L`); compressed
//! edges are left alone. A strand with no stretched edge costs one pass.
//!
//! One linearised backward-Euler step lets a fast-turning stiff strand
//! stretch (a spring at rest has no transverse stiffness); this bounds it.

use serde::Deserialize;

use super::{Effect, EffectParams, EffectSetup, Phase, ProjectionCounts, StepContext, StrandProjection};
use crate::SimError;
use crate::scene::{Invalid, KeyPath};

/// Mass-weighted projection passes before the exact follow-the-leader pass.
/// 16 passes left no energy gain on the soft-spring hard case at 1 and 24
/// steps per frame; 4 and 8 still gained energy at one step per frame.
pub const MASS_WEIGHTED_PASSES: usize = 16;

/// Edge strain limit (`kind = "strain_limit"`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrainLimit {
    /// Largest edge strain `(l - L) / L` left after the step (0.1;
    /// compression is not limited).
    pub max_strain: f64,
}

impl Default for StrainLimit {
    fn default() -> Self {
        Self { max_strain: 0.1 }
    }
}

impl EffectParams for StrainLimit {
    const KIND: &'static str = "strain_limit";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.positive("max_strain", self.max_strain)
    }

    fn build(&self, _: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(*self))
    }
}

impl Effect for StrainLimit {
    fn name(&self) -> &'static str {
        Self::KIND
    }

    fn phase(&self) -> Phase {
        Phase::Projection
    }

    fn project(&self, ctx: &StepContext<'_>, s: &mut StrandProjection<'_>) -> ProjectionCounts {
        let r = ctx.model.range(s.strand);
        let max_len = |k: usize| ctx.model.rest_length[r.start + k - 1][0] * (1.0 + self.max_strain);
        let inverse_mass = |k: usize| {
            let m = ctx.model.mass[r.start + k];
            if s.pinned[k] || m <= 0.0 { 0.0 } else { 1.0 / m }
        };
        for pass in 0..MASS_WEIGHTED_PASSES {
            let mut stretched = false;
            for k in 1..s.x.len() {
                let d = s.x[k] - s.x[k - 1];
                let l = d.norm();
                let max_l = max_len(k);
                if l <= max_l {
                    continue;
                }
                let (wa, wb) = (inverse_mass(k - 1), inverse_mass(k));
                if wa + wb == 0.0 {
                    continue;
                }
                stretched = true;
                let excess = d * ((l - max_l) / (l * (wa + wb)));
                s.x[k - 1] += excess * wa;
                s.v[k - 1] += excess * (wa / ctx.dt_s);
                s.x[k] -= excess * wb;
                s.v[k] -= excess * (wb / ctx.dt_s);
            }
            if !stretched {
                if pass == 0 {
                    // Nothing movable was stretched: nothing for the exact pass either.
                    return ProjectionCounts::default();
                }
                break;
            }
        }
        for k in 1..s.x.len() {
            if s.pinned[k] {
                continue;
            }
            let d = s.x[k] - s.x[k - 1];
            let l = d.norm();
            let max_l = max_len(k);
            if l > max_l {
                s.x[k] = s.x[k - 1] + (d / l) * max_l;
            }
        }
        ProjectionCounts::default()
    }
}
