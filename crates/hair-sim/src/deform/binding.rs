//! Strand roots bound to a deforming scalp.
//!
//! At load each strand's root (its first vertex) is bound to the closest
//! scalp triangle: the triangle, the barycentric coordinates of the closest
//! point, and the root's offset along the interpolated vertex normal there.
//! The strand's other kinematic vertices (the first segment, paper section
//! 5: the root and first segment are kinematic) are stored in the
//! triangle's orthonormal frame (first edge, normal, their cross product),
//! so they follow the surface's rotation as well as its position, and the
//! first segment keeps its angle to the surface. What the offset and
//! barycentrics leave over at the bind pose (the root is off the
//! interpolated normal's line when the face and vertex normals differ) is
//! kept in the frame too, so that the bind pose is reproduced exactly.

use hair_core::{P64, vertex_normals_f64};
use nalgebra::Matrix3;
use parry3d::query::PointQueryWithLocation;
use rayon::prelude::*;

use super::DeformingState;
use crate::model::StrandModel;
use crate::parry_glam;
use crate::transform::V3;

/// One bound root.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Root {
    strand: u32,
    triangle: u32,
    bary: [f64; 3],
    /// Offset along the interpolated normal, metres.
    offset: f64,
    /// Bind-pose remainder, in the triangle frame.
    residual: V3,
}

/// The kinematic vertices of every strand, bound to a scalp.
#[derive(Debug, Clone)]
pub struct ScalpBinding {
    roots: Vec<Root>,
    /// Per bound kinematic vertex: global index, its root's index in
    /// `roots`, its position relative to the root in the triangle frame.
    vertices: Vec<(usize, u32, V3)>,
    normals: Vec<V3>,
}

/// The orthonormal frame of triangle `t` (columns: first edge, normal x
/// edge, normal), or `None` for a degenerate triangle.
fn triangle_frame(p: &[V3], t: [u32; 3]) -> Option<Matrix3<f64>> {
    let [a, b, c] = t.map(|i| p[i as usize]);
    let e1 = (b - a).try_normalize(1e-15)?;
    let n = (b - a).cross(&(c - a)).try_normalize(1e-30)?;
    let e2 = n.cross(&e1);
    Some(Matrix3::from_columns(&[e1, e2, n]))
}

impl ScalpBinding {
    /// Binds every strand with a kinematic vertex to `scalp` at its current
    /// state. A root farther than `tolerance_m` from the scalp, or bound to
    /// a degenerate triangle, is an error naming the strand.
    pub fn bind(model: &StrandModel, scalp: &DeformingState, tolerance_m: f64) -> Result<Self, String> {
        let tris = scalp.triangles();
        let mesh = hair_core::TriangleMesh {
            vertices: scalp.positions.iter().map(|p| p.cast()).collect(),
            normals: None,
            triangles: tris.to_vec(),
        };
        let tm = parry_glam::trimesh_deformable(&mesh)?;
        let mut normals = Vec::new();
        vertex_normals_f64(&scalp.positions, tris, &mut normals);
        let p = &scalp.positions;
        let strands: Vec<usize> = (0..model.strand_count())
            .filter(|&s| model.range(s).any(|i| model.pinned[i]))
            .collect();
        let roots: Vec<Root> = strands
            .par_iter()
            .map(|&s| {
                let root = model.rest[model.range(s).start];
                let (proj, (tri, loc)) = tm.project_local_point_and_get_location(parry_glam::to_glam(&root), false);
                let closest = parry_glam::from_glam(proj.point);
                let distance = (root - closest).norm();
                // A NaN distance (a non-finite root) is refused too.
                if distance.is_nan() || distance > tolerance_m {
                    return Err(format!(
                        "strand {s}: root {root:?} is {distance:.3e} m from the scalp (tolerance {tolerance_m:e} m)"
                    ));
                }
                let t = tris[tri as usize];
                let bary = loc
                    .barycentric_coordinates()
                    .map_or([1.0 / 3.0; 3], |b| b.map(f64::from));
                let frame = triangle_frame(p, t)
                    .ok_or_else(|| format!("strand {s}: its closest scalp triangle {tri} has no area"))?;
                let (on, n) = surface_point(p, &normals, t, bary);
                let offset = (root - on).dot(&n);
                let residual = frame.transpose() * (root - on - n * offset);
                Ok(Root {
                    strand: s as u32,
                    triangle: tri,
                    bary,
                    offset,
                    residual,
                })
            })
            .collect::<Result<_, String>>()?;
        let mut vertices = Vec::new();
        for (k, r) in roots.iter().enumerate() {
            let range = model.range(r.strand as usize);
            let frame = triangle_frame(p, tris[r.triangle as usize]).unwrap_or_else(Matrix3::identity);
            let root = model.rest[range.start];
            for i in range.filter(|&i| model.pinned[i]) {
                vertices.push((i, k as u32, frame.transpose() * (model.rest[i] - root)));
            }
        }
        Ok(Self {
            roots,
            vertices,
            normals,
        })
    }

    /// Strands bound.
    pub fn strand_count(&self) -> usize {
        self.roots.len()
    }

    /// Puts the bound kinematic vertices on `scalp` as it is now, into
    /// `out` (indexed by global vertex; other entries are left alone).
    pub fn place(&mut self, scalp: &DeformingState, out: &mut [V3]) {
        let p = &scalp.positions;
        let tris = scalp.triangles();
        vertex_normals_f64(p, tris, &mut self.normals);
        let normals = &self.normals;
        let placed: Vec<(V3, Matrix3<f64>)> = self
            .roots
            .par_iter()
            .map(|r| {
                let t = tris[r.triangle as usize];
                // A triangle collapsed by the animation keeps the identity:
                // the root still rides on its surface point.
                let frame = triangle_frame(p, t).unwrap_or_else(Matrix3::identity);
                let (on, n) = surface_point(p, normals, t, r.bary);
                (on + n * r.offset + frame * r.residual, frame)
            })
            .collect();
        for &(i, k, local) in &self.vertices {
            let (root, frame) = &placed[k as usize];
            out[i] = root + frame * local;
        }
    }

    /// Bound strands, their triangle (welded scalp topology) and
    /// barycentric coordinates, for tests and diagnostics.
    pub fn roots(&self) -> impl Iterator<Item = (usize, u32, [f64; 3])> + '_ {
        self.roots.iter().map(|r| (r.strand as usize, r.triangle, r.bary))
    }
}

/// The point at barycentric `bary` of triangle `t` and the interpolated
/// (normalised) vertex normal there.
fn surface_point(p: &[V3], normals: &[P64], t: [u32; 3], bary: [f64; 3]) -> (V3, V3) {
    let mut on = V3::zeros();
    let mut n = V3::zeros();
    for k in 0..3 {
        on += p[t[k] as usize] * bary[k];
        n += normals[t[k] as usize] * bary[k];
    }
    let n = n.try_normalize(1e-30).unwrap_or_else(|| {
        let [a, b, c] = t.map(|i| p[i as usize]);
        (b - a).cross(&(c - a)).try_normalize(1e-30).unwrap_or(V3::y())
    });
    (on, n)
}
