//! Triangle meshes (heads, bodies, colliders) shared by readers, colliders
//! and the renderer.

use crate::{Aabb, Vec3};

/// An indexed triangle mesh. Triangles index into `vertices`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriangleMesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Optional per-vertex normals (same length as `vertices` when present).
    pub normals: Option<Vec<Vec3>>,
    /// Vertex indices of each triangle, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// Bounding box of the vertices.
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(&self.vertices)
    }

    /// The first triangle that indexes past the vertex array, if any.
    pub fn first_bad_triangle(&self) -> Option<usize> {
        let n = self.vertices.len() as u64;
        self.triangles
            .iter()
            .position(|t| t.iter().any(|&i| u64::from(i) >= n))
    }

    /// Area-weighted vertex normals computed from the triangles.
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut n = vec![Vec3::zeros(); self.vertices.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            let face = (b - a).cross(&(c - a));
            for &i in t {
                n[i as usize] += face;
            }
        }
        for v in &mut n {
            let len = v.norm();
            *v = if len > 0.0 { *v / len } else { Vec3::y() };
        }
        n
    }
}
