//! Accuracy against the analytic sphere, box and rotated box for order 1
//! and 2 at band widths 2, 3 and 5 (default refined initialisation), with
//! the time of each build: `cargo run -p hair-bench --release --example
//! accuracy_table`. Errors are over every band voxel, edges and corners
//! included; then the closest-triangle solver at the same band widths.
//!
//! Two eikonal columns: over all interior band voxels (what `diagnose`
//! reports; on a box it counts the creases of the exact distance too), and
//! off the medial axis (within 0.71 cell) and off the voxels where the
//! exact field's own central difference leaves [0.99, 1.01] (outside convex
//! edges and corners, where the distance is a cylinder or sphere of a few
//! cells), as in `tests/analytic.rs`.

use hair_bench::sdf::{AccuracyRow, eikonal_off_medial_axis, measure_accuracy_with, report_sphere};
use hair_core::Vec3;
use hair_levelset::{Order, SdfOptions, Solver, density_to_sdf_with};
use hair_testkit::shapes::{Shape, dense_density};

fn print_row(r: &AccuracyRow, off_medial: f64) {
    println!(
        "| {} | {:.4} | {:.4} | {:.3} | {:.3} | {} | {:.4} |",
        r.setting,
        r.max_error_cells,
        r.mean_error_cells,
        r.eikonal_failure_percent,
        off_medial,
        r.band_voxels,
        r.seconds
    );
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (sphere, n, cell) = report_sphere();
    let center = Vec3::new(0.503, 0.49, 0.511);
    let shapes = [
        sphere,
        Shape::Box {
            center,
            half_extent: Vec3::new(0.3, 0.2, 0.25),
        },
        Shape::rotated_box(
            center,
            Vec3::new(0.25, 0.18, 0.21),
            Vec3::new(1.0, 2.0, 3.0),
            30f32.to_radians(),
        ),
    ];
    println!(
        "| setting | max err (cells) | mean err (cells) | eikonal fail % | eikonal fail % off medial axis | band voxels | seconds |"
    );
    println!("|---|---|---|---|---|---|---|");
    for shape in &shapes {
        let density = dense_density(shape, n, cell, 8.0)?;
        let mut settings = Vec::new();
        for order in [Order::First, Order::Second] {
            for band_cells in [2, 3, 5] {
                settings.push((order, band_cells, Solver::FastMarching));
            }
        }
        // The closest-triangle solver (no upwind order) at the same band widths.
        for band_cells in [2, 3, 5] {
            settings.push((Order::Second, band_cells, Solver::ClosestTriangle));
        }
        for (order, band_cells, solver) in settings {
            let options = SdfOptions {
                band_cells,
                order,
                ..SdfOptions::default()
            };
            let row = measure_accuracy_with(shape, n, cell, &options, solver)?;
            let sdf = density_to_sdf_with(&density, 8.0, &options, solver)?;
            print_row(&row, eikonal_off_medial_axis(&sdf, shape, cell).0);
        }
    }
    Ok(())
}
