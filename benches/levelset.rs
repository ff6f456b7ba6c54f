//! Density to SDF speed on a synthetic hair-shell density (a 2 cm layer on
//! a 9 cm head) at 2 mm and 1 mm cells, with throughput per band voxel; the
//! same shell inside a grid padded with active empty blocks (cost must follow
//! the band, not the box); and the accuracy-versus-time rows on the analytic
//! sphere (order 1 vs 2, band widths 2, 3, 5), printed before the timings.
//! The closest-triangle solver is timed on the same sparse shells.
//!
//! `cargo bench --bench levelset`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use hair_bench::sdf::accuracy_rows;
use hair_core::Vec3;
use hair_grid::{DenseGrid, Grid, GridGeometry, SparseGrid};
use hair_levelset::{Order, SdfOptions, Solver, density_to_sdf, density_to_sdf_with};
use hair_testkit::shapes::{Shape, density_grid};

const ISO: f32 = 2.0;

fn shell() -> Shape {
    Shape::Shell {
        center: Vec3::new(0.0, 1.5, 0.0),
        inner: 0.09,
        outer: 0.11,
    }
}

/// Node box of the shell plus `pad` cells on every side.
fn shell_box(geometry: &GridGeometry, pad: i32) -> ([i32; 3], [i32; 3]) {
    let lo = geometry
        .to_grid(&Vec3::new(-0.12, 1.38, -0.12))
        .map(|c| c.floor() as i32 - pad);
    let hi = geometry
        .to_grid(&Vec3::new(0.12, 1.62, 0.12))
        .map(|c| c.ceil() as i32 + pad);
    (lo, hi)
}

fn bench_shell(c: &mut Criterion) {
    let mut group = c.benchmark_group("density_to_sdf_shell");
    group.sample_size(10);
    for cell_mm in [2.0f32, 1.0] {
        let geometry = GridGeometry::new(Vec3::zeros(), cell_mm * 1e-3).unwrap();
        let (lo, hi) = shell_box(&geometry, 0);
        let sparse = density_grid(SparseGrid::new(geometry), &shell(), lo, hi, ISO).unwrap();
        let sdf = density_to_sdf(&sparse, ISO, &SdfOptions::default()).unwrap();
        let band = sdf.band_voxel_count();
        eprintln!(
            "shell {cell_mm} mm: {} density blocks, {band} band voxels in {} blocks",
            sparse.active_block_count(),
            sdf.block_count()
        );
        group.throughput(Throughput::Elements(band as u64));
        for order in [Order::First, Order::Second] {
            let options = SdfOptions {
                order,
                ..SdfOptions::default()
            };
            group.bench_function(format!("{cell_mm}mm/{order:?}/sparse"), |b| {
                b.iter(|| density_to_sdf(black_box(&sparse), ISO, &options).unwrap())
            });
        }
        let options = SdfOptions::default();
        group.bench_function(format!("{cell_mm}mm/ClosestTriangle/sparse"), |b| {
            b.iter(|| {
                density_to_sdf_with(black_box(&sparse), ISO, &options, Solver::ClosestTriangle).unwrap()
            })
        });
        if cell_mm == 2.0 {
            // The same shell in a dense grid whose box is padded by 60 cells
            // of active, empty blocks on every side (about 5x the volume).
            for pad in [0, 60] {
                let (plo, phi) = shell_box(&geometry, pad);
                let mut dense = DenseGrid::new(geometry, plo, phi).unwrap();
                let (blo, bhi) = dense.block_box();
                for z in blo[2]..=bhi[2] {
                    for y in blo[1]..=bhi[1] {
                        for x in blo[0]..=bhi[0] {
                            dense.block_mut([x, y, z]).unwrap();
                        }
                    }
                }
                let dense = density_grid(dense, &shell(), lo, hi, ISO).unwrap();
                eprintln!(
                    "  dense, padded {pad} cells: {} active blocks",
                    dense.active_block_count()
                );
                group.bench_function(format!("{cell_mm}mm/Second/dense_pad{pad}"), |b| {
                    b.iter(|| density_to_sdf(black_box(&dense), ISO, &SdfOptions::default()).unwrap())
                });
            }
        }
    }
    group.finish();
}

fn print_accuracy(_: &mut Criterion) {
    eprintln!("| setting | max err (cells) | mean err (cells) | eikonal fail % | seconds |");
    eprintln!("|---|---|---|---|---|");
    for r in accuracy_rows().unwrap() {
        eprintln!(
            "| {} | {:.4} | {:.4} | {:.3} | {:.4} |",
            r.setting, r.max_error_cells, r.mean_error_cells, r.eikonal_failure_percent, r.seconds
        );
    }
}

criterion_group!(benches, print_accuracy, bench_shell);
criterion_main!(benches);
