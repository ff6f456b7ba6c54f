//! `hair grid GROOM --cell H [--density D.npy] [--json]`: splat a groom's
//! vertices into a sparse density grid (paper eq. 1) and report it.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use hair_core::Vec3;
use hair_grid::{Grid, GridGeometry, SparseGrid, splat_density, to_dense};
use serde_json::json;

use super::inspect::print_text;

/// Arguments of `hair grid`.
#[derive(clap::Args)]
pub struct Args {
    /// Groom file (.tfx, .hair, .obj polylines).
    groom: PathBuf,
    /// Cell size in the groom's length unit (metres for the real grooms).
    #[arg(long)]
    cell: f32,
    /// Write the density as a dense `.npy` array (f32, shape [nz, ny, nx]).
    #[arg(long)]
    density: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs `hair grid`.
pub fn run(args: Args) -> Result<ExitCode> {
    if !(args.cell.is_finite() && args.cell > 0.0) {
        bail!("--cell {}: the cell size must be finite and positive", args.cell);
    }
    let groom = hair_io::load_groom(&args.groom)?;
    if groom.is_empty() {
        bail!(
            "{}: the groom has no strands, so there is no density",
            args.groom.display()
        );
    }
    // World origin at 0 keeps grids of different frames and grooms aligned.
    let geometry = GridGeometry::new(Vec3::zeros(), args.cell)?;
    let mut density = SparseGrid::new(geometry);
    splat_density(&mut density, groom.positions())?;
    let dense = to_dense(&density)?;
    let total: f64 = dense.data.iter().map(|&d| f64::from(d)).sum();
    let max = dense.data.iter().copied().fold(0.0f32, f32::max);
    let mut report = json!({
        "groom": args.groom.display().to_string(),
        "cell_size": args.cell,
        "origin": dense.origin_world,
        "shape_zyx": dense.shape,
        "vertex_min": dense.vertex_min,
        "active_blocks": density.active_block_count(),
        "memory_bytes": density.memory_bytes(),
        "total_density": total,
        "max_density": max,
    });
    if let Some(path) = &args.density {
        dense.save_npy(path)?;
        report["density_npy"] = json!(path.display().to_string());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_text(&report, 0);
    }
    Ok(ExitCode::SUCCESS)
}
