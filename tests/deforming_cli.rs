//! The `hair` binary on a deforming character built in code (the
//! procedural ellipsoid head written as an OBJ sequence): a resumed run is
//! the uninterrupted run byte for byte, and bad sequences are refused
//! naming the file and the frame, without a panic.

use std::path::{Path, PathBuf};
use std::process::Output;

use hair_testkit::cli::text;
use hair_testkit::deforming::{ELLIPSOID_CENTER, deforming_head, groom_on_mesh};

fn hair(args: &[&str]) -> Output {
    hair_testkit::cli::run(env!("CARGO_BIN_EXE_hair"), args)
}

/// Writes the head sequence (frames 1..=17), a groom on it and a scene
/// naming them; returns the scene path.
fn deforming_scene(dir: &Path, frames: u64) -> PathBuf {
    let (rest, anim) = deforming_head(17, 24.0);
    hair_pipeline::sequence::save_obj_sequence(&anim, dir, "head.%04d.obj", 1).unwrap();
    let groom = groom_on_mesh(&rest, 60, 10, 0.12, ELLIPSOID_CENTER[1] + 0.03);
    hair_io::save_groom(&groom, dir.join("groom.hair")).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!(
            r#"frames = {frames}
[groom]
path = "groom.hair"
[solver]
substeps = 4
[[colliders]]
kind = "mesh"
path = "head.%04d.obj"
[colliders.animation]
kind = "obj_sequence"
first_frame = 1
last_frame = 17
frame_rate = 24.0
[[effects]]
kind = "gravity"
[[effects]]
kind = "springs"
[[effects]]
kind = "strain_limit"
[[effects]]
kind = "collisions"
"#
        ),
    )
    .unwrap();
    scene
}

#[test]
fn a_resumed_deforming_run_is_the_uninterrupted_run_byte_for_byte() {
    let dir = hair_testkit::files::scratch("deforming_cli", "resume");
    let scene = deforming_scene(&dir, 12);
    let full = dir.join("full.mcap");
    let o = hair(&[
        "simulate",
        scene.to_str().unwrap(),
        "--checkpoint-every",
        "4",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(&full).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 3 / 4]).unwrap();
    let o = hair(&[
        "simulate",
        scene.to_str().unwrap(),
        "--resume",
        cut.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("checkpoint at frame "), "{}", text(&o));
    assert!(
        std::fs::read(&cut).unwrap() == bytes,
        "the resumed log differs from the uninterrupted run"
    );
}

#[test]
fn bad_sequences_are_refused_naming_file_and_frame() {
    let dir = hair_testkit::files::scratch("deforming_cli", "bad");
    let scene = deforming_scene(&dir, 2);
    let run = || {
        hair(&[
            "simulate",
            scene.to_str().unwrap(),
            "--out",
            dir.join("o.mcap").to_str().unwrap(),
        ])
    };
    let refuse = |what: &str, expect: &[&str]| {
        let o = run();
        let t = text(&o);
        assert!(!o.status.success(), "{what}: accepted\n{t}");
        assert!(!t.contains("panicked"), "{what}: {t}");
        for e in expect {
            assert!(t.contains(e), "{what}: no {e:?} in\n{t}");
        }
    };
    let frame = |k: u32| dir.join(format!("head.{k:04}.obj"));
    let good = std::fs::read_to_string(frame(5)).unwrap();
    // A missing frame.
    std::fs::remove_file(frame(5)).unwrap();
    refuse("missing frame", &["head.0005.obj", "frame 5", "missing"]);
    // A frame with one vertex fewer (its last triangle then indexes past them).
    let mut lines: Vec<&str> = good.lines().collect();
    let first_face = lines.iter().position(|l| l.starts_with("f ")).unwrap();
    lines.remove(first_face - 1);
    let faces: Vec<String> = lines[first_face - 1..].iter().map(|s| s.to_string()).collect();
    let short: String = lines[..first_face - 1]
        .iter()
        .map(|l| format!("{l}\n"))
        .collect::<String>()
        + &faces
            .iter()
            .filter(|f| {
                !f.split_whitespace()
                    .skip(1)
                    .any(|i| i.parse::<usize>().ok() == Some(first_face))
            })
            .map(|l| format!("{l}\n"))
            .collect::<String>();
    std::fs::write(frame(5), short).unwrap();
    refuse("vertex count", &["head.0005.obj", "frame 5", "vertices"]);
    // NaN in a frame.
    std::fs::write(
        frame(5),
        good.replacen("v ", "v nan ", 1)
            .replacen("v nan ", "v nan 0 0 #", 1),
    )
    .unwrap();
    let o = run();
    assert!(
        !o.status.success() && !text(&o).contains("panicked"),
        "{}",
        text(&o)
    );
    assert!(text(&o).contains("head.0005.obj"), "{}", text(&o));
    // Restored, the scene runs.
    std::fs::write(frame(5), &good).unwrap();
    let o = run();
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_deforming_run_logs_the_same_bytes_on_one_and_two_threads_and_diff_names_a_changed_mesh() {
    let dir = hair_testkit::files::scratch("deforming_cli", "threads");
    let scene = deforming_scene(&dir, 6);
    let log = |threads: &str, name: &str| {
        let out = dir.join(name);
        let o = hair(&[
            "simulate",
            scene.to_str().unwrap(),
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        out
    };
    let (one, two) = (log("1", "one.mcap"), log("2", "two.mcap"));
    assert!(
        std::fs::read(&one).unwrap() == std::fs::read(&two).unwrap(),
        "1 and 2 threads logged different bytes"
    );
    // The log names the sequence and its content hash.
    let o = hair(&["inspect", one.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["meshes"]["head.%04d.obj"]
            .as_str()
            .is_some_and(|h| h.len() == 16),
        "{v}"
    );
    // One frame of the character changed: diff names the sequence.
    let f = dir.join("head.0017.obj");
    let moved: String = std::fs::read_to_string(&f)
        .unwrap()
        .lines()
        .enumerate()
        .map(
            |(i, l)| match (i, l.split_whitespace().collect::<Vec<_>>().as_slice()) {
                (0, ["v", x, y, z]) => format!("v {} {y} {z}\n", x.parse::<f64>().unwrap() + 0.001),
                _ => format!("{l}\n"),
            },
        )
        .collect();
    std::fs::write(&f, moved).unwrap();
    let changed = log("2", "changed.mcap");
    let o = hair(&["diff", one.to_str().unwrap(), changed.to_str().unwrap()]);
    assert!(text(&o).contains("head.%04d.obj"), "{}", text(&o));
    // And the sequence itself is inspected frame by frame.
    let pattern = dir.join("head.%04d.obj");
    let o = hair(&["inspect", pattern.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        (
            v["first_frame"].as_u64(),
            v["last_frame"].as_u64(),
            v["frames"].as_u64()
        ),
        (Some(1), Some(17), Some(17)),
        "{v}"
    );
    assert!(
        v["largest_vertex_displacement_m"]
            .as_f64()
            .is_some_and(|d| d > 0.01),
        "{v}"
    );
}
