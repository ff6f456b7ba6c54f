//! Edge, bending and torsion springs `(i, i + o)`, `o = 1, 2, 3`.
//!
//! A spring of rest length `L` between `x_i` and `x_j` with `d = x_j - x_i`,
//! `l = |d|`, `u = d / l` has stiffness `k = S / L` and damping `c = D / L`
//! (`S` in newtons per unit strain, `D` in newton-seconds), so a strand's
//! response does not depend on how finely it is sampled:
//!
//! ```text
//! f_i = k (l - L) u + c (u · (v_j - v_i)) u = -f_j
//! -∂f_i/∂x_j = -K,  K = k [u uᵀ + max(0, 1 - L / l) (I - u uᵀ)]
//! -∂f_i/∂v_j = -C,  C = c u uᵀ
//! ```
//!
//! The `max(0, ·)` drops the transverse term of a compressed spring, which
//! would make `K` indefinite (Baraff and Witkin; Choi and Ko): the projected
//! Hessian keeps the implicit system positive definite.

use serde::Deserialize;

use super::{Effect, EffectParams, EffectSetup, StepContext, StrandView};
use crate::SimError;
use crate::scene::{Invalid, KeyPath};
use crate::system::{StrandSystem, spring_block};
use crate::transform::V3;

/// Spring stiffness and damping per spring kind (`kind = "springs"`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Springs {
    /// Stiffness `S` of the edge springs `(i, i+1)`, N per unit strain (5).
    pub stretch: f64,
    /// Stiffness of the bending springs `(i, i+2)` (0.05).
    pub bend: f64,
    /// Stiffness of the torsion springs `(i, i+3)` (0.02).
    pub twist: f64,
    /// Damping `D` of the edge springs, N·s (1e-4).
    pub stretch_damping: f64,
    /// Damping of the bending springs (1e-6).
    pub bend_damping: f64,
    /// Damping of the torsion springs (1e-6).
    pub twist_damping: f64,
}

impl EffectParams for Springs {
    const KIND: &'static str = "springs";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.non_negative("stretch", self.stretch)?;
        at.non_negative("bend", self.bend)?;
        at.non_negative("twist", self.twist)?;
        at.non_negative("stretch_damping", self.stretch_damping)?;
        at.non_negative("bend_damping", self.bend_damping)?;
        at.non_negative("twist_damping", self.twist_damping)
    }

    fn build(&self, _: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(*self))
    }
}

impl Default for Springs {
    fn default() -> Self {
        Self {
            stretch: 5.0,
            bend: 0.05,
            twist: 0.02,
            stretch_damping: 1e-4,
            bend_damping: 1e-6,
            twist_damping: 1e-6,
        }
    }
}

/// One spring of a strand as [`Springs::for_each_spring`] visits it.
struct SpringAt {
    i: usize,
    j: usize,
    stiff: f64,
    rest: f64,
    inv_rest: f64,
    /// `x_j - x_i` and its length (above 1e-12).
    d: V3,
    l: f64,
}

impl Springs {
    /// Calls `f` for every spring (i, i+1), (i, i+2), (i, i+3) with a
    /// positive rest length and a non-degenerate current length, skipping
    /// reaches without stiffness (`stiffness_only`) or without stiffness
    /// and damping.
    #[inline]
    fn for_each_spring(&self, s: &StrandView<'_>, stiffness_only: bool, mut f: impl FnMut(SpringAt)) {
        const BATCH: usize = 16;
        let n = s.x.len();
        for (o0, (stiff, damp)) in self.per_reach().into_iter().enumerate() {
            if stiff == 0.0 && (stiffness_only || damp == 0.0) {
                continue;
            }
            let o = o0 + 1;
            let m = n.saturating_sub(o);
            // Lengths first, a batch at a time: the square roots of
            // independent springs then overlap instead of each spring's
            // waiting on its own.
            let mut d = [V3::zeros(); BATCH];
            let mut l = [0.0; BATCH];
            for start in (0..m).step_by(BATCH) {
                let len = BATCH.min(m - start);
                for k in 0..len {
                    let i = start + k;
                    d[k] = s.x[i + o] - s.x[i];
                    l[k] = d[k].norm();
                }
                for k in 0..len {
                    let i = start + k;
                    let rest = s.rest_length[i][o0];
                    if l[k] < 1e-12 || rest <= 0.0 {
                        continue;
                    }
                    f(SpringAt {
                        i,
                        j: i + o,
                        stiff,
                        rest,
                        inv_rest: s.inv_rest_length[i][o0],
                        d: d[k],
                        l: l[k],
                    });
                }
            }
        }
    }

    /// [`Effect::add_forces`] with the Jacobians (`JAC`) or without: the
    /// springs of [`Self::for_each_spring`] written straight into the
    /// strand's slices, the branch on `JAC` hoisted and the bounds checked
    /// once per strand. The same operations in the same order as
    /// [`StrandSystem::add_spring`], so the same bits. With `FC`, also
    /// [`Effect::add_potential_force`] into `fc` from the same lengths, the
    /// same operations in the same order as there (so the same bits);
    /// without, `fc` is not touched.
    #[inline]
    fn add_forces_into<const JAC: bool, const FC: bool>(
        &self,
        s: &StrandView<'_>,
        sys: &mut StrandSystem,
        fc: &mut [V3],
    ) {
        let n = s.x.len();
        let fc = if FC { &mut fc[..n] } else { &mut fc[..0] };
        let h = sys.step_s();
        let (force, jacobian, kv) = sys.parts_mut(n);
        let (x, v) = (&s.x[..n], &s.v[..n]);
        let (rest_length, inv_rest_length) = (&s.rest_length[..n], &s.inv_rest_length[..n]);
        const BATCH: usize = 16;
        for (o0, (stiff, damp)) in self.per_reach().into_iter().enumerate() {
            if stiff == 0.0 && damp == 0.0 {
                continue;
            }
            let o = o0 + 1;
            let m = n.saturating_sub(o);
            // Lengths and their inverses first, a batch at a time: the square
            // roots and divisions of independent springs then overlap instead
            // of each spring's waiting on its own.
            let mut d = [V3::zeros(); BATCH];
            let mut l = [0.0; BATCH];
            let mut inv_l = [0.0; BATCH];
            for start in (0..m).step_by(BATCH) {
                let len = BATCH.min(m - start);
                for k in 0..len {
                    let i = start + k;
                    d[k] = x[i + o] - x[i];
                    l[k] = d[k].norm();
                    inv_l[k] = 1.0 / l[k];
                }
                for k in 0..len {
                    let i = start + k;
                    let j = i + o;
                    let rest = rest_length[i][o0];
                    if l[k] < 1e-12 || rest <= 0.0 {
                        continue;
                    }
                    let inv_rest = inv_rest_length[i][o0];
                    // One division per spring: divisions dominated the profile.
                    let u = d[k] * inv_l[k];
                    let (ks, cs) = (stiff * inv_rest, damp * inv_rest);
                    let f = u * (ks * (l[k] - rest) + cs * u.dot(&(v[j] - v[i])));
                    force[i] += f;
                    force[j] -= f;
                    if FC && stiff != 0.0 {
                        let fs = d[k] * (stiff * inv_rest * (l[k] - rest) / l[k]);
                        fc[i] += fs;
                        fc[j] -= fs;
                    }
                    if JAC {
                        let transverse = (1.0 - rest * inv_l[k]).max(0.0);
                        let (a, kdv) = spring_block(h, &u, ks, cs, transverse, &(v[i] - v[j]));
                        jacobian[i][0] += a;
                        jacobian[j][0] += a;
                        jacobian[i][o] -= a;
                        kv[i] += kdv;
                        kv[j] -= kdv;
                    }
                }
            }
        }
    }

    fn per_reach(&self) -> [(f64, f64); 3] {
        [
            (self.stretch, self.stretch_damping),
            (self.bend, self.bend_damping),
            (self.twist, self.twist_damping),
        ]
    }
}

impl Effect for Springs {
    fn name(&self) -> &'static str {
        Self::KIND
    }

    fn add_forces(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        if sys.jacobians {
            self.add_forces_into::<true, false>(s, sys, &mut []);
        } else {
            self.add_forces_into::<false, false>(s, sys, &mut []);
        }
    }

    fn add_forces_and_potential_force(
        &self,
        _ctx: &StepContext<'_>,
        s: &StrandView<'_>,
        sys: &mut StrandSystem,
        potential_force: &mut [V3],
    ) {
        if sys.jacobians {
            self.add_forces_into::<true, true>(s, sys, potential_force);
        } else {
            self.add_forces_into::<false, true>(s, sys, potential_force);
        }
    }

    fn add_potential_force(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>, force: &mut [V3]) {
        self.for_each_spring(s, true, |sp| {
            let f = sp.d * (sp.stiff * sp.inv_rest * (sp.l - sp.rest) / sp.l);
            force[sp.i] += f;
            force[sp.j] -= f;
        });
    }

    fn potential_energy(&self, _ctx: &StepContext<'_>, s: &StrandView<'_>) -> f64 {
        const BATCH: usize = 16;
        let n = s.x.len();
        let (x, rest_length) = (&s.x[..n], &s.rest_length[..n]);
        let mut e = 0.0;
        for (o0, (stiff, _)) in self.per_reach().into_iter().enumerate() {
            let o = o0 + 1;
            let m = n.saturating_sub(o);
            // Lengths first, a batch at a time (as in `for_each_spring`): the
            // square roots overlap the divisions instead of waiting on them.
            // The same operations in the same order, so the same sum.
            let mut l = [0.0; BATCH];
            for start in (0..m).step_by(BATCH) {
                let len = BATCH.min(m - start);
                for (k, l) in l[..len].iter_mut().enumerate() {
                    let i = start + k;
                    *l = (x[i + o] - x[i]).norm();
                }
                for (k, l) in l[..len].iter().enumerate() {
                    let rest = rest_length[start + k][o0];
                    if rest > 0.0 {
                        let dl = l - rest;
                        e += 0.5 * stiff / rest * dl * dl;
                    }
                }
            }
        }
        e
    }
}
