//! A skinned bust made reproducibly from a static mesh by linear-blend
//! skinning with four bones: the chest holds still, the shoulders rise,
//! the neck bends forward and sideways, and the head turns 40° on it.
//! Weights are smooth functions of height (and of the distance from the
//! midline for the shoulders), so the neck's skin stretches and shears
//! rather than moving rigidly.

use hair_core::{AnimatedMesh, TriangleMesh};
use hair_sim::{RigidTransform, V3};
use nalgebra::UnitQuaternion;

/// The bones' placement on a bust (metres, the mesh's coordinates).
#[derive(Debug, Clone, Copy)]
pub struct BustRig {
    /// Height below which the chest and shoulders hold the skin.
    pub chest_top_y: f64,
    /// Height above which the neck bone holds the skin fully.
    pub neck_full_y: f64,
    /// Height where the head bone starts to take over from the neck.
    pub head_start_y: f64,
    /// Height above which the head bone holds the skin fully.
    pub head_full_y: f64,
    /// The neck's pivot.
    pub neck_pivot: V3,
    /// The head's pivot.
    pub head_pivot: V3,
    /// Half-width at which a vertex below the neck is all shoulder.
    pub shoulder_half_width: f64,
}

impl BustRig {
    /// The rig fitted to Sintel's collider mesh (its chin is near y =
    /// 1.46 m, the base of its neck near 1.38 m).
    pub const SINTEL: Self = Self {
        chest_top_y: 1.36,
        neck_full_y: 1.42,
        head_start_y: 1.45,
        head_full_y: 1.52,
        neck_pivot: V3::new(0.0, 1.38, -0.01),
        head_pivot: V3::new(0.0, 1.47, 0.0),
        shoulder_half_width: 0.08,
    };
}

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The bones' transforms at animation phase `s` (0: rest, 1: full pose):
/// shoulders, neck, head (the head's composed with the neck's).
fn pose(rig: &BustRig, s: f64) -> [RigidTransform; 3] {
    let shoulders = RigidTransform::from_translation(V3::new(0.0, 0.015 * s, 0.0));
    let bend = UnitQuaternion::from_euler_angles(20f64.to_radians() * s, 0.0, 12f64.to_radians() * s);
    let neck = RigidTransform::about_pivot(bend, V3::zeros(), rig.neck_pivot);
    let turn = UnitQuaternion::from_axis_angle(&V3::y_axis(), 40f64.to_radians() * s);
    let head = neck.compose(&RigidTransform::about_pivot(turn, V3::zeros(), rig.head_pivot));
    [shoulders, neck, head]
}

/// Skin weights of a rest vertex: chest, shoulders, neck, head (sum 1).
fn weights(rig: &BustRig, p: &V3) -> [f64; 4] {
    let neck_in = smoothstep(rig.chest_top_y, rig.neck_full_y, p.y);
    let head_in = smoothstep(rig.head_start_y, rig.head_full_y, p.y);
    let body = 1.0 - neck_in;
    let shoulder = body * (p.x.abs() / rig.shoulder_half_width).clamp(0.0, 1.0);
    [
        body - shoulder,
        shoulder,
        neck_in * (1.0 - head_in),
        neck_in * head_in,
    ]
}

/// `frames` frames of `mesh` at `fps`, skinned by `rig`: the pose eases in
/// and out over the whole sequence (rest at the first frame, full pose at
/// the last).
pub fn skinned_bust(mesh: &TriangleMesh, rig: &BustRig, frames: usize, fps: f64) -> AnimatedMesh {
    let rest: Vec<V3> = mesh.vertices.iter().map(|v| v.cast()).collect();
    let w: Vec<[f64; 4]> = rest.iter().map(|p| weights(rig, p)).collect();
    let times: Vec<f64> = (0..frames).map(|k| k as f64 / fps).collect();
    let positions = (0..frames)
        .map(|k| {
            let s = smoothstep(0.0, 1.0, k as f64 / (frames.max(2) - 1) as f64);
            let [shoulders, neck, head] = pose(rig, s);
            rest.iter()
                .zip(&w)
                .map(|(p, w)| {
                    (p * w[0] + shoulders.apply(p) * w[1] + neck.apply(p) * w[2] + head.apply(p) * w[3])
                        .cast()
                })
                .collect()
        })
        .collect();
    AnimatedMesh::new(mesh.triangles.clone(), times, positions).unwrap_or_else(|e| panic!("{e}"))
}
