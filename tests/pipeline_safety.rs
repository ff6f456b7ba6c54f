//! The `hair` binary as a render farm runs it: no output overwrites an
//! input, two writers of one log do not mix, an interrupt leaves a finished
//! log to resume, a closed pipe is no crash, summaries come as JSON, and
//! every scene shipped in `scenes/` runs as it is.

use hair_testkit::cli::{arg as s, text};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn hair(args: &[&str]) -> Output {
    hair_testkit::cli::run(env!("CARGO_BIN_EXE_hair"), args)
}

const PROCEDURAL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/procedural.toml");

/// A copy of the procedural scene in `dir` and a short log of it.
fn scene_and_log(dir: &Path) -> (PathBuf, PathBuf) {
    let scene = dir.join("p.toml");
    std::fs::copy(PROCEDURAL, &scene).unwrap();
    let log = dir.join("p.mcap");
    let o = hair(&["simulate", s(&scene), "--frames", "3", "--out", s(&log)]);
    assert!(o.status.success(), "{}", text(&o));
    (scene, log)
}

#[test]
fn an_output_that_is_an_input_is_refused_before_anything_is_written() {
    let dir = hair_testkit::files::scratch("safety", "clobber");
    let (scene, log) = scene_and_log(&dir);
    let groom = dir.join("g.hair");
    let o = hair(&["replay", s(&log), "--export", s(&groom)]);
    assert!(o.status.success(), "{}", text(&o));
    let hard = dir.join("hard.toml");
    std::fs::hard_link(&scene, &hard).unwrap();
    let soft = dir.join("soft.toml");
    std::os::unix::fs::symlink(&scene, &soft).unwrap();
    let before = |p: &Path| std::fs::read(p).unwrap();
    let (scene_bytes, groom_bytes, log_bytes) = (before(&scene), before(&groom), before(&log));
    let cases: [&[&str]; 8] = [
        &["simulate", s(&scene), "--frames", "1", "--out", s(&scene)],
        &["simulate", s(&scene), "--frames", "1", "--out", s(&hard)],
        &["simulate", s(&scene), "--frames", "1", "--out", s(&soft)],
        &["render", s(&groom), "--out", s(&groom), "--size", "32x24"],
        &["grid", s(&groom), "--cell", "0.01", "--density", s(&groom)],
        &["grid", s(&groom), "--cell", "0.01", "--sdf", s(&groom)],
        &["replay", s(&log), "--export", s(&log)],
        &["render", s(&log), "--out", s(&log), "--size", "32x24"],
    ];
    for args in cases {
        let o = hair(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains("is the input"), "{args:?}: {}", text(&o));
    }
    assert!(before(&scene) == scene_bytes, "the scene was overwritten");
    assert!(before(&groom) == groom_bytes, "the groom was overwritten");
    assert!(before(&log) == log_bytes, "the log was overwritten");
}

#[test]
fn a_second_writer_of_a_log_is_refused_and_the_first_one_s_file_is_kept() {
    let dir = hair_testkit::files::scratch("safety", "lock");
    let (scene, log) = scene_and_log(&dir);
    let bytes = std::fs::read(&log).unwrap();
    // This process holds the log's lock, as a running `hair simulate` does.
    let holder = std::fs::File::open(&log).unwrap();
    holder.try_lock().unwrap();
    for args in [
        vec!["simulate", s(&scene), "--frames", "2", "--out", s(&log)],
        vec!["simulate", s(&scene), "--resume", s(&log), "--frames", "5"],
    ] {
        let o = hair(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains("another process is writing"), "{}", text(&o));
    }
    assert!(std::fs::read(&log).unwrap() == bytes, "the held log was changed");
    drop(holder);
    let o = hair(&["simulate", s(&scene), "--frames", "2", "--out", s(&log)]);
    assert!(o.status.success(), "{}", text(&o));
}

/// Waits until the log at `path` holds more than `bytes` bytes.
fn wait_for_growth(path: &Path, bytes: u64) {
    let start = Instant::now();
    while std::fs::metadata(path).map_or(0, |m| m.len()) <= bytes {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the run never started logging"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn sigint_and_sigterm_finish_the_log_and_it_resumes_to_the_uninterrupted_frames() {
    let dir = hair_testkit::files::scratch("safety", "interrupt");
    let scene = dir.join("p.toml");
    std::fs::copy(PROCEDURAL, &scene).unwrap();
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let log = dir.join(format!("{signal}.mcap"));
        let child = Command::new(env!("CARGO_BIN_EXE_hair"))
            .args(["simulate", s(&scene), "--frames", "100000", "--out", s(&log)])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // A few frames in (a frame of this scene is about 150 kB).
        wait_for_growth(&log, 600_000);
        let k = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{}", text(&o));
        assert!(text(&o).contains("--resume"), "{}", text(&o));
        // Finished, not recovered: summary and footer are there.
        let mut reader = hair::io::log::FrameLogReader::open(&log).unwrap();
        let summary = reader.summary().clone();
        assert!(summary.recovered.is_none(), "{:?}", summary.recovered);
        let last = summary.frames - 1;
        assert!((2..100_000).contains(&last), "{last}");
        assert_eq!(reader.frames().count() as u64, summary.frames);
        python_mcap_reads_every_message(&log);

        // Resumed a little further, it equals a run that was never stopped.
        let until = (last + 2).to_string();
        let o = hair(&["simulate", s(&scene), "--resume", s(&log), "--frames", &until]);
        assert!(o.status.success(), "{}", text(&o));
        let straight = dir.join(format!("{signal}-straight.mcap"));
        let o = hair(&["simulate", s(&scene), "--frames", &until, "--out", s(&straight)]);
        assert!(o.status.success(), "{}", text(&o));
        let o = hair(&["diff", s(&log), s(&straight), "--tol", "0"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    }
}

/// The official Python `mcap` reader's indexed path (the summary section)
/// reads every message of the log; skipped where the package is missing.
fn python_mcap_reads_every_message(log: &Path) {
    let script = "import sys\nfrom mcap.reader import make_reader\n\
        r = make_reader(open(sys.argv[1], 'rb'))\ns = r.get_summary()\n\
        n = sum(1 for _ in r.iter_messages())\n\
        assert s is not None and n == s.statistics.message_count, (n, s)\nprint(n)\n";
    match Command::new("python3").args(["-c", script, s(log)]).output() {
        Ok(o) if o.status.success() => {}
        Ok(o) if String::from_utf8_lossy(&o.stderr).contains("No module named") => {
            println!("skipped: no python mcap package")
        }
        Ok(o) => panic!("the python mcap reader failed: {}", text(&o)),
        Err(_) => println!("skipped: no python3"),
    }
}

#[test]
fn a_closed_pipe_ends_quietly_and_a_full_disk_is_an_error() {
    let dir = hair_testkit::files::scratch("safety", "pipe");
    let (_, log) = scene_and_log(&dir);
    for args in [
        vec!["diff", s(&log), s(&log), "--per-frame"],
        vec!["replay", s(&log)],
        vec!["inspect", s(&log)],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_hair"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader goes before the first line is written.
        drop(child.stdout.take());
        let mut err = String::new();
        child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    let full = std::fs::File::options().write(true).open("/dev/full").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_hair"))
        .args(["inspect", s(&log)])
        .stdout(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("No space left"), "{}", text(&o));
}

#[test]
fn simulate_replay_and_render_print_json_when_asked() {
    let dir = hair_testkit::files::scratch("safety", "json");
    let scene = dir.join("p.toml");
    std::fs::copy(PROCEDURAL, &scene).unwrap();
    let log = dir.join("p.mcap");
    let json = |o: &Output| -> serde_json::Value {
        assert!(o.status.success(), "{}", text(o));
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(o)))
    };
    let v = json(&hair(&[
        "simulate",
        s(&scene),
        "--frames",
        "3",
        "--out",
        s(&log),
        "--json",
    ]));
    assert_eq!(v["frames"], 3);
    assert_eq!(v["frames_in_log"], 4);
    assert_eq!(v["log_bytes"], std::fs::metadata(&log).unwrap().len());
    assert!(v["checkpoint_bytes"].as_u64().unwrap() > 0);
    assert_eq!(v["interrupted"], false);
    let v = json(&hair(&["replay", s(&log), "--frame", "2", "--json"]));
    assert_eq!(v["log"]["frames"], 4);
    assert_eq!(v["frames"][0]["frame"], 2);
    let png = dir.join("r.png");
    let v = json(&hair(&[
        "render",
        s(&log),
        "--out",
        s(&png),
        "--size",
        "32x24",
        "--json",
    ]));
    assert_eq!(v[0]["file"], s(&png));
    assert!(v[0]["curves"].as_u64().unwrap() > 0);
}

/// Writes the skinned Sintel bust that `scenes/sintel_skinned.toml` reads
/// (what the README's `skin_sintel` command makes) when it is not there yet.
fn make_skinned_bust(scenes: &Path, data: &Path) {
    let dir = scenes.join("sintel-skinned");
    if dir.join("bust.0049.obj").is_file() {
        return;
    }
    let mesh = hair::io::load_mesh(data.join("sintel/sintel-collider.obj")).unwrap();
    let rig = &hair_testkit::skinning::BustRig::SINTEL;
    let anim = hair_testkit::skinning::skinned_bust(&mesh, rig, 49, 24.0);
    std::fs::create_dir_all(&dir).unwrap();
    hair::pipeline::sequence::save_obj_sequence(&anim, &dir, "bust.%04d.obj", 1).unwrap();
}

#[test]
fn every_scene_in_scenes_runs_as_shipped() {
    let dir = hair_testkit::files::scratch("safety", "scenes");
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"));
    if let Some(data) = hair_testkit::data::data_dir() {
        make_skinned_bust(root, &data);
    }
    let scenes = std::fs::read_dir(root).unwrap();
    let mut ran = 0;
    for entry in scenes {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let text_of_scene = std::fs::read_to_string(&path).unwrap();
        if text_of_scene.contains("shared/data") && hair_testkit::data::data_dir().is_none() {
            continue;
        }
        let out = dir.join(path.file_name().unwrap()).with_extension("mcap");
        let o = hair(&["simulate", s(&path), "--frames", "2", "--out", s(&out)]);
        assert!(o.status.success(), "{}: {}", path.display(), text(&o));
        ran += 1;
    }
    assert!(ran >= 2, "{ran} scenes ran");
}

#[test]
fn runaway_sizes_are_refused_with_what_they_would_cost() {
    let dir = hair_testkit::files::scratch("safety", "sizes");
    let (_, log) = scene_and_log(&dir);
    let png = dir.join("r.png");
    let o = hair(&["render", s(&log), "--out", s(&png), "--render-hairs", "1000000"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("GB") && text(&o).contains("at most"),
        "{}",
        text(&o)
    );
    assert!(!png.exists());
    // A band far wider than the groom: the hint is to lower the band, not
    // to take a finer cell (which would make the box larger still).
    let groom = dir.join("g.hair");
    let o = hair(&["replay", s(&log), "--export", s(&groom)]);
    assert!(o.status.success(), "{}", text(&o));
    let o = hair(&[
        "grid",
        s(&groom),
        "--cell",
        "0.005",
        "--band",
        "1000",
        "--sdf",
        s(&dir.join("s.npy")),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("margin") && !text(&o).contains("a cell of"),
        "{}",
        text(&o)
    );
}

#[test]
fn exported_grooms_carry_the_thickness_the_run_used() {
    let dir = hair_testkit::files::scratch("safety", "thickness");
    let (scene, log) = scene_and_log(&dir);
    let thickness = hair::sim::Scene::from_toml_str(&std::fs::read_to_string(&scene).unwrap(), "p.toml")
        .unwrap()
        .strands
        .thickness_m as f32;
    let out = dir.join("last.hair");
    let o = hair(&["replay", s(&log), "--export", s(&out)]);
    assert!(o.status.success(), "{}", text(&o));
    let groom = hair::io::load_groom(&out).unwrap();
    let t = groom.thickness().expect("a thickness array");
    assert!(t.iter().all(|&x| x == thickness), "{:?} vs {thickness}", &t[..3]);
}

#[test]
fn colliders_that_cannot_give_a_signed_distance_are_refused_and_holes_are_warned_of() {
    let dir = hair_testkit::files::scratch("safety", "colliders");
    let cube =
        "v -1 0.5 -1\nv 1 0.5 -1\nv 1 2.5 -1\nv -1 2.5 -1\nv -1 0.5 1\nv 1 0.5 1\nv 1 2.5 1\nv -1 2.5 1\n";
    let faces = [
        "f 1 3 2\nf 1 4 3\n",
        "f 5 6 7\nf 5 7 8\n",
        "f 1 2 6\nf 1 6 5\n",
        "f 4 8 7\nf 4 7 3\n",
        "f 1 5 8\nf 1 8 4\n",
        "f 2 3 7\nf 2 7 6\n",
    ];
    let cases = [
        ("flat", "v 0 1 0\nv 1 1 0\nv 2 1 0\nf 1 2 3\nf 3 2 1\n".to_string(), Some("zero area")),
        (
            "fin",
            "v 0 1.4 0\nv 0.1 1.4 0\nv 0 1.5 0\nv 0.1 1.5 0.02\nv 0.2 1.45 0\nf 1 2 3\nf 2 4 3\nf 2 5 4\nf 3 4 1\n".to_string(),
            Some("open sheet"),
        ),
        ("holed", format!("{cube}{}", faces[1..].concat()), None),
    ];
    for (name, obj, refusal) in cases {
        let mesh = dir.join(format!("{name}.obj"));
        std::fs::write(&mesh, obj).unwrap();
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(
            &scene,
            format!(
                "frames = 1\n[groom.procedural]\nstrands = 20\nvertices = 8\n[[colliders]]\nkind = \"mesh\"\npath = \"{}\"\n[[effects]]\nkind = \"collisions\"\n",
                s(&mesh)
            ),
        )
        .unwrap();
        let o = hair(&[
            "simulate",
            s(&scene),
            "--out",
            s(&dir.join(format!("{name}.mcap"))),
        ]);
        match refusal {
            Some(why) => {
                assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
                assert!(
                    text(&o).contains("cannot be a collider") && text(&o).contains(why),
                    "{name}: {}",
                    text(&o)
                );
            }
            None => {
                assert!(o.status.success(), "{name}: {}", text(&o));
                let err = String::from_utf8_lossy(&o.stderr);
                assert!(
                    err.contains("warning") && err.contains("4 open edges"),
                    "{name}: {err}"
                );
            }
        }
    }
}
