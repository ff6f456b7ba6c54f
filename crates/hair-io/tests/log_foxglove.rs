//! The Foxglove channels of a frame log: strands as line segments that
//! decode with the `foxglove` crate's own types and equal the frame state,
//! the head transforms, the colliders sent once, their absence when off,
//! and resumed logs byte-identical to uninterrupted ones.

use std::io::Cursor;
use std::path::Path;

use foxglove::Encode;
use foxglove::messages::{FrameTransform, SceneUpdate, line_primitive};
use hair_core::{Groom, TriangleMesh, Vec3};
use hair_io::log::{
    COLLIDER_TOPIC, FrameLogReader, FrameLogWriter, FrameRecord, HeadPose, LogCompression, LogOptions,
    SCENE_TOPIC, TF_TOPIC,
};
use hair_testkit::logs::{LOG_SCENE, frame_state, write_log};
use hair_testkit::meshes::closed_sphere;
use prost::Message;

/// Strands of 2 to 6 vertices, so that a boundary off by one shows.
fn uneven_groom() -> Groom {
    Groom::from_strands((0..7).map(|s| {
        (0..2 + s % 5)
            .map(|i| Vec3::new(s as f32 * 0.01, -(i as f32) * 0.005, 0.0))
            .collect::<Vec<_>>()
    }))
    .unwrap()
}

/// A nodding, drifting head: a different pose on every frame.
fn pose(frame: u64) -> HeadPose {
    let half = 0.05 * frame as f64;
    HeadPose {
        translation: [0.01 * frame as f64, 1.45, -1e-3 * frame as f64],
        rotation_xyzw: [half.sin(), 0.0, 0.0, half.cos()],
    }
}

fn colliders() -> Vec<TriangleMesh> {
    vec![
        closed_sphere(Vec3::new(0.0, 0.1, 0.0), 0.09, 6, 8),
        closed_sphere(Vec3::new(0.0, -0.1, 0.0), 0.05, 4, 6),
    ]
}

fn foxglove_options(every: u32) -> LogOptions {
    LogOptions {
        foxglove_every: every,
        foxglove_colliders: colliders(),
        frames_per_chunk: 2,
        ..LogOptions::default()
    }
}

/// Frames `from..to` of `g` with their head poses.
fn write_frames(w: &mut FrameLogWriter<impl std::io::Write + std::io::Seek>, g: &Groom, from: u64, to: u64) {
    for f in from..to {
        let (p, v) = frame_state(g, f);
        w.write_record(&FrameRecord {
            head: Some(pose(f)),
            ..FrameRecord::new(f, f as f64 / 24.0, &p, &v)
        })
        .unwrap();
    }
}

fn log_bytes(g: &Groom, frames: u64, options: &LogOptions) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, LOG_SCENE, g).unwrap();
    write_frames(&mut w, g, 0, frames);
    w.finish().unwrap().into_inner()
}

/// The segments a strand topology implies, computed apart from the writer.
fn expected_segments(offsets: &[u32]) -> Vec<u32> {
    let mut out = Vec::new();
    for s in 0..offsets.len() - 1 {
        for v in offsets[s]..offsets[s + 1] - 1 {
            out.extend([v, v + 1]);
        }
    }
    out
}

#[test]
fn scene_updates_decode_and_equal_the_frame_state_and_topology() {
    let g = uneven_groom();
    let bytes = log_bytes(&g, 7, &foxglove_options(3));
    let scene_schema = SceneUpdate::get_schema().unwrap();
    let (mut scenes, mut transforms, mut collider_msgs) = (Vec::new(), Vec::new(), 0);
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.as_str();
        if ![SCENE_TOPIC, TF_TOPIC, COLLIDER_TOPIC].contains(&topic) {
            continue;
        }
        let schema = m.channel.schema.as_ref().unwrap();
        assert_eq!(
            (schema.encoding.as_str(), m.channel.message_encoding.as_str()),
            ("protobuf", "protobuf")
        );
        if topic == TF_TOPIC {
            assert_eq!(schema.name, "foxglove.FrameTransform");
            transforms.push((
                m.sequence,
                m.log_time,
                FrameTransform::decode(&m.data[..]).unwrap(),
            ));
            continue;
        }
        assert_eq!(schema.name, "foxglove.SceneUpdate");
        assert_eq!(
            &schema.data[..],
            &scene_schema.data[..],
            "the crate's descriptor set"
        );
        let update = SceneUpdate::decode(&m.data[..]).unwrap();
        assert_eq!(update.entities.len(), 1);
        let e = &update.entities[0];
        let ts = e.timestamp.unwrap();
        assert_eq!(ts.total_nanos(), m.log_time);
        if topic == COLLIDER_TOPIC {
            collider_msgs += 1;
            assert_eq!(m.log_time, 0);
            assert_eq!((e.frame_id.as_str(), e.frame_locked), ("head", true));
            assert!(e.lines.is_empty());
            for (prim, mesh) in e.triangles.iter().zip(colliders()) {
                assert_eq!(prim.indices.len(), 3 * mesh.triangles.len());
                assert_eq!(
                    prim.indices,
                    mesh.triangles.iter().flatten().copied().collect::<Vec<_>>()
                );
                let xyz: Vec<[f64; 3]> = prim.points.iter().map(|p| [p.x, p.y, p.z]).collect();
                let want: Vec<[f64; 3]> = mesh
                    .vertices
                    .iter()
                    .map(|v| [v.x, v.y, v.z].map(f64::from))
                    .collect();
                assert_eq!(xyz, want);
            }
            assert_eq!(e.triangles.len(), 2);
            continue;
        }
        assert_eq!(e.frame_id, "world");
        assert!(e.triangles.is_empty());
        assert_eq!(e.lines.len(), 1, "all strands in one primitive");
        let line = &e.lines[0];
        assert_eq!(line.r#type, line_primitive::Type::LineList as i32);
        assert_eq!(line.indices, expected_segments(g.strand_offsets()));
        let (p, _) = frame_state(&g, u64::from(m.sequence));
        let xyz: Vec<[f64; 3]> = line.points.iter().map(|q| [q.x, q.y, q.z]).collect();
        let want: Vec<[f64; 3]> = p.iter().map(|v| [v.x, v.y, v.z].map(f64::from)).collect();
        assert_eq!(xyz, want, "frame {}", m.sequence);
        assert_eq!(m.log_time, (m.sequence as f64 / 24.0 * 1e9).round() as u64);
        scenes.push(m.sequence);
    }
    assert_eq!(collider_msgs, 1, "the colliders are sent once");
    assert_eq!(scenes, [0, 3, 6]);
    assert_eq!(transforms.iter().map(|t| t.0).collect::<Vec<_>>(), [0, 3, 6]);
    for (frame, log_time, tf) in &transforms {
        let want = pose(u64::from(*frame));
        assert_eq!(
            (tf.parent_frame_id.as_str(), tf.child_frame_id.as_str()),
            ("world", "head")
        );
        assert_eq!(tf.timestamp.unwrap().total_nanos(), *log_time);
        let t = tf.translation.unwrap();
        let r = tf.rotation.unwrap();
        assert_eq!([t.x, t.y, t.z], want.translation);
        assert_eq!([r.x, r.y, r.z, r.w], want.rotation_xyzw);
    }
    // The reader decodes the frames as before and hands the poses back.
    let mut r = FrameLogReader::from_bytes(bytes, Path::new("f.mcap")).unwrap();
    let heads: Vec<Option<HeadPose>> = r.frames().map(|f| f.unwrap().head).collect();
    let want: Vec<Option<HeadPose>> = (0..7).map(|f| (f % 3 == 0).then(|| pose(f))).collect();
    assert_eq!(heads, want);
    assert_eq!(r.read_frame(3).unwrap().head, Some(pose(3)));
    assert_eq!(r.read_frame(4).unwrap().head, None);
}

/// With the option off, colliders and poses given change nothing: the log
/// is byte for byte the one of a writer that never heard of Foxglove.
#[test]
fn without_foxglove_every_the_log_is_unchanged() {
    let g = uneven_groom();
    let plain = LogOptions {
        frames_per_chunk: 2,
        ..LogOptions::default()
    };
    let off = foxglove_options(0);
    assert!(log_bytes(&g, 5, &off) == write_log_without_poses(&g, 5, &plain));
}

fn write_log_without_poses(g: &Groom, frames: u64, options: &LogOptions) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, LOG_SCENE, g).unwrap();
    for f in 0..frames {
        let (p, v) = frame_state(g, f);
        w.write_frame(f, f as f64 / 24.0, &p, &v).unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// A log cut anywhere and resumed with the same options equals the
/// uninterrupted log: the strands are re-encoded from the copied states,
/// the poses of the copied frames are read back from their transforms.
#[test]
fn resumed_log_with_foxglove_equals_uninterrupted_log() {
    let g = uneven_groom();
    let dir = std::env::temp_dir().join(format!("hair-io-fox-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    for compression in [LogCompression::None, LogCompression::Zstd] {
        let options = LogOptions {
            compression,
            ..foxglove_options(2)
        };
        let full = log_bytes(&g, 9, &options);
        let mut resumed_from = Vec::new();
        for cut in (0..full.len()).step_by((full.len() / 30).max(1)) {
            std::fs::write(&path, &full[..cut]).unwrap();
            let Ok((mut w, last)) = FrameLogWriter::resume(&path, &options) else {
                continue; // cut before the topology
            };
            let next = last.as_ref().map_or(0, |f| f.frame + 1);
            resumed_from.push(next);
            write_frames(&mut w, &g, next, 9);
            w.finish().unwrap();
            assert!(
                std::fs::read(&path).unwrap() == full,
                "{compression:?}: cut at {cut} resumed from frame {next}"
            );
        }
        assert!(resumed_from.iter().any(|&f| f > 1 && f < 9), "{resumed_from:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The strand update is a function of the state: two writers, the same
/// bytes; and the existing fixture writer still reads back with the channel.
#[test]
fn scene_bytes_are_a_function_of_the_state() {
    let g = uneven_groom();
    assert!(log_bytes(&g, 4, &foxglove_options(1)) == log_bytes(&g, 4, &foxglove_options(1)));
    let bytes = write_log(&g, 4, &foxglove_options(1), true);
    let r = FrameLogReader::from_bytes(bytes, Path::new("s.mcap")).unwrap();
    let scene = r
        .summary()
        .channels
        .iter()
        .find(|c| c.topic == SCENE_TOPIC)
        .unwrap();
    assert_eq!(scene.message_count, 4);
    // No pose given: no transform channel.
    assert!(r.summary().channels.iter().all(|c| c.topic != TF_TOPIC));
}
