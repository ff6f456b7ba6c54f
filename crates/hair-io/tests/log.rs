//! Frame logs: exact round trips, random access, determinism, recovery of
//! files cut short, damaged files, and diffs.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use hair_core::{Groom, Vec3};
use hair_io::ErrorKind;
use hair_io::log::{
    FrameLogReader, FrameLogWriter, LogCompression, LogOptions, STATE_TOPIC, STATS_TOPIC, TOPOLOGY_TOPIC,
    diff_readers, diff_scenes,
};
use hair_testkit::mutation::{Rng, mutate, mutation_count};

const SCENE: &str = "[solver]\ndt = 0.004\nsubsteps = 4\n\n[groom]\nfile = \"emit001.tfx\"\n";

fn groom(strands: usize, per_strand: usize) -> Groom {
    let g = Groom::from_strands((0..strands).map(|s| {
        (0..per_strand)
            .map(|i| Vec3::new(s as f32 * 0.01, -(i as f32) * 0.005, (s % 7) as f32 * 1e-3))
            .collect::<Vec<_>>()
    }))
    .unwrap();
    // Some thickness and an extra pinned vertex, so the topology is not trivial.
    let mut pinned = g.pinned().to_vec();
    pinned[1] = true;
    Groom::new(
        g.positions().to_vec(),
        g.strand_offsets().to_vec(),
        pinned,
        Some((0..strands).map(|s| 1e-4 + s as f32 * 1e-6).collect()),
    )
    .unwrap()
}

/// Deterministic frame state, including awkward values (negative zero,
/// subnormals, large magnitudes) whose bits must survive.
fn state(g: &Groom, frame: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut rng = Rng(frame * 7919 + 1);
    let mut unit = || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
    let p: Vec<Vec3> = g
        .positions()
        .iter()
        .map(|p| p + Vec3::new(unit(), unit(), unit()) * 0.01 * frame as f32)
        .collect();
    let mut v: Vec<Vec3> = p.iter().map(|_| Vec3::new(unit(), unit(), unit())).collect();
    v[0] = Vec3::new(-0.0, f32::MIN_POSITIVE / 4.0, 3.0e38);
    (p, v)
}

fn write_log(g: &Groom, frames: u64, options: &LogOptions, stats: bool) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, SCENE, g).unwrap();
    let mut stages = BTreeMap::new();
    stages.insert("springs".to_string(), "on".to_string());
    stages.insert("smoothing".to_string(), "off".to_string());
    w.write_stages(&stages).unwrap();
    for f in 0..frames {
        let (p, v) = state(g, f);
        let t = f as f64 / 24.0;
        if stats {
            w.write_frame_with_stats(
                f,
                t,
                &p,
                &v,
                &[("energy", f as f64 * 0.5), ("residual", f64::NAN)],
            )
            .unwrap();
        } else {
            w.write_frame(f, t, &p, &v).unwrap();
        }
    }
    assert_eq!(w.frames_written(), frames);
    w.finish().unwrap().into_inner()
}

fn bits(v: &[Vec3]) -> Vec<u32> {
    v.iter()
        .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
        .collect()
}

fn all_options() -> Vec<LogOptions> {
    let mut out = Vec::new();
    for compression in [LogCompression::None, LogCompression::Lz4, LogCompression::Zstd] {
        for frames_per_chunk in [1, 3] {
            out.push(LogOptions {
                compression,
                frames_per_chunk,
                ..Default::default()
            });
        }
    }
    out
}

#[test]
fn round_trip_is_bit_exact_and_random_access_equals_stream() {
    let g = groom(30, 8);
    for options in all_options() {
        let bytes = write_log(&g, 10, &options, true);
        let mut r = FrameLogReader::from_bytes(bytes, Path::new("a.mcap")).unwrap();
        let s = r.summary().clone();
        assert_eq!(s.frames, 10, "{options:?}");
        assert_eq!(s.first_frame, Some(0));
        assert_eq!(s.recovered, None);
        assert_eq!(s.chunks, 10usize.div_ceil(options.frames_per_chunk as usize));
        assert_eq!((s.strand_count, s.vertex_count), (30, 240));
        assert_eq!(s.scene_toml.as_deref(), Some(SCENE));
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
            let (p, v) = state(&g, f as u64);
            assert_eq!(frame.frame, f as u64);
            assert_eq!(frame.time_s, f as f64 / 24.0);
            assert_eq!(bits(&frame.positions), bits(&p), "{options:?} frame {f}");
            assert_eq!(bits(&frame.velocities), bits(&v));
            assert_eq!(frame.stats.len(), 2);
            assert_eq!(frame.stats[0], ("energy".to_string(), f as f64 * 0.5));
            assert!(frame.stats[1].1.is_nan(), "non-finite stats come back as NaN");
        }
        for f in [9u64, 0, 4, 5, 3] {
            let frame = r.read_frame(f).unwrap();
            assert_eq!(bits(&frame.positions), bits(&stream[f as usize].positions));
            assert_eq!(bits(&frame.velocities), bits(&stream[f as usize].velocities));
            let stat_bits = |s: &[(String, f64)]| {
                s.iter()
                    .map(|(k, v)| (k.clone(), v.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(stat_bits(&frame.stats), stat_bits(&stream[f as usize].stats));
        }
        let g5 = r.groom_at(5).unwrap();
        assert_eq!(bits(g5.positions()), bits(&stream[5].positions));
        assert_eq!(g5.strand_offsets(), g.strand_offsets());
        assert_eq!(g5.thickness(), g.thickness());
        let e = r.read_frame(10).unwrap_err();
        assert!(e.to_string().contains("not in the log"), "{e}");
    }
}

#[test]
fn logs_are_deterministic() {
    let g = groom(12, 6);
    for options in all_options() {
        assert_eq!(
            write_log(&g, 6, &options, true),
            write_log(&g, 6, &options, true),
            "{options:?}"
        );
    }
}

#[test]
fn writer_refuses_inconsistent_frames() {
    let g = groom(3, 4);
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), SCENE, &g).unwrap();
    let (p, v) = state(&g, 0);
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
    let g = groom(10, 5);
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
                        let (p, v) = state(&g, f.frame);
                        assert_eq!(bits(&f.positions), bits(&p));
                        assert_eq!(bits(&f.velocities), bits(&v));
                    }
                    if let Some(last) = frames.last() {
                        let again = r.read_frame(last.frame).unwrap();
                        assert_eq!(bits(&again.positions), bits(&last.positions));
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
    let g = groom(8, 4);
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
                        let (p, v) = state(&g, f.frame);
                        assert_eq!(
                            bits(&f.positions),
                            bits(&p),
                            "{compression:?}: mutation {i}, frame {}",
                            f.frame
                        );
                        assert_eq!(bits(&f.velocities), bits(&v), "{compression:?}: mutation {i}");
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
    let g = groom(8, 4);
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
    let g = groom(5, 4);
    let path = std::env::temp_dir().join(format!("hair-io-log-{}.mcap", std::process::id()));
    let mut w = FrameLogWriter::create(&path, &LogOptions::default(), SCENE, &g).unwrap();
    for f in 0..3 {
        let (p, v) = state(&g, f);
        w.write_frame(f, f as f64 * 0.1, &p, &v).unwrap();
    }
    w.finish().unwrap();
    let mut r = FrameLogReader::open(&path).unwrap();
    assert_eq!(r.frame_count(), 3);
    assert_eq!(bits(&r.read_frame(2).unwrap().positions), bits(&state(&g, 2).0));
    assert!(r.summary().file_len > 0);
    std::fs::remove_file(&path).ok();
}

#[test]
fn diff_of_identical_runs_is_zero_and_a_perturbation_is_located() {
    let g = groom(10, 5);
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
    let d = diff_readers(&mut ra, &mut rb, 0.0).unwrap();
    assert!(d.matches() && d.identical, "{d:?}");
    assert_eq!(d.max, 0.0);
    assert_eq!(d.per_frame.len(), 5);
    assert!(d.scene.is_empty());

    // Move strand 3, vertex 2 by 1 mm from frame 3 on, in another scene.
    let scene_b = SCENE.replace("dt = 0.004", "dt = 0.002") + "[wind]\nspeed = 3.0\n";
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), &scene_b, &g).unwrap();
    for f in 0..5 {
        let (mut p, v) = state(&g, f);
        if f >= 3 {
            p[3 * 5 + 2].x += 1e-3;
        }
        w.write_frame(f, f as f64 / 24.0, &p, &v).unwrap();
    }
    let c = w.finish().unwrap().into_inner();
    let mut rc = FrameLogReader::from_bytes(c, Path::new("c.mcap")).unwrap();
    let d = diff_readers(&mut ra, &mut rc, 1e-4).unwrap();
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
    assert!(diff_readers(&mut ra, &mut rc2, 1e-2).unwrap().matches());
}

fn rc_bytes(g: &Groom, scene: &str) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), scene, g).unwrap();
    for f in 0..5 {
        let (mut p, v) = state(g, f);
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
    let g = groom(6, 4);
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
                let (p, v) = state(&g, f);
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
                assert_eq!(bits(&r.read_frame(8).unwrap().positions), bits(&state(&g, 8).0));
            }
        }
        assert!(resumed_from.iter().any(|&f| f > 0 && f < 9), "{resumed_from:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The optional Foxglove channel holds every k-th frame's positions as a
/// `foxglove.PointCloud` whose base64 data decodes to the exact f32 bytes.
#[test]
fn foxglove_point_cloud_channel() {
    let g = groom(4, 3);
    let options = LogOptions {
        foxglove_points_every: 2,
        ..Default::default()
    };
    let bytes = write_log(&g, 5, &options, false);
    let mut clouds = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic == hair_io::log::POINTS_TOPIC {
            assert_eq!(m.channel.schema.as_ref().unwrap().name, "foxglove.PointCloud");
            assert_eq!(m.channel.message_encoding, "json");
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            assert_eq!(v["point_stride"], 12);
            assert_eq!(v["fields"][2]["name"], "z");
            clouds.push((m.sequence, decode_base64(v["data"].as_str().unwrap())));
        }
    }
    assert_eq!(clouds.iter().map(|c| c.0).collect::<Vec<_>>(), [0, 2, 4]);
    for (frame, raw) in clouds {
        let expected: Vec<u8> = state(&g, u64::from(frame))
            .0
            .iter()
            .flat_map(|p| p.iter().flat_map(|c| c.to_le_bytes()).collect::<Vec<_>>())
            .collect();
        assert_eq!(raw, expected, "frame {frame}");
    }
    // The reader ignores the extra channel.
    let mut r = FrameLogReader::from_bytes(bytes, Path::new("f.mcap")).unwrap();
    assert_eq!(r.frames().count(), 5);
}

fn decode_base64(s: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        b'/' => 63,
        _ => panic!("bad base64 {c}"),
    };
    let mut out = Vec::new();
    for q in s.as_bytes().chunks(4) {
        let n = q
            .iter()
            .take_while(|&&c| c != b'=')
            .fold(0u32, |n, &c| (n << 6) | u32::from(value(c)));
        let k = q.iter().filter(|&&c| c != b'=').count();
        let n = n << (6 * (4 - k));
        out.extend_from_slice(&n.to_be_bytes()[1..k]);
    }
    out
}

/// A writer dropped without `finish` (a run that stops on an error) still
/// leaves a summary, without the `hair.chunks` record: the reader then
/// counts frames from the message indexes, also for irregular chunks made
/// by metadata written mid-run.
#[test]
fn dropped_writer_leaves_a_readable_log_with_irregular_chunks() {
    let g = groom(5, 4);
    let path = std::env::temp_dir().join(format!("hair-io-drop-{}.mcap", std::process::id()));
    let options = LogOptions {
        frames_per_chunk: 3,
        ..Default::default()
    };
    for finish in [false, true] {
        let mut w = FrameLogWriter::create(&path, &options, SCENE, &g).unwrap();
        for f in 0..8 {
            if f == 4 {
                let mut stages = BTreeMap::new();
                stages.insert("collisions".to_string(), "on since frame 4".to_string());
                w.write_stages(&stages).unwrap(); // closes the chunk after frame 3
            }
            let (p, v) = state(&g, f);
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
                bits(&r.read_frame(f).unwrap().positions),
                bits(&state(&g, f).0),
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
    let g = groom(5, 4);
    let path = std::env::temp_dir().join(format!("hair-io-mi-{}.mcap", std::process::id()));
    let mut w = FrameLogWriter::create(&path, &LogOptions::default(), SCENE, &g).unwrap();
    for f in 0..5 {
        let (p, v) = state(&g, f);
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
    assert_eq!(bits(&frames[4].positions), bits(&state(&g, 4).0));
}

/// A log with a checkpoint every 3 frames (and at the last) and per-frame
/// wall-clock timings; `clock` varies the timings only.
fn write_checkpointed(g: &Groom, frames: u64, options: &LogOptions, clock: f64) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, SCENE, g).unwrap();
    for f in 0..frames {
        let (p, v) = state(g, f);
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
    let g = groom(5, 4);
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
    let d = diff_readers(&mut a, &mut b, 0.0).unwrap();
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
            let (p, v) = state(&g, f);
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
    let g = groom(5000, 10); // 50,000 vertices: 2.8 MB checkpoints
    let p = g.positions().to_vec();
    let v = vec![Vec3::zeros(); p.len()];
    let ckpt: Vec<u8> = (0..56 * p.len()).map(|i| (i % 251) as u8).collect();
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), &LogOptions::default(), SCENE, &g).unwrap();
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
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, SCENE, g).unwrap();
    for f in 0..frames {
        let (p, v) = state(g, f);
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
    let g = groom(40, 10);
    for (compression, frames_per_chunk) in [(LogCompression::Lz4, 1), (LogCompression::None, 3)] {
        let options = LogOptions {
            compression,
            frames_per_chunk,
            checkpoint_every: 2,
            ..Default::default()
        };
        let mut bytes = write_big_checkpoints(&g, 7, &options);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let ck_channel = summary
            .channels
            .values()
            .find(|c| c.topic == hair_io::log::CHECKPOINT_TOPIC)
            .unwrap()
            .id;
        let state_channel = summary
            .channels
            .values()
            .find(|c| c.topic == hair_io::log::STATE_TOPIC)
            .unwrap()
            .id;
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
            assert_eq!(bits(&frame.positions), bits(&state(&g, f).0), "frame {f}");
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
    let g = groom(40, 10);
    let options = LogOptions {
        frames_per_chunk: 2,
        checkpoint_every: 2,
        ..Default::default()
    };
    let full = write_big_checkpoints(&g, 7, &options);
    let summary = mcap::Summary::read(&full).unwrap().unwrap();
    let ck_channel = summary
        .channels
        .values()
        .find(|c| c.topic == hair_io::log::CHECKPOINT_TOPIC)
        .unwrap()
        .id;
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
        assert_eq!(bits(&r.read_frame(3).unwrap().positions), bits(&state(&g, 3).0));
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
            let (p, v) = state(&g, f);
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
