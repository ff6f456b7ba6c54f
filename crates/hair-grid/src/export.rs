//! Dense export of a grid: a C-order copy of its values over a vertex box,
//! ready for the `.npy` writer ([`crate::save_npy`]).

use std::io::Write;
use std::path::Path;

use crate::{BLOCK_DIM, Grid, GridError, Vertex, block_origin};

/// Largest dense export accepted (2^31 values, 8 GiB).
const MAX_EXPORT: u64 = 1 << 31;

/// A dense copy of a grid over a vertex box, C order `[nz][ny][nx]`.
#[derive(Clone, Debug, PartialEq)]
pub struct DenseArray {
    /// Values, `x` fastest: index `(z * ny + y) * nx + x` relative to `vertex_min`.
    pub data: Vec<f32>,
    /// `[nz, ny, nx]`.
    pub shape: [usize; 3],
    /// Vertex of element `[0, 0, 0]`.
    pub vertex_min: Vertex,
    /// World position of element `[0, 0, 0]` (computed in f64).
    pub origin_world: [f64; 3],
    /// Cell size (spacing of the elements) in world units.
    pub cell_size: f32,
}

impl DenseArray {
    /// Value of the element at vertex `v`, if inside the box.
    pub fn get(&self, v: Vertex) -> Option<f32> {
        let r: [i64; 3] = std::array::from_fn(|k| i64::from(v[k]) - i64::from(self.vertex_min[k]));
        let [nz, ny, nx] = self.shape.map(|n| n as i64);
        if r[0] < 0 || r[1] < 0 || r[2] < 0 || r[0] >= nx || r[1] >= ny || r[2] >= nz {
            return None;
        }
        Some(self.data[((r[2] * ny + r[1]) * nx + r[0]) as usize])
    }

    /// Writes the array as `.npy` (format 1.0, `<f4`, C order, shape `(nz, ny, nx)`)
    /// with [`crate::write_npy`].
    pub fn write_npy<W: Write>(&self, w: W) -> std::io::Result<()> {
        crate::write_npy(w, &self.shape, &self.data)
    }

    /// [`DenseArray::write_npy`] to a file, atomically ([`crate::save_npy`]);
    /// errors name the file.
    pub fn save_npy(&self, path: &Path) -> Result<(), GridError> {
        crate::save_npy(path, &self.shape, &self.data)
    }
}

/// A dense copy of `grid` over the bounding box of its active blocks (an
/// empty `[0, 0, 0]` array for an empty grid). Vertices of inactive blocks
/// inside the box read as the background.
pub fn to_dense<G: Grid>(grid: &G) -> Result<DenseArray, GridError> {
    let blocks = grid.active_blocks();
    if blocks.is_empty() {
        return to_dense_box(grid, [0; 3], [-1; 3]);
    }
    let mut lo = [i32::MAX; 3];
    let mut hi = [i32::MIN; 3];
    for b in &blocks {
        let o = block_origin(*b);
        for k in 0..3 {
            lo[k] = lo[k].min(o[k]);
            hi[k] = hi[k].max(o[k] + BLOCK_DIM - 1);
        }
    }
    to_dense_box(grid, lo, hi)
}

/// A dense copy of `grid` over vertices `vmin ..= vmax` (empty when `vmax < vmin`).
pub fn to_dense_box<G: Grid>(grid: &G, vmin: Vertex, vmax: Vertex) -> Result<DenseArray, GridError> {
    let n: [u64; 3] = std::array::from_fn(|k| (i64::from(vmax[k]) - i64::from(vmin[k]) + 1).max(0) as u64);
    let count = n[0] * n[1] * n[2];
    if count > MAX_EXPORT {
        return Err(GridError::TooLarge {
            blocks: count.div_ceil(512),
            bytes: count * 4,
        });
    }
    let [nx, ny, nz] = n.map(|x| x as usize);
    let mut data = vec![grid.background(); nx * ny * nz];
    if count > 0 {
        for b in grid.active_blocks() {
            let Some(blk) = grid.block(b) else { continue };
            for (i, &val) in blk.iter().enumerate() {
                let v = crate::block_vertex(b, i);
                let r: [i64; 3] = std::array::from_fn(|k| i64::from(v[k]) - i64::from(vmin[k]));
                if (0..3).all(|k| r[k] >= 0 && (r[k] as u64) < n[k]) {
                    data[((r[2] as usize * ny) + r[1] as usize) * nx + r[0] as usize] = val;
                }
            }
        }
    }
    let g = grid.geometry();
    let h = f64::from(g.cell_size());
    let origin = g.origin();
    Ok(DenseArray {
        data,
        shape: [nz, ny, nx],
        vertex_min: vmin,
        origin_world: std::array::from_fn(|k| f64::from(origin[k]) + f64::from(vmin[k]) * h),
        cell_size: g.cell_size(),
    })
}
