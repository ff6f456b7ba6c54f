//! The momentum-conserving smoothing filter of the velocity grid (paper
//! section 5.1).
//!
//! The separable kernel `[1, 2, 1] / 4` is applied along x, then y, then z,
//! `passes` times, to momentum `D * V` and to density `D` alike; velocity is
//! divided out afterwards. Each 1-D pass hands every value out with weights
//! summing to 1, so total momentum and total density are unchanged, and
//! since `|m|^2 / d` is jointly convex and 1-homogeneous the grid kinetic
//! energy `1/2 sum |M|^2 / D` can only fall. Blocks that the kernel spreads
//! into are activated, so nothing is lost at block boundaries.

use rayon::prelude::*;

use crate::{Block, BlockCoord, Grid, GridError, VelocityGrid, block_order};

/// Stride of one step along each axis inside a block.
const STRIDE: [usize; 3] = [1, 8, 64];

/// Local indices of the 64 starts of the lines along `axis` (the face at
/// layer 0 normal to `axis`).
fn line_starts(axis: usize) -> [usize; 64] {
    // The two axes other than `axis`, as strides.
    let (u, v) = match axis {
        0 => (8, 64),
        1 => (1, 64),
        _ => (1, 8),
    };
    std::array::from_fn(|k| (k & 7) * u + (k >> 3) * v)
}

/// Whether the face `layer` (0 or 7) normal to `axis` holds a value other
/// than `bg`.
fn face_differs(blk: &Block, starts: &[usize; 64], stride: usize, layer: usize, bg: f32) -> bool {
    starts.iter().any(|&i| blk[i + layer * stride] != bg)
}

/// One pass of `[1, 2, 1] / 4` along `axis` (0, 1 or 2), into a new grid.
pub fn filter_121<G: Grid>(input: &G, axis: usize) -> Result<G, GridError> {
    let mut out = input.empty_like();
    filter_121_into(input, axis, &mut out)?;
    Ok(out)
}

/// One pass of `[1, 2, 1] / 4` along `axis` into `out`, which is cleared
/// first (reusing its memory: no allocation once it has grown).
pub fn filter_121_into<G: Grid>(input: &G, axis: usize, out: &mut G) -> Result<(), GridError> {
    out.clear();
    let axis = axis.min(2);
    let bg = input.background();
    let s = STRIDE[axis];
    let starts = line_starts(axis);
    let step = |b: BlockCoord, d: i32| {
        let mut n = b;
        n[axis] += d;
        n
    };
    let active = input.active_blocks();
    let mut dest = active.clone();
    for &b in &active {
        if let Some(blk) = input.block(b) {
            if face_differs(blk, &starts, s, 0, bg) {
                dest.push(step(b, -1));
            }
            if face_differs(blk, &starts, s, 7, bg) {
                dest.push(step(b, 1));
            }
        }
    }
    dest.sort_unstable_by_key(block_order);
    dest.dedup();
    // Every value of every destination block is written below, so fresh
    // blocks need no filling first.
    let blocks = out.activate_blocks(&dest)?;
    let background: Block = [bg; 512];
    blocks
        .into_par_iter()
        .zip(dest.par_iter())
        .for_each(|((o, _), &b)| {
            let cur = input.block(b).unwrap_or(&background);
            let prev = input.block(step(b, -1)).unwrap_or(&background);
            let next = input.block(step(b, 1)).unwrap_or(&background);
            for &l in &starts {
                let mut line = [0f32; 10];
                line[0] = prev[l + 7 * s];
                for k in 0..8 {
                    line[k + 1] = cur[l + k * s];
                }
                line[9] = next[l];
                for k in 0..8 {
                    o[l + k * s] = (0.25 * line[k] + 0.5 * line[k + 1]) + 0.25 * line[k + 2];
                }
            }
        });
    Ok(())
}

/// `passes` rounds of the separable `[1, 2, 1] / 4` filter (x, y, z) on one grid.
pub fn smooth<G: Grid>(input: &G, passes: usize) -> Result<G, GridError> {
    let mut a = input.empty_like();
    if passes == 0 {
        // A copy, built through the trait.
        let keys = input.active_blocks();
        let blocks = a.blocks_mut(&keys)?;
        for (o, b) in blocks.into_iter().zip(&keys) {
            if let Some(src) = input.block(*b) {
                o.copy_from_slice(src);
            }
        }
        return Ok(a);
    }
    // Ping-pong between two grids: input -> a, then a <-> b.
    let mut b = input.empty_like();
    filter_121_into(input, 0, &mut a)?;
    let mut in_a = true;
    for step in 1..3 * passes {
        if in_a {
            filter_121_into(&a, step % 3, &mut b)?;
        } else {
            filter_121_into(&b, step % 3, &mut a)?;
        }
        in_a = !in_a;
    }
    Ok(if in_a { a } else { b })
}

/// Filter passes of `[1, 2, 1] / 4` whose combined kernel has standard
/// deviation about `radius_cells` (each pass adds variance 1/2 per axis).
pub fn passes_for_radius(radius_cells: f32) -> usize {
    if radius_cells.is_finite() && radius_cells > 0.0 {
        (2.0 * radius_cells * radius_cells).ceil() as usize
    } else {
        0
    }
}

impl<G: Grid> VelocityGrid<G> {
    /// The momentum-conserving smoothing of paper section 5.1: `passes` rounds of
    /// the separable `[1, 2, 1] / 4` filter on momentum and on density.
    pub fn smoothed(&self, passes: usize) -> Result<Self, GridError> {
        let [mx, my, mz] = &self.momentum;
        Ok(VelocityGrid {
            density: smooth(&self.density, passes)?,
            momentum: [smooth(mx, passes)?, smooth(my, passes)?, smooth(mz, passes)?],
        })
    }
}
