//! Analytic shapes with a known signed distance, and density fields whose
//! iso surface is exactly that shape: the fixtures of the level-set tests.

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
    /// The union of two boxes sharing one frame (`axes`, as in
    /// [`Shape::RotatedBox`]), e.g. an L: its boundary has concave edges
    /// where the boxes meet; see [`Shape::l_shape`].
    BoxUnion {
        /// Origin of the box frame (world units).
        center: Vec3,
        /// Unit edge directions of both boxes, orthonormal.
        axes: [Vec3; 3],
        /// Each box as (centre in the box frame, half edge lengths).
        boxes: [(Vec3, Vec3); 2],
    },
    /// A solid cylinder with flat caps: a curved face meeting two planes
    /// in circular convex edges.
    Cylinder {
        /// Centre (world units).
        center: Vec3,
        /// Unit direction of the axis.
        axis: Vec3,
        /// Radius (world units).
        radius: f32,
        /// Half the length along the axis (world units).
        half_height: f32,
    },
    /// The union of two overlapping balls: a concave circular crease where
    /// the spheres meet.
    SphereUnion {
        /// Centres (world units).
        centers: [Vec3; 2],
        /// Radii (world units).
        radii: [f32; 2],
    },
}

/// Per axis, the interval `[lo, hi]` of a box in its frame.
fn box_interval(b: &(Vec3, Vec3)) -> ([f32; 3], [f32; 3]) {
    (
        [b.0.x - b.1.x, b.0.y - b.1.y, b.0.z - b.1.z],
        [b.0.x + b.1.x, b.0.y + b.1.y, b.0.z + b.1.z],
    )
}

/// The point of the box `[lo, hi]` nearest `q` (inclusive; infinite
/// bounds allowed), or `None` if the box is empty.
fn clamp_to(q: &Vec3, lo: &[f32; 3], hi: &[f32; 3]) -> Option<Vec3> {
    (0..3).all(|k| lo[k] <= hi[k]).then(|| {
        Vec3::new(
            q.x.clamp(lo[0], hi[0]),
            q.y.clamp(lo[1], hi[1]),
            q.z.clamp(lo[2], hi[2]),
        )
    })
}

/// Candidate nearest boundary points of a union of two boxes (in their
/// frame) from `q`: outside, the nearest point of each box; inside, of each
/// region `h_a ∩ h_b` of the complement, `h_a` and `h_b` one of the six
/// half-spaces outside a face of either box. The distance to the union
/// (outside) or to its complement (inside) is the least distance.
fn box_union_candidates(q: &Vec3, boxes: &[(Vec3, Vec3); 2]) -> (bool, Vec<Vec3>) {
    let iv = boxes.map(|b| box_interval(&b));
    let inside = iv
        .iter()
        .any(|(lo, hi)| (0..3).all(|k| lo[k] < q[k] && q[k] < hi[k]));
    let mut out = Vec::new();
    if !inside {
        for (lo, hi) in &iv {
            out.extend(clamp_to(q, lo, hi));
        }
        return (false, out);
    }
    let half = |(lo, hi): &([f32; 3], [f32; 3]), h: usize| {
        let (mut l, mut u) = ([f32::NEG_INFINITY; 3], [f32::INFINITY; 3]);
        let k = h / 2;
        if h.is_multiple_of(2) {
            u[k] = lo[k];
        } else {
            l[k] = hi[k];
        }
        (l, u)
    };
    for ha in 0..6 {
        for hb in 0..6 {
            let (la, ua) = half(&iv[0], ha);
            let (lb, ub) = half(&iv[1], hb);
            let lo: [f32; 3] = std::array::from_fn(|k| la[k].max(lb[k]));
            let hi: [f32; 3] = std::array::from_fn(|k| ua[k].min(ub[k]));
            out.extend(clamp_to(q, &lo, &hi));
        }
    }
    (true, out)
}

/// Whether two candidate features are within `2 tol` in distance (the
/// least and another whose nearest point is elsewhere): `p` is near the
/// medial axis.
fn two_nearest_within(q: &Vec3, points: &[Vec3], tol: f32) -> bool {
    let Some(best) = points
        .iter()
        .min_by(|a, b| (*a - q).norm().total_cmp(&(*b - q).norm()))
    else {
        return false;
    };
    let d0 = (best - q).norm();
    points
        .iter()
        .any(|x| (x - best).norm() > 0.1 * tol && (x - q).norm() < d0 + 2.0 * tol)
}

/// For a union of two balls, the nearest point to `p` of the part of
/// sphere `i` outside the other ball (on their circle if the radial
/// projection is covered).
fn sphere_union_point(p: &Vec3, centers: &[Vec3; 2], radii: &[f32; 2], i: usize) -> Vec3 {
    let (ca, cb, ra, rb) = (centers[i], centers[1 - i], radii[i], radii[1 - i]);
    let d = p - ca;
    let radial = ca + d * (ra / d.norm().max(1e-30));
    if (radial - cb).norm() >= rb {
        return radial;
    }
    let axis = cb - ca;
    let dist = axis.norm();
    let u = axis / dist;
    let t0 = (dist * dist + ra * ra - rb * rb) / (2.0 * dist);
    let rc = (ra * ra - t0 * t0).max(0.0).sqrt();
    let perp = d - u * u.dot(&d);
    let w = if perp.norm() > 1e-30 {
        perp.normalize()
    } else {
        u.cross(&Vec3::x())
            .try_normalize(1e-12)
            .unwrap_or_else(|| u.cross(&Vec3::y()).normalize())
    };
    ca + u * t0 + w * rc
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

    /// An L: the box frame turned by `angle` about `axis` (as in
    /// [`Shape::rotated_box`]) and, in it, the union of `[0, 2a] x [0, b]
    /// x [0, c]` and `[0, b] x [0, 2a] x [0, c]` shifted so that `center`
    /// is the middle of the bounding box `[0, 2a]^2 x [0, c]`.
    pub fn l_shape(center: Vec3, a: f32, b: f32, c: f32, axis: Vec3, angle: f32) -> Self {
        let Shape::RotatedBox { axes, .. } = Shape::rotated_box(center, Vec3::zeros(), axis, angle) else {
            unreachable!("rotated_box makes a RotatedBox")
        };
        let h = Vec3::new(a, b * 0.5, c * 0.5);
        Shape::BoxUnion {
            center,
            axes,
            boxes: [
                (Vec3::new(0.0, b * 0.5 - a, 0.0), h),
                (Vec3::new(b * 0.5 - a, 0.0, 0.0), Vec3::new(h.y, h.x, h.z)),
            ],
        }
    }

    /// `p` in the frame of `center` and `axes`.
    fn frame(p: &Vec3, center: &Vec3, axes: &[Vec3; 3]) -> Vec3 {
        let d = p - center;
        Vec3::new(axes[0].dot(&d), axes[1].dot(&d), axes[2].dot(&d))
    }

    /// Cylinder coordinates `(r, z)` of `p`.
    fn cylinder_rz(p: &Vec3, center: &Vec3, axis: &Vec3) -> (f32, f32) {
        let d = p - center;
        let z = axis.dot(&d);
        ((d - axis * z).norm(), z)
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
            Shape::BoxUnion { center, axes, boxes } => {
                let q = Self::frame(p, &center, &axes);
                let (inside, points) = box_union_candidates(&q, &boxes);
                let d = points
                    .iter()
                    .map(|x| (x - q).norm())
                    .fold(f32::INFINITY, f32::min);
                if inside { -d } else { d }
            }
            Shape::Cylinder {
                center,
                axis,
                radius,
                half_height,
            } => {
                let (r, z) = Self::cylinder_rz(p, &center, &axis);
                let (a, b) = (r - radius, z.abs() - half_height);
                (a.max(0.0).hypot(b.max(0.0))) + a.max(b).min(0.0)
            }
            Shape::SphereUnion { centers, radii } => {
                let d = [0, 1].map(|i| (p - centers[i]).norm() - radii[i]);
                if d[0] >= 0.0 && d[1] >= 0.0 {
                    return d[0].min(d[1]);
                }
                -[0, 1]
                    .map(|i| (sphere_union_point(p, &centers, &radii, i) - p).norm())
                    .into_iter()
                    .fold(f32::INFINITY, f32::min)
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
            // Two features of the boundary (faces, edges, corners of the
            // complement inside; the two boxes outside, in the notch of a
            // concave edge) within `2 tol` of each other in distance.
            Shape::BoxUnion { center, axes, boxes } => {
                let q = Self::frame(p, &center, &axes);
                let (_, points) = box_union_candidates(&q, &boxes);
                two_nearest_within(&q, &points, tol)
            }
            Shape::Cylinder {
                center,
                axis,
                radius,
                half_height,
            } => {
                let (r, z) = Self::cylinder_rz(p, &center, &axis);
                if r > radius + tol || z.abs() > half_height + tol {
                    return false;
                }
                let mut d = [radius - r, half_height - z, half_height + z];
                d.sort_by(f32::total_cmp);
                r < tol || d[1] - d[0] < 2.0 * tol
            }
            Shape::SphereUnion { centers, radii } => {
                let points = [0, 1].map(|i| sphere_union_point(p, &centers, &radii, i));
                let d = [0, 1].map(|i| (p - centers[i]).norm() - radii[i]);
                if d[0] >= 0.0 && d[1] >= 0.0 {
                    return (d[0] - d[1]).abs() < 2.0 * tol;
                }
                (p - centers[0]).norm() < tol
                    || (p - centers[1]).norm() < tol
                    || two_nearest_within(p, &points, tol)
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

/// A rotation (axis, angle) from a seed: a deterministic xorshift stream
/// giving an axis uniform on the sphere and an angle in `(0, pi)`.
pub fn seeded_rotation(seed: u32) -> (Vec3, f32) {
    let mut s = seed.wrapping_mul(0x9e37_79b9) | 1;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        s as f32 / u32::MAX as f32
    };
    for _ in 0..4 {
        next();
    }
    let z = 2.0 * next() - 1.0;
    let phi = std::f32::consts::TAU * next();
    let r = (1.0 - z * z).max(0.0).sqrt();
    (
        Vec3::new(r * phi.cos(), r * phi.sin(), z),
        std::f32::consts::PI * (0.05 + 0.9 * next()),
    )
}

/// The shapes of the generalisation study (hair-levelset's
/// `tests/generalisation.rs`), named, for the 64^3 grid of 1/64 cells:
/// boxes at six seeded rotations, other aspect ratios, sizes and sub-cell
/// offsets, L-shapes, cylinders with flat caps and two overlapping balls.
pub fn generalisation_shapes() -> Vec<(String, Shape)> {
    let cell = 1.0 / 64.0;
    let center = Vec3::new(0.503, 0.49, 0.511);
    let rotated = |seed: u32, half_extent: Vec3| {
        let (axis, angle) = seeded_rotation(seed);
        Shape::rotated_box(center, half_extent, axis, angle)
    };
    let mut out: Vec<(String, Shape)> = (1..=6)
        .map(|seed| {
            let shape = rotated(seed, Vec3::new(0.25, 0.18, 0.21));
            (format!("box rot seed {seed}"), shape)
        })
        .collect();
    // Faces on grid planes (offset 0), and 0.25, 0.5, 0.99 cell off them.
    out.extend([0.0f32, 0.25, 0.5, 0.99].map(|off| {
        let shape = Shape::Box {
            center: Vec3::repeat(0.5 + off * cell) + Vec3::new(0.0, 0.3, 0.7) * (off * cell),
            half_extent: Vec3::new(16.0, 13.0, 10.0) * cell,
        };
        (format!("box aligned, faces +{off} cell"), shape)
    }));
    let (axis9, angle9) = seeded_rotation(9);
    let tilted = Vec3::new(1.0, 2.0, 3.0);
    let named = [
        (
            "slab 26x6x20 cells, rot",
            rotated(7, Vec3::new(13.0, 3.0, 10.0) * cell),
        ),
        (
            "slab 40x4x24 cells, aligned",
            Shape::Box {
                center,
                half_extent: Vec3::new(20.0, 2.0, 12.0) * cell,
            },
        ),
        (
            "small box 8x10x7 cells, rot",
            rotated(8, Vec3::new(4.0, 5.0, 3.5) * cell),
        ),
        (
            "L aligned",
            Shape::l_shape(center, 18.3 * cell, 14.6 * cell, 20.2 * cell, Vec3::z(), 0.0),
        ),
        (
            "L turned 30 deg about (1,2,3)",
            Shape::l_shape(
                center,
                15.3 * cell,
                12.6 * cell,
                17.2 * cell,
                tilted,
                30f32.to_radians(),
            ),
        ),
        (
            "L rot seed 9",
            Shape::l_shape(center, 15.3 * cell, 12.6 * cell, 17.2 * cell, axis9, angle9),
        ),
        (
            "cylinder along z",
            Shape::Cylinder {
                center,
                axis: Vec3::z(),
                radius: 14.3 * cell,
                half_height: 12.2 * cell,
            },
        ),
        (
            "cylinder tilted",
            Shape::Cylinder {
                center,
                axis: tilted.normalize(),
                radius: 13.3 * cell,
                half_height: 11.2 * cell,
            },
        ),
        (
            "two balls",
            Shape::SphereUnion {
                centers: [
                    center - Vec3::new(7.1, 3.2, 2.3) * cell,
                    center + Vec3::new(7.9, 2.8, 1.7) * cell,
                ],
                radii: [13.3 * cell, 11.6 * cell],
            },
        ),
    ];
    out.extend(named.map(|(name, shape)| (name.to_string(), shape)));
    out
}
