//! Analytic shapes with known signed distance, and density fields whose iso
//! surface is exactly that shape: the fixtures of the tests, the benchmarks
//! and the accuracy report.

use hair_core::Vec3;
use hair_grid::{DenseGrid, Grid, GridError, GridGeometry, SparseGrid};

/// A shape whose exact signed distance is known in closed form.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A ball.
    Sphere {
        /// Centre (world units).
        center: Vec3,
        /// Radius (world units).
        radius: f32,
    },
    /// An axis-aligned box.
    Box {
        /// Centre (world units).
        center: Vec3,
        /// Half the edge lengths (world units).
        half_extent: Vec3,
    },
    /// A box with edges along three orthonormal `axes` (rows of the
    /// rotation from world to box frame), so that its faces, edges and
    /// corners are not aligned with the grid; see [`Shape::rotated_box`].
    RotatedBox {
        /// Centre (world units).
        center: Vec3,
        /// Half the edge lengths along the box axes (world units).
        half_extent: Vec3,
        /// Unit edge directions of the box, orthonormal.
        axes: [Vec3; 3],
    },
    /// A spherical shell `r0 <= |p - center| <= r1`, a stand-in for a hair
    /// layer on a head: thin, curved, hollow.
    Shell {
        /// Centre (world units).
        center: Vec3,
        /// Inner radius (world units).
        inner: f32,
        /// Outer radius (world units).
        outer: f32,
    },
}

impl Shape {
    /// A box rotated by `angle` radians about `axis` (any non-zero vector),
    /// by Rodrigues' formula.
    pub fn rotated_box(center: Vec3, half_extent: Vec3, axis: Vec3, angle: f32) -> Self {
        let k = axis.normalize();
        let (s, c) = angle.sin_cos();
        let rotate = |v: Vec3| v * c + k.cross(&v) * s + k * (k.dot(&v) * (1.0 - c));
        Shape::RotatedBox {
            center,
            half_extent,
            axes: [rotate(Vec3::x()), rotate(Vec3::y()), rotate(Vec3::z())],
        }
    }

    /// `|p - center|` in the box frame, for both box variants.
    fn box_frame(&self, p: &Vec3) -> Option<(Vec3, Vec3)> {
        match *self {
            Shape::Box { center, half_extent } => Some(((p - center).abs(), half_extent)),
            Shape::RotatedBox {
                center,
                half_extent,
                axes,
            } => {
                let d = p - center;
                Some((
                    Vec3::new(
                        axes[0].dot(&d).abs(),
                        axes[1].dot(&d).abs(),
                        axes[2].dot(&d).abs(),
                    ),
                    half_extent,
                ))
            }
            _ => None,
        }
    }

    /// For a box, the signed distances of `p` to the planes of its three
    /// nearest faces (positive outside), sorted ascending; `None` otherwise.
    pub fn box_face_offsets(&self, p: &Vec3) -> Option<[f32; 3]> {
        let (q, h) = self.box_frame(p)?;
        let mut d = [q.x - h.x, q.y - h.y, q.z - h.z];
        d.sort_by(f32::total_cmp);
        Some(d)
    }

    /// The exact signed distance (negative inside).
    pub fn exact_sdf(&self, p: &Vec3) -> f32 {
        match *self {
            Shape::Sphere { center, radius } => (p - center).norm() - radius,
            Shape::Box { .. } | Shape::RotatedBox { .. } => {
                let (q, h) = self.box_frame(p).unwrap_or((Vec3::zeros(), Vec3::zeros()));
                let q = q - h;
                let outside = q.sup(&Vec3::zeros()).norm();
                outside + q.max().min(0.0)
            }
            Shape::Shell { center, inner, outer } => {
                let r = (p - center).norm();
                (inner - r).max(r - outer)
            }
        }
    }

    /// Whether `p` is on the shape's medial axis within `tol` (world units):
    /// where the gradient of the exact distance is discontinuous.
    pub fn near_medial_axis(&self, p: &Vec3, tol: f32) -> bool {
        match *self {
            Shape::Sphere { center, .. } => (p - center).norm() < tol,
            Shape::Box { .. } | Shape::RotatedBox { .. } => {
                // Inside, the distance to each face is half_extent - |q|; the
                // medial axis is where the two smallest are equal.
                let (q, half_extent) = self.box_frame(p).unwrap_or((Vec3::zeros(), Vec3::zeros()));
                let mut d = [half_extent.x - q.x, half_extent.y - q.y, half_extent.z - q.z];
                if d.iter().any(|&x| x < -tol) {
                    return false;
                }
                d.sort_by(f32::total_cmp);
                d[1] - d[0] < 2.0 * tol
            }
            Shape::Shell { center, inner, outer } => {
                let r = (p - center).norm();
                r < tol || (r - 0.5 * (inner + outer)).abs() < tol
            }
        }
    }

    /// A density that falls linearly with the exact distance, one unit per
    /// cell: `max(0, iso - S(p) / cell_size)`. Its `iso` set is the shape's
    /// surface; it vanishes `iso` cells outside it.
    pub fn distance_density(&self, p: &Vec3, iso: f32, cell_size: f32) -> f32 {
        (iso - self.exact_sdf(p) / cell_size).max(0.0)
    }
}

/// A density grid sampling `shape.distance_density` on the nodes
/// `vmin ..= vmax`, on either backend. The sparse one stores only blocks
/// holding a positive density, the dense one every block of the box, so the
/// two differ in memory but must give the same field.
pub fn density_grid<G: Grid>(
    mut grid: G,
    shape: &Shape,
    vmin: [i32; 3],
    vmax: [i32; 3],
    iso: f32,
) -> Result<G, GridError> {
    let geometry = *grid.geometry();
    for z in vmin[2]..=vmax[2] {
        for y in vmin[1]..=vmax[1] {
            for x in vmin[0]..=vmax[0] {
                let d =
                    shape.distance_density(&geometry.vertex_to_world([x, y, z]), iso, geometry.cell_size());
                if d > 0.0 {
                    grid.set([x, y, z], d)?;
                }
            }
        }
    }
    Ok(grid)
}

/// [`density_grid`] on a dense backend covering `0 ..= n - 1` on each axis,
/// origin 0, with every block active.
pub fn dense_density(shape: &Shape, n: i32, cell_size: f32, iso: f32) -> Result<DenseGrid, GridError> {
    let geometry = GridGeometry::new(Vec3::zeros(), cell_size)?;
    let mut grid = DenseGrid::new(geometry, [0; 3], [n - 1; 3])?;
    // Every block of the box active, as after a splat that touched them all.
    let (lo, hi) = grid.block_box();
    for z in lo[2]..=hi[2] {
        for y in lo[1]..=hi[1] {
            for x in lo[0]..=hi[0] {
                grid.block_mut([x, y, z])?;
            }
        }
    }
    density_grid(grid, shape, [0; 3], [n - 1; 3], iso)
}

/// [`density_grid`] on a sparse backend over `0 ..= n - 1` on each axis, origin 0.
pub fn sparse_density(shape: &Shape, n: i32, cell_size: f32, iso: f32) -> Result<SparseGrid, GridError> {
    let geometry = GridGeometry::new(Vec3::zeros(), cell_size)?;
    density_grid(SparseGrid::new(geometry), shape, [0; 3], [n - 1; 3], iso)
}
