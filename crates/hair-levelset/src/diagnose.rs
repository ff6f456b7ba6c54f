//! Health report of a signed distance field (OpenVDB's `checkLevelSet` in spirit).

use std::fmt;

use serde::Serialize;

use crate::SdfGrid;
use crate::blocks::step;

/// `|grad S|` must lie in `[1 - EIKONAL_TOLERANCE, 1 + EIKONAL_TOLERANCE]`.
pub const EIKONAL_TOLERANCE: f32 = 0.01;

/// A node is a kink (on the medial axis, or where fronts from two parts of
/// the shell meet) when the second difference of `S` along some axis exceeds
/// this many cells. A smooth shell of radius `R` cells gives at most `1 / R`,
/// so only features tighter than two cells are excluded as kinks.
pub const KINK_CELLS: f32 = 0.5;

/// What [`diagnose`] found. Counts are of grid nodes ("voxels").
///
/// - `band_voxels`: nodes with `|S| < K h` (plus any non-finite ones).
/// - `interior_voxels`: band voxels whose six face neighbours are in the band
///   too, so `grad S` is a central difference; band-edge nodes, whose
///   neighbours are clamped, are not tested.
/// - `eikonal_failures`: interior voxels with `|grad S|` outside
///   `[0.99, 1.01]`. This is the figure OpenVDB's fog-to-SDF bar applies to.
/// - `kink_voxels`: interior voxels with a second difference above
///   [`KINK_CELLS`] along some axis. There `S` has a crease and no finite
///   difference can have unit length, so `smooth_eikonal_failures` leaves
///   them out; on analytic shapes that is how the medial axis is excluded.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SdfDiagnostics {
    /// Nodes in the band.
    pub band_voxels: usize,
    /// Stored 8^3 blocks.
    pub blocks: usize,
    /// NaN or infinite values among the stored nodes.
    pub non_finite: usize,
    /// Band voxels whose six neighbours are in the band.
    pub interior_voxels: usize,
    /// Interior voxels failing the eikonal check.
    pub eikonal_failures: usize,
    /// `eikonal_failures` as a percentage of `interior_voxels` (0 if none).
    pub eikonal_failure_percent: f64,
    /// Interior voxels on a crease of `S`.
    pub kink_voxels: usize,
    /// Interior voxels off the creases failing the eikonal check.
    pub smooth_eikonal_failures: usize,
    /// `smooth_eikonal_failures` as a percentage of the non-kink interior voxels.
    pub smooth_eikonal_failure_percent: f64,
    /// Smallest finite band value of `S` (world units; 0 if the band is empty).
    pub min_value: f32,
    /// Largest finite band value of `S` (world units; 0 if the band is empty).
    pub max_value: f32,
}

fn percent(part: usize, whole: usize) -> f64 {
    if whole == 0 {
        0.0
    } else {
        100.0 * part as f64 / whole as f64
    }
}

/// Checks a signed distance field: non-finite values, band size, and how
/// many band voxels satisfy `|grad S| = 1` within [`EIKONAL_TOLERANCE`].
pub fn diagnose(sdf: &SdfGrid) -> SdfDiagnostics {
    let bg = sdf.background();
    let h = sdf.cell_size();
    let mut band_voxels = 0;
    let mut non_finite = 0;
    let mut interior_voxels = 0;
    let mut eikonal_failures = 0;
    let mut kink_voxels = 0;
    let mut smooth_eikonal_failures = 0;
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    sdf.for_each_band_node(|ijk, s| {
        band_voxels += 1;
        if !s.is_finite() {
            non_finite += 1;
            return;
        }
        lo = lo.min(s);
        hi = hi.max(s);
        let mut grad2 = 0.0f32;
        let mut kink = false;
        for axis in 0..3 {
            let a = sdf.value(step(ijk, 2 * axis));
            let b = sdf.value(step(ijk, 2 * axis + 1));
            if !(a.abs() < bg && b.abs() < bg) {
                return;
            }
            let g = (b - a) / (2.0 * h);
            grad2 += g * g;
            kink |= ((a - 2.0 * s + b) / h).abs() > KINK_CELLS;
        }
        interior_voxels += 1;
        let bad = (grad2.sqrt() - 1.0).abs() > EIKONAL_TOLERANCE;
        eikonal_failures += bad as usize;
        if kink {
            kink_voxels += 1;
        } else {
            smooth_eikonal_failures += bad as usize;
        }
    });
    if lo > hi {
        (lo, hi) = (0.0, 0.0);
    }
    SdfDiagnostics {
        band_voxels,
        blocks: sdf.block_count(),
        non_finite,
        interior_voxels,
        eikonal_failures,
        eikonal_failure_percent: percent(eikonal_failures, interior_voxels),
        kink_voxels,
        smooth_eikonal_failures,
        smooth_eikonal_failure_percent: percent(smooth_eikonal_failures, interior_voxels - kink_voxels),
        min_value: lo,
        max_value: hi,
    }
}

impl fmt::Display for SdfDiagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "band voxels: {} in {} blocks, non-finite: {}",
            self.band_voxels, self.blocks, self.non_finite
        )?;
        writeln!(
            f,
            "eikonal |grad S| outside [{:.2}, {:.2}]: {:.3}% of {} interior band voxels",
            1.0 - EIKONAL_TOLERANCE,
            1.0 + EIKONAL_TOLERANCE,
            self.eikonal_failure_percent,
            self.interior_voxels
        )?;
        writeln!(
            f,
            "  excluding {} kink voxels: {:.3}%",
            self.kink_voxels, self.smooth_eikonal_failure_percent
        )?;
        write!(f, "S range: [{}, {}]", self.min_value, self.max_value)
    }
}
