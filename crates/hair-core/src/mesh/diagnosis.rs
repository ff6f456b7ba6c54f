//! What a mesh is as a collider. A signed distance needs a closed surface
//! with a consistent winding: inside is where the outward normals point
//! away from. Zero-area triangles have no normal, an open edge lets the
//! inside leak out (the sign flips across the hole), and an edge walked
//! the same way by both its triangles means one of them faces inward.

use std::collections::HashMap;

use super::TriangleMesh;

/// Defects of a triangle mesh as a closed, consistently wound surface.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeshDiagnosis {
    /// Triangles.
    pub triangles: usize,
    /// Distinct edges.
    pub edges: usize,
    /// Triangles of zero area (collinear or repeated corners).
    pub degenerate_triangles: usize,
    /// Edges used by one triangle only (the rims of holes).
    pub open_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges whose two triangles walk them the same way (one is flipped).
    pub inconsistent_edges: usize,
    /// The volume the triangles enclose by the divergence theorem (positive
    /// for outward winding; only meaningful for a closed surface).
    pub signed_volume: f64,
}

impl MeshDiagnosis {
    /// Closed, manifold, consistently wound, no zero-area triangle.
    pub fn is_clean(&self) -> bool {
        self.degenerate_triangles == 0
            && self.open_edges == 0
            && self.non_manifold_edges == 0
            && self.inconsistent_edges == 0
    }

    /// Why the mesh cannot give a signed distance at all, if it cannot:
    /// no triangle with an area, or a sheet more rim than surface (a quarter
    /// or more of its edges open: a fin, a strip), which has no inside. A
    /// closed body with a few holes, or a large ground plane, is usable.
    pub fn unusable(&self) -> Option<String> {
        if self.triangles == self.degenerate_triangles {
            return Some(format!(
                "all {} triangles have zero area, so there is no surface to collide with",
                self.triangles
            ));
        }
        if 4 * self.open_edges >= self.edges {
            return Some(format!(
                "it is an open sheet ({} of its {} edges are open), so it has no inside",
                self.open_edges, self.edges
            ));
        }
        None
    }

    /// The defects in words, for a warning (`None` when clean).
    pub fn defects(&self) -> Option<String> {
        if self.is_clean() {
            return None;
        }
        let mut parts = Vec::new();
        for (n, what) in [
            (self.degenerate_triangles, "zero-area triangles"),
            (self.open_edges, "open edges (holes)"),
            (self.non_manifold_edges, "edges shared by more than two triangles"),
            (self.inconsistent_edges, "edges with inconsistent winding"),
        ] {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        }
        Some(parts.join(", "))
    }
}

impl TriangleMesh {
    /// The mesh's defects as a collider surface ([`MeshDiagnosis`]).
    /// Triangles indexing past the vertices are skipped (see
    /// [`TriangleMesh::first_bad_triangle`]).
    pub fn diagnose(&self) -> MeshDiagnosis {
        let mut d = MeshDiagnosis {
            triangles: self.triangles.len(),
            ..MeshDiagnosis::default()
        };
        // Directed edge counts; an undirected edge is (min, max).
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for t in &self.triangles {
            let Some(p) = t
                .iter()
                .map(|&i| self.vertices.get(i as usize).map(|v| v.cast::<f64>()))
                .collect::<Option<Vec<_>>>()
            else {
                continue;
            };
            let cross = (p[1] - p[0]).cross(&(p[2] - p[0]));
            let scale = (p[1] - p[0]).norm_squared().max((p[2] - p[0]).norm_squared());
            // NaN corners count as degenerate too.
            let has_area = cross.norm() > 1e-12 * scale;
            if !has_area {
                d.degenerate_triangles += 1;
            }
            d.signed_volume += p[0].dot(&p[1].cross(&p[2])) / 6.0;
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        let mut undirected: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        for (&(a, b), &n) in &directed {
            if a == b {
                continue;
            }
            let e = undirected.entry((a.min(b), a.max(b))).or_insert((0, 0));
            if a < b {
                e.0 += n;
            } else {
                e.1 += n;
            }
        }
        d.edges = undirected.len();
        for &(forward, backward) in undirected.values() {
            match forward + backward {
                1 => d.open_edges += 1,
                2 if forward != 1 => d.inconsistent_edges += 1,
                2 => {}
                _ => d.non_manifold_edges += 1,
            }
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use crate::{TriangleMesh, Vec3};

    fn mesh(vertices: &[[f32; 3]], triangles: &[[u32; 3]]) -> TriangleMesh {
        TriangleMesh {
            vertices: vertices.iter().map(|&v| Vec3::from(v)).collect(),
            normals: None,
            triangles: triangles.to_vec(),
        }
    }

    const TETRA: [[f32; 3]; 4] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    const OUTWARD: [[u32; 3]; 4] = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];

    #[test]
    fn a_closed_outward_tetrahedron_is_clean_with_its_volume() {
        let d = mesh(&TETRA, &OUTWARD).diagnose();
        assert!(d.is_clean(), "{d:?}");
        assert!((d.signed_volume - 1.0 / 6.0).abs() < 1e-9, "{d:?}");
        assert_eq!(d.unusable(), None);
        let sphere = TriangleMesh::uv_sphere(Vec3::zeros(), 1.0, 12, 24).diagnose();
        // The render sphere repeats its pole vertices: zero-area triangles there.
        assert!(
            sphere.degenerate_triangles > 0 && sphere.unusable().is_none(),
            "{sphere:?}"
        );
    }

    #[test]
    fn holes_flips_and_flat_meshes_are_named() {
        let holed = mesh(&TETRA, &OUTWARD[..3]).diagnose();
        assert_eq!((holed.open_edges, holed.inconsistent_edges), (3, 0));
        assert!(holed.defects().unwrap().contains("3 open edges"));
        let mut flipped = OUTWARD;
        flipped[3] = [1, 3, 2];
        let d = mesh(&TETRA, &flipped).diagnose();
        assert_eq!(d.inconsistent_edges, 3, "{d:?}");
        let flat = mesh(&[[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], &[[0, 1, 2]]).diagnose();
        assert!(flat.unusable().unwrap().contains("zero area"), "{flat:?}");
        // A folded open fin: area, but no inside.
        let fin = mesh(
            &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.2]],
            &[[0, 1, 2], [1, 3, 2]],
        )
        .diagnose();
        assert!(fin.unusable().unwrap().contains("open sheet"), "{fin:?}");
    }
}
