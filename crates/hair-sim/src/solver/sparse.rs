//! Backward Euler as one global system solved with faer's sparse Cholesky.
//!
//! The pattern (each strand's lower band, strands block-diagonal) never
//! changes during a run, so the symbolic factorisation is computed once in
//! [`SparseImplicit::new`]; each step only refills the values, runs the
//! numeric factorisation into preallocated `L` storage and solves, with all
//! scratch memory allocated up front (no allocation per step inside faer).
//! The ordering is the identity: the banded pattern has no fill outside the
//! band, so a fill-reducing ordering buys nothing. The upper triangle is
//! stored: faer 0.24's symbolic analysis with `SymmetricOrdering::Identity`
//! reads the matrix as upper without converting a lower one (it panics on a
//! lower pattern).

use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use rayon::prelude::*;

use super::{
    ChunkOutcome, ChunkState, Globalised, LineSearch, SolveInput, SolveReport, SolveTimes, Solver,
    SolverKind, accumulate, accumulate_with_potential_force, kinematic_dv, strand_view, update_strand,
};
use crate::system::{Band, BlockBand, HALF_BANDWIDTH, ResidualSums, StrandSystem, assemble_blocks};
use crate::transform::V3;
use crate::{SimError, StrandModel};

/// The global sparse backward-Euler solver.
pub struct SparseImplicit {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    l_values: Vec<f64>,
    rhs: Vec<f64>,
    /// The right-hand side as given to the solve (for the residual).
    b: Vec<f64>,
    /// Start of each strand's values in `values` (strands + 1 entries).
    value_offsets: Vec<usize>,
    scratch: MemBuffer,
    max_len: usize,
}

impl std::fmt::Debug for SparseImplicit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseImplicit")
            .field("dof", &self.rhs.len())
            .field("nnz", &self.values.len())
            .field("l_nnz", &self.l_values.len())
            .finish_non_exhaustive()
    }
}

/// Number of stored entries of an `n`-dof band (one triangle).
fn band_nnz(n: usize) -> usize {
    (0..n).map(|c| c - c.saturating_sub(HALF_BANDWIDTH) + 1).sum()
}

impl SparseImplicit {
    /// Analyses the pattern of `model`'s system once.
    pub fn new(model: &StrandModel) -> Result<Self, SimError> {
        let dof = 3 * model.vertex_count();
        let mut col_ptr = Vec::with_capacity(dof + 1);
        let mut row_idx = Vec::new();
        let mut value_offsets = Vec::with_capacity(model.strand_count() + 1);
        col_ptr.push(0usize);
        for s in 0..model.strand_count() {
            value_offsets.push(row_idx.len());
            let r = model.range(s);
            let (g, n) = (3 * r.start, 3 * r.len());
            for c in 0..n {
                for row in c.saturating_sub(HALF_BANDWIDTH)..=c {
                    row_idx.push(g + row);
                }
                col_ptr.push(row_idx.len());
            }
            debug_assert_eq!(row_idx.len() - value_offsets[s], band_nnz(n));
        }
        value_offsets.push(row_idx.len());
        let nnz = row_idx.len();
        let pattern = SymbolicSparseColMat::new_checked(dof, dof, col_ptr, None, row_idx);
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Upper,
            SymmetricOrdering::Identity,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| SimError::Sparse(format!("{e:?}")))?;
        let req = symbolic
            .factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default())
            .or(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
        let l_len = symbolic.len_val();
        Ok(Self {
            pattern,
            symbolic,
            values: vec![0.0; nnz],
            l_values: vec![0.0; l_len],
            rhs: vec![0.0; dof],
            b: vec![0.0; dof],
            value_offsets,
            scratch: MemBuffer::new(req),
            max_len: model.max_strand_len(),
        })
    }
}

/// Copies a strand's band into its CSC values: the upper triangle, column by
/// column, rows ascending (the band stores the lower one; `A` is symmetric).
fn band_to_csc(band: &Band, out: &mut [f64]) {
    let n = band.dof();
    let mut k = 0;
    for c in 0..n {
        for r in c.saturating_sub(HALF_BANDWIDTH)..=c {
            out[k] = band.get(c, r);
            k += 1;
        }
    }
}

/// Residual of one strand's reduced system from its CSC values (upper
/// triangle, as written by [`band_to_csc`]), the solution `x` and the
/// right-hand side `b` (both `3n` scalars), over the free rows.
fn csc_band_residual(vals: &[f64], pinned: &[bool], x: &[f64], b: &[f64], y: &mut Vec<f64>) -> ResidualSums {
    let n = x.len();
    y.clear();
    y.resize(n, 0.0);
    let mut k = 0;
    for c in 0..n {
        for r in c.saturating_sub(HALF_BANDWIDTH)..=c {
            let a = vals[k];
            k += 1;
            y[r] += a * x[c];
            if r != c {
                y[c] += a * x[r];
            }
        }
    }
    let mut out = ResidualSums::default();
    for (d, (yd, bd)) in y.iter().zip(b).enumerate() {
        if !pinned[d / 3] {
            out.residual_sq += (yd - bd) * (yd - bd);
            out.rhs_sq += bd * bd;
        }
    }
    out
}

impl Solver for SparseImplicit {
    fn kind(&self) -> SolverKind {
        SolverKind::Sparse
    }

    fn advance(
        &mut self,
        input: &SolveInput<'_>,
        parts: &mut [ChunkState<'_>],
    ) -> Result<SolveReport, SimError> {
        let mut times = self.assemble(input, parts);
        let t0 = Instant::now();
        self.factorise(input)?;
        let t1 = Instant::now();
        self.solve_in_place();
        let outcome = self.update(input, parts)?;
        let t2 = Instant::now();
        times.factorisation_s += (t1 - t0).as_secs_f64();
        times.solve_s += (t2 - t1).as_secs_f64();
        Ok(ChunkOutcome { times, ..outcome }.report(input))
    }
}

impl SparseImplicit {
    /// Forces and each strand's band into the global values and
    /// right-hand side, chunk by chunk in parallel.
    fn assemble(&mut self, input: &SolveInput<'_>, parts: &mut [ChunkState<'_>]) -> SolveTimes {
        let model = input.ctx.model;
        let h = input.ctx.dt_s;
        let max_len = self.max_len;
        // Split the value and right-hand-side arrays at chunk boundaries.
        let mut value_parts = Vec::with_capacity(parts.len());
        let mut rhs_parts = Vec::with_capacity(parts.len());
        let (mut values, mut rhs) = (&mut self.values[..], &mut self.rhs[..]);
        for p in parts.iter() {
            let s = &p.chunk.strands;
            let nv = self.value_offsets[s.end] - self.value_offsets[s.start];
            let (a, rest) = std::mem::take(&mut values).split_at_mut(nv);
            values = rest;
            value_parts.push(a);
            let (a, rest) = std::mem::take(&mut rhs).split_at_mut(3 * p.chunk.vertices.len());
            rhs = rest;
            rhs_parts.push(a);
        }
        let offsets = &self.value_offsets;
        let assembled: Vec<SolveTimes> = parts
            .par_iter_mut()
            .zip(value_parts.par_iter_mut())
            .zip(rhs_parts.par_iter_mut())
            .map_init(
                || {
                    let scratch = (
                        StrandSystem::with_capacity(max_len),
                        BlockBand::default(),
                        Band::default(),
                    );
                    (scratch, Vec::new(), vec![V3::zeros(); max_len])
                },
                |((sys, blocks, band), dvk, rhs_v), ((part, vals), rhs)| {
                    let base = part.chunk.vertices.start;
                    let vbase = offsets[part.chunk.strands.start];
                    let mut times = SolveTimes::default();
                    for s in part.chunk.strands.clone() {
                        let r = model.range(s);
                        let l = r.start - base..r.end - base;
                        let t0 = Instant::now();
                        accumulate(
                            input,
                            &strand_view(input, s, l.clone(), part.x, part.v),
                            sys,
                            true,
                        );
                        let t1 = Instant::now();
                        kinematic_dv(input, s, &part.x[l.clone()], &part.v[l.clone()], dvk);
                        assemble_blocks(
                            sys,
                            &model.mass[r.clone()],
                            &model.pinned[r],
                            &part.v[l.clone()],
                            dvk,
                            h,
                            blocks,
                            rhs_v,
                        );
                        blocks.to_band(band);
                        for (k, b) in rhs_v[..l.len()].iter().enumerate() {
                            let o = 3 * (l.start + k);
                            rhs[o..o + 3].copy_from_slice(b.as_slice());
                        }
                        band_to_csc(band, &mut vals[offsets[s] - vbase..offsets[s + 1] - vbase]);
                        times.forces_s += (t1 - t0).as_secs_f64();
                        times.assembly_s += t1.elapsed().as_secs_f64();
                    }
                    times
                },
            )
            .collect();
        assembled
            .into_iter()
            .fold(SolveTimes::default(), SolveTimes::plus)
    }

    /// The numeric factorisation into the preallocated `L` (the right-hand
    /// side is kept for the residual first).
    fn factorise(&mut self, input: &SolveInput<'_>) -> Result<(), SimError> {
        self.b.copy_from_slice(&self.rhs);
        let a = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        let stack = MemStack::new(&mut self.scratch);
        self.symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                a,
                Side::Upper,
                LltRegularization::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .map(|_| ())
            .map_err(|_| SimError::NotPositiveDefinite {
                frame: input.frame,
                step: input.step,
                strand: 0,
            })
    }

    /// `rhs <- A⁻¹ rhs`.
    fn solve_in_place(&mut self) {
        let llt = LltRef::new(&self.symbolic, &self.l_values);
        llt.solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(&mut self.rhs, self.pattern.nrows(), 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
    }

    /// Each strand's residual when asked, its line search with the energy
    /// guard, and its state update, chunk by chunk in parallel; summed in
    /// chunk order.
    fn update(&self, input: &SolveInput<'_>, parts: &mut [ChunkState<'_>]) -> Result<ChunkOutcome, SimError> {
        let max_len = self.max_len;
        let results: Vec<Result<ChunkOutcome, SimError>> = parts
            .par_iter_mut()
            .map_init(
                || UpdateScratch {
                    dv: Vec::new(),
                    y: Vec::new(),
                    sys: StrandSystem::with_capacity(max_len),
                    line_search: LineSearch::with_capacity(max_len),
                    potential_force: vec![V3::zeros(); max_len],
                },
                |sc, part| {
                    let mut outcome = ChunkOutcome::default();
                    for s in part.chunk.strands.clone() {
                        self.update_strand(input, part, s, sc, &mut outcome)?;
                    }
                    Ok(outcome)
                },
            )
            .collect();
        ChunkOutcome::sum_in_order(results)
    }

    fn update_strand(
        &self,
        input: &SolveInput<'_>,
        part: &mut ChunkState<'_>,
        s: usize,
        sc: &mut UpdateScratch,
        outcome: &mut ChunkOutcome,
    ) -> Result<(), SimError> {
        let model = input.ctx.model;
        let offsets = &self.value_offsets;
        let base = part.chunk.vertices.start;
        let r = model.range(s);
        let l = r.start - base..r.end - base;
        let dofs = 3 * r.start..3 * r.end;
        if input.measure_residual {
            outcome.residual = outcome.residual.plus(csc_band_residual(
                &self.values[offsets[s]..offsets[s + 1]],
                &model.pinned[r.clone()],
                &self.rhs[dofs.clone()],
                &self.b[dofs.clone()],
                &mut sc.y,
            ));
        }
        sc.dv.clear();
        sc.dv
            .extend(self.rhs[dofs].chunks_exact(3).map(|c| V3::new(c[0], c[1], c[2])));
        // The global matrix is block diagonal by strand, so Φ is a sum
        // over strands and the line search runs strand by strand. The
        // start-of-step force was not kept: evaluate it again (no Jacobians).
        let g = if input.energy_guard {
            let view = strand_view(input, s, l.clone(), part.x, part.v);
            accumulate_with_potential_force(input, &view, &mut sc.sys, false, &mut sc.potential_force);
            sc.line_search.globalise(
                input,
                s,
                &part.x[l.clone()],
                &part.v[l.clone()],
                &mut sc.dv,
                &sc.sys.force[..l.len()],
                &sc.potential_force[..l.len()],
            )?
        } else {
            Globalised::FULL_STEP
        };
        outcome.add(&g);
        update_strand(
            input,
            s,
            &mut part.x[l.clone()],
            &mut part.v[l],
            &sc.dv,
            g.velocity_scale,
        );
        Ok(())
    }
}

/// Per-thread buffers of [`SparseImplicit::update`].
struct UpdateScratch {
    dv: Vec<V3>,
    y: Vec<f64>,
    sys: StrandSystem,
    line_search: LineSearch,
    potential_force: Vec<V3>,
}
