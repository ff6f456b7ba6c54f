//! What logging every frame costs a run: the same scene's frames stepped
//! with no log, then through `simulate_to_log` (every frame to MCAP on the
//! writer thread, with and without resume checkpoints, uncompressed and
//! LZ4), alternating, in one process. Prints the frame-loop wall time of
//! each, the logged runs' overhead over the bare steps and the file size.
//!
//! `cargo run --release --example logging_cost -- SCENE.toml [FRAMES] [ROUNDS]`
//! (default `scenes/sintel.toml`, 24 frames, 2 rounds).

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
    let rounds: usize = args.get(2).map_or(Ok(2), |a| a.parse())?;
    let loaded = LoadedScene::load(&scene)?;
    let out = std::env::temp_dir().join(format!("hair-logging-cost-{}.mcap", std::process::id()));
    let runs = [
        ("no checkpoints", 0, LogCompression::None),
        ("no checkpoints, LZ4", 0, LogCompression::Lz4),
        ("checkpoints every 10 frames", 10, LogCompression::None),
    ];
    println!("{}: {frames} frames, {rounds} rounds", scene.display());
    for round in 0..rounds {
        let mut sim = Simulation::new(&loaded.scene, &loaded.groom, &loaded.meshes)?;
        let t = Instant::now();
        for _ in 0..frames {
            sim.step_frame()?;
        }
        let bare = t.elapsed().as_secs_f64();
        println!("round {round}: steps alone {bare:.3} s");
        for (name, every, compression) in runs {
            let options = LogOptions {
                checkpoint_every: every,
                compression,
                ..LogOptions::default()
            };
            let r = simulate_to_log(&loaded, frames, &out, &options, |_| {})?;
            println!(
                "round {round}: logged, {name}: {:.3} s, {:+.1}% (loop's logging {:.3} s, writer thread {:.3} s, {} checkpoints)",
                r.loop_s,
                100.0 * (r.loop_s / bare - 1.0),
                r.logging_s,
                r.log_writer_s,
                r.checkpoints.0
            );
            println!("  file {:.1} MB", std::fs::metadata(&out)?.len() as f64 / 1e6);
        }
    }
    let _ = std::fs::remove_file(&out);
    Ok(())
}
