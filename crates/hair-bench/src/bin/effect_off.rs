//! The springs-only step (springs and gravity, banded implicit, 2 substeps
//! per frame) of the Sintel groom (a generated Sintel-sized groom without
//! ../shared/data), timed: median wall time per step over `frames` frames
//! after one warm-up frame. Prints whether this build has the `volumetric`
//! feature; `benches/effect_off.sh` runs it from builds with and without it
//! back to back and prints the ratio (switching an effect off removes its
//! cost). A binary, not an example: examples build with the
//! dev-dependencies, whose `hair` turns hair-sim's `volumetric` back on.
//!
//! `cargo run -p hair-bench --release --bin effect_off [frames] [threads]`

use hair_bench::data::{SINTEL_GROOM, load_groom};
use hair_sim::effects::{Gravity, Springs};
use hair_sim::scene::{EffectSpec, GroomSpec};
use hair_sim::{Scene, Simulation};
use hair_testkit::strands;

fn main() {
    let mut args = std::env::args().skip(1);
    let frames: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(10);
    let threads: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(0);
    let (groom, name) = match load_groom(SINTEL_GROOM) {
        Some(g) => (g, "Sintel"),
        None => (strands::sintel_like(11_400, 16), "generated Sintel-sized"),
    };
    let mut scene = Scene::generated(hair_core::GroomParams::default());
    scene.groom = GroomSpec {
        path: Some("supplied".into()),
        procedural: None,
        generator: None,
    };
    scene.effects = vec![
        EffectSpec::new(Gravity::default()),
        EffectSpec::new(Springs::default()),
    ];
    scene.solver.substeps = 2;
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("thread pool: {e}");
            std::process::exit(1)
        }
    };
    let result = pool.install(|| -> Result<Vec<f64>, hair_sim::SimError> {
        let mut sim = Simulation::new(&scene, &groom, &[])?;
        sim.step_frame()?;
        let mut t = Vec::with_capacity(frames);
        for _ in 0..frames {
            t.push(sim.step_frame()?.step_time_s);
        }
        Ok(t)
    });
    let mut t = match result {
        Ok(t) if !t.is_empty() => t,
        Ok(_) => return,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(1)
        }
    };
    t.sort_by(f64::total_cmp);
    println!(
        "volumetric={} {name} groom, {} vertices, springs only: median {:.3} ms/step (min {:.3}, {} frames x 2 steps)",
        cfg!(feature = "volumetric"),
        groom.vertex_count(),
        1e3 * t[t.len() / 2],
        1e3 * t[0],
        t.len()
    );
}
