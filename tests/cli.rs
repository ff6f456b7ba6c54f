//! End-to-end tests of the `hair` binary: the demo on a fresh clone, the log
//! it writes read back, determinism across thread counts, and clear errors.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hair(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hair"))
        .args(args)
        .output()
        .expect("the hair binary runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn demo_runs_without_input_files_and_its_outputs_are_readable() {
    let dir = scratch("demo");
    let out = dir.to_str().unwrap();
    let o = hair(&[
        "demo",
        "--out",
        out,
        "--frames",
        "6",
        "--size",
        "160x120",
        "--render-hairs",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let log = dir.join("run.mcap");
    for f in [
        "run.mcap",
        "frame_0000.png",
        "frame_0003.png",
        "frame_0006.png",
        "figure3.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing: {}", text(&o));
    }
    // PNGs start with the PNG signature and decode to the size asked for.
    let png = std::fs::read(dir.join("frame_0006.png")).unwrap();
    let header = png::Decoder::new(std::io::Cursor::new(png)).read_info().unwrap();
    assert_eq!((header.info().width, header.info().height), (160, 120));
    let o = hair(&["inspect", log.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["frames"], 7);
    let effects = v["stages"]["effects"].as_str().unwrap();
    for e in ["collisions", "wind", "smoothing", "density_target"] {
        assert!(effects.contains(e), "{effects}");
    }
}

#[test]
fn same_scene_on_one_and_two_threads_gives_identical_logs() {
    let dir = scratch("threads");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/procedural.toml");
    let a = dir.join("a.mcap");
    let b = dir.join("b.mcap");
    for (threads, out) in [("1", &a), ("2", &b)] {
        let o = hair(&[
            "--threads",
            threads,
            "simulate",
            scene,
            "--frames",
            "4",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = hair(&["diff", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "log bytes differ"
    );
}

#[test]
fn diff_exits_one_when_runs_differ_and_names_the_scene_change() {
    let dir = scratch("differ");
    let scene =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/procedural.toml")).unwrap();
    let windier = format!("{scene}\n[[effects]]\nkind = \"wind\"\nvelocity_m_s = [4.0, 0.0, 0.5]\n");
    let (sa, sb) = (dir.join("a.toml"), dir.join("b.toml"));
    std::fs::write(&sa, &scene).unwrap();
    std::fs::write(&sb, &windier).unwrap();
    let (a, b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    for (s, out) in [(&sa, &a), (&sb, &b)] {
        let o = hair(&[
            "simulate",
            s.to_str().unwrap(),
            "--frames",
            "3",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let o = hair(&["diff", a.to_str().unwrap(), b.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["max"].as_f64().unwrap() > 0.0);
    let keys: Vec<&str> = v["scene_differences"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|d| d["key"].as_str())
        .collect();
    // Arrays of tables (the effect list) are compared as a whole.
    assert!(keys.contains(&"effects"), "{keys:?}");
}

#[test]
fn bad_inputs_give_clear_errors_and_exit_two() {
    let dir = scratch("bad");
    let missing = dir.join("nope.tfx");
    let o = hair(&["inspect", missing.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("nope.tfx"), "{}", text(&o));

    let typo = dir.join("typo.toml");
    std::fs::write(&typo, "frames = 3\nfrmes = 4\n[groom.procedural]\nstrands = 4\n").unwrap();
    let o = hair(&[
        "simulate",
        typo.to_str().unwrap(),
        "--out",
        dir.join("t.mcap").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let msg = text(&o);
    assert!(msg.contains("frmes") && msg.contains("typo.toml:2:"), "{msg}");

    let truncated = dir.join("cut.hair");
    std::fs::write(&truncated, b"HAIR\x05\x00\x00\x00").unwrap();
    let o = hair(&["grid", truncated.to_str().unwrap(), "--cell", "0.01"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("cut.hair"), "{}", text(&o));
    assert!(!text(&o).contains("panicked"), "{}", text(&o));

    let o = hair(&["grid", truncated.to_str().unwrap(), "--cell", "-1"]);
    assert_eq!(o.status.code(), Some(2));
}
