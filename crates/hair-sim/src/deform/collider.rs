//! A deforming mesh collider queried exactly: a parry3d mesh whose vertices
//! are replaced every step and whose bounding-volume tree and
//! pseudo-normals (the inside test) are refitted, not rebuilt
//! ([`parry3d::shape::TriMesh::set_vertices`]). The contact's surface
//! velocity is the interpolated vertex velocity at the closest point, which
//! friction is measured against.

use hair_core::{AnimatedMesh, TriangleMesh};
use parry3d::math::Vector as GVec3;
use parry3d::query::PointQueryWithLocation;
use parry3d::shape::TriMesh;

use super::DeformingState;
use crate::parry_glam;
use crate::transform::V3;

/// Signed distance, outward normal and surface velocity at a contact, and
/// the clearance ([`DeformingCollider::contact`]).
pub type SurfaceContact = (Option<(f64, V3, V3)>, f64);

/// A mesh collider that deforms over time (world coordinates).
#[derive(Debug, Clone)]
pub struct DeformingCollider {
    state: DeformingState,
    mesh: TriMesh,
    /// `S(t)` at the end of the current step ([`DeformingState::swept_l1`]).
    swept_l1_m: f64,
    glam: Vec<GVec3>,
}

impl DeformingCollider {
    /// The collider of `mesh`, placed at `time_s`.
    pub fn new(mesh: AnimatedMesh, time_s: f64) -> Result<Self, String> {
        let state = DeformingState::new(mesh, time_s);
        let tm = TriangleMesh {
            vertices: state.positions.iter().map(|p| p.cast()).collect(),
            normals: None,
            triangles: state.triangles().to_vec(),
        };
        let d = tm.diagnose();
        if let Some(why) = d.unusable() {
            return Err(format!("cannot be a collider: {why}"));
        }
        let mesh = parry_glam::trimesh_deformable(&tm)?;
        let swept_l1_m = state.swept_l1(time_s);
        Ok(Self {
            state,
            mesh,
            swept_l1_m,
            glam: Vec::new(),
        })
    }

    /// The evaluated state (positions at the end of the step, velocities).
    pub fn state(&self) -> &DeformingState {
        &self.state
    }

    /// Moves the surface to the end of the step `t0 -> t1`.
    pub fn set_step(&mut self, t0: f64, t1: f64) {
        self.state.set_step(t0, t1);
        self.glam.clear();
        self.glam
            .extend(self.state.positions.iter().map(parry_glam::to_glam));
        self.mesh.set_vertices(&self.glam);
        self.swept_l1_m = self.state.swept_l1(t1);
    }

    /// `S(t)` at the end of the current step.
    pub fn swept_l1_m(&self) -> f64 {
        self.swept_l1_m
    }

    /// Signed distance, outward normal and surface velocity at the closest
    /// point of the surface to `p`, and a clearance (`|Δp|₁` the point may
    /// move, the surface held, and stay at least `band` away).
    pub fn contact(&self, p: &V3, band: f64) -> SurfaceContact {
        let (proj, location) = self
            .mesh
            .project_local_point_and_get_location(parry_glam::to_glam(p), false);
        self.answer(p, band, proj, location)
    }

    /// [`DeformingCollider::contact`] for a point known to be outside the
    /// mesh: `None` when the surface is farther than `max_dist` (a query
    /// that prunes the bounding-volume tree at `max_dist`, several times
    /// cheaper than the unbounded one away from the surface).
    pub fn contact_outside(&self, p: &V3, band: f64, max_dist: f64) -> Option<SurfaceContact> {
        let (proj, location) = self.mesh.project_local_point_and_get_location_with_max_dist(
            parry_glam::to_glam(p),
            false,
            max_dist as f32,
        )?;
        Some(self.answer(p, band, proj, location))
    }

    fn answer(
        &self,
        p: &V3,
        band: f64,
        proj: parry3d::query::PointProjection,
        (tri, loc): (u32, parry3d::shape::TrianglePointLocation),
    ) -> SurfaceContact {
        let closest = parry_glam::from_glam(proj.point);
        let diff = p - closest;
        let l = diff.norm();
        if !l.is_finite() {
            return (None, 0.0);
        }
        let d = if proj.is_inside { -l } else { l };
        let t = self.state.triangles()[tri as usize].map(|i| i as usize);
        let x = &self.state.positions;
        let n = if l > 1e-9 {
            Some(diff / l * d.signum())
        } else {
            (x[t[1]] - x[t[0]])
                .cross(&(x[t[2]] - x[t[0]]))
                .try_normalize(1e-30)
        };
        let bary = loc.barycentric_coordinates().unwrap_or([1.0 / 3.0; 3]);
        let v = &self.state.velocities;
        let velocity =
            v[t[0]] * f64::from(bary[0]) + v[t[1]] * f64::from(bary[1]) + v[t[2]] * f64::from(bary[2]);
        // The exact distance is 1-Lipschitz and |Δp|₂ <= |Δp|₁.
        let clearance = (d - band).max(0.0);
        (n.map(|n| (d, n, velocity)), clearance)
    }
}
