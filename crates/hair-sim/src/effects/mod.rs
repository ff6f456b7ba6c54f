//! Effects: everything that acts on the strands, one type per file, each
//! implementing [`Effect`] and declaring what it needs from the step
//! ([`StepNeeds`]). The stepper builds only what some listed effect needs
//! (the collider set; the density and velocity grids of the volumetric
//! effects, see [`crate::volume`]) and reports which stages ran.
//!
//! An effect acts in one [`Phase`]: force effects add forces and their
//! Jacobians to each strand's [`StrandSystem`] before the solve; projection
//! effects correct positions and velocities after it (collisions).

mod collisions;
#[cfg(feature = "volumetric")]
mod density_target;
mod drag;
mod gravity;
#[cfg(feature = "volumetric")]
mod smoothing;
mod springs;
mod strain_limit;
mod wind;

pub use collisions::Collisions;
#[cfg(feature = "volumetric")]
pub use density_target::DensityTarget;
pub use drag::Drag;
pub use gravity::Gravity;
#[cfg(feature = "volumetric")]
pub use smoothing::Smoothing;
pub use springs::Springs;
pub use strain_limit::StrainLimit;
pub use wind::Wind;

use crate::collider::ColliderSet;
use crate::model::StrandModel;
use crate::system::StrandSystem;
use crate::transform::{RigidTransform, V3};
use crate::volume::{VolumeFields, VolumeUse};

/// What an effect needs the stepper to build each step.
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
    /// Nothing.
    pub const NONE: Self = Self {
        density_grid: false,
        velocity_grid: false,
        collider_sdf: false,
    };

    /// The union of two sets of needs.
    pub fn union(self, other: Self) -> Self {
        Self {
            density_grid: self.density_grid || other.density_grid,
            velocity_grid: self.velocity_grid || other.velocity_grid,
            collider_sdf: self.collider_sdf || other.collider_sdf,
        }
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
    /// Per-vertex penetration still tolerated while a vertex that started
    /// inside a collider is pushed out gently, metres.
    pub allowed_depth: &'a mut [f64],
    /// Per-vertex reach, metres: the largest collider distance the vertex can
    /// be held at without stretching its strand, `min_k (d_k + s_ik)` over
    /// the strand's kinematic vertices `k` (`d_k` their head-local collider
    /// distance, fixed since both move with the head; `s_ik` the rest arc
    /// length between them; the distance field is 1-Lipschitz). A contact
    /// shell thicker than this (a 50 µm segment next to a root on the skin
    /// under a 0.5 mm shell) cannot be reached: collisions push such a
    /// vertex only to its reach. Infinite without colliders.
    pub reach_m: &'a [f64],
    /// Per-vertex collider clearances of contact band
    /// [`StrandProjection::clearance_band_m`] (empty: none kept). A cache
    /// only: results never depend on it (see [`Clearance`]).
    pub clearance: &'a mut [Clearance],
    /// The contact band the clearances are for, metres.
    pub clearance_band_m: f64,
}

/// Where a vertex was last queried against the colliders (head-local) and
/// how far it may move from there (`|Δp|₁`, metres) while it is certainly
/// not in contact ([`ColliderSet::query_with_clearance`]): the collision
/// effect skips the query of such a vertex. The skip gives exactly what the
/// query would, so a cleared, stale or missing cache changes no result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Clearance {
    /// Head-local position at the query.
    pub at: V3,
    /// Clearance from there, metres (0: query every step).
    pub l1_m: f64,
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

/// One thing acting on the strands. Implementations must be deterministic
/// and act on one strand at a time (strands are processed in parallel).
pub trait Effect: Send + Sync + std::fmt::Debug {
    /// Short name, as in the scene file (`"gravity"`, `"springs"`...).
    fn name(&self) -> &'static str;

    /// When the effect acts.
    fn phase(&self) -> Phase {
        Phase::Force
    }

    /// What the effect needs built each step.
    fn needs(&self) -> StepNeeds {
        StepNeeds::NONE
    }

    /// What a volumetric effect reads from the step's grids (with
    /// [`StepNeeds::density_grid`] or [`StepNeeds::velocity_grid`]).
    fn volume_use(&self) -> Option<VolumeUse> {
        None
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

    /// Contact distance of a collision effect, metres (used to find the
    /// vertices that start inside a collider).
    fn contact_thickness_m(&self) -> Option<f64> {
        None
    }

    /// Corrects one strand after the solve.
    fn project(&self, _ctx: &StepContext<'_>, _strand: &mut StrandProjection<'_>) -> ProjectionCounts {
        ProjectionCounts::default()
    }
}
