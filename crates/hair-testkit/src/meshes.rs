//! Meshes for collider, distance and render tests. The sphere is the mesh
//! primitive [`TriangleMesh::uv_sphere`] (the one the renderer draws sphere
//! colliders with); [`closed_sphere`] is that sphere made watertight for
//! colliders.

use hair_core::{TriangleMesh, Vec3};
use hair_sim::V3;

/// An axis-aligned box mesh from `lo` to `hi`, outward-facing triangles, no normals.
pub fn box_mesh(lo: V3, hi: V3) -> TriangleMesh {
    let v = |x: f64, y: f64, z: f64| Vec3::new(x as f32, y as f32, z as f32);
    let vertices = vec![
        v(lo.x, lo.y, lo.z),
        v(hi.x, lo.y, lo.z),
        v(hi.x, hi.y, lo.z),
        v(lo.x, hi.y, lo.z),
        v(lo.x, lo.y, hi.z),
        v(hi.x, lo.y, hi.z),
        v(hi.x, hi.y, hi.z),
        v(lo.x, hi.y, hi.z),
    ];
    let triangles = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [3, 7, 6],
        [3, 6, 2],
        [0, 4, 7],
        [0, 7, 3],
        [1, 2, 6],
        [1, 6, 5],
    ];
    TriangleMesh {
        vertices,
        normals: None,
        triangles,
    }
}

/// [`TriangleMesh::uv_sphere`] with each pole welded into one vertex and the
/// zero-area triangles there dropped: a closed mesh, as a mesh collider
/// needs. Parry's inside test (its pseudo-normals) is wrong near the rows of
/// coincident pole vertices of the render sphere, and the baked distance
/// field then flips sign there (a slope bound near 10 instead of 1).
pub fn closed_sphere(center: Vec3, radius: f32, rings: u32, segments: u32) -> TriangleMesh {
    let (rings, segments) = (rings.max(2), segments.max(3));
    let open = TriangleMesh::uv_sphere(center, radius, rings, segments);
    let normals = open.normals.unwrap_or_default();
    // Row 0 (north) and row `rings` (south) become one vertex each.
    let row = |i: u32| i / segments;
    let south = 1 + (rings - 1) * segments;
    let weld = |i: u32| match row(i) {
        0 => 0,
        r if r == rings => south,
        _ => i - segments + 1,
    };
    let inner = segments as usize..(rings * segments) as usize;
    let mut vertices = vec![center + Vec3::y() * radius];
    vertices.extend_from_slice(&open.vertices[inner.clone()]);
    vertices.push(center - Vec3::y() * radius);
    let mut n = vec![Vec3::y()];
    n.extend_from_slice(&normals[inner]);
    n.push(-Vec3::y());
    let triangles = open
        .triangles
        .iter()
        .map(|t| t.map(weld))
        .filter(|[a, b, c]| a != b && b != c && a != c)
        .collect();
    TriangleMesh {
        vertices,
        normals: Some(n),
        triangles,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_sphere_is_the_uv_sphere_with_welded_poles() {
        let (rings, segments) = (6, 10);
        let open = TriangleMesh::uv_sphere(Vec3::new(0.1, 1.5, 0.0), 0.09, rings, segments);
        let closed = closed_sphere(Vec3::new(0.1, 1.5, 0.0), 0.09, rings, segments);
        assert_eq!(closed.vertices.len() as u32, (rings - 1) * segments + 2);
        assert_eq!(closed.triangles.len() as u32, 2 * (rings - 1) * segments);
        assert_eq!(
            closed.vertices[1..closed.vertices.len() - 1],
            open.vertices[10..60]
        );
        // Closed: every edge is shared by exactly two triangles, once each way.
        let mut edges = std::collections::HashMap::new();
        for t in &closed.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        assert!(
            edges
                .iter()
                .all(|(&(a, b), &c)| c == 1 && edges.get(&(b, a)) == Some(&1))
        );
    }
}
