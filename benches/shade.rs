//! Render speed: 1280x720, 10 render hairs per keyhair of the Sintel groom
//! (11,400 keyhairs, about 114,000 curves) with deep shadows, on 2 threads.
//! Falls back to a procedural groom of the same size without the data.
//!
//! `cargo bench --bench shade`; the phase split is printed once.

use criterion::{Criterion, criterion_group, criterion_main};
use hair_bench::data::sintel_with_bust;
use hair_bench::process_cpu_s;
use hair_bench::render::time_render;
use hair_core::{TriangleMesh, Vec3};
use hair_shade::{RenderOptions, ShadowMode};
use hair_testkit::strands;

fn scene() -> (hair_core::Groom, hair_core::TriangleMesh, &'static str) {
    match sintel_with_bust() {
        Some((g, m)) => (g, m, "sintel"),
        None => (
            strands::falling_groom(Vec3::zeros(), 0.1, 11_400, 16, 1)
                .expect("the procedural groom fits u32 indices"),
            TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 48, 64),
            "procedural",
        ),
    }
}

fn bench_render(c: &mut Criterion) {
    let (groom, head, name) = scene();
    let options = RenderOptions {
        width: 1280,
        height: 720,
        shadows: ShadowMode::Deep,
        ..Default::default()
    };
    let threads = 2;
    let cpu0 = process_cpu_s();
    if let Ok((r, report)) = time_render(&groom, None, Some(&head), 10, &options, threads) {
        if let (Some(a), Some(b)) = (cpu0, process_cpu_s()) {
            println!("process CPU for one interpolation + render: {:.2} s", b - a);
        }
        println!("{name}: {report}");
        let out = std::env::temp_dir().join("hair-shade-bench.png");
        if r.image.write_png(&out).is_ok() {
            println!("image: {}", out.display());
        }
    }
    let mut group = c.benchmark_group("render");
    group.sample_size(10);
    group.bench_function(format!("{name}_1280x720_10_per_keyhair_deep_2_threads"), |b| {
        b.iter(|| time_render(&groom, None, Some(&head), 10, &options, threads).map(|r| r.1.render.total_s))
    });
    group.finish();
}

criterion_group!(benches, bench_render);
criterion_main!(benches);
