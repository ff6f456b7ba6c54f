//! Criterion benchmarks: splat throughput (density, density+momentum; dense
//! and sparse; 1 and 2 threads) on the Sintel groom at 2 mm cells (or a
//! synthetic groom of the same size when ../shared/data is absent), and
//! block-table lookups on shell-shaped key sets with three hashes.
//!
//! `cargo bench --bench grid`; the one-shot table with ratios and memory
//! is `cargo run -p hair-bench --release --example splat_report`.

use std::hash::{BuildHasher, Hasher};
use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use hair_bench::data::sintel_positions;
use hair_bench::splat::shell_cloud;
use hair_core::Vec3;
use hair_grid::hash::{BlockHashBuilder, BlockKey};
use hair_grid::*;

fn groom() -> Vec<Vec3> {
    sintel_positions().unwrap_or_else(|| shell_cloud(11_400, 16, 1))
}

fn splat(c: &mut Criterion) {
    let points = groom();
    let velocities: Vec<Vec3> = points
        .iter()
        .map(|p| Vec3::new(p.y.sin(), p.z.cos(), 0.5 * p.x))
        .collect();
    let geometry = GridGeometry::new(Vec3::zeros(), 0.002).expect("geometry");
    let dense = DenseGrid::covering(geometry, &points, 1).expect("dense grid");
    let mut group = c.benchmark_group("splat_sintel_2mm");
    group.throughput(Throughput::Elements(points.len() as u64));
    group.sample_size(20);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let mut splatter = Splatter::new();
        let mut run = |name: &str, g: &mut (dyn FnMut(&mut Splatter) + Send)| {
            group.bench_function(BenchmarkId::new(name, threads), |b| {
                b.iter(|| pool.install(|| g(&mut splatter)))
            });
        };
        let mut d = dense.empty_like();
        run("dense_density", &mut |s| {
            d.clear();
            s.density(&mut d, &points).expect("splat");
        });
        let mut sp = SparseGrid::new(geometry);
        run("sparse_density", &mut |s| {
            sp.clear();
            s.density(&mut sp, &points).expect("splat");
        });
        let mut dv = VelocityGrid::new(dense.empty_like());
        run("dense_momentum", &mut |s| {
            dv.splat_with(s, &points, &velocities).expect("splat")
        });
        let mut sv = VelocityGrid::new(SparseGrid::new(geometry));
        run("sparse_momentum", &mut |s| {
            sv.splat_with(s, &points, &velocities).expect("splat")
        });
    }
    let mut d = dense.empty_like();
    group.bench_function(BenchmarkId::new("dense_direct_density", 1), |b| {
        b.iter(|| {
            d.clear();
            splat_density_direct(&mut d, &points).expect("splat");
        })
    });
    group.finish();
}

/// Blocks of a spherical shell of radius `r` blocks, 2 blocks thick: the
/// key pattern of a hair shell.
fn shell_keys(r: i32) -> Vec<BlockCoord> {
    let mut out = Vec::new();
    for z in -r - 2..=r + 2 {
        for y in -r - 2..=r + 2 {
            for x in -r - 2..=r + 2 {
                let d = f64::from(x * x + y * y + z * z).sqrt();
                if (d - f64::from(r)).abs() <= 1.0 {
                    out.push([x + 3000, y - 200, z + 17]);
                }
            }
        }
    }
    out
}

/// The identity on packed keys: the bad hash the tests guard against.
#[derive(Clone, Copy, Default)]
struct IdentityBuilder;
struct Identity(u64);
impl Hasher for Identity {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) | u64::from(b);
        }
    }
    fn write_u64(&mut self, k: u64) {
        self.0 = k;
    }
}
impl BuildHasher for IdentityBuilder {
    type Hasher = Identity;
    fn build_hasher(&self) -> Identity {
        Identity(0)
    }
}

fn lookups<S: BuildHasher + Default>(c: &mut Criterion, name: &str, keys: &[BlockCoord]) {
    let mut map: hashbrown::HashMap<BlockKey, u32, S> = hashbrown::HashMap::with_hasher(S::default());
    for (i, k) in keys.iter().enumerate() {
        map.insert(BlockKey::new(*k), i as u32);
    }
    // Probe in strand-like order: each key and its +x neighbour.
    c.bench_function(&format!("block_lookup_{name}"), |b| {
        b.iter(|| {
            let mut s = 0u64;
            for k in keys {
                s += u64::from(*map.get(&BlockKey::new(*k)).unwrap_or(&0));
                s += u64::from(*map.get(&BlockKey::new([k[0] + 1, k[1], k[2]])).unwrap_or(&0));
            }
            black_box(s)
        })
    });
}

fn hashes(c: &mut Criterion) {
    let keys = shell_keys(24);
    lookups::<BlockHashBuilder>(c, "block_hash", &keys);
    lookups::<hashbrown::DefaultHashBuilder>(c, "foldhash", &keys);
    lookups::<IdentityBuilder>(c, "identity", &keys);
}

criterion_group!(benches, splat, hashes);
criterion_main!(benches);
