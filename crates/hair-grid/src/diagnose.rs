//! Summary statistics of a grid, shared by tests and the CLI (like
//! OpenVDB's `checkLevelSet`).

use rayon::prelude::*;

use crate::Grid;

/// What [`diagnose`] found in a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct GridDiagnosis {
    /// Active 8^3 blocks.
    pub active_blocks: usize,
    /// Sum of all values (f64, block order).
    pub total: f64,
    /// Smallest finite value in active blocks (`+inf` when none).
    pub min: f32,
    /// Largest finite value in active blocks (`-inf` when none).
    pub max: f32,
    /// Vertices of active blocks whose value differs from the background.
    pub non_background: usize,
    /// NaN or infinite values (should be 0).
    pub non_finite: usize,
    /// Bytes held by the grid.
    pub memory_bytes: usize,
}

/// Scans every active block of `grid` (in parallel, reduced in block order).
pub fn diagnose<G: Grid>(grid: &G) -> GridDiagnosis {
    let bg = grid.background();
    let blocks = grid.active_blocks();
    let per_block: Vec<(f64, f32, f32, usize, usize)> = blocks
        .par_iter()
        .map(|&b| {
            let mut acc = (0.0f64, f32::INFINITY, f32::NEG_INFINITY, 0usize, 0usize);
            if let Some(blk) = grid.block(b) {
                for &x in blk.iter() {
                    if x.is_finite() {
                        acc.0 += f64::from(x);
                        acc.1 = acc.1.min(x);
                        acc.2 = acc.2.max(x);
                    } else {
                        acc.4 += 1;
                    }
                    if x != bg {
                        acc.3 += 1;
                    }
                }
            }
            acc
        })
        .collect();
    let mut d = GridDiagnosis {
        active_blocks: blocks.len(),
        total: 0.0,
        min: f32::INFINITY,
        max: f32::NEG_INFINITY,
        non_background: 0,
        non_finite: 0,
        memory_bytes: grid.memory_bytes(),
    };
    for (t, lo, hi, nb, nf) in per_block {
        d.total += t;
        d.min = d.min.min(lo);
        d.max = d.max.max(hi);
        d.non_background += nb;
        d.non_finite += nf;
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GridGeometry, SparseGrid};
    use hair_core::Vec3;

    #[test]
    fn diagnosis_counts_values_and_non_finite_entries() {
        let mut g = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 1.0).unwrap());
        g.set([0, 0, 0], 2.0).unwrap();
        g.set([9, 0, 0], -1.0).unwrap();
        g.set([1, 0, 0], f32::NAN).unwrap();
        let d = diagnose(&g);
        assert_eq!(d.active_blocks, 2);
        assert_eq!(d.total, 1.0);
        assert_eq!((d.min, d.max), (-1.0, 2.0));
        assert_eq!(d.non_background, 3);
        assert_eq!(d.non_finite, 1);
        assert!(d.memory_bytes >= 2 * 2048);
    }

    #[test]
    fn empty_grid_diagnosis() {
        let g = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 1.0).unwrap());
        let d = diagnose(&g);
        assert_eq!((d.active_blocks, d.non_background, d.non_finite), (0, 0, 0));
        assert_eq!(d.total, 0.0);
    }
}
