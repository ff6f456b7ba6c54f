//! The step's volumetric grids (paper sections 5.1 and 5.2),
//! built by the stepper once per step, only when some effect asks for them
//! ([`crate::Needs`] of the effects), and shared.
//!
//! **Velocity smoothing** ([`crate::effects::Smoothing`]): all particles'
//! density `D` and momentum `D V` are splatted on a sparse grid of cell
//! `h_s`, smoothed `passes` times with the momentum-conserving `[1, 2, 1] / 4`
//! filter, and the grid velocity `V(p_i)` is sampled at every particle. The
//! drag target `U_i` is that sample shifted by one constant vector `c` so that
//! `sum m_i U_i = sum m_i v_i` exactly (the grid transfer alone conserves
//! momentum only to second order), and, should its spread about the mean
//! velocity exceed that of the particle velocities, scaled toward the mean
//! until it does not (a guard that does not fire on ordinary states). The
//! effect then applies `f_i = m_i r (U_i - v_i)` implicitly; on its own that
//! step is `v⁺ = (v + h r U) / (1 + h r)`, which keeps total momentum and
//! cannot raise kinetic energy (`v⁺` is a convex blend of `v` and `U`).
//!
//! **Density target** ([`crate::effects::DensityTarget`]): the particles'
//! density `Ds` and the target's `Dt` on a grid of cell `h_t` give
//! `E = 1/2 sum_v (Ds - Dt)^2` and the per-particle gradient `-dE/dP_i`
//! (hair-grid's [`hair_grid::density_target_forces`]). The effect adds
//! `F_i = m_i k (-dE/dP_i)` with the Gauss-Newton self-stiffness
//! `m_i k D(p_i) sum_v grad w_iv grad w_ivᵀ` in the step's matrix (the
//! particle's own splat, scaled by the local density to stand for the cell's
//! collective mode), which keeps moderate strengths stable at frame-sized
//! steps. With the coarse-to-fine schedule the grid starts at
//! `h_t 2^(levels-1)` and halves whenever `E` has not fallen by
//! [`REFINE_TOLERANCE`] for [`REFINE_PATIENCE`] steps, down to `h_t`.
//!
//! Grids are placed at the world origin (cells nest across levels). When the
//! smoothing and the target use the same cell size, the density splatted with
//! the momentum is reused: the density is splatted once per step.

use crate::system::M3;
use crate::transform::V3;

// The grids themselves: compiled only with the `volumetric` feature (the
// default). Without it no effect can ask for a grid, `Volume` has no value,
// and the stepper's grid paths compile to nothing: the baseline for "a
// springs-only scene steps as fast as without the volumetric code".
#[cfg(feature = "volumetric")]
mod grids;
#[cfg(feature = "volumetric")]
pub(crate) use grids::Volume;
#[cfg(feature = "volumetric")]
pub use grids::momentum_conserving_targets;
#[cfg(not(feature = "volumetric"))]
mod off;
#[cfg(not(feature = "volumetric"))]
pub(crate) use off::Volume;

/// Relative fall of `E` that counts as progress on a coarse level.
pub const REFINE_TOLERANCE: f64 = 1e-3;

/// Steps without progress after which the coarse-to-fine schedule halves the cell.
pub const REFINE_PATIENCE: u32 = 4;

/// What a volumetric effect reads from the step's grids.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VolumeUse {
    /// The smoothed grid velocity at every particle.
    Smoothing {
        /// Cell size, metres.
        cell_size_m: f64,
        /// Passes of the `[1, 2, 1] / 4` filter (x, y, z each).
        passes: usize,
    },
    /// `-dE/dP` toward a target density at every particle.
    DensityTarget {
        /// Finest cell size, metres.
        cell_size_m: f64,
        /// Levels of the coarse-to-fine schedule (1: the finest only).
        levels: usize,
        /// Start coarse and refine when `E` stops falling.
        coarse_to_fine: bool,
    },
}

/// Per-particle fields of one step, read by the volumetric effects through
/// [`crate::effects::StepContext::volume`]. Fields an effect did not ask for
/// are empty.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VolumeFields {
    /// Drag target `U_i` of the velocity smoothing, m/s (global vertex index).
    pub smoothing_target: Vec<V3>,
    /// Scale applied by the kinetic-energy guard this step (1: inactive).
    pub smoothing_guard: f64,
    /// `-dE/dP_i`, per metre (multiply by `m_i k` for a force).
    pub target_gradient: Vec<V3>,
    /// Where each particle sits in the target grid, what its Gauss-Newton
    /// self-stiffness is computed from ([`VolumeFields::target_stiffness`]):
    /// 16 bytes a particle instead of a 72-byte matrix written and read
    /// back every step.
    pub target_cells: Vec<TargetCell>,
    /// Cell size of the target grid as the grid holds it (`f32`), metres.
    pub target_grid_cell: f32,
    /// `E` at the start of the step on the current grid.
    pub target_energy: Option<f64>,
    /// Cell size of the current target grid, metres.
    pub target_cell_m: Option<f64>,
}

impl VolumeFields {
    /// Gauss-Newton self-stiffness of `E` at particle `i`, per m² (multiply
    /// by `m_i k`); `None` when the step computed no target fields.
    pub fn target_stiffness(&self, i: usize) -> Option<M3> {
        self.target_cells
            .get(i)
            .map(|c| c.stiffness(self.target_grid_cell))
    }
}

/// A particle's place in the density target's grid: its cell fractions and
/// the simulated density interpolated there.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TargetCell {
    /// Position within its cell, each component in `[0, 1)`.
    pub frac: [f32; 3],
    /// Simulated density at the particle.
    pub density: f32,
}

impl TargetCell {
    /// Gauss-Newton self-stiffness of `E` per m² on a grid of cell `h_m`:
    /// the particle's own splat's `sum_v grad w grad wᵀ / h²`, times the
    /// local density (at least 1, standing for the cell's collective mode).
    pub fn stiffness(&self, h_m: f32) -> M3 {
        let f = self.frac.map(f64::from);
        // sum over the two corners along an axis of w^2, and of ±w.
        let s = f.map(|f| (1.0 - f) * (1.0 - f) + f * f);
        let d = f.map(|f| 2.0 * f - 1.0);
        let h = f64::from(h_m);
        let local = f64::from(self.density).max(1.0);
        let k = local / (h * h);
        let diag = |a: usize, b: usize| 2.0 * s[a] * s[b] * k;
        let off = |a: usize, b: usize, c: usize| d[a] * d[b] * s[c] * k;
        M3::new(
            diag(1, 2),
            off(0, 1, 2),
            off(0, 2, 1),
            off(0, 1, 2),
            diag(0, 2),
            off(1, 2, 0),
            off(0, 2, 1),
            off(1, 2, 0),
            diag(0, 1),
        )
    }
}

/// How often grids were built (for tests and reports: a scene that needs no
/// grid builds none; a scene with smoothing and target at one cell size
/// splats density once per step).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct GridCounters {
    /// Steps that built at least one grid.
    pub steps_with_grids: u64,
    /// Density splats of the simulated particles during steps (the momentum
    /// splat counts here too: it splats the density with it).
    pub density_splats: u64,
    /// Momentum splats (velocity smoothing).
    pub momentum_splats: u64,
    /// Splats of the target point set (once per level).
    pub target_splats: u64,
    /// Density splats for the per-frame energy report (finest grid, end of frame).
    pub report_splats: u64,
}

/// State of the coarse-to-fine schedule (part of [`crate::SimState`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetSchedule {
    /// Current level, 0 = coarsest.
    pub level: usize,
    /// Lowest `E` seen on this level.
    pub best_energy: f64,
    /// Steps since `E` last fell by [`REFINE_TOLERANCE`].
    pub stalled_steps: u32,
}

/// Which grids one step built and how long they took (CPU seconds).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct GridStep {
    pub density: bool,
    pub velocity: bool,
    pub seconds: f64,
    pub parts: GridTimes,
}

/// Elapsed seconds of the parts of the grids stage (summed over a frame's
/// steps by the stepper): where the volumetric method's time goes.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GridTimes {
    /// Copying positions (and velocities) to `f32` and checking that the
    /// hair's box fits the grids.
    pub prepare_s: f64,
    /// Density (and momentum) splats of the hair.
    pub splat_s: f64,
    /// The smoothing filter's passes.
    pub smoothing_s: f64,
    /// Sampling the smoothed velocity at every vertex and the
    /// momentum-conserving drag targets.
    pub sampling_s: f64,
    /// Splatting the target point set (once per schedule level).
    pub target_build_s: f64,
    /// The density target's energy, gradient and self-stiffness at every vertex.
    pub target_s: f64,
    /// The end-of-frame energy report on the finest target grid.
    pub report_s: f64,
}

impl GridTimes {
    /// Names and seconds of each part (the timing channel's keys are
    /// `grids.NAME_s`).
    pub fn parts(&self) -> [(&'static str, f64); 7] {
        [
            ("prepare", self.prepare_s),
            ("splat", self.splat_s),
            ("smoothing", self.smoothing_s),
            ("sampling", self.sampling_s),
            ("target_build", self.target_build_s),
            ("target", self.target_s),
            ("report", self.report_s),
        ]
    }
}

impl std::ops::AddAssign<&GridTimes> for GridTimes {
    fn add_assign(&mut self, o: &GridTimes) {
        self.prepare_s += o.prepare_s;
        self.splat_s += o.splat_s;
        self.smoothing_s += o.smoothing_s;
        self.sampling_s += o.sampling_s;
        self.target_build_s += o.target_build_s;
        self.target_s += o.target_s;
        self.report_s += o.report_s;
    }
}
