//! Runs the Sintel-sized benchmark scene for a few frames on one thread, for
//! profiling: `perf record cargo run --release -p hair-bench --example step_profile`.
use hair_bench::step::benchmark_scene;
use hair_core::Vec3;
use hair_sim::scene::ColliderSpec;
use hair_sim::{Simulation, SolverKind};
use hair_testkit::{meshes, strands};

fn main() {
    let groom = strands::sintel_like(11_400, 16);
    let mesh = meshes::closed_sphere(Vec3::new(0.0, 1.5, 0.0), 0.09, 24, 48);
    let colliders = vec![ColliderSpec::Mesh {
        path: "sphere".into(),
        sdf_resolution: 32,
        exact: false,
        animation: None,
    }];
    let scene = benchmark_scene(SolverKind::Banded, 4, colliders);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    pool.install(|| {
        let mut sim = Simulation::new(&scene, &groom, &[mesh]).expect("simulation");
        for _ in 0..6 {
            let s = sim.step_frame().expect("frame");
            println!("{:.1} ms per step", 1e3 * s.times.wall_s / f64::from(s.steps));
        }
    });
}
