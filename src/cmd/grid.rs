//! `hair grid GROOM --cell H [--density D.npy] [--sdf S.npy (--iso X |
//! --iso-rel F) [--band K] [--normals N.npy] [--order 1|2] [--solver fmm|exact]] [--json]`: splat a
//! groom's vertices into a sparse density grid (paper eq. 1), optionally build
//! the hair shell's narrow-band signed distance (paper section 4.1: the
//! eikonal equation solved from the density's isosurface), and report both.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use hair_core::Vec3;
use hair_grid::{
    Grid, GridGeometry, SparseGrid, passes_for_radius, smooth, splat_density, strand_samples, to_dense,
};
use hair_levelset::{Order, SdfOptions, Solver, density_to_sdf_with, diagnose, mean_positive_density};
use serde_json::json;

use hair::pipeline::refuse_overwriting;

use super::inspect::print_text;
use crate::output::out;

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
    /// Splat the strands as curves (points every half cell along each
    /// segment) instead of one point per vertex.
    #[arg(long)]
    curves: bool,
    /// Smooth the density with the [1,2,1] filter over this radius in cells
    /// before taking the shell (a raw splat of strands is a sponge of thin
    /// tubes; about 5 cells gives a shell that passes the eikonal check).
    #[arg(long, default_value_t = 0.0)]
    smooth: f32,
    /// Write the hair shell's signed distance as `.npy` (same box as the density).
    #[arg(long)]
    sdf: Option<PathBuf>,
    /// Iso density of the shell (absolute; depends on the cell size).
    #[arg(long, conflicts_with = "iso_rel")]
    iso: Option<f32>,
    /// Iso density as a fraction of the mean nonzero density.
    #[arg(long)]
    iso_rel: Option<f32>,
    /// Narrow band half-width in cells.
    #[arg(long, default_value_t = 3)]
    band: u32,
    /// Write the shell normals grad S / |grad S| as `.npy` (shape [nz, ny, nx, 3]).
    #[arg(long)]
    normals: Option<PathBuf>,
    /// Upwind order of the fast-marching update.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(1..=2))]
    order: u8,
    /// How the band is filled: `fmm` (fast marching, the default) or `exact`
    /// (the distance to the shell's triangles by closest-triangle propagation:
    /// exact on smooth shells, about 2x the time).
    #[arg(long, default_value = "fmm", value_parser = ["fmm", "exact"])]
    solver: String,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Refuses, before any splatting, a cell size so small for the groom that
/// its box (grown by the smoothing and the band) would not fit.
fn check_box_size(args: &Args, groom: &hair_core::Groom, geometry: &GridGeometry) -> Result<()> {
    let b = groom.bounds();
    let margin = f64::from(args.smooth) + f64::from(args.band) + 2.0;
    geometry.check_box(b.min, b.max, margin).with_context(|| {
        format!(
            "{}: the groom does not fit a grid of --cell {}",
            args.groom.display(),
            args.cell
        )
    })
}

/// Percentage of band voxels allowed to fail the eikonal check before the
/// command warns (OpenVDB's bar for fog to SDF: 90% must pass).
const EIKONAL_BAR_PERCENT: f64 = 10.0;

/// Runs `hair grid`.
pub fn run(args: Args) -> Result<ExitCode> {
    if !(args.cell.is_finite() && args.cell > 0.0) {
        bail!("--cell {}: the cell size must be finite and positive", args.cell);
    }
    if !(args.smooth.is_finite() && args.smooth >= 0.0) {
        bail!(
            "--smooth {}: the radius must be finite and non-negative",
            args.smooth
        );
    }
    for out in [&args.density, &args.sdf, &args.normals].into_iter().flatten() {
        refuse_overwriting(out, std::slice::from_ref(&args.groom))?;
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
    check_box_size(&args, &groom, &geometry)?;
    let (density, dense_box, mut report) = density_grid(&args, &groom, geometry)?;
    let wants_shell =
        args.sdf.is_some() || args.normals.is_some() || args.iso.is_some() || args.iso_rel.is_some();
    if wants_shell {
        report["shell"] = shell(&args, &density, &dense_box, &mut report)?;
    }
    if args.json {
        out!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_text(&report, 0)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The vertex box of the density's dense export.
struct DenseBox {
    /// First vertex, x y z.
    vertex_min: [i32; 3],
    /// Vertices along z, y, x.
    shape: [usize; 3],
}

/// The groom's (smoothed) density, written to `--density`, its dense box,
/// and the report of it.
fn density_grid(
    args: &Args,
    groom: &hair_core::Groom,
    geometry: GridGeometry,
) -> Result<(SparseGrid, DenseBox, serde_json::Value)> {
    let mut raw = SparseGrid::new(geometry);
    let points = if args.curves {
        strand_samples(groom, 0.5 * args.cell)
    } else {
        groom.positions().to_vec()
    };
    splat_density(&mut raw, &points)?;
    let density = if args.smooth > 0.0 {
        smooth(&raw, passes_for_radius(args.smooth))?
    } else {
        raw
    };
    let dense = to_dense(&density)?;
    let total: f64 = dense.data.iter().map(|&d| f64::from(d)).sum();
    let max = dense.data.iter().copied().fold(0.0f32, f32::max);
    let mut report = json!({
        "groom": args.groom.display().to_string(),
        "cell_size": args.cell,
        "splatted_points": points.len(),
        "smoothing_radius_cells": args.smooth,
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
    let dense_box = DenseBox {
        vertex_min: dense.vertex_min,
        shape: dense.shape,
    };
    Ok((density, dense_box, report))
}

/// The iso value of the shell: `--iso`, or `--iso-rel` times the mean
/// positive density.
fn iso_value(args: &Args, density: &SparseGrid) -> Result<f32> {
    match (args.iso, args.iso_rel) {
        (Some(x), None) => Ok(x),
        (None, Some(f)) => {
            if !(f.is_finite() && f > 0.0) {
                bail!("--iso-rel {f}: must be finite and positive");
            }
            Ok((mean_positive_density(density) * f64::from(f)) as f32)
        }
        _ => bail!("the shell needs an iso value: --iso X or --iso-rel F"),
    }
}

/// The hair shell's signed distance (and normals) over the density's box
/// grown by the band, written where asked; returns the report of it, and
/// warns when the band fails the eikonal check.
fn shell(
    args: &Args,
    density: &SparseGrid,
    dense: &DenseBox,
    report: &mut serde_json::Value,
) -> Result<serde_json::Value> {
    let iso = iso_value(args, density)?;
    if args.band == 0 {
        bail!("--band 0: the narrow band needs at least one cell");
    }
    let options = SdfOptions {
        band_cells: args.band,
        order: if args.order == 1 {
            Order::First
        } else {
            Order::Second
        },
        ..SdfOptions::default()
    };
    let start = std::time::Instant::now();
    let solver = if args.solver == "exact" {
        Solver::ClosestTriangle
    } else {
        Solver::FastMarching
    };
    let sdf = density_to_sdf_with(density, iso, &options, solver)?;
    let seconds = start.elapsed().as_secs_f64();
    let d = diagnose(&sdf);
    if d.eikonal_failure_percent > EIKONAL_BAR_PERCENT {
        eprintln!(
            "warning: {:.1}% of the band's voxels have |grad S| outside [0.99, 1.01] (bar: {EIKONAL_BAR_PERCENT}%): {}",
            d.eikonal_failure_percent,
            if args.smooth < 5.0 || !args.curves {
                "the density is likely a sponge of one-cell tubes around single strands; a hair volume needs `--curves --smooth 5` (or more)"
            } else {
                "the shell has features finer than the cells; smooth more or use smaller cells"
            }
        );
    }
    // Export over the density's box grown by the band, so the whole band fits.
    let k = args.band as i32;
    let vmin = dense.vertex_min.map(|c| c - k);
    let vmax: [i32; 3] = std::array::from_fn(|a| dense.vertex_min[a] + dense.shape[2 - a] as i32 - 1 + k);
    if let Some(path) = &args.sdf {
        sdf.save_sdf_npy(path, vmin, vmax)?;
        report["sdf_npy"] = json!(path.display().to_string());
    }
    if let Some(path) = &args.normals {
        sdf.save_normals_npy(path, vmin, vmax)?;
        report["normals_npy"] = json!(path.display().to_string());
    }
    Ok(json!({
        "iso": iso,
        "band_cells": args.band,
        "order": args.order,
        "solver": args.solver,
        "export_vertex_min": vmin,
        "export_vertex_max": vmax,
        "seconds": seconds,
        "us_per_band_voxel": seconds * 1e6 / (d.band_voxels.max(1) as f64),
        "diagnose": serde_json::to_value(&d)?,
    }))
}
