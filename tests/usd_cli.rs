//! `hair replay --export` to USD end to end: a simulated run exported as
//! one time-sampled stage (keyhairs, render hairs, the moving head), read
//! back through the library, and a `.usda` groom simulated from a scene.

use std::path::{Path, PathBuf};
use std::process::Output;

use hair::io::log::FrameLogReader;
use hair::io::{UsdReadOptions, parse_usd_mesh_animation};
use hair_testkit::cli::{arg as s, text};

fn hair(args: &[&str]) -> Output {
    hair_testkit::cli::run(env!("CARGO_BIN_EXE_hair"), args)
}

const PROCEDURAL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/procedural.toml");

fn run(dir: &Path, frames: &str) -> PathBuf {
    let scene = dir.join("p.toml");
    std::fs::copy(PROCEDURAL, &scene).unwrap();
    let log = dir.join("p.mcap");
    let o = hair(&["simulate", s(&scene), "--frames", frames, "--out", s(&log)]);
    assert!(o.status.success(), "{}", text(&o));
    log
}

#[test]
fn a_run_exports_as_one_stage_and_reads_back() {
    let dir = hair_testkit::files::scratch("usd_cli", "export");
    let log = run(&dir, "4");
    let out = dir.join("run.usdc");
    let o = hair(&["replay", s(&log), "--export", s(&out), "--with-head", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["exported"]["samples"], 5, "{v}");
    // The importer reads the first sample; it is frame 0 of the log.
    let mut r = FrameLogReader::open(&log).unwrap();
    let g = hair::io::load_groom(&out).unwrap();
    assert_eq!(g.positions(), r.read_frame(0).unwrap().positions.as_slice());
    // The head is there, with one transform per frame.
    let bytes = std::fs::read(&out).unwrap();
    let head = UsdReadOptions {
        prim: Some("/hair/head".into()),
        ..UsdReadOptions::default()
    };
    let a = parse_usd_mesh_animation(&bytes, &out, &head).unwrap();
    assert!(!a.triangles.is_empty());
    // Exports are functions of the log: the same bytes again.
    let again = dir.join("again.usdc");
    let o = hair(&["replay", s(&log), "--export", s(&again), "--with-head"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::read(&again).unwrap() == bytes,
        "two exports of one log differ"
    );
    // Render hairs: K per keyhair.
    let rh = dir.join("rh.usda");
    let o = hair(&[
        "replay",
        s(&log),
        "--export",
        s(&rh),
        "--render-hairs",
        "3",
        "--frames",
        "1..3",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let g3 = hair::io::load_groom(&rh).unwrap();
    assert_eq!(g3.strand_count(), 3 * g.strand_count());
    // One frame: a one-sample stage.
    let one = dir.join("one.usda");
    let o = hair(&["replay", s(&log), "--frame", "2", "--export", s(&one)]);
    assert!(o.status.success(), "{}", text(&o));
    let g2 = hair::io::load_groom(&one).unwrap();
    assert_eq!(g2.positions(), r.read_frame(2).unwrap().positions.as_slice());
    // The options are for USD only.
    let o = hair(&[
        "replay",
        s(&log),
        "--export",
        s(&dir.join("x.obj")),
        "--with-head",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[test]
fn a_usda_groom_is_simulated_from_a_scene() {
    let dir = hair_testkit::files::scratch("usd_cli", "scene");
    let groom = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/hair-io/tests/data/hand_groom.usda");
    let o = hair(&["inspect", s(&groom), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["strands"], 3, "{v}");
    let scene = dir.join("s.toml");
    std::fs::write(&scene, format!("frames = 2\n\n[groom]\npath = {:?}\n", s(&groom))).unwrap();
    let log = dir.join("s.mcap");
    let o = hair(&["simulate", s(&scene), "--out", s(&log)]);
    assert!(o.status.success(), "{}", text(&o));
    let r = FrameLogReader::open(&log).unwrap();
    assert_eq!(r.summary().strand_count, 3);
}
