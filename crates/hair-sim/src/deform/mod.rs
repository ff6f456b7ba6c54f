//! A deforming character: animated meshes evaluated at the substeps
//! ([`DeformingState`]), collided with exactly through a parry3d mesh whose
//! bounding volumes are refitted every step ([`DeformingCollider`]), and
//! the strands' roots bound to a scalp surface they ride on
//! ([`ScalpBinding`]).
//!
//! The paper's keyhairs follow a rigid head (section 5); here the
//! kinematic vertices of each strand follow the triangle they were bound
//! to at load, and collisions and friction are measured against the surface
//! as it is at the end of each step, moving with the interpolated vertex
//! velocities.

mod binding;
mod collider;
mod contacts;

pub use binding::ScalpBinding;
pub use collider::DeformingCollider;
pub use contacts::Contact;

use std::collections::HashMap;

use hair_core::AnimatedMesh;

use crate::transform::V3;

/// An animated mesh with coincident vertices welded (the seams of an OBJ
/// split vertices that move together; the inside test and the vertex
/// normals need them joined), evaluated at a step: positions at the end of
/// the step and the vertex velocities over it.
#[derive(Debug, Clone)]
pub struct DeformingState {
    mesh: AnimatedMesh,
    /// For each welded vertex, one original vertex it stands for.
    representative: Vec<u32>,
    /// Triangles over the welded vertices, in the mesh's triangle order.
    triangles: Vec<[u32; 3]>,
    /// `S(t)` at each mesh frame: the sum over the intervals before it of
    /// their largest vertex displacement (`|Δp|₁`).
    swept_at_frame: Vec<f64>,
    scratch: Vec<V3>,
    /// Welded positions at the end of the current step.
    pub positions: Vec<V3>,
    /// Welded vertex velocities over the current step, m/s.
    pub velocities: Vec<V3>,
}

impl DeformingState {
    /// The state of `mesh` at `time_s`, at rest.
    pub fn new(mesh: AnimatedMesh, time_s: f64) -> Self {
        let (representative, weld) = weld(&mesh);
        let triangles = mesh
            .triangles()
            .iter()
            .map(|t| t.map(|i| weld[i as usize]))
            .collect();
        let mut swept_at_frame = vec![0.0];
        for k in 0..mesh.frame_count() - 1 {
            let last = swept_at_frame[k];
            swept_at_frame.push(last + mesh.max_step_l1(k));
        }
        let mut s = Self {
            mesh,
            representative,
            triangles,
            swept_at_frame,
            scratch: Vec::new(),
            positions: Vec::new(),
            velocities: Vec::new(),
        };
        s.set_step(time_s, time_s);
        s
    }

    /// The animated mesh.
    pub fn mesh(&self) -> &AnimatedMesh {
        &self.mesh
    }

    /// Welded triangles.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Evaluates the step from `t0` to `t1`: positions at `t1`, velocities
    /// `(x(t1) - x(t0)) / (t1 - t0)` (zero for an empty step), the same
    /// difference the rigid head's surface velocity is taken from.
    pub fn set_step(&mut self, t0: f64, t1: f64) {
        self.mesh.positions_at(t1, &mut self.scratch);
        let rep = &self.representative;
        self.positions.clear();
        self.positions
            .extend(rep.iter().map(|&i| self.scratch[i as usize]));
        self.velocities.clear();
        if t1 > t0 {
            self.mesh.positions_at(t0, &mut self.scratch);
            let h = t1 - t0;
            let (p, s) = (&self.positions, &self.scratch);
            self.velocities
                .extend(rep.iter().zip(p).map(|(&i, p1)| (p1 - s[i as usize]) / h));
        } else {
            self.velocities.resize(rep.len(), V3::zeros());
        }
    }

    /// `S(t)`, nondecreasing: no point of the surface moves farther (`|Δp|₁`)
    /// between times `a` and `b` than `|S(b) - S(a)|`.
    pub fn swept_l1(&self, time_s: f64) -> f64 {
        let (a, b, s) = self.mesh.interval(time_s);
        let base = self.swept_at_frame[a];
        if a == b {
            base
        } else {
            base + s * (self.swept_at_frame[b] - base)
        }
    }
}

/// Welds vertices whose positions are bitwise equal in every frame: the
/// welded vertices' representatives and each original vertex's welded index.
fn weld(mesh: &AnimatedMesh) -> (Vec<u32>, Vec<u32>) {
    let n = mesh.vertex_count();
    let key = |i: usize| -> Vec<u32> {
        (0..mesh.frame_count())
            .flat_map(|k| mesh.frame(k)[i].iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    let mut seen: HashMap<Vec<u32>, u32> = HashMap::with_capacity(n);
    let mut representative = Vec::new();
    let mut map = Vec::with_capacity(n);
    for i in 0..n {
        let next = representative.len() as u32;
        let w = *seen.entry(key(i)).or_insert(next);
        if w == next {
            representative.push(i as u32);
        }
        map.push(w);
    }
    (representative, map)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hair_core::Vec3;

    #[test]
    fn coincident_vertices_weld_and_velocities_are_step_differences() {
        let f = |z: f32| {
            vec![
                Vec3::new(0.0, 0.0, z),
                Vec3::new(1.0, 0.0, z),
                Vec3::new(0.0, 1.0, z),
                Vec3::new(0.0, 0.0, z),
            ]
        };
        let m = AnimatedMesh::new(vec![[0, 1, 2], [3, 2, 1]], vec![0.0, 1.0], vec![f(0.0), f(2.0)]).unwrap();
        let mut s = DeformingState::new(m, 0.0);
        assert_eq!(s.positions.len(), 3);
        assert_eq!(s.triangles(), &[[0, 1, 2], [0, 2, 1]]);
        s.set_step(0.25, 0.5);
        assert!((s.positions[0].z - 1.0).abs() < 1e-12);
        assert!((s.velocities[2].z - 2.0).abs() < 1e-12);
        assert!((s.swept_l1(0.5) - 1.0).abs() < 1e-12 && s.swept_l1(3.0) == 2.0);
    }
}
