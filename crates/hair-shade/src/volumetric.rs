//! Volumetric normals from the hair shell (paper section 4.1): splat the
//! keyhair vertices into a density grid (hair-grid, paper eq. 1), take the
//! signed distance `S` to the iso surface `D = D_iso`, the solution of
//! `|grad S| = 1` with `S = 0` on the shell and `S < 0` inside
//! (hair-levelset), and read `N = grad S / |grad S|` at every control vertex
//! (paper eq. 2) instead of projecting the vertices onto the shell, which
//! the paper notes is slow.
//!
//! Vertices deeper inside the hair than the narrow band have no gradient
//! (`S` is clamped there); they take the normal of the nearest vertex of their
//! strand that has one, or, for a strand with none, the direction from the
//! groom's centre. [`ShellNormals::fallbacks`] counts them.

use hair_core::{Groom, Vec3};
use hair_grid::{GridGeometry, SparseGrid, passes_for_radius, smooth, splat_density, strand_samples};
use hair_levelset::{SdfGrid, SdfOptions, density_to_sdf, mean_positive_density};

use crate::ShadeError;
use crate::camera::normalize_or;

/// How the hair shell is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellParams {
    /// Cell size `h` (world units); `None` is 1/48 of the groom's largest extent.
    pub cell_size: Option<f32>,
    /// Iso value as a fraction of the mean positive density.
    pub iso_relative: f32,
    /// Narrow band half-width in cells.
    pub band_cells: u32,
    /// Radius, in cells, of the `[1, 2, 1]` smoothing applied to the density
    /// before the shell is taken (0 for none). The raw splat of strands is a
    /// sponge of thin tubes whose shell has no useful normal: on Sintel at
    /// 2 mm the share of band voxels failing the eikonal check falls from 96%
    /// unsmoothed to 0.5% at 5 cells (hair-levelset's real-groom test).
    pub smoothing_cells: f32,
}

impl Default for ShellParams {
    fn default() -> Self {
        Self {
            cell_size: None,
            iso_relative: 0.5,
            band_cells: 6,
            smoothing_cells: 1.5,
        }
    }
}

/// Per-vertex shell normals and the field they came from.
#[derive(Debug, Clone)]
pub struct ShellNormals {
    /// One unit normal per vertex of the groom.
    pub normals: Vec<Vec3>,
    /// The signed distance to the shell.
    pub sdf: SdfGrid,
    /// The absolute iso density used.
    pub iso: f32,
    /// Vertices outside the band that borrowed a normal.
    pub fallbacks: usize,
}

/// The hair shell of `groom` and the normal `N = grad S` at each vertex.
pub fn shell_normals(groom: &Groom, params: &ShellParams) -> Result<ShellNormals, ShadeError> {
    let bounds = groom.bounds();
    let cell = params
        .cell_size
        .unwrap_or(bounds.extent().max() / 48.0)
        .max(f32::MIN_POSITIVE);
    let origin = if bounds.is_empty() {
        Vec3::zeros()
    } else {
        bounds.min
    };
    let mut raw = SparseGrid::new(GridGeometry::new(origin, cell)?);
    // Splat the strands as curves (points every half cell), then smooth.
    splat_density(&mut raw, &strand_samples(groom, 0.5 * cell))?;
    let density = smooth(&raw, passes_for_radius(params.smoothing_cells.max(0.0)))?;
    let iso = (params.iso_relative as f64 * mean_positive_density(&density)) as f32;
    let options = SdfOptions {
        band_cells: params.band_cells.max(1),
        ..Default::default()
    };
    let sdf = density_to_sdf(&density, iso, &options)?;
    let center = bounds.center();
    let mut normals = Vec::with_capacity(groom.vertex_count());
    let mut fallbacks = 0;
    for s in groom.strands() {
        let own: Vec<Option<Vec3>> = s.positions.iter().map(|p| sdf.sample_normal(p)).collect();
        for (v, n) in own.iter().enumerate() {
            let n = match n {
                Some(n) => *n,
                None => {
                    fallbacks += 1;
                    // The nearest vertex along the strand with a normal (root side first on ties).
                    (1..s.len())
                        .find_map(|d| {
                            let before = v.checked_sub(d).and_then(|i| own[i]);
                            before.or_else(|| own.get(v + d).copied().flatten())
                        })
                        .unwrap_or_else(|| normalize_or(s.positions[v] - center, Vec3::y()))
                }
            };
            normals.push(n);
        }
    }
    Ok(ShellNormals {
        normals,
        sdf,
        iso,
        fallbacks,
    })
}

/// Angles in degrees between corresponding unit vectors.
pub fn angles_deg(a: &[Vec3], b: &[Vec3]) -> Vec<f32> {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.dot(y).clamp(-1.0, 1.0).acos().to_degrees())
        .collect()
}
