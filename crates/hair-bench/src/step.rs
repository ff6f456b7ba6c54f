//! Keyhair step throughput (the implicit step of paper section 5), split by
//! stage, callable from the sim criterion bench and `hair bench speed`.

use anyhow::Result;
use hair_core::{Groom, TriangleMesh};
use hair_sim::effects::Drag;
use hair_sim::scene::{ColliderSpec, Integrator, LinearSolver, Scene, SolverSettings};
use hair_sim::{Simulation, SolverKind, StageTimes};

use crate::with_threads;

/// Result of [`measure_step_throughput`].
#[derive(Debug, Clone, PartialEq)]
pub struct Throughput {
    /// Rayon threads used.
    pub threads: usize,
    /// Solver measured.
    pub solver: SolverKind,
    /// Vertices in the groom.
    pub vertices: usize,
    /// Steps measured.
    pub steps: u64,
    /// Vertex-steps per second of wall time, over all measured frames.
    pub vertex_steps_per_s: f64,
    /// Vertex-steps per second of the fastest frame (robust to a shared, loaded machine).
    pub best_vertex_steps_per_s: f64,
    /// Stage times summed over the measured frames (CPU seconds per stage).
    pub times: StageTimes,
}

/// Steps `frames` frames of `scene` on a pool of `threads` threads (after one
/// warm-up frame) and reports vertex-steps per second and the stage split.
pub fn measure_step_throughput(
    scene: &Scene,
    groom: &Groom,
    meshes: &[TriangleMesh],
    threads: usize,
    frames: u64,
) -> Result<Throughput> {
    with_threads(threads, || -> Result<_> {
        let mut sim = Simulation::new(scene, groom, meshes)?;
        sim.step_frame()?;
        let mut times = StageTimes::default();
        let mut steps = 0u64;
        let mut best: f64 = 0.0;
        for _ in 0..frames {
            let s = sim.step_frame()?;
            steps += u64::from(s.steps);
            best = best.max(f64::from(s.steps) * groom.vertex_count() as f64 / s.times.wall_s.max(1e-12));
            times += &s.times;
        }
        Ok(Throughput {
            threads,
            solver: sim.solver_kind(),
            vertices: groom.vertex_count(),
            steps,
            vertex_steps_per_s: (steps as f64 * groom.vertex_count() as f64) / times.wall_s.max(1e-12),
            best_vertex_steps_per_s: best,
            times,
        })
    })?
}

/// The benchmark scene: springs, gravity, drag and collisions against the
/// given colliders, implicit with `solver`, `substeps` steps per 1/24 s frame.
pub fn benchmark_scene(solver: SolverKind, substeps: u32, colliders: Vec<ColliderSpec>) -> Scene {
    let mut scene = Scene::generated(hair_core::GroomParams::default());
    scene.solver = SolverSettings {
        dt_s: 1.0 / 24.0,
        substeps,
        integrator: if solver == SolverKind::Explicit {
            Integrator::Explicit
        } else {
            Integrator::Implicit
        },
        linear_solver: if solver == SolverKind::Sparse {
            LinearSolver::Sparse
        } else {
            LinearSolver::Banded
        },
        energy_guard: false,
    };
    scene.colliders = colliders;
    scene.effects.push(Drag::default().into());
    scene
}
