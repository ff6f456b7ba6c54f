//! The one boundary between this crate's nalgebra (`f64`) vectors and
//! parry3d 0.31's glam (`f32`) vectors. Every parry call goes through here.

use hair_core::TriangleMesh;
use parry3d::math::Vector as GVec3;
use parry3d::query::PointQuery;
use parry3d::shape::{TriMesh, TriMeshFlags};

use crate::transform::V3;

/// nalgebra `f64` to glam `f32`.
#[inline]
pub fn to_glam(v: &V3) -> GVec3 {
    GVec3::new(v.x as f32, v.y as f32, v.z as f32)
}

/// glam `f32` to nalgebra `f64`.
#[inline]
pub fn from_glam(v: GVec3) -> V3 {
    V3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
}

/// Builds an oriented parry `TriMesh` (pseudo-normals for inside tests).
pub fn trimesh(mesh: &TriangleMesh) -> Result<TriMesh, String> {
    if let Some(t) = mesh.first_bad_triangle() {
        return Err(format!(
            "triangle {t} indexes past the {} vertices",
            mesh.vertices.len()
        ));
    }
    if let Some(i) = mesh
        .vertices
        .iter()
        .position(|v| !v.iter().all(|c| c.is_finite()))
    {
        return Err(format!("vertex {i} is not finite"));
    }
    let vertices: Vec<GVec3> = mesh.vertices.iter().map(|v| GVec3::new(v.x, v.y, v.z)).collect();
    TriMesh::with_flags(
        vertices,
        mesh.triangles.clone(),
        TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES,
    )
    .map_err(|e| e.to_string())
}

/// Builds an oriented parry `TriMesh` whose vertices will move
/// ([`TriMesh::set_vertices`] refits its BVH and pseudo-normals). The
/// vertices are taken as given (the caller welds them): a merge would
/// renumber them and break the correspondence with the animation.
pub fn trimesh_deformable(mesh: &TriangleMesh) -> Result<TriMesh, String> {
    if let Some(t) = mesh.first_bad_triangle() {
        return Err(format!(
            "triangle {t} indexes past the {} vertices",
            mesh.vertices.len()
        ));
    }
    let vertices: Vec<GVec3> = mesh.vertices.iter().map(|v| GVec3::new(v.x, v.y, v.z)).collect();
    TriMesh::with_flags(
        vertices,
        mesh.triangles.clone(),
        TriMeshFlags::ORIENTED | TriMeshFlags::DEFORMABLE,
    )
    .map_err(|e| e.to_string())
}

/// Signed distance from `p` (mesh coordinates) to the mesh, negative inside,
/// and the closest surface point.
pub fn signed_distance(mesh: &TriMesh, p: &V3) -> (f64, V3) {
    let proj = mesh.project_local_point(to_glam(p), false);
    let closest = from_glam(proj.point);
    let d = (p - closest).norm();
    (if proj.is_inside { -d } else { d }, closest)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_trip_and_cube_distance_is_signed() {
        let v = V3::new(0.25, -1.5, 3.0);
        assert_eq!(from_glam(to_glam(&v)), v);
        let mesh = hair_testkit::meshes::box_mesh(V3::new(-1.0, -1.0, -1.0), V3::new(1.0, 1.0, 1.0));
        let tm = trimesh(&mesh).unwrap();
        let (d_in, _) = signed_distance(&tm, &V3::new(0.5, 0.0, 0.0));
        let (d_out, c) = signed_distance(&tm, &V3::new(3.0, 0.0, 0.0));
        assert!((d_in + 0.5).abs() < 1e-6, "{d_in}");
        assert!((d_out - 2.0).abs() < 1e-6, "{d_out}");
        assert!((c - V3::new(1.0, 0.0, 0.0)).norm() < 1e-6);
    }
}
