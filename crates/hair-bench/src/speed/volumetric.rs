//! What the paper's volumetric effects cost on a real groom: the step of
//! `scenes/sintel_volumetric.toml` (gravity, springs, drag, turbulent wind,
//! strain limit, mesh collisions, velocity smoothing at 1 cm with 2 passes,
//! a density target at 1 cm coarse to fine over 2 levels toward the groom's
//! own shape) next to the step of `scenes/sintel.toml` (the same without
//! wind, smoothing and target), on 1 and 2 threads in one run, with the
//! grids stage by part and, for scale, one density-and-momentum splat of
//! the same groom at the same cell.

use anyhow::Result;
use hair_core::{Groom, TriangleMesh, Vec3};
use hair_grid::{GridGeometry, SparseGrid, Splatter, VelocityGrid};
use hair_sim::effects::{
    CollisionsParams, DensityTarget, Gravity, Smoothing, Springs, StrainLimit, TargetSource, WindParams,
};
use hair_sim::scene::{ColliderSpec, EffectSpec};
use hair_sim::{Simulation, StageTimes, V3};

use super::Subject;
use super::effects::grid_parts;
use crate::report::{Table, ms};
use crate::scenes::{drag, scene};
use crate::{Effort, best_of, with_threads};

/// The cell of the smoothing and of the target's finest level, metres.
const CELL_M: f64 = 0.01;

/// The effects of `scenes/sintel.toml`, and with `volumetric` those of
/// `scenes/sintel_volumetric.toml`.
fn effects(volumetric: bool) -> Vec<EffectSpec> {
    let mut e = vec![
        EffectSpec::new(Gravity::default()),
        EffectSpec::new(Springs::default()),
        drag(1.0),
    ];
    if volumetric {
        e.push(EffectSpec::new(WindParams {
            velocity_m_s: V3::new(1.5, 0.0, 0.5),
            turbulence: 0.5,
            ..WindParams::default()
        }));
    }
    e.push(EffectSpec::new(StrainLimit::default()));
    e.push(EffectSpec::new(CollisionsParams::default()));
    if volumetric {
        e.push(EffectSpec::new(Smoothing {
            cell_size_m: CELL_M,
            rate_per_s: 10.0,
            passes: 2,
            radius_cells: None,
        }));
        e.push(EffectSpec::new(DensityTarget {
            source: TargetSource {
                groom: Some("<the groom itself>".into()),
                log: None,
                frame: None,
            },
            strength: 0.5,
            cell_size_m: CELL_M,
            coarse_to_fine: true,
            levels: 2,
        }));
    }
    e
}

/// Seconds per step (median over the frames after a warm-up frame) and the
/// summed stage times.
fn run(
    groom: &Groom,
    mesh: &TriangleMesh,
    substeps: u32,
    volumetric: bool,
    threads: usize,
    frames: usize,
) -> Result<(f64, StageTimes)> {
    let mut s = scene(effects(volumetric));
    s.solver.substeps = substeps;
    s.colliders = vec![ColliderSpec::Mesh {
        path: "<the groom's mesh>".into(),
        sdf_resolution: 64,
        exact: false,
        animation: None,
    }];
    with_threads(threads, || -> Result<_> {
        let mut sim = Simulation::new(&s, groom, std::slice::from_ref(mesh))?;
        if sim.has_density_target() {
            sim.set_density_target(groom.positions())?;
        }
        sim.step_frame()?;
        let mut steps = Vec::new();
        let mut times = StageTimes::default();
        for _ in 0..frames {
            let f = sim.step_frame()?;
            steps.push(f.step_time_s);
            times += &f.times;
        }
        steps.sort_by(f64::total_cmp);
        Ok((steps[steps.len() / 2], times))
    })?
}

/// One density-and-momentum splat of `groom` at [`CELL_M`] on `threads`
/// threads, seconds (best of a few).
fn splat_s(groom: &Groom, threads: usize) -> Result<f64> {
    let g = GridGeometry::new(Vec3::zeros(), CELL_M as f32)?;
    let x = groom.positions();
    let v = vec![Vec3::new(0.1, 0.0, 0.0); x.len()];
    let mut grid = VelocityGrid::new(SparseGrid::new(g));
    let mut splatter = Splatter::new();
    let (best, ()) = with_threads(threads, || {
        best_of(5, || Ok(grid.splat_with(&mut splatter, x, &v)?))
    })??;
    Ok(best)
}

/// The "All volumetric effects" section.
pub fn volumetric_cost(subjects: &[Subject], effort: Effort) -> Result<String> {
    let mut md = String::from("## All volumetric effects against springs only\n\n");
    let Some(s) = subjects.iter().find(|s| s.name == "Sintel") else {
        return Ok(md);
    };
    let Some(mesh) = s.mesh.as_ref() else {
        md += "skipped: no real data (the Sintel groom and collider are needed).\n\n";
        return Ok(md);
    };
    let frames = effort.pick(6, 1, 1);
    md += &format!(
        "{} ({} vertices), {} steps per frame, median step over {frames} frame(s) after a warm-up frame: \
         `scenes/sintel.toml`'s effects against `scenes/sintel_volumetric.toml`'s (turbulent wind, \
         smoothing at 1 cm with 2 passes, a density target at 1 cm coarse to fine over 2 levels). \
         \"splat\" is one density-and-momentum splat of the groom at 1 cm; grid parts are per step.\n\n",
        s.source,
        s.groom.vertex_count(),
        s.substeps
    );
    let mut t = Table::new(&[
        "threads",
        "springs-only ms/step",
        "all effects ms/step",
        "ratio",
        "all effects M vertex-steps/s",
        "grids ms/step",
        "splat ms",
        "grids / splat",
        "grids by part, ms/step",
        "wind ms/step (CPU)",
    ]);
    for threads in [1, 2] {
        let (base, _) = run(&s.groom, mesh, s.substeps, false, threads, frames)?;
        let (all, times) = run(&s.groom, mesh, s.substeps, true, threads, frames)?;
        let steps = (frames as u32 * s.substeps) as f64;
        let grids = times.grids_s / steps;
        let splat = splat_s(&s.groom, threads)?;
        let wind = times
            .forces_by_effect()
            .find(|(k, _)| *k == "wind")
            .map_or(0.0, |(_, x)| x / steps);
        t.row(vec![
            threads.to_string(),
            ms(base),
            ms(all),
            format!("{:.2}x", all / base),
            format!("{:.2}", s.groom.vertex_count() as f64 / all / 1e6),
            ms(grids),
            ms(splat),
            format!("{:.1}x", grids / splat),
            grid_parts(&times.grid_parts, steps),
            ms(wind),
        ]);
    }
    md += &t.to_markdown();
    md += "\n";
    Ok(md)
}
