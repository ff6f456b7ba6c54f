//! Sintel-sized implicit step: 11,400 strands x 16 vertices (synthetic, on a
//! 9 cm scalp) with springs, gravity, drag, strain limit and collisions
//! against a mesh head (the real Sintel collider when ../shared/data is
//! present, else a sphere mesh), banded vs faer sparse, on 1 and 2 threads.
//!
//! `cargo bench --bench sim` prints vertex-steps per second and the split
//! by stage, then runs the criterion timings of one step.

use criterion::Criterion;
use hair_bench::data::{SINTEL_COLLIDER, load_mesh};
use hair_bench::process_cpu_s;
use hair_bench::step::{benchmark_scene, measure_step_throughput};
use hair_core::{TriangleMesh, Vec3};
use hair_sim::scene::ColliderSpec;
use hair_sim::{Simulation, SolverKind};
use hair_testkit::{meshes, strands};

fn head_mesh() -> (TriangleMesh, &'static str) {
    match load_mesh(SINTEL_COLLIDER) {
        Some(m) => (m, "sintel-collider.obj"),
        None => (
            meshes::closed_sphere(Vec3::new(0.0, 1.5, 0.0), 0.09, 24, 48),
            "sphere mesh",
        ),
    }
}

fn main() {
    let groom = strands::sintel_like(11_400, 16);
    let (mesh, mesh_name) = head_mesh();
    let colliders = vec![ColliderSpec::Mesh {
        path: mesh_name.into(),
        sdf_resolution: 64,
        exact: false,
        animation: None,
    }];
    let meshes = vec![mesh];
    let frames: u64 = std::env::var("HAIR_BENCH_FRAMES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(6);
    println!(
        "Sintel-sized step: {} strands x 16 = {} vertices, collider: {mesh_name}; stage columns: CPU ms per step",
        groom.strand_count(),
        groom.vertex_count()
    );
    println!(
        "| solver | threads | M vertex-steps/s wall | best frame | per CPU-second | forces | assembly | factorisation | solve | collisions |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for solver in [SolverKind::Banded, SolverKind::Sparse] {
        for threads in [1, 2] {
            let scene = benchmark_scene(solver, 4, colliders.clone());
            let cpu0 = process_cpu_s();
            match measure_step_throughput(&scene, &groom, &meshes, threads, frames) {
                Ok(t) => {
                    // Process CPU time (includes set-up and the warm-up frame): on a
                    // shared, loaded machine this is the time the run actually got.
                    let cpu = process_cpu_s().zip(cpu0).map(|(b, a)| b - a);
                    let per_cpu = cpu.map_or(f64::NAN, |c| t.steps as f64 * t.vertices as f64 / c / 1e6);
                    let per = |s: f64| 1e3 * s / t.steps as f64;
                    println!(
                        "| {} | {} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                        solver.name(),
                        threads,
                        t.vertex_steps_per_s / 1e6,
                        t.best_vertex_steps_per_s / 1e6,
                        per_cpu,
                        per(t.times.forces_s),
                        per(t.times.assembly_s),
                        per(t.times.factorisation_s),
                        per(t.times.solve_s),
                        per(t.times.projection_s),
                    );
                }
                Err(e) => println!("| {} | {threads} | error: {e} |", solver.name()),
            }
        }
    }

    // Best frame of many short frames on a smaller groom: an estimate of the
    // uncontended per-vertex cost when the shared machine is loaded.
    let small = strands::sintel_like(1_000, 16);
    for threads in [1, 2] {
        let scene = benchmark_scene(SolverKind::Banded, 1, colliders.clone());
        if let Ok(t) = measure_step_throughput(&scene, &small, &meshes, threads, 200) {
            println!(
                "best of 200 one-step frames, 1,000 x 16 groom, banded, {threads} thread(s): {:.2} M vertex-steps/s",
                t.best_vertex_steps_per_s / 1e6
            );
        }
    }

    let mut c = Criterion::default().sample_size(10).configure_from_args();
    let mut group = c.benchmark_group("sintel_step");
    for solver in [SolverKind::Banded, SolverKind::Sparse] {
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let scene = benchmark_scene(solver, 1, colliders.clone());
            let mut sim = pool.install(|| Simulation::new(&scene, &groom, &meshes).unwrap());
            group.bench_function(format!("{}_{}t", solver.name(), threads), |b| {
                b.iter(|| pool.install(|| sim.step_frame().unwrap()))
            });
        }
    }
    group.finish();
    c.final_summary();
}
