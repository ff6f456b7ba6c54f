//! Triangle meshes (heads, bodies, colliders) shared by readers, colliders
//! and the renderer.

mod animated;
mod diagnosis;

pub use animated::{AnimatedMesh, AnimatedMeshError, P64, vertex_normals_f64};
pub use diagnosis::MeshDiagnosis;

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

    /// A UV sphere with outward unit normals: `rings + 1` rows of `segments`
    /// vertices from the north pole (`+y`) to the south pole, each pole a row
    /// of coincident vertices (so every row is a plain ring and the shading
    /// normals stay exact there). `rings` is at least 2 and `segments` at
    /// least 3. The renderer draws sphere colliders with it.
    pub fn uv_sphere(center: Vec3, radius: f32, rings: u32, segments: u32) -> Self {
        let (rings, segments) = (rings.max(2), segments.max(3));
        let mut vertices = Vec::new();
        let mut normals = Vec::new();
        for r in 0..=rings {
            let theta = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..segments {
                let phi = std::f32::consts::TAU * s as f32 / segments as f32;
                let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                vertices.push(center + n * radius);
                normals.push(n);
            }
        }
        let mut triangles = Vec::new();
        for r in 0..rings {
            for s in 0..segments {
                let a = r * segments + s;
                let b = r * segments + (s + 1) % segments;
                let c = a + segments;
                let d = b + segments;
                triangles.push([a, b, d]);
                triangles.push([a, d, c]);
            }
        }
        Self {
            vertices,
            normals: Some(normals),
            triangles,
        }
    }
}
