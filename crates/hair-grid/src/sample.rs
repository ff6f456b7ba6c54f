//! Trilinear sampling and gradients of a grid at world points.

use hair_core::Vec3;
use rayon::prelude::*;

use crate::{CellPoint, Grid, GridError};

/// Trilinear interpolation of the 8 corner values of a cell (what
/// [`sample`] computes from [`Grid::cell_values`]).
#[inline]
pub fn interpolate(c: &CellPoint, values: &[f32; 8]) -> f32 {
    let w = c.weights();
    (0..8).map(|k| w[k] * values[k]).sum()
}

/// Gradient of the trilinear interpolant in grid units (per cell).
#[inline]
pub(crate) fn gradient_grid(c: &CellPoint, d: &[f32; 8]) -> [f32; 3] {
    let [fx, fy, fz] = c.frac;
    let (gx, gy, gz) = (1.0 - fx, 1.0 - fy, 1.0 - fz);
    // Differences along each axis of the cell's 4 edges.
    let dx = [d[1] - d[0], d[3] - d[2], d[5] - d[4], d[7] - d[6]];
    let dy = [d[2] - d[0], d[3] - d[1], d[6] - d[4], d[7] - d[5]];
    let dz = [d[4] - d[0], d[5] - d[1], d[6] - d[2], d[7] - d[3]];
    [
        gy * gz * dx[0] + fy * gz * dx[1] + gy * fz * dx[2] + fy * fz * dx[3],
        gx * gz * dy[0] + fx * gz * dy[1] + gx * fz * dy[2] + fx * fz * dy[3],
        gx * gy * dz[0] + fx * gy * dz[1] + gx * fy * dz[2] + fx * fy * dz[3],
    ]
}

/// Trilinear value of `grid` at a world point; `None` when the point cannot
/// be located (non-finite or out of range).
#[inline]
pub fn sample<G: Grid + ?Sized>(grid: &G, p_world: &Vec3) -> Option<f32> {
    let c = grid.geometry().locate(p_world)?;
    Some(interpolate(&c, &grid.cell_values(c.lower)))
}

/// Gradient (world units: per unit length) of the trilinear interpolant at
/// a world point. On a grid plane the one-sided derivative of the cell above
/// is taken.
#[inline]
pub fn sample_gradient<G: Grid + ?Sized>(grid: &G, p_world: &Vec3) -> Option<Vec3> {
    let c = grid.geometry().locate(p_world)?;
    let g = gradient_grid(&c, &grid.cell_values(c.lower));
    Some(Vec3::from(g) / grid.geometry().cell_size())
}

/// [`sample`] at many points in parallel; an error names the first point
/// that cannot be located.
pub fn sample_many<G: Grid>(grid: &G, points_world: &[Vec3]) -> Result<Vec<f32>, GridError> {
    let out: Vec<Option<f32>> = points_world.par_iter().map(|p| sample(grid, p)).collect();
    collect_located(grid, points_world, out)
}

/// [`sample_gradient`] at many points in parallel.
pub fn sample_gradient_many<G: Grid>(grid: &G, points_world: &[Vec3]) -> Result<Vec<Vec3>, GridError> {
    let out: Vec<Option<Vec3>> = points_world
        .par_iter()
        .map(|p| sample_gradient(grid, p))
        .collect();
    collect_located(grid, points_world, out)
}

/// The values of `out` (one per point of `points_world`, `None` where a
/// point could not be located in `grid`), or the error naming the first
/// point that could not: for callers that sample points their own way.
pub fn collect_located<G: Grid, T>(
    grid: &G,
    points_world: &[Vec3],
    out: Vec<Option<T>>,
) -> Result<Vec<T>, GridError> {
    if let Some(i) = out.iter().position(Option::is_none) {
        return Err(grid
            .geometry()
            .try_locate(i, &points_world[i])
            .err()
            .unwrap_or(GridError::BadVertex([0; 3])));
    }
    Ok(out.into_iter().flatten().collect())
}
