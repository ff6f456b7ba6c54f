//! Colliders in head-local coordinates: analytic spheres and capsules, and
//! triangle meshes, sampled through a signed distance field baked once at rest
//! (exact parry3d distances at the nodes, sign from parry's inside test) or
//! queried exactly with parry3d.

use hair_core::TriangleMesh;
use parry3d::shape::TriMesh;
use rayon::prelude::*;

pub use crate::deform::Contact;
use crate::deform::DeformingCollider;
use crate::parry_glam;
use crate::transform::V3;

/// A signed distance on a dense node grid, sampled trilinearly.
#[derive(Debug, Clone)]
pub struct DenseSdf {
    /// Position of node (0, 0, 0).
    pub origin: V3,
    /// Node spacing, metres.
    pub cell_m: f64,
    /// Nodes along x, y, z.
    pub dims: [usize; 3],
    /// Signed distances, x fastest.
    pub values: Vec<f64>,
    /// Largest `|Δvalue| / cell_m` between neighbouring nodes (any axis):
    /// it bounds every partial derivative of the trilinear interpolant, so
    /// the sampled distance changes by at most `lipschitz · |Δp|₁` (about 1
    /// for a true distance; more where the inside test flips a sign).
    pub lipschitz: f64,
}

impl DenseSdf {
    /// Bakes the signed distance of `mesh` on a grid with `resolution` cells
    /// along the mesh's longest side, padded by 15% of that side.
    pub fn bake(mesh: &TriMesh, bounds: (V3, V3), resolution: usize) -> Self {
        let (lo, hi) = bounds;
        let extent = (hi - lo).max().max(1e-9);
        let pad = 0.15 * extent;
        let cell_m = (extent + 2.0 * pad) / resolution.max(2) as f64;
        let origin = lo - V3::repeat(pad);
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a] + 2.0 * pad) / cell_m).ceil() as usize + 1).max(2));
        let layer = dims[0] * dims[1];
        let mut values = vec![0.0; layer * dims[2]];
        values.par_chunks_mut(dims[0]).enumerate().for_each(|(row, out)| {
            let (j, k) = (row % dims[1], row / dims[1]);
            for (i, value) in out.iter_mut().enumerate() {
                let p = origin + V3::new(i as f64, j as f64, k as f64) * cell_m;
                *value = parry_glam::signed_distance(mesh, &p).0;
            }
        });
        let lipschitz = lipschitz(&values, dims) / cell_m;
        Self {
            origin,
            cell_m,
            dims,
            values,
            lipschitz,
        }
    }

    /// The cell holding `p`: index of its node `(0, 0, 0)` and the
    /// fractions along each axis, or, outside the grid, how far outside
    /// (metres, along the axis farthest out; NaN for a NaN point).
    #[inline]
    fn cell(&self, p: &V3) -> Result<(usize, [f64; 3]), f64> {
        let g = (p - self.origin) / self.cell_m;
        let mut base = [0usize; 3];
        let mut t = [0.0; 3];
        for a in 0..3 {
            let top = (self.dims[a] - 1) as f64;
            if !(g[a] >= 0.0 && g[a] <= top) {
                return Err(self.outside_by(&g));
            }
            // `g >= 0`: truncation is the floor (without a libm call).
            let b = (g[a] as usize).min(self.dims[a] - 2);
            base[a] = b;
            t[a] = g[a] - b as f64;
        }
        let [nx, ny, _] = self.dims;
        Ok((base[2] * nx * ny + base[1] * nx + base[0], t))
    }

    #[cold]
    fn outside_by(&self, g: &V3) -> f64 {
        let mut out = 0.0f64;
        for a in 0..3 {
            let top = (self.dims[a] - 1) as f64;
            let by = if g[a] < 0.0 {
                -g[a]
            } else if g[a] > top {
                g[a] - top
            } else if g[a].is_nan() {
                return f64::NAN;
            } else {
                0.0
            };
            out = out.max(by);
        }
        out * self.cell_m
    }

    /// The 8 corner values of the cell at `i0`, `c[k][j][i]`.
    #[inline(always)]
    fn corners(&self, i0: usize) -> [[[f64; 2]; 2]; 2] {
        let [nx, ny, _] = self.dims;
        let v = &self.values;
        let pair = |o: usize| match v.get(o..o + 2) {
            Some(&[a, b]) => [a, b],
            _ => [f64::NAN; 2],
        };
        [
            [pair(i0), pair(i0 + nx)],
            [pair(i0 + nx * ny), pair(i0 + nx * ny + nx)],
        ]
    }

    /// Trilinear signed distance at `p`, or `None` outside the grid.
    pub fn sample_distance(&self, p: &V3) -> Option<f64> {
        let (i0, t) = self.cell(p).ok()?;
        Some(trilinear(&self.corners(i0), t).0)
    }

    /// Trilinear signed distance and its gradient at `p`, or `None` outside the grid.
    pub fn sample(&self, p: &V3) -> Option<(f64, V3)> {
        let (i0, t) = self.cell(p).ok()?;
        let c = self.corners(i0);
        let (d, rows) = trilinear(&c, t);
        Some((d, self.gradient(&c, rows, t)))
    }

    /// [`DenseSdf::sample`] where the distance is at most `limit`, `None`
    /// where it is farther or outside the grid: one cell lookup for the
    /// distance test and the gradient (the same values as
    /// [`DenseSdf::sample_distance`] then [`DenseSdf::sample`]).
    #[inline]
    pub fn sample_within(&self, p: &V3, limit: f64) -> Option<(f64, V3)> {
        self.sample_within_or_clearance(p, limit).ok()
    }

    /// [`DenseSdf::sample_within`], with, where it gives `None`, a
    /// clearance: how far (`|Δp|₁`, metres, before any safety margin) `p`
    /// can move and still give `None` (`Err`).
    #[inline]
    pub fn sample_within_or_clearance(&self, p: &V3, limit: f64) -> Result<(f64, V3), f64> {
        let (i0, t) = self.cell(p)?;
        let c = self.corners(i0);
        let (d, rows) = trilinear(&c, t);
        if d > limit {
            return Err((d - limit) / self.lipschitz);
        }
        Ok((d, self.gradient(&c, rows, t)))
    }

    #[inline]
    fn gradient(&self, c: &[[[f64; 2]; 2]; 2], rows: [f64; 4], t: [f64; 3]) -> V3 {
        let [_, ty, tz] = t;
        let [c00, c10, c01, c11] = rows;
        let dx0 = lerp(c[0][0][1] - c[0][0][0], c[0][1][1] - c[0][1][0], ty);
        let dx1 = lerp(c[1][0][1] - c[1][0][0], c[1][1][1] - c[1][1][0], ty);
        let gx = lerp(dx0, dx1, tz);
        let gy = lerp(c10 - c00, c11 - c01, tz);
        let c0 = lerp(c00, c10, ty);
        let c1 = lerp(c01, c11, ty);
        let gz = c1 - c0;
        V3::new(gx, gy, gz) / self.cell_m
    }
}

/// Largest difference between neighbouring nodes along any axis.
fn lipschitz(values: &[f64], dims: [usize; 3]) -> f64 {
    let [nx, ny, nz] = dims;
    let mut m = 0.0f64;
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let o = (k * ny + j) * nx + i;
                let v = values[o];
                if i + 1 < nx {
                    m = m.max((values[o + 1] - v).abs());
                }
                if j + 1 < ny {
                    m = m.max((values[o + nx] - v).abs());
                }
                if k + 1 < nz {
                    m = m.max((values[o + nx * ny] - v).abs());
                }
            }
        }
    }
    m
}

#[inline(always)]
fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s
}

/// Trilinear interpolation of the corners `c[k][j][i]` at fractions `t`, and
/// the four x-interpolated rows `(j, k) = (0,0), (1,0), (0,1), (1,1)`.
#[inline(always)]
fn trilinear(c: &[[[f64; 2]; 2]; 2], t: [f64; 3]) -> (f64, [f64; 4]) {
    let [tx, ty, tz] = t;
    let c00 = lerp(c[0][0][0], c[0][0][1], tx);
    let c10 = lerp(c[0][1][0], c[0][1][1], tx);
    let c01 = lerp(c[1][0][0], c[1][0][1], tx);
    let c11 = lerp(c[1][1][0], c[1][1][1], tx);
    let c0 = lerp(c00, c10, ty);
    let c1 = lerp(c01, c11, ty);
    (lerp(c0, c1, tz), [c00, c10, c01, c11])
}

/// One collider shape, in head-local coordinates.
#[derive(Debug, Clone)]
pub enum ColliderShape {
    /// A ball.
    Sphere {
        /// Centre, metres.
        center: V3,
        /// Radius, metres.
        radius: f64,
    },
    /// A segment swept by a ball.
    Capsule {
        /// First end of the axis.
        a: V3,
        /// Second end of the axis.
        b: V3,
        /// Radius, metres.
        radius: f64,
    },
    /// A closed triangle mesh.
    Mesh {
        /// The baked field (fast path).
        sdf: DenseSdf,
        /// The parry mesh, for exact queries.
        mesh: Box<TriMesh>,
        /// Query parry exactly instead of sampling the field.
        exact: bool,
    },
    /// A closed triangle mesh that deforms over time, in world coordinates,
    /// queried exactly ([`DeformingCollider`]).
    Deforming(Box<DeformingCollider>),
}

impl ColliderShape {
    /// Builds a mesh collider, baking its field at `resolution` cells.
    pub fn mesh(mesh: &TriangleMesh, resolution: usize, exact: bool) -> Result<Self, String> {
        if mesh.triangles.is_empty() {
            return Err("the mesh has no triangle".into());
        }
        let tm = parry_glam::trimesh(mesh)?;
        let b = mesh.bounds();
        let sdf = DenseSdf::bake(&tm, (b.min.cast(), b.max.cast()), resolution);
        Ok(Self::Mesh {
            sdf,
            mesh: Box::new(tm),
            exact,
        })
    }

    /// Signed distance (negative inside) and outward unit normal at `p`, or
    /// `None` when `p` is certainly farther than `band` outside.
    pub fn query(&self, p: &V3, band: f64) -> Option<(f64, V3)> {
        self.query_with_clearance(p, band).0
    }

    /// [`ColliderShape::query`] and a clearance `c >= 0` (before any safety
    /// margin): every `p'` with `|p' - p|₁ < c` gives `None` or a distance
    /// of at least `band` (0 when there is no such guarantee).
    #[inline]
    pub fn query_with_clearance(&self, p: &V3, band: f64) -> (Option<(f64, V3)>, f64) {
        match self {
            Self::Sphere { center, radius } => {
                let d = p - center;
                let l = d.norm();
                let n = if l > 1e-12 { d / l } else { V3::y() };
                // An exact distance is 1-Lipschitz, and |Δp|₂ <= |Δp|₁.
                (Some((l - radius, n)), (l - radius - band).max(0.0))
            }
            Self::Capsule { a, b, radius } => {
                let ab = b - a;
                let len2 = ab.norm_squared();
                let s = if len2 > 0.0 {
                    ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = p - (a + ab * s);
                let l = d.norm();
                let n = if l > 1e-12 { d / l } else { V3::y() };
                (Some((l - radius, n)), (l - radius - band).max(0.0))
            }
            Self::Mesh { sdf, mesh, exact } => {
                // Cheap reject first: most vertices are far from the surface.
                let (d, g) = match sdf.sample_within_or_clearance(p, band + sdf.cell_m * 2.0) {
                    Ok(dg) => dg,
                    Err(clearance) => return (None, clearance.max(0.0)),
                };
                if *exact {
                    let (d, closest) = parry_glam::signed_distance(mesh, p);
                    let diff = p - closest;
                    let l = diff.norm();
                    let n = if l > 1e-9 {
                        Some(diff / l * d.signum())
                    } else {
                        g.try_normalize(1e-12)
                    };
                    return (n.map(|n| (d, n)), 0.0);
                }
                // The field's own distance is the answer: no contact while it
                // stays at least `band`.
                let clearance = if d > band { (d - band) / sdf.lipschitz } else { 0.0 };
                (g.try_normalize(1e-12).map(|n| (d, n)), clearance)
            }
            Self::Deforming(c) => {
                let (q, clearance) = c.contact(p, band);
                (q.map(|(d, n, _)| (d, n)), clearance)
            }
        }
    }

    /// [`ColliderShape::query_with_clearance`] with the surface velocity of
    /// a deforming mesh.
    #[inline]
    pub fn contact_with_clearance(&self, p: &V3, band: f64) -> (Option<Contact>, f64) {
        if let Self::Deforming(c) = self {
            let (q, clearance) = c.contact(p, band);
            let contact = q.map(|(distance, normal, v)| Contact {
                distance,
                normal,
                velocity: Some(v),
            });
            return (contact, clearance);
        }
        let (q, clearance) = self.query_with_clearance(p, band);
        let contact = q.map(|(distance, normal)| Contact {
            distance,
            normal,
            velocity: None,
        });
        (contact, clearance)
    }
}

/// All colliders of a scene.
#[derive(Debug, Clone, Default)]
pub struct ColliderSet {
    /// The shapes.
    pub shapes: Vec<ColliderShape>,
}

impl ColliderSet {
    /// Safety margin taken off every clearance, metres: far above the
    /// rounding of the distances it bounds.
    pub const CLEARANCE_MARGIN_M: f64 = 1e-9;

    /// The deepest contact at `p` (head-local): signed distance and normal of
    /// the collider with the smallest distance, if any is within `band`.
    pub fn query(&self, p: &V3, band: f64) -> Option<(f64, V3)> {
        let mut best: Option<(f64, V3)> = None;
        for s in &self.shapes {
            if let Some((d, n)) = s.query(p, band)
                && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, n));
            }
        }
        best
    }

    /// [`ColliderSet::query`] and a clearance (`|Δp|₁`, metres, margin
    /// taken off; 0 for none): every `p'` closer to `p` than that gives
    /// `None` or a distance of at least `band`, so a vertex that has moved
    /// less than its clearance since it was queried is certainly not in
    /// contact, without a query.
    pub fn query_with_clearance(&self, p: &V3, band: f64) -> (Option<(f64, V3)>, f64) {
        let mut best: Option<(f64, V3)> = None;
        let mut clearance = f64::INFINITY;
        let mut nan = false;
        for s in &self.shapes {
            let (q, c) = s.query_with_clearance(p, band);
            nan |= c.is_nan();
            clearance = clearance.min(c);
            if let Some((d, n)) = q
                && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, n));
            }
        }
        // NaN (a NaN point) and no shape give no clearance.
        let clearance = if self.shapes.is_empty() || nan {
            0.0
        } else {
            (clearance - Self::CLEARANCE_MARGIN_M).max(0.0)
        };
        (best, clearance)
    }

    /// Whether there is no collider.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn baked_sdf_matches_exact_distances_near_a_sphere_mesh() {
        let mesh = hair_testkit::meshes::closed_sphere(hair_core::Vec3::zeros(), 0.1, 24, 48);
        let shape = ColliderShape::mesh(&mesh, 48, false).unwrap();
        let ColliderShape::Mesh { sdf, mesh: tm, .. } = &shape else {
            unreachable!()
        };
        let mut worst: f64 = 0.0;
        for k in 0..200 {
            let t = k as f64 * 0.37;
            let dir = V3::new(
                t.sin() * (1.3 * t).cos(),
                (1.3 * t).sin(),
                t.cos() * (1.3 * t).cos(),
            )
            .normalize();
            let p = dir * (0.08 + 0.04 * ((k % 7) as f64 / 6.0));
            let (d_sdf, g) = sdf.sample(&p).unwrap();
            assert_eq!(sdf.sample_distance(&p).unwrap().to_bits(), d_sdf.to_bits());
            // The fused lookup gives the same bits, and rejects exactly above its limit.
            assert_eq!(sdf.sample_within(&p, d_sdf), Some((d_sdf, g)));
            assert_eq!(sdf.sample_within(&p, d_sdf - 1e-9 * d_sdf.abs().max(1e-9)), None);
            let (d_exact, _) = parry_glam::signed_distance(tm, &p);
            worst = worst.max((d_sdf - d_exact).abs());
            assert!(g.normalize().dot(&dir) > 0.9);
        }
        // Trilinear interpolation of an exact distance: error well under a cell.
        assert!(worst < 0.25 * sdf.cell_m, "worst {worst}, cell {}", sdf.cell_m);
        assert!(sdf.sample(&V3::new(1.0, 0.0, 0.0)).is_none());
    }

    /// Within its clearance of a queried point, every point gives `None` or
    /// a distance of at least the band, for every kind of shape.
    #[test]
    fn clearance_bounds_the_query_nearby() {
        let mesh = hair_testkit::meshes::closed_sphere(hair_core::Vec3::new(0.01, -0.02, 0.0), 0.1, 24, 48);
        let sets = [
            ColliderShape::mesh(&mesh, 40, false).unwrap(),
            ColliderShape::mesh(&mesh, 40, true).unwrap(),
            ColliderShape::Sphere {
                center: V3::new(0.3, 0.0, 0.0),
                radius: 0.05,
            },
            ColliderShape::Capsule {
                a: V3::new(-0.3, 0.0, 0.0),
                b: V3::new(-0.3, 0.2, 0.0),
                radius: 0.04,
            },
        ]
        .map(|s| ColliderSet { shapes: vec![s] });
        let all = ColliderSet {
            shapes: sets.iter().flat_map(|s| s.shapes.clone()).collect(),
        };
        let band = 5e-4;
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let (mut cleared, mut probes) = (0, 0);
        for set in sets.iter().chain([&all]) {
            for _ in 0..400 {
                let p = V3::new(rnd(), rnd(), rnd()) * 0.5;
                let (q, c) = set.query_with_clearance(&p, band);
                assert_eq!(q, set.query(&p, band));
                assert!(c >= 0.0);
                if c == 0.0 {
                    continue;
                }
                cleared += 1;
                for _ in 0..8 {
                    // A random direction, scaled to just inside the L1 clearance.
                    let dir = V3::new(rnd(), rnd(), rnd());
                    let l1 = dir.x.abs() + dir.y.abs() + dir.z.abs();
                    let p2 = p + dir * (0.999 * c / l1);
                    probes += 1;
                    if let Some((d, _)) = set.query(&p2, band) {
                        assert!(d >= band, "{p:?} -> {p2:?}: {d} within band, clearance {c}");
                    }
                }
            }
        }
        assert!(cleared > 100 && probes > 800, "{cleared} {probes}");
        // The baked field's slope bound is about 1 for a distance.
        let ColliderShape::Mesh { sdf, .. } = &sets[0].shapes[0] else {
            unreachable!()
        };
        assert!(sdf.lipschitz > 0.5 && sdf.lipschitz < 1.5, "{}", sdf.lipschitz);
        // A NaN point has no clearance.
        assert_eq!(all.query_with_clearance(&V3::repeat(f64::NAN), band).1, 0.0);
    }

    #[test]
    fn capsule_and_sphere_distances_are_exact() {
        let c = ColliderShape::Capsule {
            a: V3::zeros(),
            b: V3::new(0.0, 1.0, 0.0),
            radius: 0.1,
        };
        let (d, n) = c.query(&V3::new(0.3, 0.5, 0.0), 1.0).unwrap();
        assert!((d - 0.2).abs() < 1e-12 && (n - V3::x()).norm() < 1e-12);
        let (d, _) = c.query(&V3::new(0.0, -0.5, 0.0), 1.0).unwrap();
        assert!((d - 0.4).abs() < 1e-12);
        let s = ColliderShape::Sphere {
            center: V3::zeros(),
            radius: 1.0,
        };
        assert!((s.query(&V3::new(0.0, 0.5, 0.0), 1.0).unwrap().0 + 0.5).abs() < 1e-12);
    }
}
