//! The Sintel scene (`scenes/sintel.toml`) in up to four variants, with and
//! without `[solver] energy_guard` and with and without a turbulent wind
//! (demo.toml's: 1.5 m/s, turbulence 0.5, inserted before the strain limit),
//! stepped frame by frame in turn on one pool, so that the ratios between
//! variants come from the same run on a shared, noisy machine. Prints each
//! variant's stage CPU times summed over the frames after one warm-up frame,
//! and their ratios to the first variant; with one thread, also the
//! worker's CPU time (on-CPU only, so less sensitive to other processes).
//!
//! `cargo run -p hair-bench --release --example guard_profile -- [frames] [threads] [variants...]`
//! with variants among `base guard wind guardwind` (default: all four);
//! a name with `still` keeps the head at its first keyframe (every strand
//! undriven: the energy guard's bound and Newton iterations act).

use hair_bench::data::workspace_dir;
use hair_sim::effects::{StrainLimit, WindParams};
use hair_sim::scene::EffectSpec;
use hair_sim::{Scene, Simulation, StageTimes, V3};

fn main() {
    let mut args = std::env::args().skip(1);
    let frames: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(8);
    let threads: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let mut variants: Vec<String> = args.collect();
    if variants.is_empty() {
        variants = ["base", "guard", "wind", "guardwind"].map(String::from).to_vec();
    }
    let scene_path = workspace_dir().join("scenes/sintel.toml");
    let text = std::fs::read_to_string(&scene_path).expect("scenes/sintel.toml");
    let base = Scene::from_toml_str(&text, &scene_path.display().to_string()).expect("scene");
    let dir = scene_path.parent().expect("scenes/");
    let groom =
        hair_io::load_groom(dir.join(base.groom.path.as_deref().expect("groom path"))).expect("groom");
    let meshes: Vec<_> = base
        .mesh_paths()
        .into_iter()
        .map(|p| hair_io::load_mesh(dir.join(p)).expect("mesh"))
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut sims: Vec<(String, Simulation, StageTimes)> = variants
            .iter()
            .map(|name| {
                let mut scene = base.clone();
                scene.solver.energy_guard = name.contains("guard");
                if name.contains("still") {
                    scene.head.keyframes.truncate(1);
                }
                if name.contains("wind") {
                    let at = scene
                        .effects
                        .iter()
                        .position(|e| e.is::<StrainLimit>())
                        .unwrap_or(scene.effects.len());
                    let wind = WindParams {
                        velocity_m_s: V3::new(1.5, 0.0, 0.5),
                        turbulence: 0.5,
                        ..WindParams::default()
                    };
                    scene.effects.insert(at, EffectSpec::new(wind));
                }
                let mut sim = Simulation::new(&scene, &groom, &meshes).expect("simulation");
                sim.step_frame().expect("warm-up frame");
                (name.clone(), sim, StageTimes::default())
            })
            .collect();
        let mut cpu = vec![0.0; sims.len()];
        for _ in 0..frames {
            for ((_, sim, t), cpu) in sims.iter_mut().zip(&mut cpu) {
                let c0 = thread_cpu_s();
                let s = sim.step_frame().expect("frame");
                *cpu += thread_cpu_s() - c0;
                *t += &s.times;
            }
        }
        println!("{frames} frames, {threads} thread(s), CPU s summed over the frames (ratio to {})", sims[0].0);
        let w0 = sims[0].2.wall_s;
        for ((name, _, t), c) in sims.iter().zip(&cpu) {
            println!(
                "{name:>10}: cpu {c:.3} ({:.3}x)  wall {:.3} ({:.3}x)  forces {:.3}  assembly {:.3}  factor {:.3}  solve {:.3}  projection {:.3}",
                c / cpu[0],
                t.wall_s,
                t.wall_s / w0,
                t.forces_s,
                t.assembly_s,
                t.factorisation_s,
                t.solve_s,
                t.projection_s
            );
        }
    });
}

/// CPU time of the calling thread, seconds (`/proc/thread-self/schedstat`:
/// time on a CPU, so another process's load does not count; with one
/// worker thread the whole step runs on it). 0 where it cannot be read.
fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |ns| ns * 1e-9)
}
