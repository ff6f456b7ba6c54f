//! Effects: everything that acts on the strands, one type per file, each
//! implementing [`Effect`]. A scene lists effects by `kind`; the table of
//! [`registry`] maps each kind to its parameters ([`EffectParams`]: checks,
//! what the step must build for it, construction). The stepper builds only
//! what some listed effect [`Needs`] (the collider set; the density and
//! velocity grids of the volumetric effects, see [`crate::volume`]) and
//! reports which stages ran.
//!
//! An effect acts in one [`Phase`]: force effects add forces and their
//! Jacobians to each strand's [`StrandSystem`] before the solve; projection
//! effects correct positions and velocities after it (strain limit,
//! collisions). An effect that keeps state from step to step (the
//! collisions' push-out depths and contact caches) owns it.

mod collisions;
#[cfg(feature = "volumetric")]
mod density_target;
mod drag;
mod gravity;
pub mod registry;
#[cfg(feature = "volumetric")]
mod smoothing;
mod springs;
mod strain_limit;
mod wind;

pub use collisions::{Clearance, Collisions, CollisionsParams};
#[cfg(feature = "volumetric")]
pub use density_target::{DensityTarget, TargetSource};
pub use drag::Drag;
pub use gravity::Gravity;
pub use registry::{EFFECTS, EffectParams, EffectSetup, EffectSpec};
#[cfg(feature = "volumetric")]
pub use smoothing::Smoothing;
pub use springs::Springs;
pub use strain_limit::StrainLimit;
pub use wind::{Wind, WindParams};

use crate::collider::ColliderSet;
use crate::model::StrandModel;
use crate::simulation::SimState;
use crate::solver::Chunk;
use crate::system::StrandSystem;
use crate::transform::{RigidTransform, V3};
use crate::volume::{VolumeFields, VolumeUse};

/// What one effect needs the stepper to build.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Needs {
    /// The colliders (and their signed distance fields).
    pub colliders: bool,
    /// A grid of the step and what the effect reads from it.
    pub grid: Option<VolumeUse>,
}

impl Needs {
    /// Nothing.
    pub const NOTHING: Self = Self {
        colliders: false,
        grid: None,
    };
}

/// What the stepper builds each step for all the effects of a scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepNeeds {
    /// The hair density grid (volumetric effects).
    pub density_grid: bool,
    /// The hair velocity grid (velocity smoothing).
    pub velocity_grid: bool,
    /// The colliders and their signed distance fields.
    pub collider_sdf: bool,
}

impl StepNeeds {
    /// The union of the effects' needs.
    pub fn of<'a>(needs: impl IntoIterator<Item = &'a Needs>) -> Self {
        needs.into_iter().fold(Self::default(), |all, n| Self {
            density_grid: all.density_grid || n.grid.is_some(),
            velocity_grid: all.velocity_grid || matches!(n.grid, Some(VolumeUse::Smoothing { .. })),
            collider_sdf: all.collider_sdf || n.colliders,
        })
    }
}

/// When an effect acts in a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Adds forces (and Jacobians) before the solve.
    Force,
    /// Corrects positions and velocities after the solve.
    Projection,
}

/// What every effect sees of the step.
#[derive(Debug, Clone, Copy)]
pub struct StepContext<'a> {
    /// Time at the start of the step, seconds.
    pub time_s: f64,
    /// Step length, seconds.
    pub dt_s: f64,
    /// Head transform at the start of the step.
    pub head_start: RigidTransform,
    /// Head transform at the end of the step.
    pub head_end: RigidTransform,
    /// The colliders, when some effect asked for them.
    pub colliders: Option<&'a ColliderSet>,
    /// The strand model (rest lengths, masses, kinematic flags).
    pub model: &'a StrandModel,
    /// Per-particle fields of the step's grids, when some effect uses a grid.
    pub volume: Option<&'a VolumeFields>,
}

/// One strand's state, read by force effects.
#[derive(Debug, Clone, Copy)]
pub struct StrandView<'a> {
    /// Strand index.
    pub strand: usize,
    /// Global index of the strand's first vertex.
    pub first_vertex: usize,
    /// Positions, world, metres.
    pub x: &'a [V3],
    /// Velocities, m/s.
    pub v: &'a [V3],
    /// Vertex masses, kg.
    pub mass: &'a [f64],
    /// Kinematic flags.
    pub pinned: &'a [bool],
    /// Spring rest lengths (see [`StrandModel::rest_length`]).
    pub rest_length: &'a [[f64; 3]],
    /// Their inverses (0 where there is no spring).
    pub inv_rest_length: &'a [[f64; 3]],
}

/// One strand's end-of-step state, corrected by projection effects.
#[derive(Debug)]
pub struct StrandProjection<'a> {
    /// Strand index.
    pub strand: usize,
    /// End-of-step positions.
    pub x: &'a mut [V3],
    /// End-of-step velocities.
    pub v: &'a mut [V3],
    /// Kinematic flags (kinematic vertices are never moved).
    pub pinned: &'a [bool],
}

/// The end-of-step state of one chunk of strands (chunks are corrected in
/// parallel).
#[derive(Debug)]
pub struct ChunkProjection<'a> {
    /// The chunk: its strands and global vertex range.
    pub chunk: &'a Chunk,
    /// Positions of the chunk's vertices.
    pub x: &'a mut [V3],
    /// Velocities of the chunk's vertices.
    pub v: &'a mut [V3],
}

impl ChunkProjection<'_> {
    /// Runs `f` on every strand of the chunk, in order, with the strand's
    /// range of chunk-local vertex indices.
    pub fn for_each_strand(
        &mut self,
        model: &StrandModel,
        mut f: impl FnMut(&mut StrandProjection<'_>, std::ops::Range<usize>),
    ) {
        let base = self.chunk.vertices.start;
        for s in self.chunk.strands.clone() {
            let r = model.range(s);
            let local = r.start - base..r.end - base;
            let mut strand = StrandProjection {
                strand: s,
                x: &mut self.x[local.clone()],
                v: &mut self.v[local.clone()],
                pinned: &model.pinned[r],
            };
            f(&mut strand, local);
        }
    }
}

/// Counts reported by projection effects.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ProjectionCounts {
    /// Vertices in contact this step.
    pub contacts: u64,
    /// Vertices still being pushed out gently.
    pub depenetrating: u64,
    /// Deepest penetration left at the end of the step, metres.
    pub max_penetration_m: f64,
}

impl ProjectionCounts {
    /// Sums counts and keeps the deepest penetration.
    pub fn merge(self, o: Self) -> Self {
        Self {
            contacts: self.contacts + o.contacts,
            depenetrating: self.depenetrating + o.depenetrating,
            max_penetration_m: self.max_penetration_m.max(o.max_penetration_m),
        }
    }
}

/// What an effect with state sees when the strands are placed: at the start
/// of a run and at a `reset` event.
#[derive(Debug, Clone, Copy)]
pub struct PlacedStrands<'a> {
    /// The strand model.
    pub model: &'a StrandModel,
    /// The colliders, when built.
    pub colliders: Option<&'a ColliderSet>,
    /// The head transform now.
    pub head: RigidTransform,
    /// Positions, world, metres.
    pub x: &'a [V3],
}

/// One thing acting on the strands. Implementations must be deterministic
/// and act on one strand at a time (strands are processed in parallel).
pub trait Effect: Send + Sync + std::fmt::Debug {
    /// Short name, as in the scene file (`"gravity"`, `"springs"`...).
    fn name(&self) -> &'static str;

    /// When the effect acts.
    fn phase(&self) -> Phase {
        Phase::Force
    }

    /// Adds forces (and, when `sys.jacobians`, the blocks of `-∂f/∂x` and
    /// `-∂f/∂v`) acting on one strand.
    fn add_forces(&self, _ctx: &StepContext<'_>, _strand: &StrandView<'_>, _sys: &mut StrandSystem) {}

    /// Potential energy of one strand under this effect, joules.
    fn potential_energy(&self, _ctx: &StepContext<'_>, _strand: &StrandView<'_>) -> f64 {
        0.0
    }

    /// Adds the conservative part of the force, `-∂U/∂x` of
    /// [`Effect::potential_energy`], to `force` (one entry per strand vertex).
    /// The backward-Euler line search holds the rest of the force (damping,
    /// drag, wind, volumetric terms) fixed at its start-of-step value; an
    /// effect with a potential must implement both or neither.
    fn add_potential_force(&self, _ctx: &StepContext<'_>, _strand: &StrandView<'_>, _force: &mut [V3]) {}

    /// [`Effect::add_forces`] into `sys` and [`Effect::add_potential_force`]
    /// into `potential_force`, the same values as the two calls (which is
    /// what this default makes): the energy guard needs both at the same
    /// state, and an effect that computes them from the same quantities
    /// (the springs' lengths) computes those once.
    fn add_forces_and_potential_force(
        &self,
        ctx: &StepContext<'_>,
        strand: &StrandView<'_>,
        sys: &mut StrandSystem,
        potential_force: &mut [V3],
    ) {
        self.add_forces(ctx, strand, sys);
        self.add_potential_force(ctx, strand, potential_force);
    }

    /// Corrects one strand after the solve.
    fn project(&self, _ctx: &StepContext<'_>, _strand: &mut StrandProjection<'_>) -> ProjectionCounts {
        ProjectionCounts::default()
    }

    /// Corrects the strands of one chunk after the solve. The default runs
    /// [`Effect::project`] on each; an effect with per-vertex state
    /// overrides this to reach its state for the chunk.
    fn project_chunk(&self, ctx: &StepContext<'_>, chunk: &mut ChunkProjection<'_>) -> ProjectionCounts {
        let mut counts = ProjectionCounts::default();
        chunk.for_each_strand(ctx.model, |s, _| counts = counts.merge(self.project(ctx, s)));
        counts
    }

    /// Called once at the start of every step, before any force, with the
    /// step's start time and positions: for what a step's forces share (the
    /// wind's turbulence lattice). Whatever it keeps must be a function of
    /// these alone, so that results stay a function of the state (a resumed
    /// run equals an uninterrupted one).
    fn begin_step(&mut self, _time_s: f64, _x: &[V3]) {}

    /// Sets the effect's per-vertex state for strands just placed.
    fn place(&mut self, _strands: &PlacedStrands<'_>) {}

    /// Writes the effect's part of the simulation state into `state`.
    fn save_state(&self, _state: &mut SimState) {}

    /// Reads the effect's part of the simulation state back (its lengths
    /// are checked against the groom before).
    fn restore_state(&mut self, _state: &SimState) {}

    /// Turns caches that never change a result on (the default) or off, for
    /// tests and timings.
    fn set_caches(&mut self, _on: bool) {}
}
