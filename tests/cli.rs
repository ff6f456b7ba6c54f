//! End-to-end tests of the `hair` binary: the demo on a fresh clone, the log
//! it writes read back, determinism across thread counts, and clear errors.

use hair_testkit::cli::text;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hair(args: &[&str]) -> Output {
    hair_testkit::cli::run(env!("CARGO_BIN_EXE_hair"), args)
}

fn scratch(name: &str) -> PathBuf {
    hair_testkit::files::scratch("cli", name)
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
    // scenes/demo.toml names the target groom shipped beside it, which
    // must be the one the demo generates.
    let shipped = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/target.hair")).unwrap();
    assert!(
        std::fs::read(dir.join("target.hair")).unwrap() == shipped,
        "scenes/target.hair differs from the demo's target groom: copy {} over it",
        dir.join("target.hair").display()
    );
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
    let wind = |v: &str| format!("{scene}\n[[effects]]\nkind = \"wind\"\nvelocity_m_s = {v}\n");
    let (sa, sb) = (dir.join("a.toml"), dir.join("b.toml"));
    std::fs::write(&sa, wind("[1.0, 0.0, 0.5]")).unwrap();
    std::fs::write(&sb, wind("[4.0, 0.0, 0.5]")).unwrap();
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
    let diffs: Vec<(&str, &str, &str)> = v["scene_differences"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| {
            let s = |k: &str| d[k].as_str().unwrap_or("");
            (s("key"), s("a"), s("b"))
        })
        .collect();
    // Effects are compared one by one, parameter by parameter.
    assert_eq!(
        diffs,
        vec![(
            "effects[kind=wind].velocity_m_s",
            "[1.0, 0.0, 0.5]",
            "[4.0, 0.0, 0.5]"
        )],
        "{}",
        text(&o)
    );
    let o = hair(&["diff", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("effects[kind=wind].velocity_m_s: [1.0, 0.0, 0.5] -> [4.0, 0.0, 0.5]"),
        "{}",
        text(&o)
    );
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

/// A block of 10 x 10 straight strands, 5 cm apart and 28 cm long, as OBJ
/// polylines.
fn block_groom(dir: &Path) -> PathBuf {
    let mut obj = String::new();
    for s in 0..100 {
        let (i, j) = (s / 10, s % 10);
        for k in 0..8 {
            obj += &format!("v {} {} {}\n", i as f32 * 0.05, k as f32 * -0.04, j as f32 * 0.05);
        }
        let ids: Vec<String> = (1..=8).map(|k| (8 * s + k).to_string()).collect();
        obj += &format!("l {}\n", ids.join(" "));
    }
    let path = dir.join("block.obj");
    std::fs::write(&path, obj).unwrap();
    path
}

#[test]
fn grid_warns_of_a_sponge_shell_and_refuses_a_cell_far_too_small() {
    let dir = scratch("grid_shell");
    let groom = block_groom(&dir);
    let sdf = dir.join("s.npy");
    let shell = |extra: &[&str]| {
        let args = [
            &[
                "grid",
                groom.to_str().unwrap(),
                "--cell",
                "0.01",
                "--iso-rel",
                "0.3",
            ][..],
            &["--sdf", sdf.to_str().unwrap(), "--json"][..],
            extra,
        ]
        .concat();
        let o = hair(&args);
        assert!(o.status.success(), "{}", text(&o));
        let fail = json_of(&o)["shell"]["diagnose"]["eikonal_failure_percent"]
            .as_f64()
            .unwrap();
        (fail, String::from_utf8_lossy(&o.stderr).to_string())
    };
    // One point per vertex, unsmoothed: a sponge of tubes, and a warning.
    let (fail, stderr) = shell(&[]);
    assert!(fail > 10.0, "{fail}");
    assert!(
        stderr.contains("warning") && stderr.contains("--curves --smooth 5"),
        "{stderr}"
    );
    // The volume the warning points to passes, and nothing is said.
    let (fail, stderr) = shell(&["--curves", "--smooth", "5"]);
    assert!(fail < 10.0, "{fail}");
    assert!(!stderr.contains("warning"), "{stderr}");
    // A cell 1000x too small is refused before any splatting, naming the file.
    let o = hair(&[
        "grid",
        groom.to_str().unwrap(),
        "--cell",
        "0.00001",
        "--curves",
        "--smooth",
        "5",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let msg = text(&o);
    assert!(
        msg.contains("block.obj") && msg.contains("over the limit"),
        "{msg}"
    );
}

/// A small scene where all resumable state matters: collisions (allowed
/// depth), velocity smoothing and a coarse-to-fine density target (its
/// schedule), on a nodding head. The target is a frame of a shorter run,
/// made first. Returns the scene path.
fn resume_scene(dir: &Path) -> PathBuf {
    let base = r#"frames = 4
[groom.procedural]
strands = 120
vertices = 10

[solver]
dt_s = 0.041666666666666664
substeps = 4

[[colliders]]
kind = "sphere"
center = [0.0, 1.5, 0.0]
radius_m = 0.09

[[effects]]
kind = "gravity"
[[effects]]
kind = "springs"
[[effects]]
kind = "drag"
[[effects]]
kind = "wind"
velocity_m_s = [2.0, 0.0, 0.5]
turbulence = 0.5
[[effects]]
kind = "strain_limit"
[[effects]]
kind = "collisions"

[head]
pivot = [0.0, 1.45, 0.0]
[[head.keyframes]]
time_s = 0.0
[[head.keyframes]]
time_s = 0.5
rotation = [0.9659258, 0.258819, 0.0, 0.0]
[[head.keyframes]]
time_s = 1.0
"#;
    let base_path = dir.join("base.toml");
    std::fs::write(&base_path, base).unwrap();
    let o = hair(&[
        "simulate",
        base_path.to_str().unwrap(),
        "--out",
        dir.join("target.mcap").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let scene = format!(
        "{base}\n[[effects]]\nkind = \"smoothing\"\ncell_size_m = 0.02\nrate_per_s = 10.0\npasses = 1\n\
         [[effects]]\nkind = \"density_target\"\nsource = {{ log = \"target.mcap\", frame = 4 }}\n\
         strength = 0.5\ncell_size_m = 0.02\ncoarse_to_fine = true\nlevels = 2\n"
    )
    .replace("frames = 4\n", "frames = 14\n");
    let path = dir.join("scene.toml");
    std::fs::write(&path, scene).unwrap();
    path
}

fn json_of(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
}

/// `hair diff` says the two logs are identical (exit 0, deviation exactly 0).
fn assert_identical_runs(a: &Path, b: &Path) {
    let o = hair(&["diff", a.to_str().unwrap(), b.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v = json_of(&o);
    assert_eq!(v["max"].as_f64(), Some(0.0), "{v}");
    assert_eq!(v["identical"], true, "{v}");
    assert_eq!(v["frames"][0], v["frames"][1], "{v}");
}

#[test]
fn resume_after_a_cut_at_any_byte_equals_the_uninterrupted_run() {
    let dir = scratch("resume_cut");
    let scene = resume_scene(&dir);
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
    let v = json_of(&hair(&["inspect", full.to_str().unwrap(), "--json"]));
    assert_eq!(v["frames"], 15);
    let effects = v["stages"]["effects"].as_str().unwrap();
    for e in ["collisions", "smoothing", "density_target"] {
        assert!(effects.contains(e), "{effects}");
    }
    let checkpoints = v["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["topic"] == "/hair/checkpoint")
        .map(|c| c["messages"].clone());
    // Frames 0, 4, 8, 12 and the last, 14.
    assert_eq!(checkpoints, Some(serde_json::json!(5)), "{v}");
    let bytes = std::fs::read(&full).unwrap();
    let cut_path = dir.join("cut.mcap");
    let mut resumed_from = Vec::new();
    for fraction in [0.3, 0.55, 0.77, 0.97] {
        let cut = (bytes.len() as f64 * fraction) as usize;
        std::fs::write(&cut_path, &bytes[..cut]).unwrap();
        let v = json_of(&hair(&["inspect", cut_path.to_str().unwrap(), "--json"]));
        let recovered = v["recovered"]["frames_recovered"]
            .as_u64()
            .expect("a recovered log");
        assert!(recovered < 15, "{v}");
        let o = hair(&["replay", cut_path.to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(
            text(&o).contains(&format!("recovered {recovered} complete frames")),
            "{}",
            text(&o)
        );
        let o = hair(&[
            "simulate",
            scene.to_str().unwrap(),
            "--resume",
            cut_path.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(
            text(&o).contains(&format!("{recovered} frames recovered from the damaged log")),
            "{}",
            text(&o)
        );
        let from = text(&o)
            .split("checkpoint at frame ")
            .nth(1)
            .and_then(|t| t.split(';').next())
            .and_then(|t| t.parse::<u64>().ok())
            .expect("the resume names its checkpoint");
        resumed_from.push(from);
        assert_identical_runs(&full, &cut_path);
        assert!(
            std::fs::read(&cut_path).unwrap() == bytes,
            "cut at {cut} of {}: the resumed log is not byte-identical",
            bytes.len()
        );
    }
    assert!(resumed_from.iter().any(|&f| f > 0), "{resumed_from:?}");

    // Resuming a finished log from its last checkpoint changes nothing, and
    // extending it with --frames equals a longer uninterrupted run.
    let o = hair(&[
        "simulate",
        scene.to_str().unwrap(),
        "--resume",
        full.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(std::fs::read(&full).unwrap() == bytes);
    let longer = dir.join("longer.mcap");
    let args = ["--checkpoint-every", "4", "--frames", "18"];
    let o = hair(
        &[
            &["simulate", scene.to_str().unwrap()][..],
            &args,
            &["--out", longer.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = hair(&[
        "simulate",
        scene.to_str().unwrap(),
        "--frames",
        "18",
        "--resume",
        full.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_identical_runs(&longer, &full);
}

#[test]
fn resume_follows_the_log_s_compression() {
    let dir = scratch("resume_lz4");
    let scene = resume_scene(&dir);
    let full = dir.join("full.mcap");
    let run = ["--checkpoint-every", "4", "--compression", "lz4", "--out"];
    let o = hair(
        &[
            &["simulate", scene.to_str().unwrap()][..],
            &run,
            &[full.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let v = json_of(&hair(&["inspect", full.to_str().unwrap(), "--json"]));
    assert_eq!(v["compression"], serde_json::json!(["lz4"]), "{v}");
    let bytes = std::fs::read(&full).unwrap();
    let cut_path = dir.join("cut.mcap");
    std::fs::write(&cut_path, &bytes[..bytes.len() * 6 / 10]).unwrap();
    // No --compression: the resume goes on in LZ4.
    let o = hair(&[
        "simulate",
        scene.to_str().unwrap(),
        "--resume",
        cut_path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::read(&cut_path).unwrap() == bytes,
        "the resumed LZ4 log is not the uninterrupted run's"
    );
}

#[test]
fn resume_after_sigkill_equals_the_uninterrupted_run() {
    let dir = scratch("resume_kill");
    let scene = resume_scene(&dir);
    let (full, killed) = (dir.join("full.mcap"), dir.join("killed.mcap"));
    let args = |out: &Path| {
        vec![
            "simulate".to_string(),
            scene.display().to_string(),
            "--frames".into(),
            "90".into(),
            "--checkpoint-every".into(),
            "5".into(),
            "--out".into(),
            out.display().to_string(),
        ]
    };
    // Kill it (SIGKILL) once a few frames are on disk. The child is paused
    // (SIGSTOP) while the log is read, so the file cannot change between
    // the read that decides and the kill: a run that finished writing in
    // that gap used to be "killed" with its summary already on disk.
    let signal = |sig: &str, pid: u32| {
        let ok = Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "kill {sig} {pid} failed");
    };
    let mut killed_mid_run = false;
    for _attempt in 0..5 {
        let _ = std::fs::remove_file(&killed);
        let mut child = Command::new(env!("CARGO_BIN_EXE_hair"))
            .args(args(&killed))
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        loop {
            std::thread::sleep(std::time::Duration::from_millis(2));
            if child.try_wait().unwrap().is_some() {
                break;
            }
            signal("-STOP", child.id());
            let log = hair_io::log::FrameLogReader::open(&killed).ok();
            let frames = log.as_ref().map_or(0, |r| r.frame_count());
            let complete = log.as_ref().is_some_and(|r| r.summary().recovered.is_none());
            if frames >= 8 && !complete {
                child.kill().unwrap();
                child.wait().unwrap();
                killed_mid_run = true;
                break;
            }
            signal("-CONT", child.id());
        }
        if killed_mid_run {
            break;
        }
        let _ = child.wait();
    }
    let o = hair(
        &[
            &["simulate"][..],
            &args(&full).iter().skip(1).map(String::as_str).collect::<Vec<_>>(),
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", text(&o));
    if killed_mid_run {
        let v = json_of(&hair(&["inspect", killed.to_str().unwrap(), "--json"]));
        let recovered = v["recovered"]["frames_recovered"]
            .as_u64()
            .expect("a killed run leaves no summary");
        assert!((8..91).contains(&recovered), "{v}");
    } else {
        eprintln!("note: in 5 runs none could be killed mid-way; resuming a finished log");
    }
    let o = hair(&[
        "simulate",
        scene.to_str().unwrap(),
        "--resume",
        killed.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_identical_runs(&full, &killed);
    assert!(
        std::fs::read(&full).unwrap() == std::fs::read(&killed).unwrap(),
        "bytes differ"
    );
}

#[test]
fn resume_refuses_another_scene_and_a_log_without_checkpoints() {
    let dir = scratch("resume_refuse");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/procedural.toml");
    let log = dir.join("none.mcap");
    let o = hair(&[
        "simulate",
        scene,
        "--frames",
        "3",
        "--checkpoint-every",
        "0",
        "--out",
        log.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let o = hair(&["simulate", scene, "--resume", log.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("none.mcap") && text(&o).contains("no usable checkpoint"),
        "{}",
        text(&o)
    );

    let other = dir.join("other.toml");
    let edited = std::fs::read_to_string(scene)
        .unwrap()
        .replace("strands = 400", "strands = 300");
    std::fs::write(&other, edited).unwrap();
    let o = hair(&[
        "simulate",
        other.to_str().unwrap(),
        "--resume",
        log.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let msg = text(&o);
    assert!(
        msg.contains("none.mcap")
            && msg.contains("different scene")
            && msg.contains("groom.procedural.strands"),
        "{msg}"
    );
    let o = hair(&[
        "simulate",
        scene,
        "--resume",
        dir.join("missing.mcap").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("missing.mcap"), "{}", text(&o));
}

#[test]
fn timing_channel_is_optional_and_ignored_by_diff() {
    let dir = scratch("timing");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/procedural.toml");
    let (plain, timed) = (dir.join("plain.mcap"), dir.join("timed.mcap"));
    for (out, extra) in [(&plain, None), (&timed, Some("--timing"))] {
        let mut args = vec!["simulate", scene, "--frames", "3", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let o = hair(&args);
        assert!(o.status.success(), "{}", text(&o));
    }
    let topics = |p: &Path| -> Vec<(String, u64)> {
        let v = json_of(&hair(&["inspect", p.to_str().unwrap(), "--json"]));
        v["channels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| {
                (
                    c["topic"].as_str().unwrap().to_string(),
                    c["messages"].as_u64().unwrap(),
                )
            })
            .collect()
    };
    assert!(!topics(&plain).iter().any(|(t, _)| t == "/hair/timing"));
    assert!(
        topics(&timed).contains(&("/hair/timing".to_string(), 3)),
        "{:?}",
        topics(&timed)
    );
    // Same frames, stats and checkpoints: the diff sees identical runs.
    assert_identical_runs(&plain, &timed);
    let o = hair(&["replay", timed.to_str().unwrap(), "--frame", "2"]);
    assert!(text(&o).contains("solve_residual"), "{}", text(&o));
}

#[test]
fn bench_records_its_report_in_the_history_only_when_asked() {
    let dir = scratch("bench-history");
    std::fs::create_dir_all(dir.join("docs")).unwrap();
    let out = dir.join("out");
    let history = dir.join("history.md");
    let run = |extra: &[&str]| {
        let mut args = vec!["bench", "speed", "--smoke", "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = Command::new(env!("CARGO_BIN_EXE_hair"))
            .args(&args)
            .current_dir(&dir)
            .output()
            .expect("the hair binary runs");
        assert!(o.status.success(), "{}", text(&o));
        text(&o)
    };
    // A smoke (or quick) run never writes the default docs/benchmarks.md.
    run(&[]);
    assert!(!dir.join("docs/benchmarks.md").exists());
    // Given a file it records there, twice: the first run moves under History.
    let flag = ["--history", history.to_str().unwrap()];
    assert!(run(&flag).contains("updated "));
    run(&flag);
    let md = std::fs::read_to_string(&history).unwrap();
    assert_eq!(md.matches("| band voxels |").count(), 2, "{md}");
    assert!(
        md.contains("\n## History\n") && md.contains("\n### Speed, 20"),
        "{md}"
    );
    assert!(!run(&["--history", "none"]).contains("updated "));
}

/// `--foxglove-every`: the same bytes on one and two threads, the head
/// transforms are the scene's head motion at each logged frame, and a
/// resume without the flag follows the log to the uninterrupted run's bytes.
#[test]
fn foxglove_channels_are_deterministic_follow_the_head_and_resume_byte_identically() {
    let dir = scratch("resume_foxglove");
    let scene = resume_scene(&dir);
    let (full, two) = (dir.join("full.mcap"), dir.join("two.mcap"));
    for (threads, out) in [("1", &full), ("2", &two)] {
        let o = hair(&[
            "--threads",
            threads,
            "simulate",
            scene.to_str().unwrap(),
            "--checkpoint-every",
            "4",
            "--foxglove-every",
            "2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let bytes = std::fs::read(&full).unwrap();
    assert!(std::fs::read(&two).unwrap() == bytes, "1 and 2 threads differ");
    let v = json_of(&hair(&["inspect", full.to_str().unwrap(), "--json"]));
    let count = |topic: &str| {
        v["channels"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["topic"] == topic)
            .map(|c| c["messages"].clone())
    };
    // Frames 0, 2, ..., 14; the sphere collider once.
    assert_eq!(count("/hair/scene"), Some(serde_json::json!(8)), "{v}");
    assert_eq!(count("/tf"), Some(serde_json::json!(8)), "{v}");
    assert_eq!(count("/hair/colliders"), Some(serde_json::json!(1)), "{v}");

    let text_of_scene = std::fs::read_to_string(&scene).unwrap();
    let motion = hair_sim::Scene::from_toml_str(&text_of_scene, "scene")
        .unwrap()
        .head_motion();
    let mut r = hair_io::log::FrameLogReader::open(&full).unwrap();
    let mut posed = 0;
    for f in r.frames() {
        let f = f.unwrap();
        let Some(head) = f.head else {
            assert!(f.frame % 2 == 1, "frame {} has no head transform", f.frame);
            continue;
        };
        let t = motion.at(f.time_s);
        let q = t.rotation.quaternion();
        assert_eq!(
            head.translation,
            [t.translation.x, t.translation.y, t.translation.z]
        );
        assert_eq!(head.rotation_xyzw, [q.i, q.j, q.k, q.w], "frame {}", f.frame);
        posed += 1;
    }
    assert_eq!(posed, 8);
    // The head does move in this scene, so the poses are not all equal.
    assert_ne!(motion.at(0.0), motion.at(0.5));

    let cut_path = dir.join("cut.mcap");
    std::fs::write(&cut_path, &bytes[..bytes.len() * 6 / 10]).unwrap();
    // No --foxglove-every: the resume goes on with the log's channels.
    let o = hair(&[
        "simulate",
        scene.to_str().unwrap(),
        "--resume",
        cut_path.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::read(&cut_path).unwrap() == bytes,
        "the resumed Foxglove log is not the uninterrupted run's"
    );
}
