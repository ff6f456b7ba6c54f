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
mod line_search;
mod sparse;

pub use banded::BandedImplicit;
pub use explicit::SymplecticEuler;
pub(crate) use line_search::{Globalised, LineSearch};
pub use line_search::{MAX_HALVINGS, MAX_NEWTON_ITERATIONS};
pub use sparse::SparseImplicit;

use std::ops::Range;

use crate::SimError;
use crate::effects::{Effect, StepContext, StrandView};
use crate::system::{ResidualSums, StrandSystem};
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

/// Force effects whose evaluation a step times one by one (a scene lists
/// each kind at most once, so every scene's force effects fit).
pub const MAX_TIMED_EFFECTS: usize = 16;

/// CPU seconds spent in each solver stage (summed over threads).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolveTimes {
    /// Force evaluation (all force effects, with their Jacobians).
    pub forces_s: f64,
    /// Part of `forces_s` spent in each force effect, in the order of
    /// [`SolveInput::effects`] (the banded solver measures it; the others
    /// leave it 0).
    pub effect_forces_s: [f64; MAX_TIMED_EFFECTS],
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
            effect_forces_s: std::array::from_fn(|i| self.effect_forces_s[i] + o.effect_forces_s[i]),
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

/// What a solver did to one chunk: its stage times, the residual sums of
/// its strands, and what the energy guard did.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ChunkOutcome {
    pub times: SolveTimes,
    pub residual: ResidualSums,
    /// Line-search halvings, summed over the strands.
    pub halvings: u64,
    /// Strands whose velocity the energy guard scaled.
    pub guarded: u64,
}

impl ChunkOutcome {
    /// Counts what the line search did to one strand.
    pub fn add(&mut self, g: &Globalised) {
        self.halvings += u64::from(g.halvings);
        self.guarded += u64::from(g.velocity_scale != 1.0);
    }

    /// The chunks' outcomes summed in chunk order (the same on any number
    /// of threads), or the first chunk's error.
    pub fn sum_in_order(results: Vec<Result<Self, SimError>>) -> Result<Self, SimError> {
        results.into_iter().try_fold(Self::default(), |all, r| {
            r.map(|c| Self {
                times: all.times.plus(c.times),
                residual: all.residual.plus(c.residual),
                halvings: all.halvings + c.halvings,
                guarded: all.guarded + c.guarded,
            })
        })
    }

    /// The step's report.
    pub fn report(self, input: &SolveInput<'_>) -> SolveReport {
        SolveReport {
            times: self.times,
            residual: input.measure_residual.then_some(self.residual),
            line_search_halvings: self.halvings,
            energy_guarded_strands: self.guarded,
        }
    }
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
