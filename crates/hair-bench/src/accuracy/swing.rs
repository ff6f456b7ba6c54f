//! The swinging groom of the time-step, integrator and solver knobs: a
//! generated groom whose head swings 6 cm sideways and back, simulated
//! (paper section 5) at a chosen step, integrator and linear solver, and
//! the extrapolated reference its runs are scored against.

use std::time::Instant;

use anyhow::{Context, Result};
use hair_sim::{Scene, SimError, Simulation, V3};

use crate::Effort;
use crate::report::sig;

/// The scene of the time-step knobs: a generated groom whose head swings
/// 6 cm sideways and back, under gravity, springs and drag (no collider, so
/// the trajectory is smooth and convergence is visible).
pub struct SwingScene {
    /// Strands of the generated groom.
    pub strands: usize,
    /// Vertices per strand.
    pub vertices: usize,
    /// Frames of 1/24 s simulated.
    pub frames: u64,
    /// Substeps of the finer of the two reference runs (the other has half).
    pub reference_substeps: u32,
    /// The implicit sweep, substeps per frame.
    pub implicit_substeps: Vec<u32>,
    /// The explicit sweep, doubling until the first stable setting.
    pub explicit_substeps: Vec<u32>,
}

/// How the swing scene's time is cut: frames of `1 / (24 frames_per_24th)`
/// s, each of `substeps` steps (the step is `1 / (24 frames_per_24th
/// substeps)` s).
#[derive(Debug, Clone, Copy)]
pub struct Split {
    /// Frames per 1/24 s.
    pub frames_per_24th: u32,
    /// Steps per frame.
    pub substeps: u32,
}

/// One run of the swing scene.
#[derive(Debug, Clone)]
pub struct SimRun {
    /// Steps per 1/24 s.
    pub substeps: u32,
    /// Final positions (f64 state, not the f32 log).
    pub positions: Vec<V3>,
    /// Wall time of the frames, seconds.
    pub wall_s: f64,
    /// Steps completed.
    pub steps: u64,
    /// Vertices of the groom.
    pub vertices: usize,
    /// The error that stopped the run (a blow-up), if any.
    pub outcome: Option<String>,
}

impl SwingScene {
    /// The scene's size and step sweeps at `effort`.
    pub fn for_effort(effort: Effort) -> Self {
        Self {
            strands: effort.pick(100, 20, 10),
            vertices: effort.pick(16, 16, 10),
            frames: effort.pick(12, 6, 6),
            reference_substeps: effort.pick(4096, 1024, 128),
            implicit_substeps: effort.pick(
                (0..=9).map(|k| 1 << k).collect(),
                (0..=8).map(|k| 1 << k).collect(),
                vec![2, 4, 8],
            ),
            // Doubling from 8 until the first stable one.
            explicit_substeps: effort.pick(
                (3..=17).map(|k| 1 << k).collect(),
                (3..=14).map(|k| 1 << k).collect(),
                vec![8, 32, 128],
            ),
        }
    }

    /// The scene file of one run.
    fn toml(&self, split: Split, integrator: &str, linear_solver: &str) -> String {
        format!(
            r#"frames = {frames}
effects = [{{ kind = "gravity" }}, {{ kind = "springs" }}, {{ kind = "drag" }}]
[groom.generator]
seed = 3
strand_count = {strands}
vertices_per_strand = {vertices}
[solver]
dt_s = {dt:?}
substeps = {substeps}
integrator = "{integrator}"
linear_solver = "{linear_solver}"
[head]
keyframes = [{{ time_s = 0.0 }}, {{ time_s = 0.25, translation = [0.06, 0.0, 0.0] }}, {{ time_s = 0.5 }}]
"#,
            frames = self.frames * u64::from(split.frames_per_24th),
            dt = 1.0 / 24.0 / f64::from(split.frames_per_24th),
            substeps = split.substeps,
            strands = self.strands,
            vertices = self.vertices,
        )
    }

    /// One run with `substeps` steps per 1/24 s frame.
    pub fn run(&self, substeps: u32, integrator: &str, linear_solver: &str) -> Result<SimRun> {
        self.run_split(
            Split {
                frames_per_24th: 1,
                substeps,
            },
            integrator,
            linear_solver,
        )
    }

    /// One run with the frame and step split of `split` (same end time).
    pub fn run_split(&self, split: Split, integrator: &str, linear_solver: &str) -> Result<SimRun> {
        let scene = Scene::from_toml_str(
            &self.toml(split, integrator, linear_solver),
            "<bench swing scene>",
        )?;
        let groom = scene
            .generate_groom()
            .context("the swing scene has no generator")??;
        let mut sim = Simulation::new(&scene, &groom, &[])?;
        let (mut steps, mut outcome) = (0u64, None);
        let clock = Instant::now();
        for _ in 0..self.frames * u64::from(split.frames_per_24th) {
            match sim.step_frame() {
                Ok(s) => steps += u64::from(s.steps),
                Err(e @ SimError::BlowUp { .. }) => {
                    outcome = Some(e.to_string());
                    break;
                }
                Err(e) => return Err(e.into()),
            }
        }
        let wall_s = clock.elapsed().as_secs_f64();
        Ok(SimRun {
            substeps: split.substeps * split.frames_per_24th,
            positions: sim.positions_f64().to_vec(),
            wall_s,
            steps,
            vertices: groom.vertex_count(),
            outcome,
        })
    }

    /// The reference: Richardson extrapolation `2 x(N) - x(N/2)` of two
    /// fine runs (backward Euler is first order, so this cancels the
    /// reference's own O(h) error), with the RMS gap between the two runs.
    pub fn reference(&self) -> Result<Reference> {
        let n = self.reference_substeps;
        let fine = self.run(n, "implicit", "banded")?;
        let half = self.run(n / 2, "implicit", "banded")?;
        for r in [&fine, &half] {
            if let Some(e) = &r.outcome {
                anyhow::bail!("the reference run ({} substeps) failed: {e}", r.substeps);
            }
        }
        let (gap, _) = position_error(&fine.positions, &half.positions);
        let positions = fine
            .positions
            .iter()
            .zip(&half.positions)
            .map(|(a, b)| 2.0 * a - b)
            .collect();
        Ok(Reference {
            wall_s: fine.wall_s + half.wall_s,
            positions,
            gap_m: gap,
        })
    }

    /// The scene in words, for the report.
    pub fn describe(&self) -> String {
        format!(
            "a generated groom of {} strands x {} vertices whose head swings 6 cm sideways and back over 0.5 s \
             (gravity, springs, drag, no collider), {} frames of 1/24 s (positions compared at t = {} s)",
            self.strands,
            self.vertices,
            self.frames,
            sig(self.frames as f64 / 24.0)
        )
    }
}

/// The extrapolated reference of the time-step knobs.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Extrapolated final positions.
    pub positions: Vec<V3>,
    /// Wall time of both runs, seconds.
    pub wall_s: f64,
    /// RMS distance between the two runs (about the finer run's own error), metres.
    pub gap_m: f64,
}

/// Wall microseconds per completed step (`-` when no frame completed).
pub fn us_per_step(run: &SimRun) -> String {
    if run.steps == 0 {
        "-".into()
    } else {
        sig(run.wall_s * 1e6 / run.steps as f64)
    }
}

/// RMS and largest distance between two position sets, metres.
pub fn position_error(a: &[V3], b: &[V3]) -> (f64, f64) {
    let (mut sum, mut max) = (0.0, 0.0f64);
    for (p, q) in a.iter().zip(b) {
        let d = (p - q).norm();
        sum += d * d;
        max = max.max(d);
    }
    ((sum / a.len().max(1) as f64).sqrt(), max)
}

/// A run with its RMS error against the reference, metres.
#[derive(Debug, Clone)]
pub struct Scored {
    /// The run.
    pub run: SimRun,
    /// RMS distance of its final positions from the reference's.
    pub rms_m: f64,
}

impl Scored {
    /// Runs `substeps` with `integrator` and `linear_solver` and scores it.
    pub fn run(
        scene: &SwingScene,
        reference: &Reference,
        substeps: u32,
        integrator: &str,
        linear_solver: &str,
    ) -> Result<Self> {
        let run = scene.run(substeps, integrator, linear_solver)?;
        let (rms_m, _) = position_error(&run.positions, &reference.positions);
        Ok(Self { run, rms_m })
    }

    /// Whether the run finished (no blow-up).
    pub fn ok(&self) -> bool {
        self.run.outcome.is_none()
    }
}

/// `n=<substeps>` labels of runs.
pub fn substep_labels<'a>(runs: impl IntoIterator<Item = &'a SimRun>) -> Vec<String> {
    runs.into_iter().map(|r| format!("n={}", r.substeps)).collect()
}
