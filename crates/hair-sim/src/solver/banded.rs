//! Backward Euler solved strand by strand: each strand's system is SPD and
//! block-banded (3x3 blocks, vertex `i` coupled to `i + 3`; scalar
//! half-bandwidth [`HALF_BANDWIDTH`](crate::system::HALF_BANDWIDTH)),
//! factorised in place by a block banded Cholesky, `O(n)` fixed-size 3x3
//! products per strand, with no symbolic phase and no global assembly.

use std::ops::Range;
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use super::{
    CHUNK_STRANDS, ChunkOutcome, ChunkState, LineSearch, MAX_TIMED_EFFECTS, SolveInput, SolveReport,
    SolveTimes, Solver, SolverKind, kinematic_dv, strand_view, update_strand,
};
use crate::packed::PackedBand;
use crate::system::{BlockBand, StrandSystem, assemble_blocks, assemble_rhs, strand_residual};
use crate::transform::V3;
use crate::{SimError, StrandModel};

/// Strands factorised together, one per lane ([`PackedBand`]).
pub const LANES: usize = 2;

/// How a chunk's strands are factorised: consecutive strands of the same
/// length share a [`PackedBand`] (lane-packed), the others go alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Group {
    /// `LANES` strands from this chunk-local index, packed.
    Packed(usize),
    /// One strand, through its [`BlockBand`].
    Single(usize),
}

/// Per-thread scratch for one chunk.
#[derive(Debug)]
struct Scratch {
    systems: Vec<StrandSystem>,
    bands: Vec<BlockBand>,
    packed: Vec<PackedBand<LANES>>,
    groups: Vec<Group>,
    rhs: Vec<Vec<V3>>,
    /// The conservative part of each strand's force, with the energy guard.
    potential_force: Vec<Vec<V3>>,
    /// The right-hand side of the strand being solved, kept for its residual.
    b: Vec<V3>,
    dv_kinematic: Vec<V3>,
    line_search: LineSearch,
}

impl Scratch {
    fn new(max_len: usize) -> Self {
        Self {
            systems: (0..CHUNK_STRANDS)
                .map(|_| StrandSystem::with_capacity(max_len))
                .collect(),
            bands: vec![BlockBand::default(); CHUNK_STRANDS],
            packed: vec![PackedBand::default(); CHUNK_STRANDS],
            groups: Vec::with_capacity(CHUNK_STRANDS),
            rhs: vec![vec![V3::zeros(); max_len]; CHUNK_STRANDS],
            potential_force: vec![vec![V3::zeros(); max_len]; CHUNK_STRANDS],
            b: vec![V3::zeros(); max_len],
            dv_kinematic: Vec::with_capacity(max_len),
            line_search: LineSearch::with_capacity(max_len),
        }
    }
}

/// A scratch taken from the solver's pool for one rayon job, put back when
/// the job ends: rayon splits a step into some 10-20 jobs, and a fresh
/// scratch each (some 200 kB, zeroed, page-faulted) cost about 2% of the step.
struct Pooled<'a> {
    /// `Some` until the drop hands it back.
    scratch: Option<Scratch>,
    max_len: usize,
    pool: &'a Mutex<Vec<Scratch>>,
}

impl Pooled<'_> {
    fn get(&mut self) -> &mut Scratch {
        let max_len = self.max_len;
        self.scratch.get_or_insert_with(|| Scratch::new(max_len))
    }
}

impl Drop for Pooled<'_> {
    fn drop(&mut self) {
        if let (Some(s), Ok(mut pool)) = (self.scratch.take(), self.pool.lock()) {
            pool.push(s);
        }
    }
}

/// The per-strand banded backward-Euler solver (the default).
#[derive(Debug)]
pub struct BandedImplicit {
    max_len: usize,
    /// Scratches of earlier steps, reused (every use overwrites what it reads).
    pool: Mutex<Vec<Scratch>>,
}

impl Clone for BandedImplicit {
    fn clone(&self) -> Self {
        Self {
            max_len: self.max_len,
            pool: Mutex::new(Vec::new()),
        }
    }
}

impl BandedImplicit {
    /// A solver for `model`'s strands.
    pub fn new(model: &StrandModel) -> Self {
        Self {
            max_len: model.max_strand_len(),
            pool: Mutex::new(Vec::new()),
        }
    }
}

impl Solver for BandedImplicit {
    fn kind(&self) -> SolverKind {
        SolverKind::Banded
    }

    fn advance(
        &mut self,
        input: &SolveInput<'_>,
        parts: &mut [ChunkState<'_>],
    ) -> Result<SolveReport, SimError> {
        let max_len = self.max_len;
        let pool = &self.pool;
        let results: Vec<Result<ChunkOutcome, SimError>> = parts
            .par_iter_mut()
            .map_init(
                || Pooled {
                    scratch: Some(
                        pool.lock()
                            .ok()
                            .and_then(|mut p| p.pop())
                            .unwrap_or_else(|| Scratch::new(max_len)),
                    ),
                    max_len,
                    pool,
                },
                |pooled, part| ChunkStep::new(input, part).run(pooled.get()),
            )
            .collect();
        Ok(ChunkOutcome::sum_in_order(results)?.report(input))
    }
}

/// One chunk's step through the banded solver, phase by phase.
struct ChunkStep<'i, 'p, 's> {
    input: &'i SolveInput<'i>,
    model: &'i StrandModel,
    part: &'p mut ChunkState<'s>,
}

impl<'i, 'p, 's> ChunkStep<'i, 'p, 's> {
    fn new(input: &'i SolveInput<'i>, part: &'p mut ChunkState<'s>) -> Self {
        Self {
            input,
            model: input.ctx.model,
            part,
        }
    }

    /// Chunk-local vertex range of strand `s`.
    fn local(&self, s: usize) -> Range<usize> {
        let base = self.part.chunk.vertices.start;
        let r = self.model.range(s);
        r.start - base..r.end - base
    }

    /// Forces, assembly, factorisation, solve and update, each timed.
    fn run(&mut self, sc: &mut Scratch) -> Result<ChunkOutcome, SimError> {
        let t0 = Instant::now();
        let effect_forces_s = self.forces(sc);
        let t1 = Instant::now();
        self.group(sc);
        self.assemble(sc);
        let t2 = Instant::now();
        self.factorise(sc)?;
        let t3 = Instant::now();
        let mut outcome = self.solve(sc)?;
        let t4 = Instant::now();
        outcome.times = SolveTimes {
            forces_s: (t1 - t0).as_secs_f64(),
            effect_forces_s,
            assembly_s: (t2 - t1).as_secs_f64(),
            factorisation_s: (t3 - t2).as_secs_f64(),
            solve_s: (t4 - t3).as_secs_f64(),
        };
        Ok(outcome)
    }

    /// Every force effect on every strand, with the conservative part of
    /// the force when the energy guard needs it; returns each effect's
    /// time. The loop runs effect by effect over the chunk's strands so
    /// that each effect is timed once per chunk; every strand still sees
    /// the effects in scene order, so its sums are those of [`super::accumulate`].
    fn forces(&self, sc: &mut Scratch) -> [f64; MAX_TIMED_EFFECTS] {
        let input = self.input;
        let strands = self.part.chunk.strands.clone();
        for (k, s) in strands.clone().enumerate() {
            let n = self.model.range(s).len();
            sc.systems[k].reset(n, input.ctx.dt_s, true);
            if input.energy_guard {
                sc.potential_force[k][..n].fill(V3::zeros());
            }
        }
        let mut times = [0.0; MAX_TIMED_EFFECTS];
        for (i, e) in input.effects.iter().enumerate() {
            let t = Instant::now();
            for (k, s) in strands.clone().enumerate() {
                let view = strand_view(input, s, self.local(s), self.part.x, self.part.v);
                if input.energy_guard {
                    let n = view.x.len();
                    e.add_forces_and_potential_force(
                        &input.ctx,
                        &view,
                        &mut sc.systems[k],
                        &mut sc.potential_force[k][..n],
                    );
                } else {
                    e.add_forces(&input.ctx, &view, &mut sc.systems[k]);
                }
            }
            times[i.min(MAX_TIMED_EFFECTS - 1)] += t.elapsed().as_secs_f64();
        }
        times
    }

    /// Groups consecutive strands of the same length into lanes.
    fn group(&self, sc: &mut Scratch) {
        let strands = self.part.chunk.strands.clone();
        let count = strands.len();
        sc.groups.clear();
        let mut k = 0;
        while k < count {
            let len = self.model.range(strands.start + k).len();
            if k + LANES <= count && (1..LANES).all(|l| self.model.range(strands.start + k + l).len() == len)
            {
                sc.groups.push(Group::Packed(k));
                k += LANES;
            } else {
                sc.groups.push(Group::Single(k));
                k += 1;
            }
        }
    }

    /// Right-hand sides of every strand, then the matrices of each group.
    fn assemble(&self, sc: &mut Scratch) {
        let (input, model) = (self.input, self.model);
        let h = input.ctx.dt_s;
        let strands = self.part.chunk.strands.clone();
        for (k, s) in strands.clone().enumerate() {
            let l = self.local(s);
            let r = model.range(s);
            kinematic_dv(
                input,
                s,
                &self.part.x[l.clone()],
                &self.part.v[l],
                &mut sc.dv_kinematic,
            );
            assemble_rhs(
                &sc.systems[k],
                &model.pinned[r],
                &sc.dv_kinematic,
                h,
                &mut sc.rhs[k],
            );
        }
        for (gi, g) in sc.groups.iter().enumerate() {
            match *g {
                Group::Packed(k0) => {
                    let systems = &sc.systems;
                    sc.packed[gi].assemble(std::array::from_fn(|l| {
                        let r = model.range(strands.start + k0 + l);
                        (&systems[k0 + l], &model.mass[r.clone()], &model.pinned[r])
                    }));
                }
                Group::Single(k) => {
                    let s = strands.start + k;
                    let l = self.local(s);
                    let r = model.range(s);
                    kinematic_dv(
                        input,
                        s,
                        &self.part.x[l.clone()],
                        &self.part.v[l.clone()],
                        &mut sc.dv_kinematic,
                    );
                    assemble_blocks(
                        &sc.systems[k],
                        &model.mass[r.clone()],
                        &model.pinned[r],
                        &self.part.v[l],
                        &sc.dv_kinematic,
                        h,
                        &mut sc.bands[k],
                        &mut sc.rhs[k],
                    );
                }
            }
        }
    }

    /// Cholesky factorisation of every group; a strand whose matrix is not
    /// positive definite is an error naming it.
    fn factorise(&self, sc: &mut Scratch) -> Result<(), SimError> {
        for (gi, g) in sc.groups.iter().enumerate() {
            let failed = match *g {
                Group::Packed(k0) => {
                    let ok = sc.packed[gi].factorize();
                    ok.iter().position(|&ok| !ok).map(|l| k0 + l)
                }
                Group::Single(k) => (!sc.bands[k].factorize()).then_some(k),
            };
            if let Some(k) = failed {
                return Err(SimError::NotPositiveDefinite {
                    frame: self.input.frame,
                    step: self.input.step,
                    strand: self.part.chunk.strands.start + k,
                });
            }
        }
        Ok(())
    }

    /// Triangular solves, the residual when asked, the line search of the
    /// energy guard, and the state update of every strand.
    fn solve(&mut self, sc: &mut Scratch) -> Result<ChunkOutcome, SimError> {
        let mut outcome = ChunkOutcome::default();
        let strands = self.part.chunk.strands.clone();
        for gi in 0..sc.groups.len() {
            let g = sc.groups[gi];
            let (k0, width) = match g {
                Group::Packed(k0) => (k0, LANES),
                Group::Single(k) => (k, 1),
            };
            if let Group::Packed(_) = g {
                for l in 0..LANES {
                    let n = self.model.range(strands.start + k0 + l).len();
                    sc.packed[gi].set_rhs(l, &sc.rhs[k0 + l][..n]);
                }
                sc.packed[gi].solve_in_place();
            }
            for k in k0..k0 + width {
                match g {
                    Group::Packed(_) => self.finish_strand(sc, k, Some((gi, k - k0)), &mut outcome)?,
                    Group::Single(_) => self.finish_strand(sc, k, None, &mut outcome)?,
                }
            }
        }
        Ok(outcome)
    }

    /// The solution of chunk strand `k` (from lane `lane` of packed group
    /// `gi`, or its own band), its residual, line search and update.
    fn finish_strand(
        &mut self,
        sc: &mut Scratch,
        k: usize,
        packed: Option<(usize, usize)>,
        outcome: &mut ChunkOutcome,
    ) -> Result<(), SimError> {
        let (input, model) = (self.input, self.model);
        let s = self.part.chunk.strands.start + k;
        let l = self.local(s);
        let r = model.range(s);
        let n = l.len();
        if input.measure_residual {
            sc.b[..n].copy_from_slice(&sc.rhs[k][..n]);
        }
        match packed {
            Some((gi, lane)) => sc.packed[gi].get_rhs(lane, &mut sc.rhs[k][..n]),
            None => sc.bands[k].solve_in_place(&mut sc.rhs[k]),
        }
        if input.measure_residual {
            outcome.residual = outcome.residual.plus(strand_residual(
                &sc.systems[k],
                &model.mass[r.clone()],
                &model.pinned[r],
                &sc.rhs[k],
                &sc.b,
            ));
        }
        let g = sc.line_search.globalise(
            input,
            s,
            &self.part.x[l.clone()],
            &self.part.v[l.clone()],
            &mut sc.rhs[k][..n],
            &sc.systems[k].force[..n],
            &sc.potential_force[k][..n],
        )?;
        outcome.add(&g);
        update_strand(
            input,
            s,
            &mut self.part.x[l.clone()],
            &mut self.part.v[l],
            &sc.rhs[k],
            g.velocity_scale,
        );
        Ok(())
    }
}
