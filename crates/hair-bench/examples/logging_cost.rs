//! What logging every frame costs a run: the same scene's frames stepped
//! with no log, then through `simulate_to_log` (every frame to MCAP on the
//! writer thread, with and without resume checkpoints, uncompressed and
//! LZ4), alternating, in one process. Prints the frame-loop wall time of
//! each, its overhead over the mean of the bare runs just before and after
//! it, the file size, and each configuration's median overhead.
//!
//! `cargo run -p hair-bench --release --example logging_cost -- SCENE.toml [FRAMES] [ROUNDS]`
//! (default `scenes/sintel.toml`, 24 frames, 3 rounds).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use hair::io::log::{LogCompression, LogOptions};
use hair::pipeline::{LoadedScene, simulate_to_log};
use hair::sim::Simulation;

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = PathBuf::from(args.first().map_or("scenes/sintel.toml", String::as_str));
    let frames: u64 = args.get(1).map_or(Ok(24), |a| a.parse())?;
    let rounds: usize = args.get(2).map_or(Ok(3), |a| a.parse())?;
    anyhow::ensure!(rounds > 0 && frames > 0, "FRAMES and ROUNDS must be at least 1");
    let loaded = LoadedScene::load(&scene)?;
    let out = std::env::temp_dir().join(format!("hair-logging-cost-{}.mcap", std::process::id()));
    let runs = [
        ("no checkpoints", 0, LogCompression::None),
        ("no checkpoints, LZ4", 0, LogCompression::Lz4),
        ("checkpoints every 10 frames", 10, LogCompression::None),
    ];
    println!("{}: {frames} frames, {rounds} rounds", scene.display());
    let bare_run = || -> Result<f64> {
        let mut sim = Simulation::new(&loaded.scene, &loaded.groom, &loaded.meshes)?;
        let t = Instant::now();
        for _ in 0..frames {
            sim.step_frame()?;
        }
        Ok(t.elapsed().as_secs_f64())
    };
    // Each logged run sits between two bare runs and is compared with their
    // mean, so a drift of the machine's speed over the rounds (larger here
    // than the logging itself) does not land on one configuration.
    let mut overheads = vec![Vec::new(); runs.len()];
    let mut before = bare_run()?;
    for round in 0..rounds {
        for (k, (name, every, compression)) in runs.into_iter().enumerate() {
            let options = LogOptions {
                checkpoint_every: every,
                compression,
                ..LogOptions::default()
            };
            let r = simulate_to_log(&loaded, frames, &out, &options, |_| {
                std::ops::ControlFlow::Continue(())
            })?;
            let after = bare_run()?;
            let bare = 0.5 * (before + after);
            let overhead = 100.0 * (r.loop_s / bare - 1.0);
            overheads[k].push(overhead);
            println!(
                "round {round}: {name}: {:.3} s against steps alone {before:.3}/{after:.3} s, {overhead:+.1}% (loop's logging {:.3} s, writer thread {:.3} s, {} checkpoints, file {:.1} MB)",
                r.loop_s,
                r.logging_s,
                r.log_writer_s,
                r.checkpoints.0,
                std::fs::metadata(&out)?.len() as f64 / 1e6
            );
            before = after;
        }
    }
    println!("median overhead over {rounds} rounds (and range):");
    for ((name, _, _), mut o) in runs.into_iter().zip(overheads) {
        o.sort_by(f64::total_cmp);
        println!(
            "  {name}: {:+.1}% ({:+.1}% to {:+.1}%)",
            o[o.len() / 2],
            o[0],
            o[o.len() - 1]
        );
    }
    let _ = std::fs::remove_file(&out);
    Ok(())
}
