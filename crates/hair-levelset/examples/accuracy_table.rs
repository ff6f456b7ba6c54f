//! Accuracy against the analytic sphere, box and rotated box for order 1
//! and 2 at band widths 2, 3 and 5 (default refined initialisation), with
//! the time of each build: `cargo run -p hair-levelset --release --example
//! accuracy_table`. Errors are over every band voxel, edges and corners
//! included; then the closest-triangle solver at the same band widths.
//!
//! Two eikonal columns: over all interior band voxels (what `diagnose`
//! reports; on a box it counts the creases of the exact distance too), and
//! off the medial axis (within 0.71 cell) and off the voxels where the
//! exact field's own central difference leaves [0.99, 1.01] (outside convex
//! edges and corners, where the distance is a cylinder or sphere of a few
//! cells), as in `tests/analytic.rs`.

use hair_core::Vec3;
use hair_levelset::fixtures::{Shape, dense_density};
use hair_levelset::{
    AccuracyRow, EIKONAL_TOLERANCE, Order, SdfGrid, SdfOptions, Solver, density_to_sdf_with,
    measure_accuracy_with, report_sphere,
};

/// Eikonal failure percent off the medial axis and off the exact field's own failures.
fn eikonal_off_medial_axis(sdf: &SdfGrid, shape: &Shape, cell: f32) -> f64 {
    let geo = *sdf.geometry();
    let grad = |f: &dyn Fn([i32; 3]) -> f32, ijk: [i32; 3]| {
        let mut g2 = 0.0f32;
        for a in 0..3 {
            let (mut lo, mut hi) = (ijk, ijk);
            lo[a] -= 1;
            hi[a] += 1;
            g2 += ((f(hi) - f(lo)) / (2.0 * cell)).powi(2);
        }
        g2.sqrt()
    };
    let exact = |q: [i32; 3]| shape.exact_sdf(&geo.vertex_to_world(q));
    let value = |q: [i32; 3]| sdf.value(q);
    let (mut bad, mut n) = (0usize, 0usize);
    sdf.for_each_band_node(|ijk, _| {
        let interior = (0..6).all(|d| {
            let mut q = ijk;
            q[d / 2] += if d % 2 == 0 { -1 } else { 1 };
            sdf.in_band(q)
        });
        if !interior
            || shape.near_medial_axis(&geo.vertex_to_world(ijk), 0.71 * cell)
            || (grad(&exact, ijk) - 1.0).abs() > EIKONAL_TOLERANCE
        {
            return;
        }
        n += 1;
        bad += ((grad(&value, ijk) - 1.0).abs() > EIKONAL_TOLERANCE) as usize;
    });
    100.0 * bad as f64 / n.max(1) as f64
}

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
            print_row(&row, eikonal_off_medial_axis(&sdf, shape, cell));
        }
    }
    Ok(())
}
