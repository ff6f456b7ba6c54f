//! Grid geometry: origin, cell size and the world <-> grid conversion.

use hair_core::Vec3;

use crate::GridError;

/// Integer index of a grid vertex `(x, y, z)`; vertex `v` sits at
/// `origin + v * h` in world space.
pub type Vertex = [i32; 3];

/// Largest absolute grid coordinate (in cells) a point may have: `2^22`
/// (8 km at 2 mm cells).
///
/// Packed block keys address vertices in `[-2^23, 2^23)`, so grids built
/// from such points can still grow (stencils, smoothing) by `2^22` cells
/// before a block is refused.
pub const MAX_GRID_COORD: f64 = (1u32 << 22) as f64;

/// Placement of a Cartesian grid in world space.
///
/// A world point `p_world` has grid coordinates `p_grid = (p_world - origin) / h`.
/// Conversions are done in `f64`, so a point `1e4` cells away from the origin
/// still gets its cell fraction to about `1e-12`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridGeometry {
    origin_world: Vec3,
    cell_size_m: f32,
}

/// A point located in the grid: the lower corner of its cell and the fraction
/// within the cell, each component in `[0, 1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellPoint {
    /// Lower corner `(floor(p.x), floor(p.y), floor(p.z))` of the cell.
    pub lower: Vertex,
    /// `p - lower`, each component in `[0, 1)`.
    pub frac: [f32; 3],
}

impl CellPoint {
    /// The eight tent weights (paper eq. 1) of the cell corners, in the order
    /// `dx + 2*dy + 4*dz` for the corner `lower + (dx, dy, dz)`.
    #[inline]
    pub fn weights(&self) -> [f32; 8] {
        let [fx, fy, fz] = self.frac;
        let (gx, gy, gz) = (1.0 - fx, 1.0 - fy, 1.0 - fz);
        let (w00, w10, w01, w11) = (gy * gz, fy * gz, gy * fz, fy * fz);
        [
            gx * w00,
            fx * w00,
            gx * w10,
            fx * w10,
            gx * w01,
            fx * w01,
            gx * w11,
            fx * w11,
        ]
    }
}

/// Cells the box of a grid's points may hold (1 GiB of `f32` were it
/// dense): a sparse grid allocates only the blocks its points touch, but a
/// box this large means the cell size is in the wrong unit (a groom in
/// centimetres given a cell in metres), and its splat, smoothing or export
/// would run for minutes and take gigabytes before failing.
pub const MAX_BOX_CELLS: f64 = (1u64 << 28) as f64;

impl GridGeometry {
    /// Refuses, before anything is splatted, points whose box `lo..hi`
    /// grown by `margin_cells` cells on every side would hold more than
    /// [`MAX_BOX_CELLS`] cells of this grid.
    pub fn check_box(&self, lo: Vec3, hi: Vec3, margin_cells: f64) -> Result<(), GridError> {
        let extent = hi - lo;
        let cell = self.cell_size_m;
        let cells: [f64; 3] =
            std::array::from_fn(|k| (f64::from(extent[k]) / f64::from(cell)).ceil() + 2.0 * margin_cells);
        let count = cells.iter().product::<f64>();
        if count.is_nan() || count > MAX_BOX_CELLS {
            return Err(GridError::BoxTooLarge {
                extent: extent.into(),
                cells,
                cell,
                count,
                limit: MAX_BOX_CELLS,
                hint: box_hint(&cells, margin_cells, extent.max()),
            });
        }
        Ok(())
    }

    /// A grid with the given world origin (position of vertex `(0, 0, 0)`) and
    /// cell size `h`.
    pub fn new(origin_world: Vec3, cell_size_m: f32) -> Result<Self, GridError> {
        if !(cell_size_m.is_finite() && cell_size_m > 0.0) {
            return Err(GridError::BadCellSize(cell_size_m));
        }
        if !origin_world.iter().all(|c| c.is_finite()) {
            return Err(GridError::BadOrigin(origin_world.into()));
        }
        Ok(GridGeometry {
            origin_world,
            cell_size_m,
        })
    }

    /// The same origin with another cell size (coarse-to-fine schedules).
    pub fn with_cell_size(&self, cell_size_m: f32) -> Result<Self, GridError> {
        Self::new(self.origin_world, cell_size_m)
    }

    /// World position of vertex `(0, 0, 0)`.
    pub fn origin(&self) -> Vec3 {
        self.origin_world
    }

    /// Cell size `h` in world units.
    pub fn cell_size(&self) -> f32 {
        self.cell_size_m
    }

    /// Grid coordinates `(p_world - origin) / h`, in `f64`.
    #[inline]
    pub fn to_grid(&self, p_world: &Vec3) -> [f64; 3] {
        let h = f64::from(self.cell_size_m);
        std::array::from_fn(|k| (f64::from(p_world[k]) - f64::from(self.origin_world[k])) / h)
    }

    /// World position `origin + p_grid * h` of grid coordinates.
    #[inline]
    pub fn to_world(&self, p_grid: [f64; 3]) -> Vec3 {
        let h = f64::from(self.cell_size_m);
        Vec3::from_fn(|k, _| (f64::from(self.origin_world[k]) + p_grid[k] * h) as f32)
    }

    /// World position of a vertex.
    #[inline]
    pub fn vertex_to_world(&self, v: Vertex) -> Vec3 {
        self.to_world(v.map(f64::from))
    }

    /// Locates a world point: its cell and fraction. `None` when the point is
    /// not finite or is more than [`MAX_GRID_COORD`] cells from the origin.
    #[inline]
    pub fn locate(&self, p_world: &Vec3) -> Option<CellPoint> {
        let g = self.to_grid(p_world);
        let mut lower = [0i32; 3];
        let mut frac = [0f32; 3];
        for k in 0..3 {
            if !g[k].is_finite() || g[k].abs() >= MAX_GRID_COORD {
                return None;
            }
            // `f64::floor` is a libm call without SSE4.1; |g| < 2^22 here,
            // so truncation through i64 is exact.
            let t = g[k] as i64 as f64;
            let fl = if t > g[k] { t - 1.0 } else { t };
            let f = (g[k] - fl) as f32;
            // A fraction just below 1 may round up to 1.0 in f32: the point is
            // then on the next plane.
            if f >= 1.0 {
                lower[k] = fl as i32 + 1;
                frac[k] = 0.0;
            } else {
                lower[k] = fl as i32;
                frac[k] = f;
            }
        }
        Some(CellPoint { lower, frac })
    }

    /// Like [`GridGeometry::locate`] but with a typed error naming point `index`.
    pub fn try_locate(&self, index: usize, p_world: &Vec3) -> Result<CellPoint, GridError> {
        self.locate(p_world).ok_or_else(|| {
            if p_world.iter().all(|c| c.is_finite()) {
                GridError::OutOfRange {
                    index,
                    value: (*p_world).into(),
                    max: MAX_GRID_COORD,
                }
            } else {
                GridError::NonFinite {
                    index,
                    value: (*p_world).into(),
                }
            }
        })
    }

    /// The smallest vertex box `(min, max)` (inclusive) holding every stencil
    /// vertex of `points`, grown by `pad` vertices on every side. `None` for no
    /// points; an error names the first point that cannot be located.
    pub fn vertex_bounds(&self, points: &[Vec3], pad: i32) -> Result<Option<(Vertex, Vertex)>, GridError> {
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        for (i, p) in points.iter().enumerate() {
            let c = self.try_locate(i, p)?;
            for k in 0..3 {
                lo[k] = lo[k].min(c.lower[k]);
                hi[k] = hi[k].max(c.lower[k] + 1);
            }
        }
        if points.is_empty() {
            return Ok(None);
        }
        Ok(Some((lo.map(|c| c - pad), hi.map(|c| c + pad))))
    }

    /// `Ok` when `other` is the same geometry; otherwise the
    /// [`GridError::GeometryMismatch`] naming both, for operations that
    /// combine grids vertex by vertex.
    pub fn check_same(&self, other: &GridGeometry) -> Result<(), GridError> {
        if self == other {
            Ok(())
        } else {
            Err(GridError::GeometryMismatch(format!("{self:?} vs {other:?}")))
        }
    }
}

/// What to change when a box is too large: with the margin (band, smoothing
/// radius) making most of its cells, a finer cell only makes it worse.
fn box_hint(cells: &[f64; 3], margin_cells: f64, largest_side: f32) -> String {
    let margin_share = cells.iter().map(|c| 2.0 * margin_cells / c).fold(0.0, f64::max);
    if margin_share > 0.5 {
        format!(
            "{margin_cells:.0} cells of margin on each side (the band and smoothing around the points) make most of it: \
             lower them, or use a coarser cell"
        )
    } else {
        format!(
            "the cell size is in the points' unit (a cell of {:.3} gives about 200 cells across them)",
            largest_side / 200.0
        )
    }
}
