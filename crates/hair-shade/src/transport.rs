//! Carrying rest-pose normals with the hair (paper section 4.1): the normals
//! are computed once at rest and re-posed at every frame through local frames
//! along the hair, propagated by parallel transport (Bishop 1975).
//!
//! The normals `N = grad S` are computed once, at rest. Each is stored as its
//! coordinates in its vertex's parallel-transport frame (hair-core
//! [`GroomFrames`]: x along the hair, root frame fixed to the head, frames
//! propagated by the minimal rotation between successive segments). At a
//! deformed pose the frames are rebuilt and the same coordinates re-posed:
//! `N' = F' c` with `c = F^{-1} N`.
//!
//! The coordinates are the solution of `F c = N` computed in `f64` (not the
//! projections `F^T N`, which differ by the frame's rounding from
//! orthonormality), and re-posing is done in `f64` too, so on the undeformed
//! groom, whose frames are rebuilt bit-identically, `F c` rounds back to the
//! rest normal exactly: the rest path is bit-for-bit the identity.

use hair_core::{Frame, Groom, GroomFrames, RootReference, Vec3};
use nalgebra::{Matrix3, Rotation3, Vector3};

use crate::ShadeError;

/// Rest normals expressed in the rest frames, ready to follow the hair.
#[derive(Debug, Clone)]
pub struct TransportedNormals {
    local: Vec<Vector3<f64>>,
    offsets: Vec<u32>,
    /// The rest root normal of each strand, the head-fixed reference of its root frame.
    root_reference: Vec<Vec3>,
}

fn frame_matrix(f: &Frame) -> Matrix3<f64> {
    Matrix3::from_columns(&[f.tangent, f.normal, f.binormal]).cast::<f64>()
}

impl TransportedNormals {
    /// Stores `normals` (one per vertex of the rest `groom`) in the rest frames.
    pub fn at_rest(groom: &Groom, normals: &[Vec3]) -> Result<Self, ShadeError> {
        if normals.len() != groom.vertex_count() {
            return Err(ShadeError::LengthMismatch {
                array: "rest normals",
                got: normals.len(),
                expected: groom.vertex_count(),
            });
        }
        for s in groom.strands() {
            let r = groom.strand_range(s.index);
            if let Some(v) = normals[r].iter().position(|n| !n.iter().all(|c| c.is_finite())) {
                return Err(ShadeError::NonFinite {
                    strand: s.index,
                    vertex: v,
                    what: "rest normal",
                });
            }
        }
        // The default root frames fix each strand's head-fixed reference; the
        // frames are then rebuilt from those references exactly as `pose` does.
        let default = GroomFrames::compute(groom, RootReference::Default)?;
        let root_reference: Vec<Vec3> = (0..groom.strand_count())
            .map(|s| default.strand(s).first().map_or(Vec3::y(), |f| f.normal))
            .collect();
        let frames = GroomFrames::compute(groom, RootReference::PerStrand(&root_reference))?;
        let local = frames
            .frames()
            .iter()
            .zip(normals)
            .map(|(f, n)| {
                let m = frame_matrix(f);
                let n = n.cast::<f64>();
                m.try_inverse().map_or_else(|| m.transpose() * n, |inv| inv * n)
            })
            .collect();
        Ok(Self {
            local,
            offsets: groom.strand_offsets().to_vec(),
            root_reference,
        })
    }

    /// The normals re-posed on `deformed` (same strands as the rest groom),
    /// the head not having turned.
    pub fn pose(&self, deformed: &Groom) -> Result<Vec<Vec3>, ShadeError> {
        self.pose_with_head_rotation(deformed, &Rotation3::identity())
    }

    /// The normals re-posed on `deformed` when the head has turned by
    /// `head_rotation` since the rest pose (the root frames turn with it).
    pub fn pose_with_head_rotation(
        &self,
        deformed: &Groom,
        head_rotation: &Rotation3<f32>,
    ) -> Result<Vec<Vec3>, ShadeError> {
        let offs = deformed.strand_offsets();
        if offs != self.offsets.as_slice() {
            let strand = offs
                .windows(2)
                .zip(self.offsets.windows(2))
                .position(|(a, b)| a[1] - a[0] != b[1] - b[0])
                .unwrap_or(offs.len().min(self.offsets.len()).saturating_sub(1));
            let len = |o: &[u32]| {
                o.get(strand + 1)
                    .zip(o.get(strand))
                    .map_or(0, |(b, a)| (b - a) as usize)
            };
            return Err(ShadeError::TopologyMismatch {
                strand,
                got: len(offs),
                expected: len(&self.offsets),
            });
        }
        let refs: Vec<Vec3> = if *head_rotation == Rotation3::identity() {
            self.root_reference.clone()
        } else {
            self.root_reference.iter().map(|r| head_rotation * r).collect()
        };
        let frames = GroomFrames::compute(deformed, RootReference::PerStrand(&refs))?;
        Ok(frames
            .frames()
            .iter()
            .zip(&self.local)
            .map(|(f, c)| (frame_matrix(f) * c).cast::<f32>())
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hair_testkit::strands::falling_groom;

    use crate::interpolate::hash01;

    fn some_normals(g: &Groom) -> Vec<Vec3> {
        (0..g.vertex_count() as u64)
            .map(|i| {
                Vec3::new(
                    hash01(9, i, 0) - 0.5,
                    hash01(9, i, 1) - 0.5,
                    hash01(9, i, 2) - 0.5,
                )
                .normalize()
            })
            .collect()
    }

    #[test]
    fn rest_pose_transport_is_the_identity_bit_for_bit() {
        let g = falling_groom(Vec3::zeros(), 0.1, 500, 16, 3).unwrap();
        let n = some_normals(&g);
        let t = TransportedNormals::at_rest(&g, &n).unwrap();
        let posed = t.pose(&g).unwrap();
        assert_eq!(posed, n);
    }

    #[test]
    fn rigid_turn_of_head_and_hair_turns_the_normals() {
        let g = falling_groom(Vec3::zeros(), 0.1, 200, 12, 4).unwrap();
        let n = some_normals(&g);
        let t = TransportedNormals::at_rest(&g, &n).unwrap();
        let rot = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(Vec3::new(0.3, 1.0, -0.2)), 0.8);
        let turned = g
            .with_positions(g.positions().iter().map(|p| rot * p).collect())
            .unwrap();
        let posed = t.pose_with_head_rotation(&turned, &rot).unwrap();
        for (a, b) in posed.iter().zip(&n) {
            assert!((a - rot * b).norm() < 2e-5, "{a:?} vs {:?}", rot * b);
        }
    }

    #[test]
    fn a_bend_turns_the_normals_past_it_by_the_bend() {
        // A straight strand along -y bent by 90 degrees about z at vertex 3.
        let rest: Vec<Vec3> = (0..7).map(|v| Vec3::new(0.0, -0.01 * v as f32, 0.0)).collect();
        let bent: Vec<Vec3> = (0..7)
            .map(|v| {
                if v <= 3 {
                    rest[v]
                } else {
                    rest[3] + Vec3::new(0.01 * (v - 3) as f32, 0.0, 0.0)
                }
            })
            .collect();
        let g = Groom::from_strands([rest]).unwrap();
        let b = g.with_positions(bent).unwrap();
        let n = vec![Vec3::new(1.0, 0.0, 0.0); 7];
        let posed = TransportedNormals::at_rest(&g, &n).unwrap().pose(&b).unwrap();
        // Frames at vertices 0..=2 follow segments along -y: unchanged. From vertex 3 on the
        // tangent is +x, reached from -y by +90 degrees about z, which takes +x to +y.
        for (v, p) in posed.iter().enumerate() {
            let want = if v < 3 { Vec3::x() } else { Vec3::y() };
            assert!((p - want).norm() < 1e-5, "vertex {v}: {p:?}");
        }
    }

    #[test]
    fn topology_and_length_mismatches_are_rejected() {
        let g = falling_groom(Vec3::zeros(), 0.1, 5, 6, 1).unwrap();
        assert!(matches!(
            TransportedNormals::at_rest(&g, &[Vec3::x()]),
            Err(ShadeError::LengthMismatch { .. })
        ));
        let t = TransportedNormals::at_rest(&g, &vec![Vec3::x(); g.vertex_count()]).unwrap();
        let other = falling_groom(Vec3::zeros(), 0.1, 5, 7, 1).unwrap();
        assert!(matches!(
            t.pose(&other),
            Err(ShadeError::TopologyMismatch {
                strand: 0,
                got: 7,
                expected: 6
            })
        ));
        let mut bad = vec![Vec3::x(); g.vertex_count()];
        bad[8] = Vec3::new(f32::NAN, 0.0, 0.0);
        assert!(matches!(
            TransportedNormals::at_rest(&g, &bad),
            Err(ShadeError::NonFinite {
                strand: 1,
                vertex: 2,
                ..
            })
        ));
    }
}
