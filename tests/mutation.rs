//! Robustness of the scene TOML parser and of the MCAP log reader against
//! damaged input (issue 9, item 3). The groom and mesh parsers have their own
//! mutation tests in `crates/hair-io/tests/mutation.rs`; the raw log format
//! in `crates/hair-io/tests/log.rs`. These cover what only the root sees:
//! every scene in `scenes/` (`scenes/demo.toml` is `hair demo`'s built-in
//! scene, included verbatim) and logs written by the pipeline.
//!
//! Each input is flipped, overwritten, truncated, extended, spliced, has
//! ranges deleted or lines duplicated, or numbers replaced by extremes,
//! deterministically; every result must be a typed error or a correct
//! parse, never a panic. `HAIR_MUTATIONS=N` sets the count per format
//! (default 10,000; e.g. `HAIR_MUTATIONS=500000` for a long run).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use hair::io::log::{Frame, FrameLogReader, LogCompression, LogOptions};
use hair::pipeline::{LoadedScene, simulate_to_log};
use hair::sim::{Scene, SceneError};
use hair_testkit::mutation::Rng;
use hair_testkit::scenes::{HEAD_SPHERE_TOML, procedural_toml};

/// Mutated inputs per format: `HAIR_MUTATIONS` or the default.
fn mutation_count(default: usize) -> usize {
    hair_testkit::mutation::mutation_count("HAIR_MUTATIONS", default)
}

/// One mutation of a text input, or of a binary one (with field overwrites anywhere).
fn mutate(base: &[u8], rng: &mut Rng, binary: bool) -> Vec<u8> {
    hair_testkit::mutation::mutate(base, rng, binary.then_some(base.len()))
}

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    hair_testkit::files::scratch("mutation", name)
}

// --- scene TOML ------------------------------------------------------------------

/// Checks one parse: an error is a typed scene error naming the file and a
/// line inside it (or 0 when it has none); a parse validates, says what its
/// effects need, builds its head motion, and parses again to the same scene.
fn check_scene(text: &str, origin: &str) -> Result<(), SceneError> {
    let scene = Scene::from_toml_str(text, origin)?;
    if let Err(e) = scene.validate() {
        panic!("{origin}: parsed but does not validate: {e}");
    }
    for e in &scene.effects {
        let _ = e.needs();
    }
    let _ = scene.head_motion().at(0.5);
    let _ = (
        scene.mesh_paths(),
        scene.density_target_sources(),
        scene.strand_params(),
    );
    assert_eq!(Scene::from_toml_str(text, origin).ok().as_ref(), Some(&scene));
    Ok(())
}

#[test]
fn scene_mutations_give_typed_errors_or_valid_scenes() {
    let dir = workspace().join("scenes");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.iter().any(|p| p.ends_with("demo.toml")), "{files:?}");
    let total = mutation_count(10_000);
    let per_file = total.div_ceil(files.len());
    let tmp = scratch("scenes");
    let (mut ok, mut refused, mut not_utf8) = (0, 0, 0);
    for (k, file) in files.iter().enumerate() {
        let base = std::fs::read(file).unwrap();
        let name = file.file_name().unwrap().to_string_lossy().to_string();
        check_scene(std::str::from_utf8(&base).unwrap(), &name).unwrap_or_else(|e| panic!("{e}"));
        let mut rng = Rng(1000 + k as u64);
        for i in 0..per_file {
            let input = mutate(&base, &mut rng, false);
            let result = catch_unwind(AssertUnwindSafe(|| match std::str::from_utf8(&input) {
                Ok(text) => match check_scene(text, &name) {
                    Ok(()) => Ok(true),
                    Err(e) => {
                        let msg = e.to_string();
                        assert!(msg.starts_with(&name), "{msg}");
                        assert!(e.line() <= text.lines().count() + 1, "{msg}");
                        Ok(false)
                    }
                },
                // Not text: the pipeline refuses the file by name before parsing.
                Err(_) => {
                    let path = tmp.join(&name);
                    std::fs::write(&path, &input).unwrap();
                    let e = LoadedScene::load(&path)
                        .err()
                        .expect("a non-UTF-8 scene must be refused");
                    assert!(e.to_string().contains(&name), "{e}");
                    Err(())
                }
            }));
            match result {
                Ok(Ok(true)) => ok += 1,
                Ok(Ok(false)) => refused += 1,
                Ok(Err(())) => not_utf8 += 1,
                Err(_) => panic!(
                    "{name}: mutation {i} (seed {}) panicked on:\n{}",
                    1000 + k,
                    String::from_utf8_lossy(&input)
                ),
            }
        }
    }
    println!(
        "{} scenes, {} mutations: {ok} parsed, {refused} refused, {not_utf8} not UTF-8",
        files.len(),
        per_file * files.len()
    );
    assert!(ok > 0 && refused > 0);
    let _ = std::fs::remove_dir_all(&tmp);
}

// --- MCAP logs written by the pipeline ----------------------------------------------

/// Peak virtual memory of this process (`VmPeak`), bytes; `None` off Linux.
fn vm_peak_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmPeak:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A frame as bits: number, time, positions, velocities, statistics.
type FrameKey = (u64, u64, Vec<u32>, Vec<u32>, Vec<(String, u64)>);

fn frame_key(f: &Frame) -> FrameKey {
    let bits = |v: &[hair::core::Vec3]| v.iter().flat_map(|p| p.iter().map(|c| c.to_bits())).collect();
    (
        f.frame,
        f.time_s.to_bits(),
        bits(&f.positions),
        bits(&f.velocities),
        f.stats.iter().map(|(k, v)| (k.clone(), v.to_bits())).collect(),
    )
}

/// A small scene's log, as `hair simulate` writes it.
fn pipeline_log(dir: &Path, options: &LogOptions) -> Vec<u8> {
    let text = format!(
        "frames = 5\n{}length_m = 0.1\n[solver]\nsubsteps = 2\n{HEAD_SPHERE_TOML}{}",
        procedural_toml(6, 8),
        r#"
        [[effects]]
        kind = "gravity"
        [[effects]]
        kind = "springs"
        [[effects]]
        kind = "wind"
        [[effects]]
        kind = "collisions"
    "#
    );
    let path = dir.join("small.toml");
    std::fs::write(&path, text).unwrap();
    let loaded = LoadedScene::load(&path).unwrap();
    let out = dir.join("small.mcap");
    let report = simulate_to_log(&loaded, 5, &out, options, |_| std::ops::ControlFlow::Continue(())).unwrap();
    assert!(report.stopped_by.is_none());
    std::fs::read(&out).unwrap()
}

#[test]
fn pipeline_log_mutations_give_typed_errors_or_the_original_frames() {
    let dir = scratch("logs");
    let total = mutation_count(10_000);
    let configs = [
        (LogCompression::Lz4, 1),
        (LogCompression::None, 2),
        (LogCompression::Zstd, 3),
    ];
    let per_config = total.div_ceil(configs.len());
    for (k, (compression, frames_per_chunk)) in configs.into_iter().enumerate() {
        let options = LogOptions {
            compression,
            frames_per_chunk,
            ..LogOptions::default()
        };
        let base = pipeline_log(&dir, &options);
        let name = Path::new("run.mcap");
        let mut original = FrameLogReader::from_bytes(base.clone(), name).unwrap();
        let topology = original.topology().clone();
        let frames: Vec<_> = original.frames().map(|f| frame_key(&f.unwrap())).collect();
        assert_eq!(frames.len(), 6);
        // Warm up the allocator before measuring the peak.
        for _ in 0..3 {
            let mut r = FrameLogReader::from_bytes(base.clone(), name).unwrap();
            assert_eq!(r.frames().count(), 6);
        }
        let peak_before = vm_peak_bytes();
        let mut rng = Rng(2000 + k as u64);
        let (mut opened, mut refused, mut frames_read) = (0, 0, 0);
        for i in 0..per_config {
            let input = mutate(&base, &mut rng, true);
            let result = catch_unwind(AssertUnwindSafe(|| -> Result<Vec<Frame>, hair::io::IoError> {
                let mut r = FrameLogReader::from_bytes(input, name)?;
                assert_eq!(r.topology(), &topology, "mutation {i}: topology changed");
                let mut good = Vec::new();
                for f in r.frames() {
                    match f {
                        Ok(f) => good.push(f),
                        Err(e) => {
                            assert!(e.to_string().starts_with("run.mcap"), "{e}");
                            break;
                        }
                    }
                }
                let first = r.summary().first_frame.unwrap_or(0);
                for frame in first..first + r.frame_count().min(16) {
                    if let Ok(f) = r.read_frame(frame) {
                        good.push(f);
                    }
                }
                Ok(good)
            }));
            match result {
                Err(_) => panic!("{compression:?}: mutation {i} (seed {}) panicked", 2000 + k),
                Ok(Err(e)) => {
                    assert!(e.to_string().starts_with("run.mcap"), "{e}");
                    refused += 1;
                }
                Ok(Ok(good)) => {
                    opened += 1;
                    for f in &good {
                        let key = frame_key(f);
                        let expected = frames.iter().find(|o| o.0 == key.0);
                        assert!(
                            expected == Some(&key),
                            "{compression:?}: mutation {i} read frame {} that differs from the original",
                            key.0
                        );
                    }
                    frames_read += good.len();
                }
            }
        }
        let growth = match (peak_before, vm_peak_bytes()) {
            (Some(a), Some(b)) => b.saturating_sub(a),
            _ => 0,
        };
        println!(
            "{compression:?} x{frames_per_chunk} ({} bytes): {per_config} mutations, {opened} opened \
             ({frames_read} frames read, all original), {refused} refused; peak memory +{} KiB",
            base.len(),
            growth / 1024
        );
        assert!(refused > 0 && opened > 0);
        // No allocation far beyond the file size: an absurd length field must
        // be refused before allocating (the peak would jump by gigabytes).
        assert!(
            growth < 256 << 20,
            "{compression:?}: peak virtual memory grew by {growth} bytes"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
