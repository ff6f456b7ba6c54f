//! Cost per step of each effect next to the springs-only step: switching an
//! effect off must remove its cost, and the volumetric effects (paper
//! sections 5.1 and 5.2) pay for their grids only when listed.

use anyhow::Result;
use hair_core::{Groom, TriangleMesh, Vec3};
use hair_sim::Simulation;
use hair_sim::V3;
use hair_sim::effects::{CollisionsParams, Gravity, Springs, WindParams};
use hair_sim::scene::{ColliderSpec, EffectSpec};
use hair_sim::volume::GridTimes;

use crate::report::{Table, ms, sig};
use crate::scenes::{drag, scene};
use crate::{Effort, with_threads};

/// One row: label and the effects of its scene.
struct Case {
    label: &'static str,
    effects: Vec<EffectSpec>,
}

/// Springs only, then springs plus one effect at a time: gravity, drag,
/// wind, collisions (when there is a mesh) and, with the `volumetric`
/// feature, velocity smoothing and a density target at `cell_m` cells.
fn cases(with_mesh: bool, cell_m: f64) -> Vec<Case> {
    let springs = EffectSpec::new(Springs::default());
    let case = |label, effect: Option<EffectSpec>| Case {
        label,
        effects: std::iter::once(springs.clone()).chain(effect).collect(),
    };
    let wind = WindParams {
        velocity_m_s: V3::new(2.0, 0.0, 0.0),
        turbulence: 0.5,
        ..WindParams::default()
    };
    let mut cases = vec![
        case("springs only", None),
        case("+ gravity", Some(EffectSpec::new(Gravity::default()))),
        case("+ drag", Some(drag(2.0))),
        case("+ wind (turbulent)", Some(EffectSpec::new(wind))),
    ];
    if with_mesh {
        cases.push(case(
            "+ collisions (mesh SDF)",
            Some(EffectSpec::new(CollisionsParams::default())),
        ));
    }
    #[cfg(feature = "volumetric")]
    cases.extend(
        volumetric_cases(cell_m)
            .into_iter()
            .map(|(l, e)| case(l, Some(e))),
    );
    #[cfg(not(feature = "volumetric"))]
    let _ = cell_m;
    cases
}

/// Velocity smoothing and a density target at `cell_m` cells.
#[cfg(feature = "volumetric")]
fn volumetric_cases(cell_m: f64) -> [(&'static str, EffectSpec); 2] {
    use hair_sim::effects::{DensityTarget, Smoothing, TargetSource};
    let smoothing = Smoothing {
        cell_size_m: cell_m,
        rate_per_s: 10.0,
        passes: 1,
        radius_cells: None,
    };
    let target = DensityTarget {
        source: TargetSource {
            groom: Some("<rest groom shifted 1 cm>".into()),
            log: None,
            frame: None,
        },
        strength: 1.0,
        cell_size_m: cell_m,
        coarse_to_fine: false,
        levels: 1,
    };
    [
        ("+ velocity smoothing", EffectSpec::new(smoothing)),
        ("+ density target", EffectSpec::new(target)),
    ]
}

/// What one case measured over its frames.
struct EffectRun {
    /// Wall time of each step's frame, per step, seconds.
    step_s: Vec<f64>,
    /// Grid time per step, averaged over the frames, seconds.
    grids_s: f64,
    /// The grids' parts summed over the frames' `steps` steps.
    grid_parts: GridTimes,
    steps: u32,
    /// The stages that ran.
    stages: Vec<&'static str>,
    /// Largest linear-solve residual.
    residual: f64,
}

/// Runs `case` on 2 threads, 2 steps per frame: one warm-up frame, then
/// `frames` frames. The density target is the rest groom shifted 1 cm
/// along x.
fn run_case(case: &Case, groom: &Groom, mesh: Option<&TriangleMesh>, frames: usize) -> Result<EffectRun> {
    let mut s = scene(case.effects.clone());
    s.solver.substeps = 2;
    let collides = s.effects.iter().any(|e| e.is::<CollisionsParams>());
    let meshes: Vec<TriangleMesh> = match mesh {
        Some(m) if collides => {
            s.colliders = vec![ColliderSpec::Mesh {
                path: "<groom mesh>".into(),
                sdf_resolution: 64,
                exact: false,
                animation: None,
            }];
            vec![m.clone()]
        }
        _ => Vec::new(),
    };
    let goal: Vec<Vec3> = groom
        .positions()
        .iter()
        .map(|p| p + Vec3::new(0.01, 0.0, 0.0))
        .collect();
    with_threads(2, || -> Result<EffectRun> {
        let mut sim = Simulation::new(&s, groom, &meshes)?;
        if sim.has_density_target() {
            sim.set_density_target(&goal)?;
        }
        sim.step_frame()?;
        let mut run = EffectRun {
            step_s: Vec::new(),
            grids_s: 0.0,
            grid_parts: GridTimes::default(),
            steps: 0,
            stages: Vec::new(),
            residual: 0.0,
        };
        for _ in 0..frames {
            let f = sim.step_frame()?;
            run.step_s.push(f.step_time_s);
            run.grids_s += f.times.grids_s / f64::from(f.steps) / frames as f64;
            run.grid_parts += &f.times.grid_parts;
            run.steps += f.steps;
            run.residual = run.residual.max(f.solve_residual.unwrap_or(0.0));
            run.stages = f.stages.iter().map(|s| s.name()).collect();
        }
        Ok(run)
    })?
}

/// The parts of the grids stage that took any time over `steps` steps, per
/// step: `splat 1.2, sampling 3.4`.
pub(super) fn grid_parts(t: &GridTimes, steps: f64) -> String {
    let parts: Vec<String> = t
        .parts()
        .into_iter()
        .filter(|(_, x)| *x > 0.0)
        .map(|(name, x)| format!("{name} {}", ms(x / steps.max(1.0))))
        .collect();
    if parts.is_empty() {
        "-".into()
    } else {
        parts.join(", ")
    }
}

/// Cost per step of each effect next to the springs-only step: the
/// springs-only scene, then springs plus one effect at a time, each timed
/// on 2 threads, banded implicit, 2 steps per frame: the median of the
/// per-step wall time (`FrameStats::step_time_s`) over the frames after a
/// warm-up frame.
pub fn effect_costs(
    groom: &Groom,
    mesh: Option<&TriangleMesh>,
    cell_m: f64,
    effort: Effort,
) -> Result<String> {
    let frames = effort.pick(6, 3, 1);
    let mut table = Table::new(&[
        "effects",
        "stages",
        "ms/step",
        "extra ms/step vs springs only",
        "grids ms/step",
        "grids by part, ms/step",
        "solve residual",
    ]);
    let mut base = None;
    for case in cases(mesh.is_some(), cell_m) {
        let row = match run_case(&case, groom, mesh, frames) {
            Ok(mut run) => {
                run.step_s.sort_by(f64::total_cmp);
                let step = run.step_s[run.step_s.len() / 2];
                let extra = base.map_or_else(|| "-".to_string(), |b: f64| ms(step - b));
                base.get_or_insert(step);
                vec![
                    case.label.into(),
                    run.stages.join(", "),
                    ms(step),
                    extra,
                    ms(run.grids_s),
                    grid_parts(&run.grid_parts, f64::from(run.steps)),
                    format!("{:.1e}", run.residual),
                ]
            }
            Err(e) => vec![case.label.into(), format!("error: {e}")],
        };
        table.row(row);
    }
    Ok(format!(
        "## Cost per step of each effect\n\n`hair_bench::speed` (effect costs): {} strands, {} vertices; springs \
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
    #[cfg(feature = "volumetric")]
    fn effect_costs_has_a_row_per_effect_and_grids_only_where_listed() {
        let groom = hair_core::generate_groom(&hair_core::GroomParams {
            strand_count: 30,
            vertices_per_strand: 8,
            ..hair_core::GroomParams::default()
        })
        .unwrap();
        let mesh = hair_testkit::meshes::closed_sphere(Vec3::zeros(), 0.08, 12, 24);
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
    #[ignore = "benchmark: cargo test --release -p hair-bench --lib effect_costs_on_sintel -- --ignored --nocapture"]
    fn effect_costs_on_sintel() {
        use crate::data::{SINTEL_COLLIDER, SINTEL_GROOM, load_groom, load_mesh};
        let (Some(groom), Some(mesh)) = (load_groom(SINTEL_GROOM), load_mesh(SINTEL_COLLIDER)) else {
            println!("skipped: no real data");
            return;
        };
        println!(
            "{}",
            effect_costs(&groom, Some(&mesh), 0.002, Effort::Full).unwrap()
        );
    }
}
