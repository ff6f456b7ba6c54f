//! Density targets (paper section 5.2, eq. 3).
//!
//! `E = 1/2 sum_v (Ds(v) - Dt(v))^2`, and the force on point `i` is
//! `F_i = -dE/dP_i`. With `Dd = Ds - Dt`, the point's cell fraction `f` and
//! `a = 1 - f`, in grid units
//!
//! ```text
//! Fx = ay az (Dd(x,y,z) - Dd(x+1,y,z)) + fy az (Dd(x,y+1,z) - Dd(x+1,y+1,z))
//!    + ay fz (Dd(x,y,z+1) - Dd(x+1,y,z+1)) + fy fz (Dd(x,y+1,z+1) - Dd(x+1,y+1,z+1))
//! ```
//!
//! and `Fy`, `Fz` likewise; world-unit forces are these divided by `h`.
//! `E` is not differentiable where a coordinate lies exactly on a grid plane;
//! that component is taken as exactly 0 there.

use hair_core::Vec3;
use rayon::prelude::*;

use crate::sample::collect_located;
use crate::{BlockCoord, BlockReader, CellPoint, Grid, GridError, block_order};

/// `E = 1/2 sum_v (Ds - Dt)^2` over every vertex active in either grid
/// (f64, summed per block, then over blocks in canonical order).
pub fn density_target_energy<G: Grid, H: Grid>(simulated: &G, target: &H) -> Result<f64, GridError> {
    simulated.geometry().check_same(target.geometry())?;
    let mut keys: Vec<BlockCoord> = simulated.active_blocks();
    keys.extend(target.active_blocks());
    keys.sort_unstable_by_key(block_order);
    keys.dedup();
    let (bs, bt) = (simulated.background(), target.background());
    let per_block: Vec<f64> = keys
        .par_iter()
        .map(|&b| {
            let (s, t) = (simulated.block(b), target.block(b));
            (0..512)
                .map(|i| {
                    let d = f64::from(s.map_or(bs, |x| x[i])) - f64::from(t.map_or(bt, |x| x[i]));
                    0.5 * d * d
                })
                .sum::<f64>()
        })
        .collect();
    Ok(per_block.iter().sum())
}

/// Forces `F_i = -dE/dP_i` (world units: per unit length) on the points that
/// were splatted into `simulated`, pulling its density toward `target`.
/// Components whose coordinate lies exactly on a grid plane are 0. Scale by
/// a strength in the caller.
pub fn density_target_forces<G: Grid, H: Grid>(
    simulated: &G,
    target: &H,
    points_world: &[Vec3],
) -> Result<Vec<Vec3>, GridError> {
    simulated.geometry().check_same(target.geometry())?;
    let geometry = simulated.geometry();
    let inv_h = 1.0 / geometry.cell_size();
    // Chunks in strand order, each with its own one-block caches.
    let out: Vec<Option<Vec3>> = points_world
        .par_chunks(1024)
        .flat_map_iter(|chunk| {
            let mut rs = BlockReader::new(simulated);
            let mut rt = BlockReader::new(target);
            chunk.iter().map(move |p| {
                let c = geometry.locate(p)?;
                Some(target_force_at(
                    &c,
                    &rs.cell_values(c.lower),
                    &rt.cell_values(c.lower),
                    inv_h,
                ))
            })
        })
        .collect();
    collect_located(simulated, points_world, out)
}

/// The force `-dE/dP` of [`density_target_forces`] on a point in cell `c`,
/// from the cell's corner values of the simulated (`s`) and target (`t`)
/// densities, `inv_h` the inverse cell size: for callers that visit the
/// points in their own order.
#[inline]
pub fn target_force_at(c: &CellPoint, s: &[f32; 8], t: &[f32; 8], inv_h: f32) -> Vec3 {
    let dd: [f32; 8] = std::array::from_fn(|k| s[k] - t[k]);
    // -dE/dp is minus the gradient of the interpolant of Dd.
    let g = crate::sample::gradient_grid(c, &dd);
    Vec3::from(std::array::from_fn::<f32, 3, _>(|k| {
        if c.frac[k] == 0.0 { 0.0 } else { -g[k] * inv_h }
    }))
}
