//! The energy guard of the implicit step (`[solver] energy_guard`): a
//! backtracking line search on the incremental potential of backward Euler,
//! further Newton iterations from where it stops, and a kinetic-energy
//! bound as the last resort, so undriven strands never gain energy at any
//! step size.

use super::{SolveInput, accumulate_with_potential_force};
use crate::SimError;
use crate::effects::StrandView;
use crate::system::{BlockBand, StrandSystem, assemble_blocks};
use crate::transform::V3;

/// Halvings of the step length one line search tries before it settles for
/// the shortest step (`2⁻⁸` of the Newton step).
pub const MAX_HALVINGS: u32 = 12;

/// Newton iterations of one backward-Euler step at most: the first (the
/// linearised step) and, while the previous one had to be shortened, more
/// from where it stopped.
pub const MAX_NEWTON_ITERATIONS: u32 = 2;

/// What [`LineSearch::globalise`] did to one strand's step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Globalised {
    /// Step halvings over all Newton iterations.
    pub halvings: u32,
    /// Factor on the end-of-step velocity (1 unless the energy guard acted).
    pub velocity_scale: f64,
}

impl Globalised {
    /// The plain linearised step, untouched.
    pub const FULL_STEP: Self = Self {
        halvings: 0,
        velocity_scale: 1.0,
    };
}

/// Per-thread buffers of the line search and the extra Newton iterations
/// (sized once per strand length: no allocation per step).
#[derive(Debug, Clone)]
pub(crate) struct LineSearch {
    /// The force held fixed over the step: total minus conservative.
    f_other: Vec<V3>,
    /// Trial positions.
    y: Vec<V3>,
    /// End-of-step velocity of the current Newton iterate.
    w: Vec<V3>,
    /// Conservative force at the iterate.
    fc: Vec<V3>,
    /// Zero kinematic `Δv` (kinematic vertices are on their targets already).
    zero: Vec<V3>,
    sys: StrandSystem,
    band: BlockBand,
    rhs: Vec<V3>,
}

impl LineSearch {
    pub(crate) fn with_capacity(n: usize) -> Self {
        Self {
            f_other: vec![V3::zeros(); n],
            y: vec![V3::zeros(); n],
            w: vec![V3::zeros(); n],
            fc: vec![V3::zeros(); n],
            zero: vec![V3::zeros(); n],
            sys: StrandSystem::with_capacity(n),
            band: BlockBand::default(),
            rhs: vec![V3::zeros(); n],
        }
    }

    fn view<'a>(input: &SolveInput<'a>, s: usize, x: &'a [V3], v: &'a [V3]) -> StrandView<'a> {
        let m = input.ctx.model;
        let r = m.range(s);
        StrandView {
            strand: s,
            first_vertex: r.start,
            x,
            v,
            mass: &m.mass[r.clone()],
            pinned: &m.pinned[r.clone()],
            rest_length: &m.rest_length[r.clone()],
            inv_rest_length: &m.inv_rest_length[r],
        }
    }

    /// The effects' potential energy `U(self.y)` (it reads the positions
    /// alone).
    fn potential(&self, input: &SolveInput<'_>, s: usize, n: usize) -> f64 {
        let view = Self::view(input, s, &self.y[..n], &self.w[..n]);
        input
            .effects
            .iter()
            .map(|e| e.potential_energy(&input.ctx, &view))
            .sum()
    }

    /// Incremental potential of trial positions `self.y`:
    /// `Σ_free |m (y - x - h v) - h² f_other|² / (2 h² m) + U(y)`, with
    /// `U(y)` given.
    fn phi(&self, input: &SolveInput<'_>, s: usize, x: &[V3], v: &[V3], potential: f64) -> f64 {
        let m = input.ctx.model;
        let r = m.range(s);
        let n = x.len();
        let h = input.ctx.dt_s;
        let h2 = h * h;
        let mut inertia = 0.0;
        let states = self.y[..n].iter().zip(x).zip(&v[..n]).zip(&self.f_other[..n]);
        for ((((y, x), v), f_other), (&mass, &pinned)) in
            states.zip(m.mass[r.clone()].iter().zip(&m.pinned[r]))
        {
            if pinned || mass <= 0.0 {
                continue;
            }
            let e = (y - x - v * h) * mass - f_other * h2;
            inertia += e.norm_squared() / (2.0 * h2 * mass);
        }
        inertia + potential
    }

    /// `(Σ_free ½ m |w|², h Σ_free f_other · w)` at velocities `w + α d`,
    /// `w = self.w`: the kinetic energy of an end-of-step state and the work
    /// the held-fixed forces do on the way there.
    fn kinetic_and_work(&self, input: &SolveInput<'_>, s: usize, d: &[V3], alpha: f64) -> (f64, f64) {
        let m = input.ctx.model;
        let r = m.range(s);
        let (mut kinetic, mut work) = (0.0, 0.0);
        for (k, g) in r.enumerate() {
            if !m.pinned[g] {
                let w = self.w[k] + d[k] * alpha;
                kinetic += 0.5 * m.mass[g] * w.norm_squared();
                work += self.f_other[k].dot(&w);
            }
        }
        (kinetic, work * input.ctx.dt_s)
    }

    /// Fills `self.y` with the end-of-step positions `x + h (w + α d)`
    /// (kinematic vertices on their targets), `w = self.w`.
    fn trial(&mut self, input: &SolveInput<'_>, s: usize, x: &[V3], d: &[V3], alpha: f64) {
        let m = input.ctx.model;
        let r = m.range(s);
        let h = input.ctx.dt_s;
        for (k, g) in r.enumerate() {
            self.y[k] = if m.pinned[g] {
                input.kinematic_target[g]
            } else {
                x[k] + (self.w[k] + d[k] * alpha) * h
            };
        }
    }

    /// Backtracks along `d` from the iterate `self.w`: the largest
    /// `α = 2⁻ʲ`, `j <= MAX_HALVINGS`, with `Φ(α) <= Φ(0)`, or `α = 0`
    /// (`j = MAX_HALVINGS + 1`) if there is none. `start` is `(Φ(0), U(0))`
    /// when known (the iterate is where the last backtrack stopped), and
    /// `u_full` is `U(1)` when known (the energy check evaluated it): the
    /// same values, not evaluated again. Returns `(α, j, U(α), Φ(α))`,
    /// with `self.y` at `α`.
    #[allow(
        clippy::too_many_arguments,
        reason = "the two known values are what saves the work"
    )]
    fn backtrack(
        &mut self,
        input: &SolveInput<'_>,
        s: usize,
        x: &[V3],
        v: &[V3],
        d: &[V3],
        start: Option<(f64, f64)>,
        u_full: Option<f64>,
    ) -> (f64, u32, f64, f64) {
        let n = x.len();
        let (phi0, u0) = start.unwrap_or_else(|| {
            self.trial(input, s, x, d, 0.0);
            let u0 = self.potential(input, s, n);
            (self.phi(input, s, x, v, u0), u0)
        });
        // Rounding slack: Φ is a sum of O(n) terms of magnitude ~|Φ|.
        let tol = 1e-12 * phi0.abs();
        let mut alpha = 1.0;
        for j in 0..=MAX_HALVINGS {
            if j > 0 {
                alpha *= 0.5;
            }
            self.trial(input, s, x, d, alpha);
            let u = match u_full {
                Some(u) if j == 0 => u,
                _ => self.potential(input, s, n),
            };
            let phi = self.phi(input, s, x, v, u);
            if phi <= phi0 + tol {
                return (alpha, j, u, phi);
            }
        }
        // No decrease even at the shortest step: stay at the iterate.
        self.trial(input, s, x, d, 0.0);
        (0.0, MAX_HALVINGS + 1, u0, phi0)
    }

    /// Globalises one strand's backward-Euler step: keeps the
    /// energy of undriven strands from rising at coarse steps.
    ///
    /// Backward Euler is the minimisation of the incremental potential
    /// `Φ(y) = 1/(2h²) (y - x̃)ᵀ M (y - x̃) + U(y)`, `x̃ = x + h v + h² M⁻¹ f_other`,
    /// over the end-of-step positions `y = x + h v⁺`, with `U` the effects'
    /// [`crate::Effect::potential_energy`] (springs, gravity) and `f_other` the rest
    /// of the start-of-step `force` (minus the effects'
    /// [`crate::Effect::add_potential_force`]: damping, drag, wind, volumetric
    /// terms), held fixed. The linearised solve gives `dv`.
    ///
    /// A strand whose kinematic vertices move this step (the head drives it),
    /// or any strand when a volumetric effect couples the strands (they
    /// exchange energy through the grids), gets step 2 alone, with the full
    /// step kept when it is stuck: no per-strand energy bound holds there.
    /// For the others:
    ///
    /// 1. The full linearised step is kept, `dv` untouched (bit-identical to
    ///    the plain step), whenever its energy `E = ½ Σ m |v⁺|² + U` (free
    ///    vertices) is no higher than at the start plus the held-fixed
    ///    forces' work `h f_other · v⁺` when that is positive (a drive such
    ///    as wind may add energy; damping may not).
    /// 2. Otherwise a backtracking line search on `Φ` along `dv` from
    ///    `y = x + h v`: the largest `α = 2⁻ʲ`, `j <= MAX_HALVINGS`, with `Φ`
    ///    not above its value there (`α = 0` if none: the projected
    ///    Hessian makes `dv` a poor direction there, e.g. free fall of a
    ///    horizontal strand whose springs are at rest).
    /// 3. Then up to [`MAX_NEWTON_ITERATIONS`]` - 1` Newton iterations on `Φ`
    ///    from there (forces, Jacobians and the gradient evaluated at the
    ///    iterate; the velocity damping kept in the SPD matrix), each with
    ///    the same line search, until one takes its full step within the
    ///    energy bound (its work term re-evaluated at the iterate).
    /// 4. If the bound still fails, the end-of-step velocity is scaled down
    ///    until it holds ([`Globalised::velocity_scale`], applied by
    ///    [`super::update_strand`]), or, if the positions alone are above it, the
    ///    strand stays where it was, at rest, for this step.
    ///
    /// `potential_force` is the conservative part of `force` (from
    /// [`accumulate_with_potential_force`] at the start of the step).
    /// `dv` becomes the total change of velocity. Strands are independent
    /// and processed in a fixed order: deterministic on any thread count.
    #[allow(
        clippy::too_many_arguments,
        reason = "the strand's state, its step and both start-of-step forces"
    )]
    pub(crate) fn globalise(
        &mut self,
        input: &SolveInput<'_>,
        s: usize,
        x: &[V3],
        v: &[V3],
        dv: &mut [V3],
        force: &[V3],
        potential_force: &[V3],
    ) -> Result<Globalised, SimError> {
        if !input.energy_guard {
            return Ok(Globalised::FULL_STEP);
        }
        let n = x.len();
        if self.y.len() < n {
            *self = Self::with_capacity(n);
        }
        for ((fo, f), fc) in self.f_other[..n].iter_mut().zip(force).zip(potential_force) {
            *fo = f - *fc;
        }
        // Energy at the start of the step (kinematic vertices left out: prescribed).
        self.w[..n].copy_from_slice(v);
        self.y[..n].copy_from_slice(x);
        if Self::driven(input, s, x) {
            Ok(self.driven_step(input, s, x, v, dv))
        } else {
            self.bounded_step(input, s, x, v, dv)
        }
    }

    /// Whether the strand exchanges energy with something else this step:
    /// the head does work through moving roots, and the volumetric effects
    /// move energy between strands. No per-strand energy bound holds then.
    fn driven(input: &SolveInput<'_>, s: usize, x: &[V3]) -> bool {
        let m = input.ctx.model;
        input.ctx.volume.is_some()
            || m.range(s)
                .enumerate()
                .any(|(k, g)| m.pinned[g] && input.kinematic_target[g] != x[k])
    }

    /// A driven strand's step: one line search on Φ (the full step if even
    /// the shortest raises Φ).
    fn driven_step(
        &mut self,
        input: &SolveInput<'_>,
        s: usize,
        x: &[V3],
        v: &[V3],
        dv: &mut [V3],
    ) -> Globalised {
        let (alpha, halvings, _, _) = self.backtrack(input, s, x, v, dv, None, None);
        if halvings == 0 || alpha == 0.0 {
            return Globalised::FULL_STEP;
        }
        for d in &mut dv[..x.len()] {
            *d *= alpha;
        }
        Globalised {
            halvings,
            velocity_scale: 1.0,
        }
    }

    /// An undriven strand's step, steps 1-4 of [`LineSearch::globalise`].
    fn bounded_step(
        &mut self,
        input: &SolveInput<'_>,
        s: usize,
        x: &[V3],
        v: &[V3],
        dv: &mut [V3],
    ) -> Result<Globalised, SimError> {
        let n = x.len();
        let (k0, _) = self.kinetic_and_work(input, s, dv, 0.0);
        let u0 = self.potential(input, s, n);
        let e_start = k0 + u0;
        // The full linearised step, kept whenever it does not raise the energy.
        self.trial(input, s, x, dv, 1.0);
        let (k1, work) = self.kinetic_and_work(input, s, dv, 1.0);
        let u1 = self.potential(input, s, n);
        let tol = 1e-12 * (k0 + u0.abs());
        if k1 + u1 <= e_start + work.max(0.0) + tol {
            return Ok(Globalised::FULL_STEP);
        }
        // Φ and U where each line search stops are where the next starts,
        // and U there is the energy bound's: each evaluated once.
        let (alpha, mut halvings, u1, phi) = self.backtrack(input, s, x, v, dv, None, Some(u1));
        let (k1, work) = self.kinetic_and_work(input, s, dv, alpha);
        let mut at = Iterate {
            kinetic: k1,
            potential: u1,
            phi,
            allowed: e_start + work.max(0.0) + tol,
        };
        for (w, d) in self.w[..n].iter_mut().zip(dv.iter()) {
            *w += d * alpha;
        }
        for _ in 1..MAX_NEWTON_ITERATIONS {
            let (alpha, j) = self.newton_iteration(input, s, x, v, dv, (e_start, tol), &mut at)?;
            halvings += j;
            // Stuck, or a full step that meets the energy bound.
            if alpha == 0.0 || (j == 0 && at.kinetic + at.potential <= at.allowed) {
                break;
            }
        }
        for k in 0..n {
            dv[k] = self.w[k] - v[k];
        }
        let velocity_scale = Self::energy_bound(&at, v, dv);
        Ok(Globalised {
            halvings,
            velocity_scale,
        })
    }

    /// One Newton iteration on Φ from the iterate `y = x + h w`: forces,
    /// Jacobians and the conservative force there, the solve, and the line
    /// search along its direction; `at` moves to where it stops and its
    /// energy bound is the start energy plus the held-fixed forces' work
    /// re-evaluated at the iterate (`(e_start, tol)`: the start energy and
    /// its rounding slack). `dv` is the first step's direction (the
    /// iterate is `x + h (w + 0 dv)`). Returns the step taken and its
    /// halvings.
    #[allow(
        clippy::too_many_arguments,
        reason = "the strand's state and the energies it is bounded by"
    )]
    fn newton_iteration(
        &mut self,
        input: &SolveInput<'_>,
        s: usize,
        x: &[V3],
        v: &[V3],
        dv: &[V3],
        (e_start, tol): (f64, f64),
        at: &mut Iterate,
    ) -> Result<(f64, u32), SimError> {
        let n = x.len();
        let m = input.ctx.model;
        let r = m.range(s);
        let h = input.ctx.dt_s;
        self.trial(input, s, x, dv, 0.0);
        let (y, w) = (&self.y[..n], &self.w[..n]);
        let view = Self::view(input, s, y, w);
        accumulate_with_potential_force(input, &view, &mut self.sys, true, &mut self.fc[..n]);
        // -h ∇Φ(y) = h (f_other + f_cons(y)) - M (w - v): assemble_blocks takes
        // h force - h² K v, so hand it that force and no K v.
        // The held-fixed forces' power, re-evaluated at the iterate's velocity
        // (damping then only takes energy out; only a drive like wind adds).
        let mut work = 0.0;
        #[allow(clippy::needless_range_loop, reason = "five arrays indexed together")]
        for k in 0..n {
            let g = r.start + k;
            if !m.pinned[g] {
                work += (self.sys.force[k] - self.fc[k]).dot(&self.w[k]) * h;
            }
            self.sys.force[k] = self.f_other[k] + self.fc[k] - (self.w[k] - v[k]) * (m.mass[g] / h);
            self.sys.kv[k] = V3::zeros();
        }
        assemble_blocks(
            &self.sys,
            &m.mass[r.clone()],
            &m.pinned[r],
            &self.w[..n],
            &self.zero[..n],
            h,
            &mut self.band,
            &mut self.rhs,
        );
        if !self.band.factorize() {
            return Err(SimError::NotPositiveDefinite {
                frame: input.frame,
                step: input.step,
                strand: s,
            });
        }
        self.band.solve_in_place(&mut self.rhs[..n]);
        let d = std::mem::take(&mut self.rhs);
        let (alpha, j, u, phi) = self.backtrack(input, s, x, v, &d, Some((at.phi, at.potential)), None);
        (at.kinetic, _) = self.kinetic_and_work(input, s, &d, alpha);
        (at.potential, at.phi) = (u, phi);
        at.allowed = e_start + work.max(0.0) + tol;
        for (w, dk) in self.w[..n].iter_mut().zip(&d[..n]) {
            *w += dk * alpha;
        }
        self.rhs = d;
        Ok((alpha, j))
    }

    /// The last resort: what the iterations left above the bound comes out
    /// of the kinetic energy (the factor on the end-of-step velocity), or,
    /// if the positions alone are above it, the strand stays where it is,
    /// at rest (`dv = -v`, factor 0).
    fn energy_bound(at: &Iterate, v: &[V3], dv: &mut [V3]) -> f64 {
        if at.kinetic + at.potential <= at.allowed {
            1.0
        } else if at.potential < at.allowed && at.kinetic > 0.0 {
            ((at.allowed - at.potential) / at.kinetic).sqrt()
        } else {
            for k in 0..v.len() {
                dv[k] = -v[k];
            }
            0.0
        }
    }
}

/// Where the energy guard's Newton iterations stand.
#[derive(Debug, Clone, Copy)]
struct Iterate {
    /// Kinetic energy of the free vertices at the iterate's velocity.
    kinetic: f64,
    /// Potential energy `U` there.
    potential: f64,
    /// Incremental potential `Φ` there.
    phi: f64,
    /// The energy the step may end with.
    allowed: f64,
}
