//! Explicit symplectic Euler: `v⁺ = v + h M⁻¹ f(x, v)`, `x⁺ = x + h v⁺`.
//! Stable only for `h` below about `2 / ω_max`; the stepper's blow-up checks
//! abort the run when it is used beyond that.

use rayon::prelude::*;

use super::{ChunkState, SolveInput, SolveReport, SolveTimes, Solver, SolverKind, accumulate, strand_view};
use crate::SimError;
use crate::system::StrandSystem;
use crate::transform::V3;

/// The explicit baseline.
#[derive(Debug, Clone, Copy, Default)]
pub struct SymplecticEuler;

impl Solver for SymplecticEuler {
    fn kind(&self) -> SolverKind {
        SolverKind::Explicit
    }

    fn advance(
        &mut self,
        input: &SolveInput<'_>,
        parts: &mut [ChunkState<'_>],
    ) -> Result<SolveReport, SimError> {
        let model = input.ctx.model;
        let h = input.ctx.dt_s;
        let times: Vec<SolveTimes> = parts
            .par_iter_mut()
            .map_init(
                || StrandSystem::with_capacity(model.max_strand_len()),
                |sys, part| {
                    let base = part.chunk.vertices.start;
                    let mut solve = 0.0;
                    let mut forces = 0.0;
                    for s in part.chunk.strands.clone() {
                        let r = model.range(s);
                        let local = r.start - base..r.end - base;
                        let ta = std::time::Instant::now();
                        accumulate(
                            input,
                            &strand_view(input, s, local.clone(), part.x, part.v),
                            sys,
                            false,
                        );
                        let tb = std::time::Instant::now();
                        forces += (tb - ta).as_secs_f64();
                        for (k, g) in r.enumerate() {
                            let i = local.start + k;
                            if model.pinned[g] {
                                let target = input.kinematic_target[g];
                                part.v[i] = (target - part.x[i]) / h;
                                part.x[i] = target;
                            } else {
                                let a: V3 = sys.force[k] / model.mass[g];
                                part.v[i] += a * h;
                                part.x[i] += part.v[i] * h;
                            }
                        }
                        solve += tb.elapsed().as_secs_f64();
                    }
                    SolveTimes {
                        forces_s: forces,
                        solve_s: solve,
                        ..SolveTimes::default()
                    }
                },
            )
            .collect();
        Ok(SolveReport {
            times: times.into_iter().fold(SolveTimes::default(), SolveTimes::plus),
            residual: None,
            line_search_halvings: 0,
            energy_guarded_strands: 0,
        })
    }
}
