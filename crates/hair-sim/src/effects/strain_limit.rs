//! Strain limiting after the solve (Provot 1995, applied root to tip as in
//! "follow the leader"): an edge longer than `(1 + max_strain) L` has its
//! outer vertex pulled back along the edge, and the part of its velocity
//! that still separates it from its parent along the edge is removed (an
//! inelastic constraint). That removes kinetic energy, but moving the vertex
//! can raise the potential: pulling it back along its edge lifts it against
//! gravity when the edge hangs downward from its parent (and it changes the
//! bending and torsion springs' lengths), so the limiter does not always take
//! energy out. It bounds stretch only (`l > (1 + max_strain) L`); compressed
//! edges are left alone.
//!
//! One linearised backward-Euler step lets a fast-turning stiff strand
//! stretch (a spring at rest has no transverse stiffness); this bounds it.

use super::{Effect, Phase, ProjectionCounts, StepContext, StrandProjection};

/// Edge strain limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrainLimit {
    /// Largest edge strain `(l - L) / L` left after the step.
    pub max_strain: f64,
}

impl Effect for StrainLimit {
    fn name(&self) -> &'static str {
        "strain_limit"
    }

    fn phase(&self) -> Phase {
        Phase::Projection
    }

    fn project(&self, ctx: &StepContext<'_>, s: &mut StrandProjection<'_>) -> ProjectionCounts {
        let r = ctx.model.range(s.strand);
        for k in 1..s.x.len() {
            if s.pinned[k] {
                continue;
            }
            let rest = ctx.model.rest_length[r.start + k - 1][0];
            let d = s.x[k] - s.x[k - 1];
            let l = d.norm();
            let max_l = rest * (1.0 + self.max_strain);
            if l > max_l {
                let u = d / l;
                s.x[k] = s.x[k - 1] + u * max_l;
                let separating = (s.v[k] - s.v[k - 1]).dot(&u);
                if separating > 0.0 {
                    s.v[k] -= u * separating;
                }
            }
        }
        ProjectionCounts::default()
    }
}
