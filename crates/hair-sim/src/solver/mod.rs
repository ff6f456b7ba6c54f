//! Integrators behind one trait: backward Euler solved per strand with a
//! banded Cholesky ([`BandedImplicit`], the default), backward Euler solved as
//! one global faer sparse Cholesky ([`SparseImplicit`]: symbolic factorisation
//! once per groom, numeric per step into preallocated storage), and explicit
//! symplectic Euler ([`SymplecticEuler`], the baseline).
//!
//! Strands are processed in fixed chunks of [`CHUNK_STRANDS`] strands in
//! rayon; every strand's arithmetic is independent of the others and of the
//! thread count, so results are bit-identical on any number of threads.

mod banded;
mod explicit;
mod sparse;

pub use banded::BandedImplicit;
pub use explicit::SymplecticEuler;
pub use sparse::SparseImplicit;

use std::ops::Range;

use crate::SimError;
use crate::effects::{Effect, StepContext, StrandView};
use crate::system::{BlockBand, ResidualSums, StrandSystem, assemble_blocks};
use crate::transform::V3;

/// Strands per parallel work item (fixed, so reductions do not depend on threads).
pub const CHUNK_STRANDS: usize = 16;

/// Which integrator steps the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverKind {
    /// Backward Euler, one banded Cholesky per strand (default: fastest, see the bench).
    #[default]
    Banded,
    /// Backward Euler, one faer sparse Cholesky over all strands.
    Sparse,
    /// Explicit symplectic Euler (conditionally stable).
    Explicit,
}

impl SolverKind {
    /// The scene-file name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Banded => "banded",
            Self::Sparse => "sparse",
            Self::Explicit => "explicit",
        }
    }
}

/// A contiguous run of whole strands.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// Strand indices.
    pub strands: Range<usize>,
    /// Global vertex indices of those strands.
    pub vertices: Range<usize>,
}

/// Splits the strands into chunks of [`CHUNK_STRANDS`].
pub fn chunks(offsets: &[usize]) -> Vec<Chunk> {
    let strands = offsets.len().saturating_sub(1);
    (0..strands)
        .step_by(CHUNK_STRANDS)
        .map(|a| {
            let b = (a + CHUNK_STRANDS).min(strands);
            Chunk {
                strands: a..b,
                vertices: offsets[a]..offsets[b],
            }
        })
        .collect()
}

/// One chunk's state, advanced in place from the start to the end of the step.
#[derive(Debug)]
pub struct ChunkState<'a> {
    /// The chunk.
    pub chunk: &'a Chunk,
    /// Positions of the chunk's vertices.
    pub x: &'a mut [V3],
    /// Velocities of the chunk's vertices.
    pub v: &'a mut [V3],
}

/// CPU seconds spent in each solver stage (summed over threads).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveTimes {
    /// Force evaluation (all force effects, with their Jacobians).
    pub forces_s: f64,
    /// Building the linear systems.
    pub assembly_s: f64,
    /// Numeric factorisation.
    pub factorisation_s: f64,
    /// Triangular solves and the state update.
    pub solve_s: f64,
}

impl SolveTimes {
    /// Adds two timings.
    pub fn plus(self, o: Self) -> Self {
        Self {
            forces_s: self.forces_s + o.forces_s,
            assembly_s: self.assembly_s + o.assembly_s,
            factorisation_s: self.factorisation_s + o.factorisation_s,
            solve_s: self.solve_s + o.solve_s,
        }
    }
}

/// What one step of a solver did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveReport {
    /// CPU time per stage.
    pub times: SolveTimes,
    /// Residual of the linear solve (`None` for explicit integration).
    pub residual: Option<ResidualSums>,
    /// Step halvings of the backward-Euler line search, summed over strands
    /// (0 when every strand took its full Newton step; always 0 for explicit
    /// integration).
    pub line_search_halvings: u64,
    /// Strands whose end-of-step velocity the energy guard scaled down (the
    /// Newton iterations ran out before the energy bound held).
    pub energy_guarded_strands: u64,
}

/// Everything a solver needs besides the state.
#[derive(Debug, Clone, Copy)]
pub struct SolveInput<'a> {
    /// The step.
    pub ctx: StepContext<'a>,
    /// Force-phase effects, in scene order.
    pub effects: &'a [&'a dyn Effect],
    /// End-of-step positions of the kinematic vertices (global, read where pinned).
    pub kinematic_target: &'a [V3],
    /// Frame and substep, for error messages.
    pub frame: u64,
    /// Substep within the frame.
    pub step: u32,
    /// Globalise each strand's step after its linear solve (line search)
    /// (`[solver] energy_guard`); otherwise the linearised step is taken as is.
    pub energy_guard: bool,
    /// Measure the residual of this step's linear solve
    /// ([`SolveReport::residual`] stays `None` otherwise): the frame's last
    /// substep only.
    pub measure_residual: bool,
}

/// An integrator.
pub trait Solver: Send + Sync + std::fmt::Debug {
    /// Which one it is.
    fn kind(&self) -> SolverKind;

    /// Advances every chunk by one step, in place, measuring the residual
    /// of the linear solve on the already assembled system.
    fn advance(
        &mut self,
        input: &SolveInput<'_>,
        parts: &mut [ChunkState<'_>],
    ) -> Result<SolveReport, SimError>;
}

/// Builds the solver of `kind` for a model (symbolic analysis happens here).
pub fn make_solver(kind: SolverKind, model: &crate::StrandModel) -> Result<Box<dyn Solver>, SimError> {
    Ok(match kind {
        SolverKind::Banded => Box::new(BandedImplicit::new(model)),
        SolverKind::Sparse => Box::new(SparseImplicit::new(model)?),
        SolverKind::Explicit => Box::new(SymplecticEuler),
    })
}

/// A view of strand `s`, whose vertices are `local` within the chunk's slices.
pub(crate) fn strand_view<'a>(
    input: &SolveInput<'a>,
    s: usize,
    local: Range<usize>,
    x: &'a [V3],
    v: &'a [V3],
) -> StrandView<'a> {
    let m = input.ctx.model;
    let r = m.range(s);
    StrandView {
        strand: s,
        first_vertex: r.start,
        x: &x[local.clone()],
        v: &v[local],
        mass: &m.mass[r.clone()],
        pinned: &m.pinned[r.clone()],
        rest_length: &m.rest_length[r.clone()],
        inv_rest_length: &m.inv_rest_length[r],
    }
}

/// Evaluates every force effect on one strand into `sys`.
pub(crate) fn accumulate(
    input: &SolveInput<'_>,
    view: &StrandView<'_>,
    sys: &mut StrandSystem,
    jacobians: bool,
) {
    sys.reset(view.x.len(), input.ctx.dt_s, jacobians);
    for e in input.effects {
        e.add_forces(&input.ctx, view, sys);
    }
}

/// [`accumulate`], and the conservative part of the force (every effect's
/// [`Effect::add_potential_force`]) into `potential_force`, in one pass over
/// the effects ([`Effect::add_forces_and_potential_force`]): the energy
/// guard's start of step and Newton iterates.
pub(crate) fn accumulate_with_potential_force(
    input: &SolveInput<'_>,
    view: &StrandView<'_>,
    sys: &mut StrandSystem,
    jacobians: bool,
    potential_force: &mut [V3],
) {
    let n = view.x.len();
    sys.reset(n, input.ctx.dt_s, jacobians);
    potential_force[..n].fill(V3::zeros());
    for e in input.effects {
        e.add_forces_and_potential_force(&input.ctx, view, sys, &mut potential_force[..n]);
    }
}

/// Writes `v⁺ = v + Δv`, `x⁺ = x + h v⁺` for one strand, placing kinematic
/// vertices exactly on their targets.
/// A `velocity_scale` other than 1 then scales the free vertices' `v⁺`
/// (after `x⁺` is taken), see [`LineSearch::globalise`].
pub(crate) fn update_strand(
    input: &SolveInput<'_>,
    s: usize,
    x: &mut [V3],
    v: &mut [V3],
    dv: &[V3],
    velocity_scale: f64,
) {
    let m = input.ctx.model;
    let r = m.range(s);
    let h = input.ctx.dt_s;
    for (k, g) in r.enumerate() {
        if m.pinned[g] {
            let target = input.kinematic_target[g];
            v[k] = (target - x[k]) / h;
            x[k] = target;
        } else {
            v[k] += dv[k];
            x[k] += v[k] * h;
            if velocity_scale != 1.0 {
                v[k] *= velocity_scale;
            }
        }
    }
}

/// Prescribed `Δv` of the kinematic vertices of one strand (zero elsewhere).
pub(crate) fn kinematic_dv(input: &SolveInput<'_>, s: usize, x: &[V3], v: &[V3], out: &mut Vec<V3>) {
    let m = input.ctx.model;
    let r = m.range(s);
    let h = input.ctx.dt_s;
    out.clear();
    out.extend(r.enumerate().map(|(k, g)| {
        if m.pinned[g] {
            (input.kinematic_target[g] - x[k]) / h - v[k]
        } else {
            V3::zeros()
        }
    }));
}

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
    #[allow(clippy::too_many_arguments)] // the two known values are what saves the work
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

    /// Globalises one strand's backward-Euler step (issue 9): keeps the
    /// energy of undriven strands from rising at coarse steps.
    ///
    /// Backward Euler is the minimisation of the incremental potential
    /// `Φ(y) = 1/(2h²) (y - x̃)ᵀ M (y - x̃) + U(y)`, `x̃ = x + h v + h² M⁻¹ f_other`,
    /// over the end-of-step positions `y = x + h v⁺`, with `U` the effects'
    /// [`Effect::potential_energy`] (springs, gravity) and `f_other` the rest
    /// of the start-of-step `force` (minus the effects'
    /// [`Effect::add_potential_force`]: damping, drag, wind, volumetric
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
    ///    [`update_strand`]), or, if the positions alone are above it, the
    ///    strand stays where it was, at rest, for this step.
    ///
    /// `potential_force` is the conservative part of `force` (from
    /// [`accumulate_with_potential_force`] at the start of the step).
    /// `dv` becomes the total change of velocity. Strands are independent
    /// and processed in a fixed order: deterministic on any thread count.
    #[allow(clippy::too_many_arguments)] // the strand's state, its step and both start-of-step forces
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
        let m = input.ctx.model;
        let r = m.range(s);
        let h = input.ctx.dt_s;
        for ((fo, f), fc) in self.f_other[..n].iter_mut().zip(force).zip(potential_force) {
            *fo = f - *fc;
        }
        // Energy at the start of the step (kinematic vertices left out: prescribed).
        self.w[..n].copy_from_slice(v);
        self.y[..n].copy_from_slice(x);
        // The head does work through moving roots, and the volumetric effects
        // move energy between strands: no per-strand energy bound then, only
        // one line search on Φ (the full step if even the shortest raises Φ).
        let driven = input.ctx.volume.is_some()
            || r.clone()
                .enumerate()
                .any(|(k, g)| m.pinned[g] && input.kinematic_target[g] != x[k]);
        if driven {
            let (alpha, halvings, _, _) = self.backtrack(input, s, x, v, dv, None, None);
            if halvings == 0 || alpha == 0.0 {
                return Ok(Globalised::FULL_STEP);
            }
            for d in &mut dv[..n] {
                *d *= alpha;
            }
            return Ok(Globalised {
                halvings,
                velocity_scale: 1.0,
            });
        }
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
        let (alpha, mut halvings, u1, mut phi_at) = self.backtrack(input, s, x, v, dv, None, Some(u1));
        let (k1, work) = self.kinetic_and_work(input, s, dv, alpha);
        let (mut kinetic, mut potential, mut allowed) = (k1, u1, e_start + work.max(0.0) + tol);
        for (w, d) in self.w[..n].iter_mut().zip(dv.iter()) {
            *w += d * alpha;
        }
        for _ in 1..MAX_NEWTON_ITERATIONS {
            // Iterate y = x + h w: forces, Jacobians and the conservative force there.
            self.trial(input, s, x, dv, 0.0);
            let (y, w) = (&self.y[..n], &self.w[..n]);
            let at = Self::view(input, s, y, w);
            accumulate_with_potential_force(input, &at, &mut self.sys, true, &mut self.fc[..n]);
            // -h ∇Φ(y) = h (f_other + f_cons(y)) - M (w - v): assemble_blocks takes
            // h force - h² K v, so hand it that force and no K v.
            // The held-fixed forces' power, re-evaluated at the iterate's velocity
            // (damping then only takes energy out; only a drive like wind adds).
            let mut work = 0.0;
            #[allow(clippy::needless_range_loop)] // five arrays indexed together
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
                &m.pinned[r.clone()],
                w,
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
            let (alpha, j, u, phi) = self.backtrack(input, s, x, v, &d, Some((phi_at, potential)), None);
            (kinetic, _) = self.kinetic_and_work(input, s, &d, alpha);
            (potential, phi_at) = (u, phi);
            allowed = e_start + work.max(0.0) + tol;
            for (w, dk) in self.w[..n].iter_mut().zip(&d[..n]) {
                *w += dk * alpha;
            }
            self.rhs = d;
            halvings += j;
            // Stuck, or a full step that meets the energy bound.
            if alpha == 0.0 || (j == 0 && kinetic + potential <= allowed) {
                break;
            }
        }
        for k in 0..n {
            dv[k] = self.w[k] - v[k];
        }
        // The last resort: what the iterations left above the start energy
        // (plus the held-fixed forces' work) comes out of the kinetic energy.
        let velocity_scale = if kinetic + potential <= allowed {
            1.0
        } else if potential < allowed && kinetic > 0.0 {
            ((allowed - potential) / kinetic).sqrt()
        } else {
            // Even at rest there the energy would be too high: the strand
            // stays where it is, at rest (energy U(x) <= the start energy).
            for k in 0..n {
                dv[k] = -v[k];
            }
            0.0
        };
        Ok(Globalised {
            halvings,
            velocity_scale,
        })
    }
}
