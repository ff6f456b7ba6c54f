//! The simulation state a run can be stopped and continued from: taken
//! every frame as the rollback point of the frame, and stored in
//! checkpoints ([`crate::checkpoint`]).

use rayon::prelude::*;

use super::Simulation;
use crate::SimError;
use crate::transform::{RigidTransform, V3};
use crate::volume::{TargetSchedule, Volume};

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
    /// Penetration still tolerated per vertex while the collisions effect
    /// pushes a vertex that started inside a collider out gently, metres
    /// (zero without collisions).
    pub allowed_depth: Vec<f64>,
    /// Coarse-to-fine schedule of the density target, if any.
    pub density_target_schedule: Option<TargetSchedule>,
}

impl Simulation {
    /// [`Simulation::state`] into `out`, reusing its buffers.
    pub(super) fn state_into(&self, out: &mut SimState) {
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
        out.allowed_depth.clear();
        out.allowed_depth.resize(self.x.len(), 0.0);
        for e in &self.effects {
            e.save_state(out);
        }
        out.density_target_schedule = self.volume.as_ref().and_then(Volume::schedule);
    }

    /// A snapshot of the state.
    pub fn state(&self) -> SimState {
        let mut s = SimState::default();
        self.state_into(&mut s);
        s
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
        for e in &mut self.effects {
            e.restore_state(state);
        }
        if let Some(v) = self.volume.as_mut() {
            v.set_schedule(state.density_target_schedule);
        }
        self.mirror();
        Ok(())
    }
}
