//! One frame: its events, its substeps (kinematic targets, the step's
//! grids, the solve, the projection effects, the blow-up checks), the
//! rollback to the frame's start when a step fails, and the frame's
//! statistics.

use std::time::Instant;

use rayon::prelude::*;

use super::{FrameStats, Simulation, Stage, StageTimes};
use crate::effects::{ChunkProjection, Effect, Phase, ProjectionCounts, StepContext, StrandView};
use crate::scene::{EventSpec, Limits, MAX_COORDINATE_M};
use crate::solver::{ChunkState, MAX_TIMED_EFFECTS, SolveInput, SolveReport, SolveTimes, SolverKind};
use crate::transform::V3;
use crate::volume::{GridStep, GridTimes, Volume};
use crate::{BlowUpQuantity, SimError, StrandModel};

/// Vertices per work item of the kinematic targets.
const TARGET_CHUNK: usize = 4096;

/// What the projection pass of one step found (and, on the frame's last
/// step, the energies), summed over chunks in chunk order.
#[derive(Debug, Clone, Copy, Default)]
struct PostStats {
    counts: ProjectionCounts,
    projection_s: f64,
    checks_s: f64,
    energies_s: f64,
    kinetic: f64,
    potential: f64,
    max_speed: f64,
    max_strain: f64,
}

impl PostStats {
    /// Adds a later chunk's statistics.
    fn merge(&mut self, p: &PostStats) {
        self.counts = self.counts.merge(p.counts);
        self.projection_s += p.projection_s;
        self.checks_s += p.checks_s;
        self.energies_s += p.energies_s;
        self.kinetic += p.kinetic;
        self.potential += p.potential;
        self.max_speed = self.max_speed.max(p.max_speed);
        self.max_strain = self.max_strain.max(p.max_strain);
    }
}

/// What one step did.
#[derive(Debug, Clone, Copy)]
struct StepReport {
    solve: SolveReport,
    post: PostStats,
    grids: GridStep,
}

/// The substeps of one frame, accumulated: times summed, the state's
/// statistics of the last step.
#[derive(Debug, Clone, Copy, Default)]
struct FrameSteps {
    solve: SolveTimes,
    /// The last step's statistics, with the projection, check and energy
    /// times summed over the frame's steps.
    post: PostStats,
    /// Contacts summed over the steps.
    contacts: u64,
    grids_s: f64,
    grid_parts: GridTimes,
    density_grid: bool,
    velocity_grid: bool,
    /// Largest relative residual of the measured linear solves.
    residual: Option<f64>,
}

impl FrameSteps {
    fn add(&mut self, r: &StepReport) {
        self.solve = self.solve.plus(r.solve.times);
        if let Some(res) = r.solve.residual {
            let res = res.relative();
            self.residual = Some(self.residual.map_or(res, |m: f64| m.max(res)));
        }
        self.contacts += r.post.counts.contacts;
        self.grids_s += r.grids.seconds;
        self.grid_parts += &r.grids.parts;
        self.density_grid |= r.grids.density;
        self.velocity_grid |= r.grids.velocity;
        let (projection_s, checks_s, energies_s) = (
            self.post.projection_s + r.post.projection_s,
            self.post.checks_s + r.post.checks_s,
            self.post.energies_s + r.post.energies_s,
        );
        self.post = PostStats {
            projection_s,
            checks_s,
            energies_s,
            ..r.post
        };
    }
}

impl Simulation {
    /// Simulates one frame (its substeps). On error the state is rolled back
    /// to the start of the frame, the last good frame.
    pub fn step_frame(&mut self) -> Result<FrameStats, SimError> {
        let wall = Instant::now();
        let frame = self.frame;
        self.apply_events(frame);
        // The frame's rollback point, in buffers kept from frame to frame
        // (no 10 MB allocation and page faults a frame).
        let mut backup = std::mem::take(&mut self.backup);
        self.state_into(&mut backup);
        let steps_started = Instant::now();
        let stepped = self.step_substeps(frame);
        let step_time_s = steps_started.elapsed().as_secs_f64() / f64::from(self.substeps.max(1));
        let report_started = Instant::now();
        let done = stepped.and_then(|steps| Ok((steps, self.end_of_frame_target_energy()?)));
        let report_s = report_started.elapsed().as_secs_f64();
        let (steps, density_target_energy) = match done {
            Ok(d) => d,
            Err(e) => {
                self.restore(&backup)?;
                self.backup = backup;
                return Err(e);
            }
        };
        self.backup = backup;
        self.frame += 1;
        self.mirror();
        Ok(FrameStats {
            frame,
            time_s: self.time_s,
            steps: self.substeps,
            vertices: self.model.vertex_count(),
            times: StageTimes {
                forces_s: steps.solve.forces_s,
                assembly_s: steps.solve.assembly_s,
                factorisation_s: steps.solve.factorisation_s,
                solve_s: steps.solve.solve_s,
                projection_s: steps.post.projection_s,
                checks_s: steps.post.checks_s,
                energies_s: steps.post.energies_s,
                grids_s: steps.grids_s
                    + if density_target_energy.is_some() {
                        report_s
                    } else {
                        0.0
                    },
                grid_parts: GridTimes {
                    report_s: if density_target_energy.is_some() {
                        report_s
                    } else {
                        0.0
                    },
                    ..steps.grid_parts
                },
                effect_forces: self.effect_forces(&steps.solve),
                wall_s: wall.elapsed().as_secs_f64(),
            },
            step_time_s,
            solve_residual: steps.residual,
            kinetic_energy_j: steps.post.kinetic,
            potential_energy_j: steps.post.potential,
            max_speed_m_s: steps.post.max_speed,
            max_strain: steps.post.max_strain,
            contacts: steps.contacts,
            depenetrating: steps.post.counts.depenetrating,
            max_penetration_m: steps.post.counts.max_penetration_m,
            stages: self.stages(&steps),
            density_target_energy,
            density_target_cell_m: self.volume.as_ref().and_then(Volume::target_cell_m),
        })
    }

    /// The force effects' kinds beside their times, in the step's order.
    fn effect_forces(&self, solve: &SolveTimes) -> [(&'static str, f64); MAX_TIMED_EFFECTS] {
        let mut out = [("", 0.0); MAX_TIMED_EFFECTS];
        let forces = self.effects.iter().filter(|e| e.phase() == Phase::Force);
        for ((o, e), &t) in out.iter_mut().zip(forces).zip(&solve.effect_forces_s) {
            *o = (e.name(), t);
        }
        out
    }

    /// The teleports and resets at the start of `frame`, in scene order.
    fn apply_events(&mut self, frame: u64) {
        let events: Vec<EventSpec> = self
            .events
            .iter()
            .filter(|e| e.frame() == frame)
            .cloned()
            .collect();
        for e in &events {
            match e.teleport_transform(self.motion.pivot) {
                Some(t) => self.teleport(t),
                None => self.reset(),
            }
        }
    }

    /// Every substep of the frame.
    fn step_substeps(&mut self, frame: u64) -> Result<FrameSteps, SimError> {
        let mut steps = FrameSteps::default();
        for step in 0..self.substeps {
            let last = step + 1 == self.substeps;
            steps.add(&self.step(frame, step, last)?);
        }
        Ok(steps)
    }

    /// The density-target energy of the end-of-frame positions.
    fn end_of_frame_target_energy(&mut self) -> Result<Option<f64>, SimError> {
        match self.volume.as_mut() {
            Some(v) => v.finest_energy(&self.x),
            None => Ok(None),
        }
    }

    /// The stages that ran this frame, in order.
    fn stages(&self, steps: &FrameSteps) -> Vec<Stage> {
        let mut stages = Vec::new();
        if steps.density_grid {
            stages.push(Stage::DensityGrid);
        }
        if steps.velocity_grid {
            stages.push(Stage::VelocityGrid);
        }
        stages.push(Stage::Forces);
        if self.solver.kind() != SolverKind::Explicit {
            stages.extend([Stage::Assembly, Stage::Factorisation]);
        }
        stages.push(Stage::Solve);
        if self.effects.iter().any(|e| e.phase() == Phase::Projection) {
            stages.push(Stage::Projection);
        }
        stages.extend([Stage::Checks, Stage::Energies]);
        stages
    }

    /// The end-of-step positions of the kinematic vertices, on the head at
    /// the end of the step.
    fn place_kinematic_targets(&mut self, head_end: &crate::RigidTransform) {
        // In parallel: a serial loop here was a visible part of a two-thread step.
        let (rest, pinned) = (&self.model.rest, &self.model.pinned);
        self.kinematic_target
            .par_chunks_mut(TARGET_CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                for (k, t) in out.iter_mut().enumerate() {
                    let i = c * TARGET_CHUNK + k;
                    if pinned[i] {
                        *t = head_end.apply(&rest[i]);
                    }
                }
            });
    }

    /// One step: kinematic targets, the step's grids (once, at the
    /// start-of-step state), the solve, then the projection pass. `energies`
    /// asks for the energy sums (the frame's last step) and the residual.
    fn step(&mut self, frame: u64, step: u32, energies: bool) -> Result<StepReport, SimError> {
        let h = self.step_s();
        let t = self.time_s;
        let head_start = self.head_at(t);
        let head_end = self.head_at(t + h);
        if let Some(c) = self.colliders.as_mut()
            && c.deforms()
        {
            c.set_step(t, t + h);
        }
        match self.scalp.as_mut() {
            Some((scalp, binding)) => {
                scalp.set_step(t, t + h);
                binding.place(scalp, &mut self.kinematic_target);
            }
            None => self.place_kinematic_targets(&head_end),
        }
        let grids = match self.volume.as_mut() {
            Some(vol) => vol.prepare(&self.x, &self.v, &self.model.mass)?,
            None => GridStep::default(),
        };
        // Each force effect's start-of-step work is part of its force time.
        let mut begin_s = [0.0; MAX_TIMED_EFFECTS];
        let mut force_index = 0;
        for e in &mut self.effects {
            let started = Instant::now();
            e.begin_step(t, &self.x);
            if e.phase() == Phase::Force {
                begin_s[force_index.min(MAX_TIMED_EFFECTS - 1)] += started.elapsed().as_secs_f64();
                force_index += 1;
            }
        }
        let ctx = StepContext {
            time_s: t,
            dt_s: h,
            head_start,
            head_end,
            colliders: self.colliders.as_ref(),
            model: &self.model,
            volume: self.volume.as_ref().map(Volume::fields),
        };
        let in_phase = |phase| -> Vec<&dyn Effect> {
            self.effects
                .iter()
                .filter(|e| e.phase() == phase)
                .map(|e| e.as_ref())
                .collect()
        };
        let (force_effects, projections) = (in_phase(Phase::Force), in_phase(Phase::Projection));
        let input = SolveInput {
            ctx,
            effects: &force_effects,
            kinematic_target: &self.kinematic_target,
            frame,
            step,
            energy_guard: self.energy_guard,
            measure_residual: energies,
        };
        let mut parts = split_chunks(&self.chunks, &mut self.x, &mut self.v);
        let mut solve = self.solver.advance(&input, &mut parts)?;
        for (t, b) in solve.times.effect_forces_s.iter_mut().zip(begin_s) {
            *t += b;
            solve.times.forces_s += b;
        }
        let post = Post {
            ctx: &ctx,
            projections: &projections,
            force_effects: &force_effects,
            limits: &self.limits,
            frame,
            step,
            energies,
        };
        let post = post.run(&mut parts)?;
        self.time_s = t + h;
        Ok(StepReport { solve, post, grids })
    }
}

/// The state split into the chunks of strands the stepper works on.
fn split_chunks<'a>(
    chunks: &'a [crate::solver::Chunk],
    x: &'a mut [V3],
    v: &'a mut [V3],
) -> Vec<ChunkState<'a>> {
    let mut out = Vec::with_capacity(chunks.len());
    let (mut x, mut v) = (x, v);
    for chunk in chunks {
        let n = chunk.vertices.len();
        let (xa, xr) = std::mem::take(&mut x).split_at_mut(n);
        let (va, vr) = std::mem::take(&mut v).split_at_mut(n);
        (x, v) = (xr, vr);
        out.push(ChunkState { chunk, x: xa, v: va });
    }
    out
}

/// The pass after the solve, chunk by chunk in parallel: the projection
/// effects in scene order, the blow-up checks, and on the frame's last step
/// the energy sums.
struct Post<'a> {
    ctx: &'a StepContext<'a>,
    projections: &'a [&'a dyn Effect],
    force_effects: &'a [&'a dyn Effect],
    limits: &'a Limits,
    frame: u64,
    step: u32,
    energies: bool,
}

impl Post<'_> {
    fn run(&self, parts: &mut [ChunkState<'_>]) -> Result<PostStats, SimError> {
        let results: Vec<Result<PostStats, SimError>> =
            parts.par_iter_mut().map(|part| self.chunk(part)).collect();
        let mut post = PostStats::default();
        for r in results {
            post.merge(&r?);
        }
        Ok(post)
    }

    fn chunk(&self, part: &mut ChunkState<'_>) -> Result<PostStats, SimError> {
        let model = self.ctx.model;
        let mut out = PostStats::default();
        let t0 = Instant::now();
        let mut chunk = ChunkProjection {
            chunk: part.chunk,
            x: &mut *part.x,
            v: &mut *part.v,
        };
        for e in self.projections {
            out.counts = out.counts.merge(e.project_chunk(self.ctx, &mut chunk));
        }
        let t1 = Instant::now();
        out.projection_s = (t1 - t0).as_secs_f64();
        let base = part.chunk.vertices.start;
        for s in part.chunk.strands.clone() {
            let r = model.range(s);
            let l = r.start - base..r.end - base;
            let check = StrandCheck {
                model,
                strand: s,
                limits: self.limits,
                frame: self.frame,
                step: self.step,
            };
            check.run(&part.x[l.clone()], &part.v[l], &mut out)?;
        }
        let t2 = Instant::now();
        out.checks_s = (t2 - t1).as_secs_f64();
        if self.energies {
            for s in part.chunk.strands.clone() {
                self.add_energies(s, base, &part.x[..], &part.v[..], &mut out);
            }
            out.energies_s = t2.elapsed().as_secs_f64();
        }
        Ok(out)
    }

    /// Adds strand `s`'s potential energy (every force effect's) and
    /// kinetic energy to `out`; `x` and `v` are its chunk's, from global
    /// vertex `base`.
    fn add_energies(&self, s: usize, base: usize, x: &[V3], v: &[V3], out: &mut PostStats) {
        let model = self.ctx.model;
        let r = model.range(s);
        let l = r.start - base..r.end - base;
        let view = StrandView {
            strand: s,
            first_vertex: r.start,
            x: &x[l.clone()],
            v: &v[l.clone()],
            mass: &model.mass[r.clone()],
            pinned: &model.pinned[r.clone()],
            rest_length: &model.rest_length[r.clone()],
            inv_rest_length: &model.inv_rest_length[r.clone()],
        };
        out.potential += self
            .force_effects
            .iter()
            .map(|e| e.potential_energy(self.ctx, &view))
            .sum::<f64>();
        out.kinetic += x[l.clone()]
            .iter()
            .zip(&v[l])
            .zip(&model.mass[r])
            .map(|((_, v), m)| 0.5 * m * v.norm_squared())
            .sum::<f64>();
    }
}

/// The blow-up check of one strand: every position and velocity finite,
/// speeds and edge strains within the scene's [`Limits`].
struct StrandCheck<'a> {
    model: &'a StrandModel,
    strand: usize,
    limits: &'a Limits,
    frame: u64,
    step: u32,
}

impl StrandCheck<'_> {
    /// Checks the strand's end-of-step state and records its largest speed
    /// and strain in `out`.
    fn run(&self, x: &[V3], v: &[V3], out: &mut PostStats) -> Result<(), SimError> {
        let r = self.model.range(self.strand);
        let limits = self.limits;
        for k in 0..x.len() {
            if !(x[k].iter().all(|c| c.is_finite()) && v[k].iter().all(|c| c.is_finite())) {
                return Err(self.blow_up(k, BlowUpQuantity::NonFinite, f64::NAN, 0.0));
            }
            let far = x[k].amax();
            if far > MAX_COORDINATE_M {
                return Err(self.blow_up(k, BlowUpQuantity::Position, far, MAX_COORDINATE_M));
            }
            let speed = v[k].norm();
            if speed > limits.max_speed_m_s {
                return Err(self.blow_up(k, BlowUpQuantity::Speed, speed, limits.max_speed_m_s));
            }
            out.max_speed = out.max_speed.max(speed);
            if k + 1 < x.len() {
                let rest = self.model.rest_length[r.start + k][0];
                let strain = ((x[k + 1] - x[k]).norm() - rest).abs() / rest;
                if strain > limits.max_strain {
                    return Err(self.blow_up(k, BlowUpQuantity::Strain, strain, limits.max_strain));
                }
                out.max_strain = out.max_strain.max(strain);
            }
        }
        Ok(())
    }

    fn blow_up(&self, vertex: usize, quantity: BlowUpQuantity, value: f64, limit: f64) -> SimError {
        SimError::BlowUp {
            frame: self.frame,
            step: self.step,
            strand: self.strand,
            vertex,
            quantity,
            value,
            limit,
        }
    }
}
