//! Frame logs with checkpoints and timings: round trips, resume, diffs
//! that ignore them, large checkpoints, readers that never touch them,
//! truncation inside them, and the earlier layout that kept them inside
//! frame chunks.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use hair_core::{Groom, Vec3};
use hair_io::log::*;
use hair_testkit::logs::{LOG_SCENE, frame_state, log_groom};
use hair_testkit::states::f32_bits;

/// The id of the channel of `topic` in a log's summary.
fn channel_id(summary: &mcap::Summary, topic: &str) -> u16 {
    summary
        .channels
        .values()
        .find(|c| c.topic == topic)
        .expect("the log has the channel")
        .id
}

/// A log with a checkpoint every 3 frames (and at the last) and per-frame
/// wall-clock timings; `clock` varies the timings only.
fn write_checkpointed(g: &Groom, frames: u64, options: &LogOptions, clock: f64) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, LOG_SCENE, g).unwrap();
    for f in 0..frames {
        let (p, v) = frame_state(g, f);
        let ckpt: Vec<u8> = (0..(f as u8 + 5)).map(|i| i ^ f as u8).collect();
        let stats = [
            ("energy", f as f64),
            ("awkward", 0.1 + f as f64 * 1.234_567_890_123_456_7e-7),
        ];
        let timing = [("step_s", clock * (f + 1) as f64)];
        w.write_record(&hair_io::log::FrameRecord {
            stats: &stats,
            timing: &timing,
            checkpoint: options.checkpoint_due(f, frames - 1).then_some(&ckpt[..]),
            ..hair_io::log::FrameRecord::new(f, f as f64 / 24.0, &p, &v)
        })
        .unwrap();
    }
    w.finish().unwrap().into_inner()
}

#[test]
fn checkpoints_and_timings_round_trip_resume_and_stay_out_of_diffs() {
    let g = log_groom(5, 4);
    let options = LogOptions {
        compression: LogCompression::Lz4,
        frames_per_chunk: 2,
        checkpoint_every: 3,
        timing: true,
        ..Default::default()
    };
    assert!(options.checkpoint_due(0, 8) && options.checkpoint_due(6, 8) && options.checkpoint_due(8, 8));
    assert!(!options.checkpoint_due(7, 8));
    assert!(
        !LogOptions {
            checkpoint_every: 0,
            ..options.clone()
        }
        .checkpoint_due(0, 8)
    );
    let full = write_checkpointed(&g, 9, &options, 0.5);
    let mut r = FrameLogReader::from_bytes(full.clone(), Path::new("ck.mcap")).unwrap();
    let f6 = r.read_frame(6).unwrap();
    // Checkpoints live in chunks of their own: read_frame leaves them out.
    assert_eq!(f6.checkpoint, None);
    assert_eq!(
        r.checkpoint(6).unwrap(),
        Some((0..11u8).map(|i| i ^ 6).collect::<Vec<_>>())
    );
    assert_eq!(f6.timing, vec![("step_s".to_string(), 3.5)]);
    assert_eq!(r.checkpoint(7).unwrap(), None);
    let with: Vec<_> = r.frames_with_checkpoints().map(Result::unwrap).collect();
    let ck_frames: Vec<u64> = with
        .iter()
        .filter(|f| f.checkpoint.is_some())
        .map(|f| f.frame)
        .collect();
    assert_eq!(ck_frames, [0, 3, 6, 8]);
    assert_eq!(
        with[3].checkpoint,
        Some((0..8u8).map(|i| i ^ 3).collect::<Vec<_>>())
    );
    assert!(r.frames().all(|f| f.unwrap().checkpoint.is_none()));
    assert_eq!(r.latest_checkpoint(8).unwrap().map(|c| c.0), Some(8));
    assert_eq!(r.latest_checkpoint(7).unwrap().map(|c| c.0), Some(6));
    assert_eq!(r.latest_checkpoint(2).unwrap().map(|c| c.0), Some(0));
    let timing = r
        .summary()
        .channels
        .iter()
        .find(|c| c.topic == hair_io::log::TIMING_TOPIC);
    assert_eq!(timing.map(|c| c.message_count), Some(9));

    // Other timings: the diff sees identical runs; only the timing channel differs.
    let other = write_checkpointed(&g, 9, &options, 0.25);
    assert_ne!(other, full);
    let mut a = FrameLogReader::from_bytes(full.clone(), Path::new("a.mcap")).unwrap();
    let mut b = FrameLogReader::from_bytes(other, Path::new("b.mcap")).unwrap();
    let d = diff_readers(&mut a, &mut b, hair_io::log::Tolerance::both(0.0)).unwrap();
    assert!(d.identical && d.matches() && d.scene.is_empty());
    // With timing off the channel is not written at all.
    let untimed = LogOptions {
        timing: false,
        ..options.clone()
    };
    let quiet = write_checkpointed(&g, 9, &untimed, 0.5);
    assert_eq!(quiet, write_checkpointed(&g, 9, &untimed, 0.25));
    let r = FrameLogReader::from_bytes(quiet, Path::new("q.mcap")).unwrap();
    assert!(
        r.summary()
            .channels
            .iter()
            .all(|c| c.topic != hair_io::log::TIMING_TOPIC)
    );

    // Cut mid-way, resume from the newest checkpoint, write the rest: same bytes.
    let dir = std::env::temp_dir().join(format!("hair-io-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let mut from = Vec::new();
    for cut in (full.len() / 5..full.len()).step_by(full.len() / 7) {
        std::fs::write(&path, &full[..cut]).unwrap();
        let mut r = FrameLogReader::open(&path).unwrap();
        let Some(first) = r.summary().first_frame else {
            continue; // cut before the first frame
        };
        let last = first + r.frame_count() - 1;
        let (ck, _) = r.latest_checkpoint(last).unwrap().unwrap();
        drop(r);
        let (mut w, kept) = FrameLogWriter::resume_through(&path, &options, Some(ck)).unwrap();
        assert_eq!(kept.as_ref().map(|f| f.frame), Some(ck));
        from.push(ck);
        for f in ck + 1..9 {
            let (p, v) = frame_state(&g, f);
            let ckpt: Vec<u8> = (0..(f as u8 + 5)).map(|i| i ^ f as u8).collect();
            let timing = [("step_s", 0.5 * (f + 1) as f64)];
            w.write_record(&hair_io::log::FrameRecord {
                stats: &[
                    ("energy", f as f64),
                    ("awkward", 0.1 + f as f64 * 1.234_567_890_123_456_7e-7),
                ],
                timing: &timing,
                checkpoint: options.checkpoint_due(f, 8).then_some(&ckpt[..]),
                ..hair_io::log::FrameRecord::new(f, f as f64 / 24.0, &p, &v)
            })
            .unwrap();
        }
        w.finish().unwrap();
        assert!(
            std::fs::read(&path).unwrap() == full,
            "cut at {cut}, resumed after frame {ck}"
        );
    }
    assert!(from.iter().any(|&f| f > 0), "{from:?}");
    std::fs::remove_dir_all(&dir).ok();
}

/// A checkpoint of 56 bytes per vertex (the f64 state the `hair` crate
/// stores) is far larger than the frame's state; the reader's record limit
/// must admit it on a groom big enough for the fixed allowance not to.
#[test]
fn full_size_checkpoints_of_a_large_groom_read_back() {
    let g = log_groom(5000, 10); // 50,000 vertices: 2.8 MB checkpoints
    let p = g.positions().to_vec();
    let v = vec![Vec3::zeros(); p.len()];
    let ckpt: Vec<u8> = (0..56 * p.len()).map(|i| (i % 251) as u8).collect();
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), LOG_SCENE, &g).unwrap();
    for f in 0..2 {
        w.write_record(&hair_io::log::FrameRecord {
            checkpoint: Some(&ckpt),
            ..hair_io::log::FrameRecord::new(f, f as f64, &p, &v)
        })
        .unwrap();
    }
    let bytes = w.finish().unwrap().into_inner();
    let mut r = FrameLogReader::from_bytes(bytes.clone(), Path::new("big.mcap")).unwrap();
    assert_eq!(r.checkpoint(1).unwrap().as_deref(), Some(&ckpt[..]));
    assert_eq!(r.latest_checkpoint(1).unwrap(), Some((1, ckpt.clone())));
    // The same through recovery of the file without its summary.
    let cut = bytes.len() - 200;
    let mut r = FrameLogReader::from_bytes(bytes[..cut].to_vec(), Path::new("big.mcap")).unwrap();
    assert!(r.summary().recovered.is_some());
    assert_eq!(r.latest_checkpoint(1).unwrap().map(|c| c.0), Some(1));
}

/// A log of `frames` frames with a checkpoint of 56 bytes per vertex every
/// 2 frames (and at the last), as the `hair` crate writes them.
fn write_big_checkpoints(g: &Groom, frames: u64, options: &LogOptions) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, LOG_SCENE, g).unwrap();
    for f in 0..frames {
        let (p, v) = frame_state(g, f);
        let ckpt: Vec<u8> = (0..56 * p.len()).map(|i| (i as u64 * 7 + f) as u8).collect();
        w.write_record(&hair_io::log::FrameRecord {
            checkpoint: options.checkpoint_due(f, frames - 1).then_some(&ckpt[..]),
            ..hair_io::log::FrameRecord::new(f, f as f64 / 24.0, &p, &v)
        })
        .unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// Each checkpoint is in a chunk of its own: with the middle of every
/// checkpoint chunk overwritten, every frame (those with a checkpoint too)
/// still reads and streams, while reading a checkpoint reports the damage.
#[test]
fn reading_frames_never_touches_checkpoint_chunks() {
    let g = log_groom(40, 10);
    for (compression, frames_per_chunk) in [(LogCompression::Lz4, 1), (LogCompression::None, 3)] {
        let options = LogOptions {
            compression,
            frames_per_chunk,
            checkpoint_every: 2,
            ..Default::default()
        };
        let mut bytes = write_big_checkpoints(&g, 7, &options);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let ck_channel = channel_id(&summary, hair_io::log::CHECKPOINT_TOPIC);
        let state_channel = channel_id(&summary, hair_io::log::STATE_TOPIC);
        let ck_chunks: Vec<_> = summary
            .chunk_indexes
            .iter()
            .filter(|c| c.message_index_offsets.contains_key(&ck_channel))
            .collect();
        assert_eq!(ck_chunks.len(), 4, "frames 0, 2, 4, 6 have checkpoints");
        for c in &ck_chunks {
            assert_eq!(
                c.message_index_offsets.len(),
                1,
                "a checkpoint chunk holds nothing else"
            );
            assert!(!c.message_index_offsets.contains_key(&state_channel));
            let mid = (c.chunk_start_offset + c.chunk_length / 2) as usize;
            for b in &mut bytes[mid..mid + 16] {
                *b ^= 0x5a;
            }
        }
        let mut r = FrameLogReader::from_bytes(bytes.clone(), Path::new("ck.mcap")).unwrap();
        assert!(r.summary().recovered.is_none(), "the summary is intact");
        for f in 0..7 {
            let frame = r.read_frame(f).unwrap();
            assert_eq!(
                f32_bits(&frame.positions),
                f32_bits(&frame_state(&g, f).0),
                "frame {f}"
            );
        }
        assert_eq!(
            r.frames().map(|f| f.unwrap().frame).collect::<Vec<_>>(),
            (0..7).collect::<Vec<_>>()
        );
        assert!(
            r.latest_checkpoint(5).is_err(),
            "the damage is in the checkpoint chunks"
        );
        assert!(r.checkpoint(4).is_err());
        assert!(r.frames_with_checkpoints().any(|f| f.is_err()));

        // Undamaged, the same reader calls give the checkpoints back.
        let clean = write_big_checkpoints(&g, 7, &options);
        let mut r = FrameLogReader::from_bytes(clean, Path::new("ck.mcap")).unwrap();
        let expect = |f: u64| -> Vec<u8> { (0..56 * 400).map(|i| (i as u64 * 7 + f) as u8).collect() };
        assert_eq!(r.latest_checkpoint(5).unwrap(), Some((4, expect(4))));
        assert_eq!(r.checkpoint(6).unwrap(), Some(expect(6)));
        assert_eq!(r.checkpoint(5).unwrap(), None);
        let with: Vec<_> = r.frames_with_checkpoints().map(Result::unwrap).collect();
        for f in &with {
            assert_eq!(
                f.checkpoint,
                (f.frame % 2 == 0).then(|| expect(f.frame)),
                "frame {}",
                f.frame
            );
        }
    }
}

/// A file cut inside a checkpoint chunk (or just after it) keeps every
/// complete frame chunk before it; the newest usable checkpoint is then the
/// previous one, and a resume from it gives the uninterrupted log.
#[test]
fn truncation_inside_a_checkpoint_chunk_keeps_the_frames_before_it() {
    let g = log_groom(40, 10);
    let options = LogOptions {
        frames_per_chunk: 2,
        checkpoint_every: 2,
        ..Default::default()
    };
    let full = write_big_checkpoints(&g, 7, &options);
    let summary = mcap::Summary::read(&full).unwrap().unwrap();
    let ck_channel = channel_id(&summary, hair_io::log::CHECKPOINT_TOPIC);
    let mut ck_chunks: Vec<_> = summary
        .chunk_indexes
        .iter()
        .filter(|c| c.message_index_offsets.contains_key(&ck_channel))
        .collect();
    ck_chunks.sort_by_key(|c| c.chunk_start_offset);
    // The checkpoint of frame 4 (third checkpoint chunk), cut in its middle
    // and just after it (before frame 4's chunk).
    let c = ck_chunks[2];
    let dir = std::env::temp_dir().join(format!("hair-io-ckcut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    for cut in [
        c.chunk_start_offset + c.chunk_length / 2,
        c.chunk_start_offset + c.chunk_length,
    ] {
        let cut = cut as usize;
        let mut r = FrameLogReader::from_bytes(full[..cut].to_vec(), Path::new("cut.mcap")).unwrap();
        let rec = r.summary().recovered.clone().unwrap();
        assert_eq!(rec.frames_recovered, 4, "cut at {cut}: {rec:?}");
        assert_eq!(
            r.frames().map(|f| f.unwrap().frame).collect::<Vec<_>>(),
            [0, 1, 2, 3]
        );
        assert_eq!(
            f32_bits(&r.read_frame(3).unwrap().positions),
            f32_bits(&frame_state(&g, 3).0)
        );
        assert_eq!(r.latest_checkpoint(3).unwrap().map(|c| c.0), Some(2));
        let with: Vec<_> = r.frames_with_checkpoints().map(Result::unwrap).collect();
        assert_eq!(
            with.iter().map(|f| f.checkpoint.is_some()).collect::<Vec<_>>(),
            [true, false, true, false]
        );

        std::fs::write(&path, &full[..cut]).unwrap();
        let (mut w, kept) = FrameLogWriter::resume_through(&path, &options, Some(2)).unwrap();
        assert_eq!(kept.map(|f| f.frame), Some(2));
        for f in 3..7 {
            let (p, v) = frame_state(&g, f);
            let ckpt: Vec<u8> = (0..56 * p.len()).map(|i| (i as u64 * 7 + f) as u8).collect();
            w.write_record(&hair_io::log::FrameRecord {
                checkpoint: options.checkpoint_due(f, 6).then_some(&ckpt[..]),
                ..hair_io::log::FrameRecord::new(f, f as f64 / 24.0, &p, &v)
            })
            .unwrap();
        }
        w.finish().unwrap();
        assert!(
            std::fs::read(&path).unwrap() == full,
            "cut at {cut}: resumed log differs"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A log of the earlier layout, each checkpoint in its frame's chunk,
/// written with the `mcap` crate from the documented layouts: 2 strands of
/// 2 vertices, frames 0..4 one per chunk, checkpoints of frames 0 and 2.
fn legacy_log(with_summary: bool) -> Vec<u8> {
    use mcap::records::MessageHeader;
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .chunk_size(None)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let none = BTreeMap::new();
    let topo_schema = w.add_schema("hair.Topology", "x-hair-le", b"").unwrap();
    let state_schema = w.add_schema("hair.State", "x-hair-le", b"").unwrap();
    let ck_schema = w.add_schema("hair.Checkpoint", "x-hair-le", b"").unwrap();
    let topo = w
        .add_channel(topo_schema, "/hair/topology", "x-hair-le", &none)
        .unwrap();
    let state = w
        .add_channel(state_schema, "/hair/state", "x-hair-le", &none)
        .unwrap();
    let ck = w
        .add_channel(ck_schema, "/hair/checkpoint", "x-hair-le", &none)
        .unwrap();
    let header = |channel_id, frame: u64| MessageHeader {
        channel_id,
        sequence: frame as u32,
        log_time: frame * 1_000_000_000,
        publish_time: frame * 1_000_000_000,
    };
    let mut t = Vec::new();
    for v in [1u32, 2, 4, 0, 0, 2, 4] {
        t.extend_from_slice(&v.to_le_bytes());
    }
    t.extend_from_slice(&[1, 0, 1, 0]);
    w.write_to_known_channel(&header(topo, 0), &t).unwrap();
    w.flush().unwrap();
    for f in 0..4u64 {
        let mut s = Vec::new();
        s.extend_from_slice(&f.to_le_bytes());
        s.extend_from_slice(&(f as f64).to_le_bytes());
        s.extend_from_slice(&4u32.to_le_bytes());
        s.extend_from_slice(&0u32.to_le_bytes());
        for i in 0..24 {
            s.extend_from_slice(&((f * 100 + i) as f32).to_le_bytes());
        }
        w.write_to_known_channel(&header(state, f), &s).unwrap();
        if f % 2 == 0 {
            let mut c = f.to_le_bytes().to_vec();
            c.extend_from_slice(&[f as u8; 7]);
            w.write_to_known_channel(&header(ck, f), &c).unwrap();
        }
        w.flush().unwrap();
    }
    if with_summary {
        w.finish().unwrap();
    }
    w.into_inner().into_inner()
}

/// Logs of the earlier layout (checkpoints inside frame chunks) still give
/// their checkpoints, indexed and recovered.
#[test]
fn checkpoints_inside_frame_chunks_of_the_earlier_layout_still_read() {
    for with_summary in [true, false] {
        let mut r = FrameLogReader::from_bytes(legacy_log(with_summary), Path::new("old.mcap")).unwrap();
        assert_eq!(r.summary().recovered.is_none(), with_summary);
        assert_eq!(r.frame_count(), 4);
        assert_eq!(
            r.read_frame(3).unwrap().positions[1],
            Vec3::new(303.0, 304.0, 305.0)
        );
        assert_eq!(r.latest_checkpoint(3).unwrap(), Some((2, vec![2; 7])));
        assert_eq!(r.latest_checkpoint(1).unwrap(), Some((0, vec![0; 7])));
        assert_eq!(r.checkpoint(2).unwrap(), Some(vec![2; 7]));
        assert_eq!(r.checkpoint(3).unwrap(), None);
        let with: Vec<_> = r.frames_with_checkpoints().map(Result::unwrap).collect();
        assert_eq!(
            with.iter().map(|f| f.checkpoint.clone()).collect::<Vec<_>>(),
            [Some(vec![0; 7]), None, Some(vec![2; 7]), None]
        );
    }
}
