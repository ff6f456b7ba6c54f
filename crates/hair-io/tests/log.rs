//! Frame logs: exact round trips, random access, determinism, recovery of
//! files cut short, damaged files, and diffs.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use hair_core::Groom;
use hair_io::ErrorKind;
use hair_io::log::{
    FrameLogReader, FrameLogWriter, LogCompression, LogOptions, STATE_TOPIC, STATS_TOPIC, TOPOLOGY_TOPIC,
    diff_readers, diff_scenes,
};
use hair_testkit::logs::{LOG_SCENE, all_log_options, frame_state, log_groom, write_log};
use hair_testkit::mutation::{Rng, mutate, mutation_count};
use hair_testkit::states::f32_bits;

#[test]
fn round_trip_is_bit_exact_and_random_access_equals_stream() {
    let g = log_groom(30, 8);
    for options in all_log_options() {
        let bytes = write_log(&g, 10, &options, true);
        let mut r = FrameLogReader::from_bytes(bytes, Path::new("a.mcap")).unwrap();
        let s = r.summary().clone();
        assert_eq!(s.frames, 10, "{options:?}");
        assert_eq!(s.first_frame, Some(0));
        assert_eq!(s.recovered, None);
        assert_eq!(s.chunks, 10usize.div_ceil(options.frames_per_chunk as usize));
        assert_eq!((s.strand_count, s.vertex_count), (30, 240));
        assert_eq!(s.scene_toml.as_deref(), Some(LOG_SCENE));
        assert_eq!(s.stages.get("springs").map(String::as_str), Some("on"));
        let (t0, t1) = s.time_range_s.unwrap();
        assert_eq!(t0, 0.0);
        assert!((t1 - 9.0 / 24.0).abs() < 1e-9);
        let topics: Vec<&str> = s.channels.iter().map(|c| c.topic.as_str()).collect();
        assert!(
            topics.contains(&STATE_TOPIC)
                && topics.contains(&TOPOLOGY_TOPIC)
                && topics.contains(&STATS_TOPIC)
        );
        let state_channel = s.channels.iter().find(|c| c.topic == STATE_TOPIC).unwrap();
        assert_eq!(state_channel.message_count, 10);
        let expected = match options.compression {
            LogCompression::None => "none",
            LogCompression::Lz4 => "lz4",
            LogCompression::Zstd => "zstd",
        };
        assert!(s.compression.iter().any(|c| c == expected), "{:?}", s.compression);
        assert_eq!(r.topology(), &hair_io::log::Topology::of(&g));

        let stream: Vec<_> = r.frames().map(Result::unwrap).collect();
        assert_eq!(stream.len(), 10);
        for (f, frame) in stream.iter().enumerate() {
            let (p, v) = frame_state(&g, f as u64);
            assert_eq!(frame.frame, f as u64);
            assert_eq!(frame.time_s, f as f64 / 24.0);
            assert_eq!(f32_bits(&frame.positions), f32_bits(&p), "{options:?} frame {f}");
            assert_eq!(f32_bits(&frame.velocities), f32_bits(&v));
            assert_eq!(frame.stats.len(), 2);
            assert_eq!(frame.stats[0], ("energy".to_string(), f as f64 * 0.5));
            assert!(frame.stats[1].1.is_nan(), "non-finite stats come back as NaN");
        }
        for f in [9u64, 0, 4, 5, 3] {
            let frame = r.read_frame(f).unwrap();
            assert_eq!(
                f32_bits(&frame.positions),
                f32_bits(&stream[f as usize].positions)
            );
            assert_eq!(
                f32_bits(&frame.velocities),
                f32_bits(&stream[f as usize].velocities)
            );
            let stat_bits = |s: &[(String, f64)]| {
                s.iter()
                    .map(|(k, v)| (k.clone(), v.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(stat_bits(&frame.stats), stat_bits(&stream[f as usize].stats));
        }
        let g5 = r.groom_at(5).unwrap();
        assert_eq!(f32_bits(g5.positions()), f32_bits(&stream[5].positions));
        assert_eq!(g5.strand_offsets(), g.strand_offsets());
        assert_eq!(g5.thickness(), g.thickness());
        let e = r.read_frame(10).unwrap_err();
        assert!(e.to_string().contains("not in the log"), "{e}");
    }
}

#[test]
fn logs_are_deterministic() {
    let g = log_groom(12, 6);
    for options in all_log_options() {
        assert_eq!(
            write_log(&g, 6, &options, true),
            write_log(&g, 6, &options, true),
            "{options:?}"
        );
    }
}

#[test]
fn writer_refuses_inconsistent_frames() {
    let g = log_groom(3, 4);
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), LOG_SCENE, &g).unwrap();
    let (p, v) = frame_state(&g, 0);
    w.write_frame(5, 0.0, &p, &v).unwrap();
    let e = w.write_frame(7, 0.1, &p, &v).unwrap_err();
    assert!(e.to_string().contains("frame 7 written after frame 5"), "{e}");
    assert!(w.write_frame(6, 0.1, &p[1..], &v[1..]).is_err());
    assert!(w.write_frame(6, -1.0, &p, &v).is_err());
    assert!(w.write_frame(6, f64::NAN, &p, &v).is_err());
    w.write_frame(6, 0.1, &p, &v).unwrap();
    let bytes = w.finish().unwrap().into_inner();
    let mut r = FrameLogReader::from_bytes(bytes, Path::new("a.mcap")).unwrap();
    assert_eq!(r.summary().first_frame, Some(5));
    assert_eq!(r.read_frame(6).unwrap().frame, 6);
    assert!(r.read_frame(4).is_err());
}

/// Cuts a finished log at many offsets: every cut either is refused with an
/// error (before the topology chunk is complete) or recovers exactly the
/// frames of the complete chunks before it, bit for bit.
#[test]
fn truncated_logs_recover_every_complete_chunk() {
    let g = log_groom(10, 5);
    for options in [
        LogOptions {
            compression: LogCompression::Lz4,
            frames_per_chunk: 1,
            ..Default::default()
        },
        LogOptions {
            compression: LogCompression::Zstd,
            frames_per_chunk: 2,
            ..Default::default()
        },
        LogOptions {
            compression: LogCompression::None,
            frames_per_chunk: 1,
            ..Default::default()
        },
    ] {
        let full = write_log(&g, 8, &options, true);
        // Where each chunk ends, from a reader over the full file's linear walk:
        // recovering the whole file minus its summary gives all frames.
        let mut recovered_counts = Vec::new();
        let step = (full.len() / 400).max(1);
        for cut in (0..full.len()).step_by(step).chain([full.len() - 1]) {
            let part = full[..cut].to_vec();
            match std::panic::catch_unwind(|| FrameLogReader::from_bytes(part, Path::new("cut.mcap"))) {
                Err(_) => panic!("cut at {cut} panicked"),
                Ok(Err(e)) => assert!(e.to_string().starts_with("cut.mcap"), "{e}"),
                Ok(Ok(mut r)) => {
                    let rec = r.summary().recovered.clone().expect("a cut file has no summary");
                    assert_eq!(rec.frames_recovered, r.frame_count());
                    assert!(rec.valid_bytes <= cut as u64);
                    let frames: Vec<_> = r.frames().map(Result::unwrap).collect();
                    assert_eq!(frames.len() as u64, rec.frames_recovered);
                    for f in &frames {
                        let (p, v) = frame_state(&g, f.frame);
                        assert_eq!(f32_bits(&f.positions), f32_bits(&p));
                        assert_eq!(f32_bits(&f.velocities), f32_bits(&v));
                    }
                    if let Some(last) = frames.last() {
                        let again = r.read_frame(last.frame).unwrap();
                        assert_eq!(f32_bits(&again.positions), f32_bits(&last.positions));
                    }
                    recovered_counts.push((cut, rec.frames_recovered));
                }
            }
        }
        // More bytes never recover fewer frames, and the data section alone
        // recovers every frame.
        assert!(
            recovered_counts.windows(2).all(|w| w[0].1 <= w[1].1),
            "{recovered_counts:?}"
        );
        assert_eq!(recovered_counts.last().map(|c| c.1), Some(8), "{options:?}");
        // A cut loses at most frames_per_chunk frames of the ones fully written.
        assert!(
            recovered_counts
                .iter()
                .any(|c| c.1 == 8 - u64::from(options.frames_per_chunk))
        );
    }
}

#[test]
fn damaged_logs_give_errors_or_correct_frames_never_panics() {
    let g = log_groom(8, 4);
    let n = mutation_count("HAIR_IO_MUTATIONS", 10_000) / 3;
    for (seed, compression, frames_per_chunk) in [
        (42, LogCompression::Lz4, 2),
        (43, LogCompression::None, 1),
        (44, LogCompression::Zstd, 3),
    ] {
        let options = LogOptions {
            compression,
            frames_per_chunk,
            ..Default::default()
        };
        let base = write_log(&g, 6, &options, true);
        let mut rng = Rng(seed);
        let (mut opened, mut refused) = (0, 0);
        for i in 0..n {
            // Half the field overwrites aim at the header, half anywhere (the
            // summary and footer sit at the end).
            let input = mutate(&base, &mut rng, Some(if i % 2 == 0 { 64 } else { base.len() }));
            let result = std::panic::catch_unwind(|| {
                let mut r = FrameLogReader::from_bytes(input, Path::new("bad.mcap"))?;
                let mut good = Vec::new();
                for f in r.frames() {
                    match f {
                        Ok(f) => good.push(f),
                        Err(_) => break,
                    }
                }
                let count = r.frame_count();
                if count > 0 {
                    let _ = r.read_frame(r.summary().first_frame.unwrap_or(0) + count - 1);
                }
                Ok::<_, hair_io::IoError>(good)
            });
            match result {
                Err(_) => panic!("{compression:?}: mutation {i} panicked"),
                Ok(Err(_)) => refused += 1,
                Ok(Ok(frames)) => {
                    opened += 1;
                    // Chunk CRCs guard the state: whatever is read is what was written.
                    for f in frames {
                        let (p, v) = frame_state(&g, f.frame);
                        assert_eq!(
                            f32_bits(&f.positions),
                            f32_bits(&p),
                            "{compression:?}: mutation {i}, frame {}",
                            f.frame
                        );
                        assert_eq!(
                            f32_bits(&f.velocities),
                            f32_bits(&v),
                            "{compression:?}: mutation {i}"
                        );
                    }
                }
            }
        }
        println!("{compression:?}: {n} damaged logs, {opened} opened, {refused} refused");
        assert!(refused > 0);
    }
}

/// A flipped bit in an uncompressed frame is caught by the chunk CRC.
#[test]
fn flipped_state_byte_fails_the_chunk_crc() {
    let g = log_groom(8, 4);
    let options = LogOptions {
        compression: LogCompression::None,
        ..Default::default()
    };
    let mut bytes = write_log(&g, 4, &options, false);
    // Find frame 2's state header (frame number and time) in the file.
    let mut header = 2u64.to_le_bytes().to_vec();
    header.extend_from_slice(&(2.0f64 / 24.0).to_le_bytes());
    let at = bytes.windows(16).position(|w| w == header.as_slice()).unwrap();
    bytes[at + 24 + 5] ^= 0x10;
    let mut r = FrameLogReader::from_bytes(bytes, Path::new("flip.mcap")).unwrap();
    assert!(r.read_frame(1).is_ok());
    let e = r.read_frame(2).unwrap_err();
    assert!(e.to_string().contains("CRC"), "{e}");
    assert_eq!(
        r.frames().filter(Result::is_ok).count(),
        2,
        "the iterator stops at the damaged frame"
    );
}

#[test]
fn empty_and_foreign_files_are_errors() {
    let e = FrameLogReader::from_bytes(Vec::new(), Path::new("empty.mcap")).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::Truncated { .. }), "{e}");
    let e = FrameLogReader::from_bytes(b"not an mcap file at all".to_vec(), Path::new("x.mcap")).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::BadMagic { .. }), "{e}");
    // A valid MCAP without our channels.
    let mut w = mcap::WriteOptions::new().create(Cursor::new(Vec::new())).unwrap();
    w.finish().unwrap();
    let bytes = w.into_inner().into_inner();
    let e = FrameLogReader::from_bytes(bytes, Path::new("other.mcap")).unwrap_err();
    assert!(e.to_string().contains("/hair/state"), "{e}");
    let e = FrameLogReader::open("/nonexistent/run.mcap").unwrap_err();
    assert!(matches!(e.kind, ErrorKind::Io(_)), "{e}");
}

#[test]
fn files_round_trip_through_the_file_system() {
    let g = log_groom(5, 4);
    let path = std::env::temp_dir().join(format!("hair-io-log-{}.mcap", std::process::id()));
    let mut w = FrameLogWriter::create(&path, &LogOptions::default(), LOG_SCENE, &g).unwrap();
    for f in 0..3 {
        let (p, v) = frame_state(&g, f);
        w.write_frame(f, f as f64 * 0.1, &p, &v).unwrap();
    }
    w.finish().unwrap();
    let mut r = FrameLogReader::open(&path).unwrap();
    assert_eq!(r.frame_count(), 3);
    assert_eq!(
        f32_bits(&r.read_frame(2).unwrap().positions),
        f32_bits(&frame_state(&g, 2).0)
    );
    assert!(r.summary().file_len > 0);
    std::fs::remove_file(&path).ok();
}

#[test]
fn diff_of_identical_runs_is_zero_and_a_perturbation_is_located() {
    let g = log_groom(10, 5);
    let a = write_log(&g, 5, &LogOptions::default(), false);
    let b = write_log(
        &g,
        5,
        &LogOptions {
            compression: LogCompression::Zstd,
            frames_per_chunk: 2,
            ..Default::default()
        },
        true,
    );
    let mut ra = FrameLogReader::from_bytes(a.clone(), Path::new("a.mcap")).unwrap();
    let mut rb = FrameLogReader::from_bytes(b, Path::new("b.mcap")).unwrap();
    let d = diff_readers(&mut ra, &mut rb, hair_io::log::Tolerance::both(0.0)).unwrap();
    assert!(d.matches() && d.identical, "{d:?}");
    assert_eq!(d.max, 0.0);
    assert_eq!(d.per_frame.len(), 5);
    assert!(d.scene.is_empty());

    // Move strand 3, vertex 2 by 1 mm from frame 3 on, in another scene.
    let scene_b = LOG_SCENE.replace("dt = 0.004", "dt = 0.002") + "[wind]\nspeed = 3.0\n";
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), &scene_b, &g).unwrap();
    for f in 0..5 {
        let (mut p, v) = frame_state(&g, f);
        if f >= 3 {
            p[3 * 5 + 2].x += 1e-3;
        }
        w.write_frame(f, f as f64 / 24.0, &p, &v).unwrap();
    }
    let c = w.finish().unwrap().into_inner();
    let mut rc = FrameLogReader::from_bytes(c, Path::new("c.mcap")).unwrap();
    let d = diff_readers(&mut ra, &mut rc, hair_io::log::Tolerance::both(1e-4)).unwrap();
    assert!(!d.matches() && !d.identical);
    let (frame, strand, vertex, dev) = d.first_exceeding.unwrap();
    assert_eq!((frame, strand, vertex), (3, 3, 2));
    assert!((dev - 1e-3).abs() < 1e-6, "{dev}");
    assert_eq!(d.per_frame[2].max, 0.0);
    assert!((d.per_frame[4].mean - dev / 50.0).abs() < 1e-9);
    assert!((d.per_frame[4].rms - dev / 50f64.sqrt()).abs() < 1e-9);
    let keys: Vec<&str> = d.scene.iter().map(|p| p.key.as_str()).collect();
    assert_eq!(keys, ["solver.dt", "wind.speed"]);
    assert_eq!(d.scene[0].a.as_deref(), Some("0.004"));
    assert_eq!(d.scene[1].a, None);
    // Within a loose tolerance the runs match.
    let mut ra = FrameLogReader::from_bytes(a, Path::new("a.mcap")).unwrap();
    let mut rc2 = FrameLogReader::from_bytes(rc_bytes(&g, &scene_b), Path::new("c.mcap")).unwrap();
    assert!(
        diff_readers(&mut ra, &mut rc2, hair_io::log::Tolerance::both(1e-2))
            .unwrap()
            .matches()
    );
}

fn rc_bytes(g: &Groom, scene: &str) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), scene, g).unwrap();
    for f in 0..5 {
        let (mut p, v) = frame_state(g, f);
        if f >= 3 {
            p[3 * 5 + 2].x += 1e-3;
        }
        w.write_frame(f, f as f64 / 24.0, &p, &v).unwrap();
    }
    w.finish().unwrap().into_inner()
}

#[test]
fn scene_diff_falls_back_to_text_for_invalid_toml() {
    assert!(diff_scenes("a = 1", "a = 1").is_empty());
    let d = diff_scenes("a = [1, 2]\n[t]\nb = 'x'", "a = [1, 3]\n[t]\nb = 'x'");
    assert_eq!(d.len(), 1);
    assert_eq!(d[0].key, "a");
    let d = diff_scenes("not = = toml", "a = 1");
    assert_eq!(d[0].key, "<scene text>");
}

/// A run cut short (anywhere in its data section) and resumed writes the
/// same bytes as an uninterrupted run.
#[test]
fn resumed_log_equals_uninterrupted_log() {
    let g = log_groom(6, 4);
    let dir = std::env::temp_dir().join(format!("hair-io-resume-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for options in [
        LogOptions {
            compression: LogCompression::Lz4,
            frames_per_chunk: 1,
            ..Default::default()
        },
        LogOptions {
            compression: LogCompression::Zstd,
            frames_per_chunk: 3,
            ..Default::default()
        },
    ] {
        let full = write_log(&g, 9, &options, true);
        let path = dir.join("run.mcap");
        let step = (full.len() / 40).max(1);
        let mut resumed_from = Vec::new();
        for cut in (0..full.len()).step_by(step) {
            std::fs::write(&path, &full[..cut]).unwrap();
            let Ok((mut w, last)) = FrameLogWriter::resume(&path, &options) else {
                continue; // cut before the topology: nothing to resume
            };
            let next = last.as_ref().map_or(0, |f| f.frame + 1);
            resumed_from.push(next);
            for f in next..9 {
                let (p, v) = frame_state(&g, f);
                w.write_frame_with_stats(
                    f,
                    f as f64 / 24.0,
                    &p,
                    &v,
                    &[("energy", f as f64 * 0.5), ("residual", f64::NAN)],
                )
                .unwrap();
            }
            w.finish().unwrap();
            if last.is_some() {
                assert!(
                    std::fs::read(&path).unwrap() == full,
                    "{options:?}: cut at {cut} resumed from frame {next}"
                );
            } else {
                // Cut before the first frame: metadata written after the
                // topology (the stages) may be lost, the frames are not.
                let mut r = FrameLogReader::open(&path).unwrap();
                assert_eq!(r.frame_count(), 9);
                assert_eq!(
                    f32_bits(&r.read_frame(8).unwrap().positions),
                    f32_bits(&frame_state(&g, 8).0)
                );
            }
        }
        assert!(resumed_from.iter().any(|&f| f > 0 && f < 9), "{resumed_from:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A writer dropped without `finish` (a run that stops on an error) still
/// leaves a summary, without the `hair.chunks` record: the reader then
/// counts frames from the message indexes, also for irregular chunks made
/// by metadata written mid-run.
#[test]
fn dropped_writer_leaves_a_readable_log_with_irregular_chunks() {
    let g = log_groom(5, 4);
    let path = std::env::temp_dir().join(format!("hair-io-drop-{}.mcap", std::process::id()));
    let options = LogOptions {
        frames_per_chunk: 3,
        ..Default::default()
    };
    for finish in [false, true] {
        let mut w = FrameLogWriter::create(&path, &options, LOG_SCENE, &g).unwrap();
        for f in 0..8 {
            if f == 4 {
                let mut stages = BTreeMap::new();
                stages.insert("collisions".to_string(), "on since frame 4".to_string());
                w.write_stages(&stages).unwrap(); // closes the chunk after frame 3
            }
            let (p, v) = frame_state(&g, f);
            w.write_frame(f, f as f64 * 0.1, &p, &v).unwrap();
        }
        if finish {
            w.finish().unwrap();
        } else {
            drop(w);
        }
        let mut r = FrameLogReader::open(&path).unwrap();
        assert_eq!(r.summary().recovered, None);
        assert_eq!(r.summary().chunks, 4, "3 + 1 + 3 + 1 frames");
        assert_eq!(
            r.summary().metadata.contains_key(hair_io::log::CHUNKS_METADATA),
            finish
        );
        assert_eq!(
            r.summary().stages.get("collisions").map(String::as_str),
            Some("on since frame 4")
        );
        for f in [7, 0, 3, 4, 6] {
            assert_eq!(
                f32_bits(&r.read_frame(f).unwrap().positions),
                f32_bits(&frame_state(&g, f).0),
                "finish {finish}, frame {f}"
            );
        }
        assert_eq!(r.frames().count(), 8);
    }
    std::fs::remove_file(&path).ok();
}

/// When the summary is readable but an index it points to is damaged, the
/// reader starts over with a linear walk and still returns every frame.
#[test]
fn damaged_message_index_falls_back_to_recovery() {
    let g = log_groom(5, 4);
    let path = std::env::temp_dir().join(format!("hair-io-mi-{}.mcap", std::process::id()));
    let mut w = FrameLogWriter::create(&path, &LogOptions::default(), LOG_SCENE, &g).unwrap();
    for f in 0..5 {
        let (p, v) = frame_state(&g, f);
        w.write_frame(f, f as f64 * 0.1, &p, &v).unwrap();
    }
    drop(w); // no hair.chunks record: opening reads the message indexes
    let mut bytes = std::fs::read(&path).unwrap();
    std::fs::remove_file(&path).ok();
    // Walk the records and spoil the opcode of the last message index.
    let (mut at, mut last_index) = (8usize, None);
    while at + 9 <= bytes.len() && bytes[at] != 0x0f {
        if bytes[at] == 0x07 {
            last_index = Some(at);
        }
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    bytes[last_index.unwrap()] = 0x7f;
    let mut r = FrameLogReader::from_bytes(bytes, Path::new("mi.mcap")).unwrap();
    let rec = r.summary().recovered.clone().unwrap();
    assert!(rec.reason.contains("summary unreadable"), "{}", rec.reason);
    assert_eq!(rec.frames_recovered, 5);
    assert_eq!(r.frame_count(), 5);
    let frames: Vec<_> = r.frames().map(Result::unwrap).collect();
    assert_eq!(
        frames.iter().map(|f| f.frame).collect::<Vec<_>>(),
        [0, 1, 2, 3, 4]
    );
    assert_eq!(f32_bits(&frames[4].positions), f32_bits(&frame_state(&g, 4).0));
}
