//! The volumetric knobs: the density-target grid schedule (final `E`,
//! paper section 5.2, Figure 5) and velocity smoothing against the grid cell
//! size (lock crossings, section 5.1, Figure 4).
//!
//! Both use hair-core's two parallel locks (`parallel_locks`), the setting
//! of hair-sim's own Figure 4 and 5 tests.

use std::time::Instant;

use anyhow::Result;
use hair_core::{Groom, Vec3};
use hair_sim::effects::{DensityTarget, Smoothing, TargetSource, WindParams};
use hair_sim::interpenetration::close_segment_pairs;
use hair_sim::scene::EffectSpec;
use hair_sim::{Simulation, V3};
use hair_testkit::strands::{LocksParams, TwoLocks, parallel_locks};

use super::Section;
use crate::Effort;
use crate::plot::{Figure, Series};
use crate::report::{Table, ms, sig};
use crate::scenes::{drag, scene, springs};

fn locks(strands_per_lock: usize, vertices: usize, separation_m: f32) -> Result<TwoLocks> {
    Ok(parallel_locks(&LocksParams {
        strands_per_lock,
        vertices,
        length_m: 0.2,
        lock_radius_m: 0.01,
        separation_m,
    })?)
}

/// The locks after `frames` frames of a steady wind of `speed` m/s along x:
/// the target shape of the density-target knob.
fn wind_blown(groom: &Groom, speed: f64, frames: usize) -> Result<Vec<Vec3>> {
    let wind = EffectSpec::new(WindParams {
        velocity_m_s: V3::new(speed, 0.0, 0.0),
        turbulence: 0.0,
        rate_per_s: 5.0,
        ..WindParams::default()
    });
    let mut sim = Simulation::new(&scene(vec![springs(0.01, 0.005), wind]), groom, &[])?;
    for _ in 0..frames {
        sim.step_frame()?;
    }
    Ok(sim.positions().to_vec())
}

/// One schedule of the density target: `levels` grids from coarse to fine
/// (or the single finest grid).
#[derive(Debug, Clone, Copy)]
struct Schedule {
    coarse_to_fine: bool,
    levels: usize,
}

/// `E` over one schedule's run.
struct TargetRun {
    /// `E` before the first frame.
    start: f64,
    /// `E` after each frame.
    per_frame: Vec<f64>,
    wall_s: f64,
}

/// The finest grid cell of the schedules, metres.
const TARGET_CELL_M: f64 = 0.004;

/// Pulls `groom` toward `goal` under `schedule` for `frames` frames.
fn run_schedule(groom: &Groom, goal: &[Vec3], schedule: Schedule, frames: usize) -> Result<TargetRun> {
    let target = EffectSpec::new(DensityTarget {
        source: TargetSource {
            groom: Some("<wind-blown locks>".into()),
            log: None,
            frame: None,
        },
        strength: 2.0,
        cell_size_m: TARGET_CELL_M,
        coarse_to_fine: schedule.coarse_to_fine,
        levels: schedule.levels,
    });
    let effects = vec![springs(0.01, 0.005), drag(20.0), target];
    let mut sim = Simulation::new(&scene(effects), groom, &[])?;
    sim.set_density_target(goal)?;
    let start = sim.density_target_energy()?.unwrap_or(f64::NAN);
    let clock = Instant::now();
    let mut per_frame = Vec::with_capacity(frames);
    for _ in 0..frames {
        per_frame.push(sim.step_frame()?.density_target_energy.unwrap_or(f64::NAN));
    }
    Ok(TargetRun {
        start,
        per_frame,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}

/// The table row of `schedule`'s run.
fn schedule_row(schedule: Schedule, run: &TargetRun) -> Vec<String> {
    let (e0, e) = (run.start, &run.per_frame);
    let frames = e.len();
    let last = e.last().copied().unwrap_or(e0);
    let (lowest_frame, lowest) = e
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap_or((0, e0));
    let name = if schedule.coarse_to_fine {
        let coarsest = TARGET_CELL_M * f64::from(1u32 << (schedule.levels - 1)) * 1e3;
        format!(
            "coarse to fine, {} levels ({} mm to 4 mm)",
            schedule.levels,
            sig(coarsest)
        )
    } else {
        "single 4 mm grid".to_string()
    };
    vec![
        name,
        sig(e0),
        sig(e[frames / 3 - 1]),
        sig(e[2 * frames / 3 - 1]),
        sig(last),
        sig(last / e0),
        format!("{} ({})", sig(lowest / e0), lowest_frame + 1),
        ms(run.wall_s),
    ]
}

/// Density-target schedule: final `E` (on the finest, 4 mm grid) after a
/// fixed number of frames, for a single fine grid and coarse-to-fine
/// schedules of 2 to 4 levels.
pub fn density_target(effort: Effort) -> Result<Section> {
    let (per_lock, vertices, wind_frames, frames) =
        effort.pick((12, 12, 24, 72), (12, 12, 24, 48), (12, 12, 24, 48));
    let l = locks(per_lock, vertices, 0.03)?;
    let goal = wind_blown(&l.groom, 4.0, wind_frames)?;
    let schedules: Vec<(bool, usize)> = effort.pick(
        vec![(false, 1), (true, 2), (true, 3), (true, 4)],
        vec![(false, 1), (true, 2), (true, 4)],
        vec![(false, 1), (true, 3)],
    );
    let mut table = Table::new(&[
        "schedule",
        "E at start",
        "E at 1/3",
        "E at 2/3",
        "final E",
        "final E / start",
        "lowest E / start (frame)",
        "wall time (ms)",
    ]);
    let (mut points, mut labels) = (Vec::new(), Vec::new());
    for (coarse_to_fine, levels) in schedules {
        let schedule = Schedule {
            coarse_to_fine,
            levels,
        };
        let run = run_schedule(&l.groom, &goal, schedule, frames)?;
        table.row(schedule_row(schedule, &run));
        let last = run.per_frame.last().copied().unwrap_or(run.start);
        points.push((run.wall_s, last / run.start));
        labels.push(if coarse_to_fine {
            format!("{levels} levels")
        } else {
            "1 level".to_string()
        });
    }
    let markdown = format!(
        "## Density-target grid schedule\n\nTwo locks of {per_lock} strands x {vertices} vertices pulled toward their \
         own shape after {wind_frames} frames of a 4 m/s wind (springs, drag 20/s, target strength 2), {frames} \
         frames. E = 1/2 sum (Ds - Dt)^2 on the finest (4 mm) grid, as hair-sim reports it, so every row is on \
         the same grid.\n\n{}\n",
        table.to_markdown()
    );
    Ok(Section {
        markdown,
        figures: vec![Figure::new(
            "density_target",
            "Density target: final E vs time",
            "simulation wall time, s",
            "final E / start",
            vec![Series::new("final E / start", points).labelled(labels)],
        )],
    })
}

/// Crossings of one Figure 4 run.
struct CrossingRun {
    per_frame: Vec<usize>,
    wall_s: f64,
}

/// Drives lock A along +x and lock B along -x (tips at 1.5 m/s) through
/// each other for `frames` frames, with velocity smoothing at `cell_mm`
/// (none: without), counting segment pairs closer than 1 mm per frame.
fn run_crossing(l: &TwoLocks, cell_mm: Option<f64>, frames: usize) -> Result<CrossingRun> {
    let mut effects = vec![springs(0.05, 0.02), drag(0.5)];
    if let Some(h) = cell_mm {
        effects.push(EffectSpec::new(Smoothing {
            cell_size_m: h * 1e-3,
            rate_per_s: 30.0,
            passes: 1,
            radius_cells: None,
        }));
    }
    let mut sim = Simulation::new(&scene(effects), &l.groom, &[])?;
    // Faster toward the tips, so the locks shear through each other.
    let mut st = sim.state();
    for s in 0..l.groom.strand_count() {
        let r = l.groom.strand_range(s);
        let sign = if l.lock_a.contains(&s) { 1.0 } else { -1.0 };
        let n = r.len();
        for (k, i) in r.enumerate() {
            if !sim.model().pinned[i] {
                st.velocities[i] = V3::x() * (sign * 1.5 * k as f64 / (n - 1) as f64);
            }
        }
    }
    sim.restore(&st)?;
    let clock = Instant::now();
    let mut per_frame = Vec::new();
    for _ in 0..frames {
        sim.step_frame()?;
        let close = close_segment_pairs(sim.positions_f64(), &l.groom, &l.lock_a, &l.lock_b, 1e-3);
        per_frame.push(close);
    }
    Ok(CrossingRun {
        per_frame,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}

/// Figure 4: two locks driven through each other at 1.5 m/s (tips), with
/// velocity smoothing on grids of several cell sizes and without it;
/// segment pairs closer than 1 mm summed over the frames.
pub fn smoothing_crossings(effort: Effort) -> Result<Section> {
    let (per_lock, vertices, frames) = effort.pick((24, 12, 12), (24, 12, 12), (24, 12, 12));
    let l = locks(per_lock, vertices, 0.04)?;
    let cells_mm: Vec<Option<f64>> = effort.pick(
        vec![None, Some(40.0), Some(20.0), Some(10.0), Some(5.0), Some(2.5)],
        vec![None, Some(20.0), Some(10.0), Some(5.0)],
        vec![None, Some(10.0)],
    );
    let mut table = Table::new(&[
        "smoothing cell (mm)",
        "crossings (sum over frames)",
        "largest per frame",
        "wall time (ms)",
    ]);
    // The run without smoothing is a series of its own: not a point of
    // the cell sweep.
    let mut smoothed = Series::new("smoothing (grid cell)", Vec::new());
    let mut without = Series::new("no smoothing", Vec::new());
    for cell in cells_mm {
        let run = run_crossing(&l, cell, frames)?;
        let total: usize = run.per_frame.iter().sum();
        table.row(vec![
            cell.map_or("none (no smoothing)".to_string(), sig),
            total.to_string(),
            run.per_frame.iter().max().copied().unwrap_or(0).to_string(),
            ms(run.wall_s),
        ]);
        let point = (run.wall_s, total as f64);
        match cell {
            Some(h) => {
                smoothed.points.push(point);
                smoothed.point_labels.push(format!("{h} mm"));
            }
            None => without.points.push(point),
        }
    }
    let markdown = format!(
        "## Figure 4: lock crossings against the smoothing grid cell\n\nTwo locks of {per_lock} strands x \
         {vertices} vertices, 4 cm apart, driven through each other (tips at 1.5 m/s) for {frames} frames; \
         springs and drag 0.5/s, plus velocity smoothing (rate 30/s, one filter pass) on a grid of the given \
         cell. Crossings: segment pairs, one from each lock, closer than 1 mm after each frame (brute force), \
         summed over the frames. Wall time includes the grids.\n\n{}\n",
        table.to_markdown()
    );
    Ok(Section {
        markdown,
        figures: vec![Figure::new(
            "figure4_crossings",
            "Figure 4: lock crossings vs time",
            "simulation wall time, s",
            "crossings (sum over frames)",
            vec![smoothed, without],
        )],
    })
}
