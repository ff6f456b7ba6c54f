//! Speed of the per-frame geometry: parallel-transport frames, B-spline
//! resampling and procedural generation, on a 10k-strand x 32-vertex groom
//! (the keyhair budget the solver is measured at).
//!
//! `cargo bench --bench core`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use hair_core::{GroomFrames, GroomParams, HairStyle, RootReference, Vec3, generate_groom, resample_groom};

fn params() -> GroomParams {
    GroomParams {
        strand_count: 10_000,
        vertices_per_strand: 32,
        style: HairStyle::Curly,
        ..GroomParams::default()
    }
}

fn geometry(c: &mut Criterion) {
    let p = params();
    let groom = generate_groom(&p).unwrap();
    let mut group = c.benchmark_group("10k x 32");
    group.sample_size(10);
    group.bench_function("generate_groom curly", |b| {
        b.iter(|| generate_groom(black_box(&p)).unwrap())
    });
    let mut frames = GroomFrames::compute(&groom, RootReference::Uniform(Vec3::z())).unwrap();
    group.bench_function("GroomFrames::update", |b| {
        b.iter(|| {
            frames
                .update(black_box(&groom), RootReference::Uniform(Vec3::z()))
                .unwrap()
        })
    });
    group.bench_function("GroomFrames::update_parallel", |b| {
        b.iter(|| {
            frames
                .update_parallel(black_box(&groom), RootReference::Uniform(Vec3::z()))
                .unwrap()
        })
    });
    let normals = vec![Vec3::y(); groom.vertex_count()];
    let local = frames.to_local(&normals).unwrap();
    group.bench_function("GroomFrames::to_world", |b| {
        b.iter(|| frames.to_world(black_box(&local)).unwrap())
    });
    group.bench_function("resample_groom to 32", |b| {
        b.iter(|| resample_groom(black_box(&groom), 32).unwrap())
    });
    group.finish();
}

criterion_group!(benches, geometry);
criterion_main!(benches);
