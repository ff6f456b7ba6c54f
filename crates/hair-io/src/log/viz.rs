//! The Foxglove channels of a log, encoded with the `foxglove` crate's
//! protobuf schemas: the strands as one line list per frame
//! ([`SCENE_TOPIC`](super::SCENE_TOPIC)), the colliders as triangle lists in
//! head coordinates, once ([`COLLIDER_TOPIC`](super::COLLIDER_TOPIC)), and
//! the head's pose as the `world` → `head` transform
//! ([`TF_TOPIC`](super::TF_TOPIC)).
//!
//! **Why one `LINE_LIST` with indices.** Foxglove draws a `LINE_STRIP`
//! through all of a primitive's points (its `indices` have no restart
//! value), so strips batched into one primitive would join each tip to the
//! next strand's root; one strip per strand is one primitive per strand
//! (11,400 on Sintel, each with its own pose, colour and thickness fields,
//! and a draw object each in the viewer). A `LINE_LIST` whose `indices`
//! pair each vertex with the next one of its strand draws exactly the
//! strands' segments from the points sent once: a `fixed32` index pair
//! (8 bytes) per segment against 29 bytes per `Point3`, where a list
//! without indices would repeat every inner vertex (58 bytes a segment).

use foxglove::Encode;
use foxglove::messages::{
    Color, FrameTransform, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, Timestamp,
    TriangleListPrimitive, Vector3, line_primitive,
};
use hair_core::{TriangleMesh, Vec3};

/// Frame id of the simulation's world frame.
pub const WORLD_FRAME: &str = "world";
/// Frame id of the head (the colliders' frame, moved by the head motion).
pub const HEAD_FRAME: &str = "head";

/// The head's rigid transform at a frame, head-local to world: `p_world =
/// R p_head + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadPose {
    /// Translation `t`, metres.
    pub translation: [f64; 3],
    /// Rotation `R` as a unit quaternion `(x, y, z, w)`.
    pub rotation_xyzw: [f64; 4],
}

impl HeadPose {
    /// The identity (the head where the groom and colliders are given).
    pub const IDENTITY: Self = Self {
        translation: [0.0; 3],
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0],
    };
}

/// The Foxglove timestamp of `time_ns` (saturating past year 2106, which
/// simulated time never reaches).
fn timestamp(time_ns: u64) -> Timestamp {
    let sec = u32::try_from(time_ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (time_ns % 1_000_000_000) as u32)
}

fn identity_pose() -> Pose {
    Pose {
        position: Some(Vector3::default()),
        orientation: Some(Quaternion {
            w: 1.0,
            ..Default::default()
        }),
    }
}

fn point(p: &Vec3) -> Point3 {
    Point3 {
        x: f64::from(p.x),
        y: f64::from(p.y),
        z: f64::from(p.z),
    }
}

/// Protobuf encoding into `buf` (cleared first). `Vec<u8>` grows as needed,
/// so encoding cannot fail.
fn encode_into<M: Encode>(message: &M, buf: &mut Vec<u8>) {
    buf.clear();
    if let Some(n) = message.encoded_len() {
        buf.reserve(n);
    }
    // Only an undersized fixed buffer makes prost fail; a Vec grows.
    let _ = message.encode(buf);
}

/// Hair colour of the strands: a mid brown, opaque.
const STRAND_COLOR: Color = Color {
    r: 0.55,
    g: 0.36,
    b: 0.2,
    a: 1.0,
};
/// Collider colour: light grey, opaque.
const COLLIDER_COLOR: Color = Color {
    r: 0.8,
    g: 0.8,
    b: 0.78,
    a: 1.0,
};

/// Encodes a frame's strands as a `foxglove.SceneUpdate`: one entity
/// `strands` in the world frame with one `LINE_LIST` primitive (the module
/// docs say why). The segment indices come from the topology once; the
/// point buffer is reused from frame to frame.
#[derive(Debug)]
pub(crate) struct StrandLines {
    indices: Vec<u32>,
    points: Vec<Point3>,
}

impl StrandLines {
    /// The segments of the strands `strand_offsets` delimits: vertex `v`
    /// to `v + 1` within each strand.
    pub(crate) fn new(strand_offsets: &[u32]) -> Self {
        let indices = strand_offsets
            .windows(2)
            .flat_map(|w| (w[0]..w[1].saturating_sub(1)).flat_map(|v| [v, v + 1]))
            .collect();
        Self {
            indices,
            points: Vec::new(),
        }
    }

    /// The update of `positions` at `time_ns`, into `buf`.
    pub(crate) fn encode(&mut self, buf: &mut Vec<u8>, time_ns: u64, positions: &[Vec3]) {
        let mut points = std::mem::take(&mut self.points);
        points.clear();
        points.extend(positions.iter().map(point));
        let line = LinePrimitive {
            r#type: line_primitive::Type::LineList as i32,
            pose: Some(identity_pose()),
            // Pixels: strands are far thinner than a pixel at any useful
            // zoom, so a world-space width would vanish.
            thickness: 1.0,
            scale_invariant: true,
            points,
            color: Some(STRAND_COLOR),
            colors: Vec::new(),
            indices: std::mem::take(&mut self.indices),
        };
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities: vec![SceneEntity {
                timestamp: Some(timestamp(time_ns)),
                frame_id: WORLD_FRAME.into(),
                id: "strands".into(),
                lines: vec![line],
                ..Default::default()
            }],
        };
        encode_into(&update, buf);
        // The buffers go back for the next frame.
        if let Some(line) = update
            .entities
            .into_iter()
            .next()
            .and_then(|e| e.lines.into_iter().next())
        {
            self.points = line.points;
            self.indices = line.indices;
        }
    }
}

/// The colliders as a `foxglove.SceneUpdate`: one entity `colliders` in the
/// head frame, locked to it (it moves with each transform), one
/// `TriangleListPrimitive` per mesh, at `log_time` 0.
pub(crate) fn encode_colliders(meshes: &[TriangleMesh]) -> Vec<u8> {
    let triangles = meshes
        .iter()
        .map(|m| TriangleListPrimitive {
            pose: Some(identity_pose()),
            points: m.vertices.iter().map(point).collect(),
            color: Some(COLLIDER_COLOR),
            colors: Vec::new(),
            indices: m.triangles.iter().flatten().copied().collect(),
        })
        .collect();
    let update = SceneUpdate {
        deletions: Vec::new(),
        entities: vec![SceneEntity {
            timestamp: Some(timestamp(0)),
            frame_id: HEAD_FRAME.into(),
            id: "colliders".into(),
            frame_locked: true,
            triangles,
            ..Default::default()
        }],
    };
    let mut buf = Vec::new();
    encode_into(&update, &mut buf);
    buf
}

/// The `world` → `head` `foxglove.FrameTransform` of `pose` at `time_ns`,
/// into `buf`.
pub(crate) fn encode_head_transform(buf: &mut Vec<u8>, time_ns: u64, pose: &HeadPose) {
    let [x, y, z] = pose.translation;
    let [qx, qy, qz, qw] = pose.rotation_xyzw;
    let tf = FrameTransform {
        timestamp: Some(timestamp(time_ns)),
        parent_frame_id: WORLD_FRAME.into(),
        child_frame_id: HEAD_FRAME.into(),
        translation: Some(Vector3 { x, y, z }),
        rotation: Some(Quaternion {
            x: qx,
            y: qy,
            z: qz,
            w: qw,
        }),
    };
    encode_into(&tf, buf);
}

/// The head pose of a transform message written by [`encode_head_transform`].
pub(crate) fn decode_head_transform(bytes: &[u8]) -> Result<HeadPose, String> {
    let tf = <FrameTransform as prost::Message>::decode(bytes).map_err(|e| format!("head transform: {e}"))?;
    let t = tf.translation.unwrap_or_default();
    let r = tf.rotation.unwrap_or_default();
    Ok(HeadPose {
        translation: [t.x, t.y, t.z],
        rotation_xyzw: [r.x, r.y, r.z, r.w],
    })
}

/// Schema name, encoding and data of a Foxglove message type.
pub(crate) fn schema_of<M: Encode>() -> (String, String, Vec<u8>) {
    match M::get_schema() {
        Some(s) => (s.name, s.encoding, s.data.into_owned()),
        None => (String::new(), String::new(), Vec::new()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_stay_inside_their_strands() {
        // A single-vertex strand has no segment.
        let l = StrandLines::new(&[0, 3, 4, 6]);
        assert_eq!(l.indices, [0, 1, 1, 2, 4, 5]);
    }

    #[test]
    fn head_transform_round_trips_exactly() {
        let pose = HeadPose {
            translation: [0.1, -2.5e-9, 3.0],
            rotation_xyzw: [0.0, 0.13052619222005157, 0.0, 0.9914448613738104],
        };
        let mut b = Vec::new();
        encode_head_transform(&mut b, 1_500_000_000, &pose);
        assert_eq!(decode_head_transform(&b).unwrap(), pose);
    }
}
