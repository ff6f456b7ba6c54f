//! Does the sharp-feature reconstruction generalise beyond the two boxes it
//! was tuned on? Order 2 fast marching on boxes at seeded random rotations,
//! other aspect ratios, sizes and sub-cell offsets, L-shapes (concave
//! edges), cylinders with flat caps (circular edges) and two overlapping
//! balls (a concave crease), all on the 64^3 grid of 1/64 cells of the
//! analytic tests: `cargo run -p hair-bench --release --example
//! generalisation_table [--held-out] [K ...]` (default K = 3); `--held-out`
//! replaces the fixtures by boxes at the seeded rotations 20-39, which no
//! test or tuning has seen, and ends with their worst error and how many
//! exceed the analytic tests' 0.15 cell bar. Errors over every band
//! voxel; eikonal failures off the medial axis (within 0.71 cell) and off
//! the voxels where the exact field's own central difference fails, as in
//! `tests/analytic.rs`.

use hair_bench::sdf::eikonal_off_medial_axis;
use hair_core::Vec3;
use hair_levelset::{Order, SdfOptions, density_to_sdf};
use hair_testkit::shapes::{Shape, dense_density, generalisation_shapes, seeded_rotation};

const CELL: f32 = 1.0 / 64.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let held_out = args.iter().any(|a| a == "--held-out");
    let bands: Vec<u32> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let bands = if bands.is_empty() { vec![3] } else { bands };
    let shapes = if held_out {
        (20..40)
            .map(|seed| {
                let (axis, angle) = seeded_rotation(seed);
                let center = Vec3::new(0.503, 0.49, 0.511);
                let shape = Shape::rotated_box(center, Vec3::new(0.25, 0.18, 0.21), axis, angle);
                (format!("held-out box rot seed {seed}"), shape)
            })
            .collect()
    } else {
        generalisation_shapes()
    };
    let (mut worst, mut over_bar, mut rows) = (0.0f64, 0usize, 0usize);
    println!(
        "| shape | K | max err (cells) | mean err (cells) | worst at S (cells) | eikonal fail % off medial axis | checked | band voxels |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, shape) in shapes {
        let density = dense_density(&shape, 64, CELL, 8.0)?;
        for &band_cells in &bands {
            let options = SdfOptions {
                band_cells,
                order: Order::Second,
                ..SdfOptions::default()
            };
            let sdf = density_to_sdf(&density, 8.0, &options)?;
            let geo = *sdf.geometry();
            let (mut max, mut at, mut sum, mut count) = (0.0f64, 0.0f32, 0.0f64, 0usize);
            sdf.for_each_band_node(|ijk, s| {
                let exact = shape.exact_sdf(&geo.vertex_to_world(ijk));
                let e = f64::from((s - exact).abs() / CELL);
                if e > max {
                    max = e;
                    at = exact / CELL;
                }
                sum += e;
                count += 1;
            });
            let (eik, checked) = eikonal_off_medial_axis(&sdf, &shape, CELL);
            worst = worst.max(max);
            over_bar += usize::from(max > 0.15);
            rows += 1;
            println!(
                "| {name} | {band_cells} | {max:.4} | {:.5} | {at:.2} | {eik:.3} | {checked} | {count} |",
                sum / count.max(1) as f64
            );
        }
    }
    println!("\nworst max error {worst:.4} cell; {over_bar} of {rows} rows above 0.15 cell");
    Ok(())
}
