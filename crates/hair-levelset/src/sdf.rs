//! The narrow-band signed distance grid: storage, lookups, normals, sampling.

use std::path::Path;

use hair_core::Vec3;
use hair_grid::hash::{BlockKey, BlockMap};
use hair_grid::{DenseArray, GridGeometry};

use crate::blocks::{BLOCK_LEN, join, split, step};
use crate::{LevelSetError, Order, write_npy_f32};

/// Largest dense export accepted (2^31 values), as in hair-grid.
const MAX_EXPORT: u64 = 1 << 31;

/// A signed distance field `S` (world units, negative inside the hair) stored
/// in 8^3 blocks where the narrow band goes.
///
/// Node `[x, y, z]` sits at `origin + cell_size * (x, y, z)`, the same nodes as
/// the density grid it came from. Within the band `|S| < band_cells *
/// cell_size`; everywhere else `S` is clamped to `+-band_cells * cell_size`
/// (OpenVDB's background convention), with the sign kept per block.
#[derive(Debug, Clone)]
pub struct SdfGrid {
    geometry: GridGeometry,
    band_cells: u32,
    iso: f32,
    order: Order,
    keys: Vec<[i32; 3]>,
    lookup: BlockMap<u32>,
    values: Vec<[f32; BLOCK_LEN]>,
    /// Blocks without band nodes that lie inside the hair (`S = -background`).
    inside_tiles: BlockMap<()>,
    source_bounds: Option<([i32; 3], [i32; 3])>,
}

impl SdfGrid {
    #[allow(
        clippy::too_many_arguments,
        reason = "the parts of the grid, as the builder has them"
    )]
    pub(crate) fn from_parts(
        geometry: GridGeometry,
        band_cells: u32,
        iso: f32,
        order: Order,
        keys: Vec<[i32; 3]>,
        values: Vec<[f32; BLOCK_LEN]>,
        inside_tiles: BlockMap<()>,
        source_bounds: Option<([i32; 3], [i32; 3])>,
    ) -> Self {
        let lookup = keys
            .iter()
            .enumerate()
            .map(|(i, &k)| (BlockKey::new(k), i as u32))
            .collect();
        Self {
            geometry,
            band_cells,
            iso,
            order,
            keys,
            lookup,
            values,
            inside_tiles,
            source_bounds,
        }
    }

    /// Placement of the grid (that of the density grid it came from).
    pub fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    /// Edge length of a cell, in world units.
    pub fn cell_size(&self) -> f32 {
        self.geometry.cell_size()
    }

    /// Half-width of the band in cells (`K`).
    pub fn band_cells(&self) -> u32 {
        self.band_cells
    }

    /// The iso value the shell was extracted at.
    pub fn iso(&self) -> f32 {
        self.iso
    }

    /// The upwind order the band was marched with.
    pub fn order(&self) -> Order {
        self.order
    }

    /// The clamp value `K * cell_size`: `|S|` equals it outside the band.
    pub fn background(&self) -> f32 {
        self.band_cells as f32 * self.cell_size()
    }

    /// Number of stored 8^3 blocks (those the band touches).
    pub fn block_count(&self) -> usize {
        self.keys.len()
    }

    /// Inclusive node bounds of the active blocks of the density grid this
    /// field came from (`None` if it had none): the natural box for a dense export.
    pub fn source_bounds(&self) -> Option<([i32; 3], [i32; 3])> {
        self.source_bounds
    }

    /// Inclusive node bounds of the stored blocks (`None` if none are stored).
    pub fn stored_bounds(&self) -> Option<([i32; 3], [i32; 3])> {
        let mut it = self.keys.iter();
        let first = *it.next()?;
        let (lo, hi) = it.fold((first, first), |(lo, hi), k| {
            (
                [lo[0].min(k[0]), lo[1].min(k[1]), lo[2].min(k[2])],
                [hi[0].max(k[0]), hi[1].max(k[1]), hi[2].max(k[2])],
            )
        });
        Some((join(lo, 0), join(hi, BLOCK_LEN - 1)))
    }

    /// `S` at a node (world units); `+-background()` outside the band.
    pub fn value(&self, ijk: [i32; 3]) -> f32 {
        let (key, local) = split(ijk);
        let key = BlockKey::new(key);
        match self.lookup.get(&key) {
            Some(&b) => self.values[b as usize][local],
            None if self.inside_tiles.contains_key(&key) => -self.background(),
            None => self.background(),
        }
    }

    /// Whether a node lies strictly inside the band (`|S| < background()`).
    pub fn in_band(&self, ijk: [i32; 3]) -> bool {
        self.value(ijk).abs() < self.background()
    }

    /// Whether a node is inside the hair (`S < 0`, i.e. density above the iso value).
    pub fn is_inside(&self, ijk: [i32; 3]) -> bool {
        self.value(ijk) < 0.0
    }

    /// Calls `f(node, S)` for every band node, block by block in a fixed order.
    pub fn for_each_band_node(&self, mut f: impl FnMut([i32; 3], f32)) {
        let bg = self.background();
        for (key, block) in self.keys.iter().zip(&self.values) {
            for (l, &s) in block.iter().enumerate() {
                if s.abs() < bg || !s.is_finite() {
                    f(join(*key, l), s);
                }
            }
        }
    }

    /// Number of band nodes.
    pub fn band_voxel_count(&self) -> usize {
        let mut n = 0;
        self.for_each_band_node(|_, _| n += 1);
        n
    }

    /// `grad S` at a node (dimensionless; unit length where `S` is exact):
    /// central differences where both neighbours along an axis are in the
    /// band, one-sided where only one is, zero along an axis with none.
    /// Zero at nodes outside the band.
    pub fn gradient_at_node(&self, ijk: [i32; 3]) -> Vec3 {
        let s0 = self.value(ijk);
        let bg = self.background();
        if s0.abs() >= bg {
            return Vec3::zeros();
        }
        let h = self.cell_size();
        let mut g = Vec3::zeros();
        for axis in 0..3 {
            let lo = self.value(step(ijk, 2 * axis));
            let hi = self.value(step(ijk, 2 * axis + 1));
            g[axis] = match (lo.abs() < bg, hi.abs() < bg) {
                (true, true) => (hi - lo) / (2.0 * h),
                (true, false) => (s0 - lo) / h,
                (false, true) => (hi - s0) / h,
                (false, false) => 0.0,
            };
        }
        g
    }

    /// The shading normal `N = grad S / |grad S|` at a node, pointing out of
    /// the hair; `None` outside the band or where the gradient vanishes.
    pub fn normal_at_node(&self, ijk: [i32; 3]) -> Option<Vec3> {
        normalized(self.gradient_at_node(ijk))
    }

    /// The node below `p_world` and the fractional position in its cell.
    /// Points hair-grid cannot locate (non-finite, absurdly far) read as the
    /// background cell, far outside.
    fn cell_of(&self, p_world: &Vec3) -> Option<([i32; 3], [f32; 3])> {
        let c = self.geometry.locate(p_world)?;
        Some((c.lower, c.frac))
    }

    /// Trilinear blend of a per-node quantity over the cell holding `p_world`.
    fn trilinear<T>(&self, p_world: &Vec3, zero: T, mut at: impl FnMut([i32; 3]) -> T) -> T
    where
        T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
    {
        let Some((b, f)) = self.cell_of(p_world) else {
            return zero;
        };
        let mut acc = zero;
        for corner in 0..8 {
            let o = [corner & 1, (corner >> 1) & 1, corner >> 2];
            let w: f32 = (0..3)
                .map(|a| if o[a] == 1 { f[a] } else { 1.0 - f[a] })
                .product();
            acc = acc + at([b[0] + o[0], b[1] + o[1], b[2] + o[2]]) * w;
        }
        acc
    }

    /// `S` at an arbitrary world point, trilinear between nodes; `None` for
    /// a point hair-grid cannot locate (non-finite or out of range).
    pub fn sample(&self, p_world: &Vec3) -> Option<f32> {
        self.cell_of(p_world)?;
        Some(self.trilinear(p_world, 0.0, |ijk| self.value(ijk)))
    }

    /// The normal at an arbitrary world point: node gradients blended
    /// trilinearly, then normalised; `None` where no corner is in the band.
    pub fn sample_normal(&self, p_world: &Vec3) -> Option<Vec3> {
        normalized(self.trilinear(p_world, Vec3::zeros(), |ijk| self.gradient_at_node(ijk)))
    }

    /// `S` on the nodes `vmin ..= vmax` as a hair-grid [`DenseArray`]
    /// (C order `[nz, ny, nx]`, origin and cell size attached).
    pub fn to_dense_box(&self, vmin: [i32; 3], vmax: [i32; 3]) -> Result<DenseArray, LevelSetError> {
        let dims = export_dims(vmin, vmax)?;
        let mut data = Vec::with_capacity(dims.iter().product());
        for_each_in_box(vmin, dims, |ijk| data.push(self.value(ijk)));
        let h = f64::from(self.cell_size());
        let o = self.geometry.origin();
        Ok(DenseArray {
            data,
            shape: [dims[2], dims[1], dims[0]],
            vertex_min: vmin,
            origin_world: std::array::from_fn(|k| f64::from(o[k]) + f64::from(vmin[k]) * h),
            cell_size: self.cell_size(),
        })
    }

    /// Node normals on `vmin ..= vmax`, x fastest, three values per node (C
    /// order `[nz, ny, nx, 3]`), zero where undefined (outside the band).
    pub fn normals_dense_box(&self, vmin: [i32; 3], vmax: [i32; 3]) -> Result<Vec<f32>, LevelSetError> {
        let dims = export_dims(vmin, vmax)?;
        let mut out = Vec::with_capacity(3 * dims.iter().product::<usize>());
        for_each_in_box(vmin, dims, |ijk| {
            let n = self.normal_at_node(ijk).unwrap_or_else(Vec3::zeros);
            out.extend_from_slice(&[n.x, n.y, n.z]);
        });
        Ok(out)
    }

    /// Writes `S` on `vmin ..= vmax` as `.npy` (`<f4`, shape `(nz, ny, nx)`).
    pub fn save_sdf_npy(&self, path: &Path, vmin: [i32; 3], vmax: [i32; 3]) -> Result<(), LevelSetError> {
        let dense = self.to_dense_box(vmin, vmax)?;
        write_npy_f32(path, &dense.shape, &dense.data)
    }

    /// Writes the node normals on `vmin ..= vmax` as `.npy` (`<f4`, shape `(nz, ny, nx, 3)`).
    pub fn save_normals_npy(&self, path: &Path, vmin: [i32; 3], vmax: [i32; 3]) -> Result<(), LevelSetError> {
        let dims = export_dims(vmin, vmax)?;
        let data = self.normals_dense_box(vmin, vmax)?;
        write_npy_f32(path, &[dims[2], dims[1], dims[0], 3], &data)
    }
}

/// Node counts per axis of `vmin ..= vmax` (zero when `vmax < vmin`), checked against the export limit.
fn export_dims(vmin: [i32; 3], vmax: [i32; 3]) -> Result<[usize; 3], LevelSetError> {
    let n: [u64; 3] = std::array::from_fn(|k| (i64::from(vmax[k]) - i64::from(vmin[k]) + 1).max(0) as u64);
    if n.iter()
        .try_fold(1u64, |acc, &x| acc.checked_mul(x))
        .is_none_or(|c| 3 * c > MAX_EXPORT)
    {
        return Err(LevelSetError::BadRegion { min: vmin, max: vmax });
    }
    Ok(n.map(|x| x as usize))
}

fn for_each_in_box(min: [i32; 3], dims: [usize; 3], mut f: impl FnMut([i32; 3])) {
    for z in 0..dims[2] as i32 {
        for y in 0..dims[1] as i32 {
            for x in 0..dims[0] as i32 {
                f([min[0] + x, min[1] + y, min[2] + z]);
            }
        }
    }
}

fn normalized(g: Vec3) -> Option<Vec3> {
    let n = g.norm();
    (n > 0.0 && n.is_finite()).then(|| g / n)
}
