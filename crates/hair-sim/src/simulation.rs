//! The stepper: owns the state, builds what the effects need, runs the
//! solver and the projection effects, checks for blow-ups and reports stats.

use std::time::Instant;

use hair_core::{Groom, TriangleMesh, Vec3};
use rayon::prelude::*;

use crate::collider::{ColliderSet, ColliderShape};
use crate::effects::{
    Clearance, Effect, Phase, ProjectionCounts, StepContext, StepNeeds, StrandProjection, StrandView,
};
use crate::scene::{ColliderSpec, EventSpec, Limits, Scene};
use crate::solver::{
    Chunk, ChunkState, SolveInput, SolveReport, SolveTimes, Solver, SolverKind, chunks, make_solver,
};
use crate::transform::{HeadMotion, RigidTransform, V3};
use crate::volume::{GridCounters, GridStep, TargetSchedule, Volume};
use crate::{BlowUpQuantity, SimError, StrandModel};

/// A stage of the step, as reported in [`FrameStats::stages`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Force effects.
    Forces,
    /// Building the linear systems (implicit only).
    Assembly,
    /// Numeric factorisation (implicit only).
    Factorisation,
    /// Solve and state update.
    Solve,
    /// Projection effects (collisions against the built collider set, strain limiting).
    Collisions,
    /// Density grid splat (velocity smoothing, density target).
    DensityGrid,
    /// Momentum splat and smoothing (velocity smoothing).
    VelocityGrid,
}

impl Stage {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Forces => "forces",
            Self::Assembly => "assembly",
            Self::Factorisation => "factorisation",
            Self::Solve => "solve",
            Self::Collisions => "collisions",
            Self::DensityGrid => "density_grid",
            Self::VelocityGrid => "velocity_grid",
        }
    }
}

/// Time spent per stage over one frame. Stage times are CPU seconds summed
/// over worker threads; `wall_s` is the frame's elapsed time.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Force effects.
    pub forces_s: f64,
    /// System assembly.
    pub assembly_s: f64,
    /// Factorisation.
    pub factorisation_s: f64,
    /// Solve and update.
    pub solve_s: f64,
    /// Collisions and the blow-up checks.
    pub collisions_s: f64,
    /// Volumetric grids: splats, smoothing, sampling, target gradients.
    pub grids_s: f64,
    /// Elapsed time of the whole frame.
    pub wall_s: f64,
}

impl std::ops::AddAssign<&StageTimes> for StageTimes {
    /// Sums every stage (frames' times into a run's).
    fn add_assign(&mut self, o: &StageTimes) {
        self.forces_s += o.forces_s;
        self.assembly_s += o.assembly_s;
        self.factorisation_s += o.factorisation_s;
        self.solve_s += o.solve_s;
        self.collisions_s += o.collisions_s;
        self.grids_s += o.grids_s;
        self.wall_s += o.wall_s;
    }
}

/// What one frame did.
///
/// Two kinds of statistics: the **reproducible** ones (energies, strain,
/// speed, contacts, solve residual, density-target energy) are functions of
/// the scene alone, bit-identical on any number of threads, and may go into
/// a log whose bytes are compared ([`FrameStats::reproducible_values`]); the
/// **wall-clock** ones (`times`, `step_time_s`) change from run to run and
/// belong in a separate channel ([`FrameStats::wall_clock_values`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FrameStats {
    /// Index of the frame just computed (0 for the first).
    pub frame: u64,
    /// Simulated time at the end of the frame, seconds.
    pub time_s: f64,
    /// Steps taken.
    pub steps: u32,
    /// Vertices stepped per step.
    pub vertices: usize,
    /// Time per stage. **Wall-clock**: not reproducible.
    pub times: StageTimes,
    /// Elapsed seconds per step (the frame's substeps, mean), grids,
    /// solve and projections included. **Wall-clock**: not reproducible.
    pub step_time_s: f64,
    /// Relative residual `‖A Δv - b‖ / ‖b‖` of the implicit linear solve
    /// of the frame's last substep (free rows; `None` for the explicit
    /// integrator). Measured on one substep per frame to keep its cost
    /// small. Reproducible.
    pub solve_residual: Option<f64>,
    /// Kinetic energy at the end of the frame, J.
    pub kinetic_energy_j: f64,
    /// Potential energy of the force effects at the end of the frame, J.
    pub potential_energy_j: f64,
    /// Largest vertex speed at the end of the frame, m/s.
    pub max_speed_m_s: f64,
    /// Largest edge strain magnitude `|l - L| / L` at the end of the frame:
    /// compression counts as well as stretch (a folded or crushed edge with
    /// `l = L / 2` reports 0.5), unlike the strain limiter, which bounds
    /// stretch `(l - L) / L` only.
    pub max_strain: f64,
    /// Vertex contacts summed over the frame's steps.
    pub contacts: u64,
    /// Vertices still being pushed out gently at the end of the frame.
    pub depenetrating: u64,
    /// Deepest penetration left at the end of the frame (gentle push-out), m.
    pub max_penetration_m: f64,
    /// Stages that ran, in order.
    pub stages: Vec<Stage>,
    /// Density-target energy `E = 1/2 sum (Ds - Dt)^2` of the end-of-frame
    /// positions on the finest target grid (`None` without a density target).
    pub density_target_energy: Option<f64>,
    /// Cell size of the target grid the schedule is on, metres.
    pub density_target_cell_m: Option<f64>,
}

impl FrameStats {
    /// Names of the fields that hold wall-clock measurements (the rest are
    /// reproducible).
    pub const WALL_CLOCK_FIELDS: [&'static str; 2] = ["times", "step_time_s"];

    /// Total energy, J.
    pub fn total_energy_j(&self) -> f64 {
        self.kinetic_energy_j + self.potential_energy_j
    }

    /// The reproducible statistics as (name, value) pairs, for a per-frame
    /// stats channel whose bytes must not depend on the machine or the
    /// thread count. Optional ones appear only when present.
    pub fn reproducible_values(&self) -> Vec<(&'static str, f64)> {
        let mut v = vec![
            ("kinetic_energy_j", self.kinetic_energy_j),
            ("potential_energy_j", self.potential_energy_j),
            ("max_speed_m_s", self.max_speed_m_s),
            ("max_strain", self.max_strain),
            ("contacts", self.contacts as f64),
            ("depenetrating", self.depenetrating as f64),
            ("max_penetration_m", self.max_penetration_m),
        ];
        if let Some(r) = self.solve_residual {
            v.push(("solve_residual", r));
        }
        if let Some(e) = self.density_target_energy {
            v.push(("density_target_energy", e));
        }
        if let Some(h) = self.density_target_cell_m {
            v.push(("density_target_cell_m", h));
        }
        v
    }

    /// The wall-clock statistics as (name, value) pairs, seconds: the step
    /// time and the time per stage. Keep them out of anything compared byte
    /// for byte.
    pub fn wall_clock_values(&self) -> Vec<(&'static str, f64)> {
        let t = &self.times;
        vec![
            ("step_time_s", self.step_time_s),
            ("frame_wall_s", t.wall_s),
            ("forces_s", t.forces_s),
            ("assembly_s", t.assembly_s),
            ("factorisation_s", t.factorisation_s),
            ("solve_s", t.solve_s),
            ("collisions_s", t.collisions_s),
            ("grids_s", t.grids_s),
        ]
    }
}

/// A snapshot for resume: restoring it continues bit-identically.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SimState {
    /// Frames completed.
    pub frame: u64,
    /// Simulated time, seconds.
    pub time_s: f64,
    /// Transform applied after the keyframed motion (set by teleports).
    pub head_offset: RigidTransform,
    /// Positions (`f64`), metres.
    pub positions: Vec<V3>,
    /// Velocities, m/s.
    pub velocities: Vec<V3>,
    /// Penetration still tolerated per vertex (gentle push-out), metres.
    pub allowed_depth: Vec<f64>,
    /// Coarse-to-fine schedule of the density target, if any.
    pub density_target_schedule: Option<TargetSchedule>,
}

#[derive(Debug, Clone, Copy, Default)]
struct PostStats {
    counts: ProjectionCounts,
    grids: GridStep,
    collisions_s: f64,
    kinetic: f64,
    potential: f64,
    max_speed: f64,
    max_strain: f64,
}

/// A running simulation. State is kept in `f64` (the solve needs it: a
/// stiff `h² K` next to a tiny mass loses everything in `f32`); positions
/// and velocities are mirrored to `f32` after every frame for output.
#[derive(Debug)]
pub struct Simulation {
    model: StrandModel,
    effects: Vec<Box<dyn Effect>>,
    colliders: Option<ColliderSet>,
    solver: Box<dyn Solver>,
    motion: HeadMotion,
    head_offset: RigidTransform,
    chunks: Vec<Chunk>,
    x: Vec<V3>,
    v: Vec<V3>,
    x32: Vec<Vec3>,
    v32: Vec<Vec3>,
    allowed_depth: Vec<f64>,
    reach_m: Vec<f64>,
    /// The rollback point of the frame being stepped (kept for its buffers).
    backup: SimState,
    /// Collider clearances of the contact band `contact_thickness_m` (a
    /// cache of the collision effect; empty without colliders).
    clearance: Vec<Clearance>,
    kinematic_target: Vec<V3>,
    frame_dt_s: f64,
    /// `[solver] energy_guard`.
    energy_guard: bool,
    substeps: u32,
    frame: u64,
    time_s: f64,
    limits: Limits,
    needs: StepNeeds,
    events: Vec<EventSpec>,
    contact_thickness_m: Option<f64>,
    volume: Option<Volume>,
}

impl Simulation {
    /// Builds a simulation from a validated scene, the loaded groom, and one
    /// mesh per mesh collider of the scene (in [`Scene::mesh_paths`] order).
    pub fn new(scene: &Scene, groom: &Groom, meshes: &[TriangleMesh]) -> Result<Self, SimError> {
        scene.validate()?;
        let model = StrandModel::new(groom, &scene.strand_params())?;
        let effects = scene.build_effects();
        let needs = effects.iter().fold(StepNeeds::NONE, |n, e| n.union(e.needs()));
        // Grids only when an effect needs them.
        let volume = if needs.density_grid || needs.velocity_grid {
            let uses: Vec<_> = effects.iter().filter_map(|e| e.volume_use()).collect();
            Volume::new(&uses)?
        } else {
            None
        };
        let expected = scene.mesh_paths().len();
        if meshes.len() != expected {
            return Err(SimError::MeshCount {
                expected,
                got: meshes.len(),
            });
        }
        // Build the colliders only when an effect needs them.
        let colliders = if needs.collider_sdf {
            let mut shapes = Vec::new();
            let mut mesh_iter = meshes.iter();
            for (i, c) in scene.colliders.iter().enumerate() {
                shapes.push(match c {
                    ColliderSpec::Sphere { center, radius_m } => ColliderShape::Sphere {
                        center: V3::from(*center),
                        radius: *radius_m,
                    },
                    ColliderSpec::Capsule { a, b, radius_m } => ColliderShape::Capsule {
                        a: V3::from(*a),
                        b: V3::from(*b),
                        radius: *radius_m,
                    },
                    ColliderSpec::Mesh {
                        sdf_resolution,
                        exact,
                        ..
                    } => {
                        let mesh = mesh_iter.next().ok_or(SimError::MeshCount {
                            expected,
                            got: meshes.len(),
                        })?;
                        ColliderShape::mesh(mesh, *sdf_resolution, *exact)
                            .map_err(|reason| SimError::Collider { collider: i, reason })?
                    }
                });
            }
            Some(ColliderSet { shapes })
        } else {
            None
        };
        let solver = make_solver(scene.solver.kind(), &model)?;
        let chunks = chunks(&model.offsets);
        let n = model.vertex_count();
        let contact_thickness_m = effects
            .iter()
            .filter_map(|e| e.contact_thickness_m())
            .reduce(f64::max);
        let reach_m = match (&colliders, contact_thickness_m) {
            (Some(c), Some(t)) => contact_reach(&model, c, t),
            _ => vec![f64::INFINITY; n],
        };
        let clearance = match (&colliders, contact_thickness_m) {
            (Some(_), Some(_)) => vec![Clearance::default(); n],
            _ => Vec::new(),
        };
        let mut sim = Self {
            model,
            effects,
            colliders,
            solver,
            motion: scene.head_motion(),
            head_offset: RigidTransform::IDENTITY,
            chunks,
            x: vec![V3::zeros(); n],
            v: vec![V3::zeros(); n],
            x32: vec![Vec3::zeros(); n],
            v32: vec![Vec3::zeros(); n],
            allowed_depth: vec![0.0; n],
            reach_m,
            backup: SimState::default(),
            clearance,
            kinematic_target: vec![V3::zeros(); n],
            frame_dt_s: scene.solver.dt_s,
            substeps: scene.solver.substeps,
            energy_guard: scene.solver.energy_guard,
            frame: 0,
            time_s: 0.0,
            limits: scene.limits,
            needs,
            events: scene.events.clone(),
            contact_thickness_m,
            volume,
        };
        sim.reset();
        Ok(sim)
    }

    /// The head transform at time `t` (keyframes, then the teleport offset).
    pub fn head_at(&self, time_s: f64) -> RigidTransform {
        self.head_offset.compose(&self.motion.at(time_s))
    }

    /// Positions after the last frame, `f32`, strand after strand.
    pub fn positions(&self) -> &[Vec3] {
        &self.x32
    }

    /// Velocities after the last frame, `f32`.
    pub fn velocities(&self) -> &[Vec3] {
        &self.v32
    }

    /// Positions in full precision.
    pub fn positions_f64(&self) -> &[V3] {
        &self.x
    }

    /// Velocities in full precision.
    pub fn velocities_f64(&self) -> &[V3] {
        &self.v
    }

    /// The strand model (masses, rest lengths, kinematic flags).
    pub fn model(&self) -> &StrandModel {
        &self.model
    }

    /// Frames completed.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Simulated time, seconds.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Step length, seconds.
    pub fn step_s(&self) -> f64 {
        self.frame_dt_s / f64::from(self.substeps)
    }

    /// The solver in use.
    pub fn solver_kind(&self) -> SolverKind {
        self.solver.kind()
    }

    /// Names of the effects, in scene order.
    pub fn effect_names(&self) -> Vec<&'static str> {
        self.effects.iter().map(|e| e.name()).collect()
    }

    /// What the effects asked the stepper to build.
    pub fn needs(&self) -> StepNeeds {
        self.needs
    }

    /// Whether the collider set was built.
    pub fn has_colliders(&self) -> bool {
        self.colliders.is_some()
    }

    /// Turns the collision effect's per-vertex clearance cache
    /// ([`crate::effects::Clearance`]) on (the default) or off. Results are
    /// the same either way, bit for bit; off, every free vertex is queried
    /// every step (for tests and timings).
    pub fn set_contact_cache(&mut self, on: bool) {
        let n = self.model.vertex_count();
        self.clearance = if on && self.colliders.is_some() && self.contact_thickness_m.is_some() {
            vec![Clearance::default(); n]
        } else {
            Vec::new()
        };
    }

    /// The colliders, when built.
    pub fn colliders(&self) -> Option<&ColliderSet> {
        self.colliders.as_ref()
    }

    /// [`Simulation::state`] into `out`, reusing its buffers.
    fn state_into(&self, out: &mut SimState) {
        out.frame = self.frame;
        out.time_s = self.time_s;
        out.head_offset = self.head_offset;
        // Copied in parallel (10 MB a frame for Sintel).
        fn copy<T: Copy + Send + Sync + Default>(out: &mut Vec<T>, from: &[T]) {
            out.resize(from.len(), T::default());
            out.par_chunks_mut(16384)
                .zip(from.par_chunks(16384))
                .for_each(|(o, f)| o.copy_from_slice(f));
        }
        copy(&mut out.positions, &self.x);
        copy(&mut out.velocities, &self.v);
        copy(&mut out.allowed_depth, &self.allowed_depth);
        out.density_target_schedule = self.volume.as_ref().and_then(Volume::schedule);
    }

    /// A snapshot of the state.
    pub fn state(&self) -> SimState {
        SimState {
            frame: self.frame,
            time_s: self.time_s,
            head_offset: self.head_offset,
            positions: self.x.clone(),
            velocities: self.v.clone(),
            allowed_depth: self.allowed_depth.clone(),
            density_target_schedule: self.volume.as_ref().and_then(Volume::schedule),
        }
    }

    /// Restores a snapshot taken from a simulation of the same groom.
    pub fn restore(&mut self, state: &SimState) -> Result<(), SimError> {
        let n = self.model.vertex_count();
        for (name, len) in [
            ("positions", state.positions.len()),
            ("velocities", state.velocities.len()),
            ("allowed_depth", state.allowed_depth.len()),
        ] {
            if len != n {
                return Err(SimError::StateMismatch {
                    reason: format!("{name} has {len} entries, the groom has {n} vertices"),
                });
            }
        }
        self.frame = state.frame;
        self.time_s = state.time_s;
        self.head_offset = state.head_offset;
        self.x.clone_from(&state.positions);
        self.v.clone_from(&state.velocities);
        self.allowed_depth.clone_from(&state.allowed_depth);
        if let Some(v) = self.volume.as_mut() {
            v.set_schedule(state.density_target_schedule);
        }
        self.mirror();
        Ok(())
    }

    /// Sets the target point set of the scene's `density_target` effect
    /// (world coordinates, metres): the vertices of another groom, or the
    /// positions of frame N of an earlier run. The scene only names the
    /// source; the caller loads it (hair-io) and hands the points here before
    /// the first step. Errors when the scene has no density target or a
    /// point is not finite.
    pub fn set_density_target(&mut self, points: &[Vec3]) -> Result<(), SimError> {
        match self.volume.as_mut() {
            Some(v) => v.set_target(points),
            None => Err(SimError::Parameter {
                key: "effects".into(),
                reason: "the scene lists no `density_target` effect".into(),
            }),
        }
    }

    /// Whether the scene has a density target (whose points the caller must set).
    pub fn has_density_target(&self) -> bool {
        self.volume.as_ref().is_some_and(Volume::has_target)
    }

    /// `E` of the current positions on the finest target grid (`None`
    /// without a density target or before the target is set).
    pub fn density_target_energy(&mut self) -> Result<Option<f64>, SimError> {
        match self.volume.as_mut() {
            Some(v) => v.finest_energy(&self.x),
            None => Ok(None),
        }
    }

    /// How often grids were built so far (all zero when no effect uses a grid).
    pub fn grid_counters(&self) -> GridCounters {
        self.volume.as_ref().map(Volume::counters).unwrap_or_default()
    }

    /// Moves the head to `head` at once. Every strand keeps its shape relative
    /// to the head, velocities are zeroed (no bounce), and the keyframed
    /// motion continues relative to the new pose.
    pub fn teleport(&mut self, head: RigidTransform) {
        let keys = self.motion.at(self.time_s);
        let map = head.compose(&self.head_at(self.time_s).inverse());
        self.head_offset = head.compose(&keys.inverse());
        self.x.par_iter_mut().for_each(|x| *x = map.apply(x));
        self.v.fill(V3::zeros());
        self.mirror();
    }

    /// Puts every strand back in its rest shape on the head (at its current
    /// pose), at rest. Time and the frame count go on.
    pub fn reset(&mut self) {
        let head = self.head_at(self.time_s);
        let rest = &self.model.rest;
        self.x
            .par_iter_mut()
            .zip(rest.par_iter())
            .for_each(|(x, r)| *x = head.apply(r));
        self.v.fill(V3::zeros());
        self.init_allowed_depth();
        self.mirror();
    }

    fn init_allowed_depth(&mut self) {
        self.allowed_depth.fill(0.0);
        let (Some(colliders), Some(thickness)) = (&self.colliders, self.contact_thickness_m) else {
            return;
        };
        let to_local = self.head_at(self.time_s).inverse();
        let pinned = &self.model.pinned;
        self.allowed_depth
            .par_iter_mut()
            .zip(self.x.par_iter())
            .zip(pinned.par_iter().zip(self.reach_m.par_iter()))
            .for_each(|((a, x), (&p, &reach))| {
                if !p && let Some((d, _)) = colliders.query(&to_local.apply(x), thickness) {
                    *a = (thickness.min(reach) - d).max(0.0);
                }
            });
    }

    fn mirror(&mut self) {
        let (x, v) = (&self.x, &self.v);
        self.x32
            .par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(o, p)| *o = p.cast());
        self.v32
            .par_iter_mut()
            .zip(v.par_iter())
            .for_each(|(o, p)| *o = p.cast());
    }

    /// Simulates one frame (its substeps). On error the state is rolled back
    /// to the start of the frame, the last good frame.
    pub fn step_frame(&mut self) -> Result<FrameStats, SimError> {
        let wall = Instant::now();
        let frame = self.frame;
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
        // The frame's rollback point, in buffers kept from frame to frame
        // (clone_from reuses them: no 10 MB allocation and page faults a frame).
        let mut backup = std::mem::take(&mut self.backup);
        self.state_into(&mut backup);
        let mut solve = SolveTimes::default();
        let mut post = PostStats::default();
        let mut contacts = 0;
        let (mut grids_s, mut density_grid, mut velocity_grid) = (0.0, false, false);
        let mut residual: Option<f64> = None;
        let steps_started = Instant::now();
        for step in 0..self.substeps {
            let last = step + 1 == self.substeps;
            match self.step(frame, step, last) {
                Ok((s, p)) => {
                    solve = solve.plus(s.times);
                    if let Some(r) = s.residual {
                        let r = r.relative();
                        residual = Some(residual.map_or(r, |m: f64| m.max(r)));
                    }
                    contacts += p.counts.contacts;
                    grids_s += p.grids.seconds;
                    density_grid |= p.grids.density;
                    velocity_grid |= p.grids.velocity;
                    let collisions_s = post.collisions_s + p.collisions_s;
                    post = p;
                    post.collisions_s = collisions_s;
                }
                Err(e) => {
                    self.restore(&backup)?;
                    self.backup = backup;
                    return Err(e);
                }
            }
        }
        let step_time_s = steps_started.elapsed().as_secs_f64() / f64::from(self.substeps.max(1));
        let density_target_energy = match self.volume.as_mut() {
            Some(v) => match v.finest_energy(&self.x) {
                Ok(e) => e,
                Err(e) => {
                    self.restore(&backup)?;
                    self.backup = backup;
                    return Err(e);
                }
            },
            None => None,
        };
        self.backup = backup;
        self.frame += 1;
        self.mirror();
        let implicit = self.solver.kind() != SolverKind::Explicit;
        let mut stages = Vec::new();
        if density_grid {
            stages.push(Stage::DensityGrid);
        }
        if velocity_grid {
            stages.push(Stage::VelocityGrid);
        }
        stages.push(Stage::Forces);
        if implicit {
            stages.extend([Stage::Assembly, Stage::Factorisation]);
        }
        stages.push(Stage::Solve);
        if self.effects.iter().any(|e| e.phase() == Phase::Projection) {
            stages.push(Stage::Collisions);
        }
        Ok(FrameStats {
            frame,
            time_s: self.time_s,
            steps: self.substeps,
            vertices: self.model.vertex_count(),
            times: StageTimes {
                forces_s: solve.forces_s,
                assembly_s: solve.assembly_s,
                factorisation_s: solve.factorisation_s,
                solve_s: solve.solve_s,
                collisions_s: post.collisions_s,
                grids_s,
                wall_s: wall.elapsed().as_secs_f64(),
            },
            step_time_s,
            solve_residual: residual,
            kinetic_energy_j: post.kinetic,
            potential_energy_j: post.potential,
            max_speed_m_s: post.max_speed,
            max_strain: post.max_strain,
            contacts,
            depenetrating: post.counts.depenetrating,
            max_penetration_m: post.counts.max_penetration_m,
            stages,
            density_target_energy,
            density_target_cell_m: self.volume.as_ref().and_then(Volume::target_cell_m),
        })
    }

    fn step(&mut self, frame: u64, step: u32, energies: bool) -> Result<(SolveReport, PostStats), SimError> {
        let h = self.step_s();
        let t = self.time_s;
        let head_start = self.head_at(t);
        let head_end = self.head_at(t + h);
        // In parallel: a serial loop here was ~2% of a two-thread step.
        let (rest, pinned) = (&self.model.rest, &self.model.pinned);
        self.kinematic_target
            .par_chunks_mut(4096)
            .enumerate()
            .for_each(|(c, out)| {
                for (k, t) in out.iter_mut().enumerate() {
                    let i = c * 4096 + k;
                    if pinned[i] {
                        *t = head_end.apply(&rest[i]);
                    }
                }
            });
        // The step's grids, once, at the start-of-step state.
        let grids = match self.volume.as_mut() {
            Some(vol) => vol.prepare(&self.x, &self.v, &self.model.mass)?,
            None => GridStep::default(),
        };
        let ctx = StepContext {
            time_s: t,
            dt_s: h,
            head_start,
            head_end,
            colliders: self.colliders.as_ref(),
            model: &self.model,
            volume: self.volume.as_ref().map(Volume::fields),
        };
        let force_effects: Vec<&dyn Effect> = self
            .effects
            .iter()
            .filter(|e| e.phase() == Phase::Force)
            .map(|e| e.as_ref())
            .collect();
        let projections: Vec<&dyn Effect> = self
            .effects
            .iter()
            .filter(|e| e.phase() == Phase::Projection)
            .map(|e| e.as_ref())
            .collect();
        let mut parts = split_parts(
            &self.chunks,
            &mut self.x,
            &mut self.v,
            &mut self.allowed_depth,
            &mut self.clearance,
        );
        let input = SolveInput {
            ctx,
            effects: &force_effects,
            kinematic_target: &self.kinematic_target,
            frame,
            step,
            energy_guard: self.energy_guard,
            measure_residual: energies,
        };
        let mut states: Vec<ChunkState<'_>> = parts
            .iter_mut()
            .map(|(c, x, v, _, _)| ChunkState { chunk: c, x, v })
            .collect();
        let times = self.solver.advance(&input, &mut states)?;
        drop(states);
        let limits = self.limits;
        let model = &self.model;
        let reach_m = &self.reach_m;
        let clearance_band_m = self.contact_thickness_m.unwrap_or(f64::NAN);
        let results: Vec<Result<PostStats, SimError>> = parts
            .par_iter_mut()
            .map(|(chunk, x, v, depth, clearance)| {
                let t0 = Instant::now();
                let mut out = PostStats::default();
                let base = chunk.vertices.start;
                for s in chunk.strands.clone() {
                    let r = model.range(s);
                    let l = r.start - base..r.end - base;
                    for e in &projections {
                        let mut proj = StrandProjection {
                            strand: s,
                            x: &mut x[l.clone()],
                            v: &mut v[l.clone()],
                            pinned: &model.pinned[r.clone()],
                            allowed_depth: &mut depth[l.clone()],
                            reach_m: &reach_m[r.clone()],
                            clearance: if clearance.is_empty() {
                                &mut []
                            } else {
                                &mut clearance[l.clone()]
                            },
                            clearance_band_m,
                        };
                        out.counts = out.counts.merge(e.project(&ctx, &mut proj));
                    }
                    check_strand(
                        model,
                        s,
                        &x[l.clone()],
                        &v[l.clone()],
                        &limits,
                        frame,
                        step,
                        &mut out,
                    )?;
                    if energies {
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
                        out.potential += force_effects
                            .iter()
                            .map(|e| e.potential_energy(&ctx, &view))
                            .sum::<f64>();
                        out.kinetic += x[l.clone()]
                            .iter()
                            .zip(&v[l.clone()])
                            .zip(&model.mass[r.clone()])
                            .map(|((_, v), m)| 0.5 * m * v.norm_squared())
                            .sum::<f64>();
                    }
                }
                out.collisions_s = t0.elapsed().as_secs_f64();
                Ok(out)
            })
            .collect();
        let mut post = PostStats::default();
        for r in results {
            let p = r?;
            post.counts = post.counts.merge(p.counts);
            post.collisions_s += p.collisions_s;
            post.kinetic += p.kinetic;
            post.potential += p.potential;
            post.max_speed = post.max_speed.max(p.max_speed);
            post.max_strain = post.max_strain.max(p.max_strain);
        }
        post.grids = grids;
        self.time_s = t + h;
        Ok((times, post))
    }
}

/// Per-vertex reach (see [`StrandProjection::reach_m`]): `min_k (d_k + s_ik)`
/// over the kinematic vertices `k` of the strand, by one forward and one
/// backward sweep. Kinematic vertices and vertices of strands without one get
/// infinity; so do kinematic vertices farther than `band` from every collider.
fn contact_reach(model: &StrandModel, colliders: &ColliderSet, band: f64) -> Vec<f64> {
    let n = model.vertex_count();
    let distance = |i: usize| {
        colliders
            .query(&model.rest[i], band)
            .map_or(f64::INFINITY, |(d, _)| d)
    };
    let mut reach = vec![f64::INFINITY; n];
    let d: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            if model.pinned[i] {
                distance(i)
            } else {
                f64::INFINITY
            }
        })
        .collect();
    for s in 0..model.strand_count() {
        let r = model.range(s);
        let mut cur = f64::INFINITY;
        for i in r.clone() {
            if model.pinned[i] {
                cur = d[i];
            } else if i > r.start {
                cur += model.rest_length[i - 1][0];
                reach[i] = cur;
            }
        }
        cur = f64::INFINITY;
        for i in r.clone().rev() {
            if model.pinned[i] {
                cur = d[i];
            } else {
                cur += model.rest_length[i][0];
                reach[i] = reach[i].min(cur);
            }
        }
    }
    reach
}

type Part<'a> = (
    &'a Chunk,
    &'a mut [V3],
    &'a mut [V3],
    &'a mut [f64],
    &'a mut [Clearance],
);

fn split_parts<'a>(
    chunks: &'a [Chunk],
    x: &'a mut [V3],
    v: &'a mut [V3],
    depth: &'a mut [f64],
    clearance: &'a mut [Clearance],
) -> Vec<Part<'a>> {
    let mut out = Vec::with_capacity(chunks.len());
    let (mut x, mut v, mut d, mut c) = (x, v, depth, clearance);
    for ch in chunks {
        let n = ch.vertices.len();
        let (xa, xr) = std::mem::take(&mut x).split_at_mut(n);
        let (va, vr) = std::mem::take(&mut v).split_at_mut(n);
        let (da, dr) = std::mem::take(&mut d).split_at_mut(n);
        // An empty cache stays empty in every part.
        let nc = n.min(c.len());
        let (ca, cr) = std::mem::take(&mut c).split_at_mut(nc);
        (x, v, d, c) = (xr, vr, dr, cr);
        out.push((ch, xa, va, da, ca));
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn check_strand(
    model: &StrandModel,
    s: usize,
    x: &[V3],
    v: &[V3],
    limits: &Limits,
    frame: u64,
    step: u32,
    out: &mut PostStats,
) -> Result<(), SimError> {
    let r = model.range(s);
    let blow = |vertex, quantity, value, limit| SimError::BlowUp {
        frame,
        step,
        strand: s,
        vertex,
        quantity,
        value,
        limit,
    };
    for k in 0..x.len() {
        if !(x[k].iter().all(|c| c.is_finite()) && v[k].iter().all(|c| c.is_finite())) {
            return Err(blow(k, BlowUpQuantity::NonFinite, f64::NAN, 0.0));
        }
        let speed = v[k].norm();
        if speed > limits.max_speed_m_s {
            return Err(blow(k, BlowUpQuantity::Speed, speed, limits.max_speed_m_s));
        }
        out.max_speed = out.max_speed.max(speed);
        if k + 1 < x.len() {
            let rest = model.rest_length[r.start + k][0];
            let strain = ((x[k + 1] - x[k]).norm() - rest).abs() / rest;
            if strain > limits.max_strain {
                return Err(blow(k, BlowUpQuantity::Strain, strain, limits.max_strain));
            }
            out.max_strain = out.max_strain.max(strain);
        }
    }
    Ok(())
}
