//! Accuracy against the analytic sphere, box and rotated box for order 1
//! and 2 at band widths 2, 3 and 5 (default refined initialisation), with
//! the time of each build: `cargo run -p hair-levelset --release --example
//! accuracy_table`. Errors are over every band voxel, edges and corners
//! included; then the closest-triangle solver at the same band widths.

use hair_core::Vec3;
use hair_levelset::fixtures::Shape;
use hair_levelset::{
    AccuracyRow, Order, SdfOptions, Solver, measure_accuracy, measure_accuracy_with, report_sphere,
};

fn print_row(r: &AccuracyRow) {
    println!(
        "| {} | {:.4} | {:.4} | {:.3} | {} | {:.4} |",
        r.setting, r.max_error_cells, r.mean_error_cells, r.eikonal_failure_percent, r.band_voxels, r.seconds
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
    println!("| setting | max err (cells) | mean err (cells) | eikonal fail % | band voxels | seconds |");
    println!("|---|---|---|---|---|---|");
    for shape in &shapes {
        for order in [Order::First, Order::Second] {
            for band_cells in [2, 3, 5] {
                let options = SdfOptions {
                    band_cells,
                    order,
                    ..SdfOptions::default()
                };
                print_row(&measure_accuracy(shape, n, cell, &options)?);
            }
        }
        // The closest-triangle solver (no upwind order) at the same band widths.
        for band_cells in [2, 3, 5] {
            let options = SdfOptions {
                band_cells,
                ..SdfOptions::default()
            };
            print_row(&measure_accuracy_with(
                shape,
                n,
                cell,
                &options,
                Solver::ClosestTriangle,
            )?);
        }
    }
    Ok(())
}
