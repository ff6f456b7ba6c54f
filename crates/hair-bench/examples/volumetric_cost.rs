//! Cost per step of the volumetric effects (paper sections 5.1 and 5.2)
//! next to the springs-only step: the real Sintel groom (every `EVERY`-th strand,
//! default 1) when ../shared/data is present, else a generated groom.
//!
//! `cargo run -p hair-bench --release --example volumetric_cost [every] [cell_m]`

use std::time::Instant;

use hair_bench::data::{SINTEL_GROOM, load_groom};
use hair_core::{Groom, Vec3};
use hair_sim::effects::{DensityTarget, Smoothing, Springs, TargetSource};
use hair_sim::scene::{EffectSpec, GroomSpec};
use hair_sim::{Scene, Simulation};

fn groom(every: usize) -> (Groom, &'static str) {
    if let Some(g) = load_groom(SINTEL_GROOM) {
        return (
            g.select_strands((0..g.strand_count()).step_by(every.max(1))),
            "Sintel",
        );
    }
    let p = hair_core::GroomParams::default();
    match hair_core::generate_groom(&p) {
        Ok(g) => (g, "generated"),
        Err(e) => {
            eprintln!("no groom: {e}");
            std::process::exit(1)
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let every = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let cell = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0.002);
    let (g, name) = groom(every);
    println!(
        "{name} groom: {} strands, {} vertices, cell {cell} m",
        g.strand_count(),
        g.vertex_count()
    );
    let springs = EffectSpec::new(Springs::default());
    let smoothing = EffectSpec::new(Smoothing {
        cell_size_m: cell,
        rate_per_s: 10.0,
        passes: 1,
        radius_cells: None,
    });
    let target = EffectSpec::new(DensityTarget {
        source: TargetSource {
            groom: Some("self".into()),
            log: None,
            frame: None,
        },
        strength: 1.0,
        cell_size_m: cell,
        coarse_to_fine: false,
        levels: 1,
    });
    let cases = [
        ("springs only", vec![springs.clone()]),
        ("springs + smoothing", vec![springs.clone(), smoothing.clone()]),
        ("springs + density_target", vec![springs.clone(), target.clone()]),
        ("springs + both", vec![springs, smoothing, target]),
    ];
    for (label, effects) in cases {
        let mut scene = Scene::generated(hair_core::GroomParams::default());
        scene.groom = GroomSpec {
            path: Some("supplied".into()),
            procedural: None,
            generator: None,
        };
        scene.effects = effects;
        scene.solver.substeps = 2;
        let mut sim = match Simulation::new(&scene, &g, &[]) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{label}: {e}");
                continue;
            }
        };
        if sim.has_density_target() {
            // The rest shape, shifted by 1 cm: a non-trivial target.
            let goal: Vec<Vec3> = g
                .positions()
                .iter()
                .map(|p| p + Vec3::new(0.01, 0.0, 0.0))
                .collect();
            if let Err(e) = sim.set_density_target(&goal) {
                eprintln!("{label}: {e}");
                continue;
            }
        }
        let frames = 3;
        let t = Instant::now();
        let mut grids_s = 0.0;
        for _ in 0..frames {
            match sim.step_frame() {
                Ok(f) => grids_s += f.times.grids_s,
                Err(e) => {
                    eprintln!("{label}: {e}");
                    break;
                }
            }
        }
        let steps = f64::from(frames * scene.solver.substeps);
        println!(
            "{label:26} {:8.2} ms/step wall, grids {:7.2} ms/step, counters {:?}",
            1e3 * t.elapsed().as_secs_f64() / steps,
            1e3 * grids_s / steps,
            sim.grid_counters()
        );
    }
}
