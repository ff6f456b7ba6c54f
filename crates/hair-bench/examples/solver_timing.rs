//! Time per band voxel of the two solvers (fast marching, closest triangle)
//! on the synthetic hair shell (a 2 cm layer on a 9 cm head) at 2 mm and
//! 1 mm, the same shell padded by 60 cells of active empty blocks, and the
//! real Sintel groom at 2 mm and 1 mm (splatted, smoothed over 5 cells, iso
//! 0.3 of the mean density, as in `tests/real_grooms.rs`): `cargo run -p
//! hair-bench --release --example solver_timing`. Best of three runs.

use std::time::Instant;

use hair_bench::data::{SINTEL_GROOM, data_file};
use hair_core::Vec3;
use hair_grid::{
    DenseGrid, Grid, GridGeometry, SparseGrid, passes_for_radius, smooth, splat_density, strand_samples,
};
use hair_levelset::{SdfOptions, Solver, density_to_sdf_with, diagnose, mean_positive_density};
use hair_testkit::shapes::{Shape, density_grid};

fn time(name: &str, density: &impl Grid, iso: f32) -> Result<(), Box<dyn std::error::Error>> {
    let mut per = [0.0f64; 2];
    for (k, solver) in [Solver::FastMarching, Solver::ClosestTriangle]
        .into_iter()
        .enumerate()
    {
        let mut best = f64::INFINITY;
        let mut sdf = None;
        for _ in 0..3 {
            let t = Instant::now();
            let s = density_to_sdf_with(density, iso, &SdfOptions::default(), solver)?;
            best = best.min(t.elapsed().as_secs_f64());
            sdf = Some(s);
        }
        let Some(sdf) = sdf else { continue };
        let d = diagnose(&sdf);
        per[k] = best * 1e9 / d.band_voxels as f64;
        println!(
            "| {name} | {solver:?} | {} | {:.4} | {:.1} | {:.2} |",
            d.band_voxels, best, per[k], d.eikonal_failure_percent
        );
    }
    println!(
        "|   ratio closest triangle / fast marching: {:.2} |",
        per[1] / per[0]
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("| case | solver | band voxels | seconds | ns / band voxel | eikonal fail % |");
    println!("|---|---|---|---|---|---|");
    let shell = Shape::Shell {
        center: Vec3::new(0.0, 1.5, 0.0),
        inner: 0.09,
        outer: 0.11,
    };
    for cell_mm in [2.0f32, 1.0] {
        let geometry = GridGeometry::new(Vec3::zeros(), cell_mm * 1e-3)?;
        let shell_box = |pad: i32| {
            let lo = geometry
                .to_grid(&Vec3::new(-0.12, 1.38, -0.12))
                .map(|c| c.floor() as i32 - pad);
            let hi = geometry
                .to_grid(&Vec3::new(0.12, 1.62, 0.12))
                .map(|c| c.ceil() as i32 + pad);
            (lo, hi)
        };
        let (lo, hi) = shell_box(0);
        let sparse = density_grid(SparseGrid::new(geometry), &shell, lo, hi, 2.0)?;
        time(&format!("shell {cell_mm} mm sparse"), &sparse, 2.0)?;
        if cell_mm == 2.0 {
            for pad in [0, 60] {
                let (plo, phi) = shell_box(pad);
                let mut dense = DenseGrid::new(geometry, plo, phi)?;
                let (blo, bhi) = dense.block_box();
                for z in blo[2]..=bhi[2] {
                    for y in blo[1]..=bhi[1] {
                        for x in blo[0]..=bhi[0] {
                            dense.block_mut([x, y, z])?;
                        }
                    }
                }
                let dense = density_grid(dense, &shell, lo, hi, 2.0)?;
                time(&format!("shell 2 mm dense, padded {pad} cells"), &dense, 2.0)?;
            }
        }
    }
    let Some(file) = data_file(SINTEL_GROOM) else {
        println!("skipped: no real data");
        return Ok(());
    };
    let groom = hair_io::load_groom(&file)?;
    for cell in [0.002f32, 0.001] {
        let mut splat = SparseGrid::new(GridGeometry::new(Vec3::zeros(), cell)?);
        splat_density(&mut splat, &strand_samples(&groom, 0.5 * cell))?;
        let density = smooth(&splat, passes_for_radius(5.0))?;
        let iso = 0.3 * mean_positive_density(&density) as f32;
        time(&format!("Sintel {} mm", cell * 1e3), &density, iso)?;
    }
    Ok(())
}
