//! The volumetric knobs of `hair bench accuracy`: the density-target grid
//! schedule (final `E`, paper section 5.2, Figure 5) and velocity smoothing
//! against the grid cell size (lock crossings, paper section 5.1, Figure 4).
//!
//! Both use hair-core's two parallel locks (`parallel_locks`), the setting
//! of hair-sim's own Figure 4 and 5 tests.

use std::time::Instant;

use anyhow::Result;
use hair_core::fixtures::{LocksParams, TwoLocks, parallel_locks};
use hair_core::{Groom, Vec3};
use hair_sim::effects::{DensityTarget, Drag, Smoothing, Springs, TargetSource, WindParams};
use hair_sim::interpenetration::close_segment_pairs;
use hair_sim::scene::{EffectSpec, GroomSpec, Integrator, LinearSolver, SolverSettings};
use hair_sim::{Scene, Simulation, V3};

use super::plot::Series;
use super::{Effort, Table, ms, sig};

fn locks(strands_per_lock: usize, vertices: usize, separation_m: f32) -> Result<TwoLocks> {
    Ok(parallel_locks(&LocksParams {
        strands_per_lock,
        vertices,
        length_m: 0.2,
        lock_radius_m: 0.01,
        separation_m,
    })?)
}

/// A scene of `effects` only (implicit, banded, 4 steps per 1/24 s frame);
/// the groom is handed to the simulation directly.
fn scene(effects: Vec<EffectSpec>) -> Scene {
    let mut s = Scene::generated(hair_core::GroomParams::default());
    s.groom = GroomSpec {
        path: Some("<bench locks>".into()),
        procedural: None,
        generator: None,
    };
    s.effects = effects;
    s.solver = SolverSettings {
        dt_s: 1.0 / 24.0,
        substeps: 4,
        integrator: Integrator::Implicit,
        linear_solver: LinearSolver::Banded,
        energy_guard: false,
    };
    s
}

fn springs(bend: f64, twist: f64) -> EffectSpec {
    EffectSpec::new(Springs {
        stretch: 5.0,
        bend,
        twist,
        stretch_damping: 1e-4,
        bend_damping: 1e-4,
        twist_damping: 1e-4,
    })
}

fn drag(rate_per_s: f64) -> EffectSpec {
    EffectSpec::new(Drag { rate_per_s })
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

/// Density-target schedule: final `E` (on the finest, 4 mm grid) after a
/// fixed number of frames, for a single fine grid and coarse-to-fine
/// schedules of 2 to 4 levels.
pub fn density_target(effort: Effort) -> Result<(String, Vec<Series>)> {
    let (per_lock, vertices, wind_frames, frames) =
        effort.pick((12, 12, 24, 72), (12, 12, 24, 48), (12, 12, 24, 48));
    let l = locks(per_lock, vertices, 0.03)?;
    let goal = wind_blown(&l.groom, 4.0, wind_frames)?;
    let cell = 0.004;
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
    let mut points = Vec::new();
    for (coarse_to_fine, levels) in schedules {
        let target = EffectSpec::new(DensityTarget {
            source: TargetSource {
                groom: Some("<wind-blown locks>".into()),
                log: None,
                frame: None,
            },
            strength: 2.0,
            cell_size_m: cell,
            coarse_to_fine,
            levels,
        });
        let mut sim = Simulation::new(
            &scene(vec![springs(0.01, 0.005), drag(20.0), target]),
            &l.groom,
            &[],
        )?;
        sim.set_density_target(&goal)?;
        let e0 = sim.density_target_energy()?.unwrap_or(f64::NAN);
        let clock = Instant::now();
        let mut e = Vec::with_capacity(frames);
        for _ in 0..frames {
            e.push(sim.step_frame()?.density_target_energy.unwrap_or(f64::NAN));
        }
        let t = clock.elapsed().as_secs_f64();
        let last = e.last().copied().unwrap_or(e0);
        let (lowest_frame, lowest) = e
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, e0));
        let name = if coarse_to_fine {
            let coarsest = cell * f64::from(1u32 << (levels - 1)) * 1e3;
            format!("coarse to fine, {levels} levels ({} mm to 4 mm)", sig(coarsest))
        } else {
            "single 4 mm grid".to_string()
        };
        table.row(vec![
            name,
            sig(e0),
            sig(e[frames / 3 - 1]),
            sig(e[2 * frames / 3 - 1]),
            sig(last),
            sig(last / e0),
            format!("{} ({})", sig(lowest / e0), lowest_frame + 1),
            ms(t),
        ]);
        points.push((t, last / e0));
    }
    let text = format!(
        "## Density-target grid schedule\n\nTwo locks of {per_lock} strands x {vertices} vertices pulled toward their \
         own shape after {wind_frames} frames of a 4 m/s wind (springs, drag 20/s, target strength 2), {frames} \
         frames. E = 1/2 sum (Ds - Dt)^2 on the finest (4 mm) grid, as hair-sim reports it, so every row is on \
         the same grid.\n\n{}\n",
        table.to_markdown()
    );
    Ok((
        text,
        vec![Series {
            label: "final E / start".into(),
            points,
        }],
    ))
}

/// Figure 4: two locks driven through each other at 1.5 m/s (tips), with
/// velocity smoothing on grids of several cell sizes and without it;
/// segment pairs closer than 1 mm summed over the frames.
pub fn smoothing_crossings(effort: Effort) -> Result<(String, Vec<Series>)> {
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
    let mut points = Vec::new();
    for cell in cells_mm {
        let mut effects = vec![springs(0.05, 0.02), drag(0.5)];
        if let Some(h) = cell {
            effects.push(EffectSpec::new(Smoothing {
                cell_size_m: h * 1e-3,
                rate_per_s: 30.0,
                passes: 1,
                radius_cells: None,
            }));
        }
        let mut sim = Simulation::new(&scene(effects), &l.groom, &[])?;
        // Lock A along +x, lock B along -x, faster toward the tips.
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
            per_frame.push(close_segment_pairs(
                sim.positions_f64(),
                &l.groom,
                &l.lock_a,
                &l.lock_b,
                1e-3,
            ));
        }
        let t = clock.elapsed().as_secs_f64();
        let total: usize = per_frame.iter().sum();
        table.row(vec![
            cell.map_or("none (no smoothing)".to_string(), sig),
            total.to_string(),
            per_frame.iter().max().copied().unwrap_or(0).to_string(),
            ms(t),
        ]);
        points.push((t, total as f64));
    }
    let text = format!(
        "## Figure 4: lock crossings against the smoothing grid cell\n\nTwo locks of {per_lock} strands x \
         {vertices} vertices, 4 cm apart, driven through each other (tips at 1.5 m/s) for {frames} frames; \
         springs and drag 0.5/s, plus velocity smoothing (rate 30/s, one filter pass) on a grid of the given \
         cell. Crossings: segment pairs, one from each lock, closer than 1 mm after each frame (brute force), \
         summed over the frames. Wall time includes the grids.\n\n{}\n",
        table.to_markdown()
    );
    Ok((
        text,
        vec![Series {
            label: "crossings".into(),
            points,
        }],
    ))
}

/// One row of [`effect_costs`]: label and the effects of its scene.
type CostCase = (&'static str, Vec<EffectSpec>);

/// Cost per step of each effect next to the springs-only step (issue 5,
/// "must reach"): the springs-only scene, then springs plus one effect at a
/// time (gravity, drag, wind, collisions with `mesh` when given, velocity
/// smoothing and a density target at `cell_m` cells), each timed on 2
/// threads, banded implicit, 2 steps per frame: the median of the
/// per-step wall time (`FrameStats::step_time_s`) over the frames after a
/// warm-up frame. The density target is the rest groom shifted 1 cm along x.
pub fn effect_costs(
    groom: &Groom,
    mesh: Option<&hair_core::TriangleMesh>,
    cell_m: f64,
    effort: Effort,
) -> Result<String> {
    use hair_sim::effects::{CollisionsParams, Gravity};
    use hair_sim::scene::ColliderSpec;
    let frames = effort.pick(6, 3, 1);
    let springs = EffectSpec::new(Springs::default());
    let with = |e: EffectSpec| vec![springs.clone(), e];
    let mut cases: Vec<CostCase> = vec![
        ("springs only", vec![springs.clone()]),
        ("+ gravity", with(EffectSpec::new(Gravity::default()))),
        ("+ drag", with(drag(2.0))),
        (
            "+ wind (turbulent)",
            with(EffectSpec::new(WindParams {
                velocity_m_s: V3::new(2.0, 0.0, 0.0),
                turbulence: 0.5,
                ..WindParams::default()
            })),
        ),
    ];
    if mesh.is_some() {
        cases.push((
            "+ collisions (mesh SDF)",
            with(EffectSpec::new(CollisionsParams::default())),
        ));
    }
    cases.push((
        "+ velocity smoothing",
        with(EffectSpec::new(Smoothing {
            cell_size_m: cell_m,
            rate_per_s: 10.0,
            passes: 1,
            radius_cells: None,
        })),
    ));
    cases.push((
        "+ density target",
        with(EffectSpec::new(DensityTarget {
            source: TargetSource {
                groom: Some("<rest groom shifted 1 cm>".into()),
                log: None,
                frame: None,
            },
            strength: 1.0,
            cell_size_m: cell_m,
            coarse_to_fine: false,
            levels: 1,
        })),
    ));
    let goal: Vec<Vec3> = groom
        .positions()
        .iter()
        .map(|p| p + Vec3::new(0.01, 0.0, 0.0))
        .collect();
    let mut table = Table::new(&[
        "effects",
        "stages",
        "ms/step",
        "extra ms/step vs springs only",
        "grids ms/step",
        "solve residual",
    ]);
    let mut base = None;
    for (label, effects) in cases {
        let mut s = scene(effects);
        s.solver.substeps = 2;
        let collides = s.effects.iter().any(|e| e.is::<CollisionsParams>());
        let meshes: Vec<hair_core::TriangleMesh> = match mesh {
            Some(m) if collides => {
                s.colliders = vec![ColliderSpec::Mesh {
                    path: "<groom mesh>".into(),
                    sdf_resolution: 64,
                    exact: false,
                }];
                vec![m.clone()]
            }
            _ => Vec::new(),
        };
        let run = super::with_threads(2, || -> Result<(Vec<f64>, f64, Vec<&'static str>, f64)> {
            let mut sim = Simulation::new(&s, groom, &meshes)?;
            if sim.has_density_target() {
                sim.set_density_target(&goal)?;
            }
            sim.step_frame()?;
            let (mut t, mut grids, mut stages, mut residual) = (Vec::new(), 0.0, Vec::new(), 0.0f64);
            for _ in 0..frames {
                let f = sim.step_frame()?;
                t.push(f.step_time_s);
                grids += f.times.grids_s / f64::from(f.steps);
                residual = residual.max(f.solve_residual.unwrap_or(0.0));
                stages = f.stages.iter().map(|s| s.name()).collect();
            }
            Ok((t, grids / frames as f64, stages, residual))
        })?;
        let row = match run {
            Ok((mut t, grids, stages, residual)) => {
                t.sort_by(f64::total_cmp);
                let step = t[t.len() / 2];
                let extra = base.map_or_else(|| "-".to_string(), |b: f64| ms(step - b));
                base.get_or_insert(step);
                vec![
                    label.into(),
                    stages.join(", "),
                    ms(step),
                    extra,
                    ms(grids),
                    format!("{residual:.1e}"),
                ]
            }
            Err(e) => vec![label.into(), format!("error: {e}")],
        };
        table.row(row);
    }
    Ok(format!(
        "## Cost per step of each effect\n\n`hair_bench::volumetric::effect_costs`: {} strands, {} vertices; springs \
         plus one effect, banded implicit, 2 threads, 2 steps per frame, median step wall time over {frames} \
         frame(s) after a warm-up frame; smoothing and density target at {} mm cells. \"extra\" is the \
         difference to the springs-only row of the same run.\n\n{}\n",
        groom.strand_count(),
        groom.vertex_count(),
        sig(cell_m * 1e3),
        table.to_markdown()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effect_costs_has_a_row_per_effect_and_grids_only_where_listed() {
        let groom = hair_core::generate_groom(&hair_core::GroomParams {
            strand_count: 30,
            vertices_per_strand: 8,
            ..hair_core::GroomParams::default()
        })
        .unwrap();
        let mesh = hair_sim::fixtures::sphere_mesh(V3::new(0.0, 0.0, 0.0), 0.08, 12);
        let md = effect_costs(&groom, Some(&mesh), 0.004, Effort::Smoke).unwrap();
        let rows: Vec<&str> = md
            .lines()
            .filter(|l| l.starts_with("| ") && !l.contains("---"))
            .collect();
        // Header plus springs only, gravity, drag, wind, collisions, smoothing, density target.
        assert_eq!(rows.len(), 8, "{md}");
        assert!(!md.contains("error"), "{md}");
        for r in &rows[1..] {
            let grids = r.contains("velocity_grid") || r.contains("density_grid");
            let volumetric = r.contains("smoothing") || r.contains("density target");
            assert_eq!(grids, volumetric, "{r}");
            assert_eq!(r.contains("solve, projection"), r.contains("(mesh SDF)"), "{r}");
        }
    }

    /// The figures of the report: Sintel at 2 mm cells, with its collider.
    #[test]
    #[ignore = "benchmark: cargo test --release -p hair --lib effect_costs_on_sintel -- --ignored --nocapture"]
    fn effect_costs_on_sintel() {
        let Some(dir) = super::super::find_data_dir() else {
            println!("skipped: no real data");
            return;
        };
        let groom =
            hair_io::load_groom(dir.join("sintel/SintelHairOriginal-sintel_hair.16points.tfx")).unwrap();
        let mesh = hair_io::load_mesh(dir.join("sintel/sintel-collider.obj")).unwrap();
        println!(
            "{}",
            effect_costs(&groom, Some(&mesh), 0.002, Effort::Full).unwrap()
        );
    }
}
