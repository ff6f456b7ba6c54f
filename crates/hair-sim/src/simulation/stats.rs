//! What a frame reports: the stages that ran, their times, and the
//! reproducible statistics of the state.

use crate::solver::MAX_TIMED_EFFECTS;
use crate::volume::GridTimes;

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
    /// Projection effects (strain limit, collisions).
    Projection,
    /// The blow-up checks of every vertex.
    Checks,
    /// The energy sums of the frame's last step.
    Energies,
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
            Self::Projection => "projection",
            Self::Checks => "checks",
            Self::Energies => "energies",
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
    /// Projection effects (strain limit, collisions).
    pub projection_s: f64,
    /// Blow-up checks.
    pub checks_s: f64,
    /// Energy sums.
    pub energies_s: f64,
    /// Volumetric grids: splats, smoothing, sampling, target gradients.
    pub grids_s: f64,
    /// `grids_s` by part.
    pub grid_parts: GridTimes,
    /// `forces_s` by force effect (kind, seconds), in scene order; unused
    /// slots have an empty kind. Measured by the banded solver (the default).
    pub effect_forces: [(&'static str, f64); MAX_TIMED_EFFECTS],
    /// Elapsed time of the whole frame.
    pub wall_s: f64,
}

impl StageTimes {
    /// The force effects' times, skipping unused slots.
    pub fn forces_by_effect(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.effect_forces.iter().copied().filter(|(k, _)| !k.is_empty())
    }
}

impl std::ops::AddAssign<&StageTimes> for StageTimes {
    /// Sums every stage (frames' times into a run's).
    fn add_assign(&mut self, o: &StageTimes) {
        self.forces_s += o.forces_s;
        self.assembly_s += o.assembly_s;
        self.factorisation_s += o.factorisation_s;
        self.solve_s += o.solve_s;
        self.projection_s += o.projection_s;
        self.checks_s += o.checks_s;
        self.energies_s += o.energies_s;
        self.grids_s += o.grids_s;
        self.grid_parts += &o.grid_parts;
        for (a, b) in self.effect_forces.iter_mut().zip(&o.effect_forces) {
            if a.0.is_empty() {
                a.0 = b.0;
            }
            a.1 += b.1;
        }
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
    pub fn wall_clock_values(&self) -> Vec<(String, f64)> {
        let t = &self.times;
        let mut v: Vec<(String, f64)> = [
            ("step_time_s", self.step_time_s),
            ("frame_wall_s", t.wall_s),
            ("forces_s", t.forces_s),
            ("assembly_s", t.assembly_s),
            ("factorisation_s", t.factorisation_s),
            ("solve_s", t.solve_s),
            ("projection_s", t.projection_s),
            ("checks_s", t.checks_s),
            ("energies_s", t.energies_s),
            ("grids_s", t.grids_s),
        ]
        .into_iter()
        .map(|(k, x)| (k.to_owned(), x))
        .collect();
        if t.grids_s > 0.0 {
            v.extend(
                t.grid_parts
                    .parts()
                    .into_iter()
                    .map(|(k, x)| (format!("grids.{k}_s"), x)),
            );
        }
        v.extend(t.forces_by_effect().map(|(k, x)| (format!("forces.{k}_s"), x)));
        v
    }
}
