//! `hair simulate SCENE.toml [--frames N] [--out RUN.mcap | --resume RUN.mcap]
//! [--checkpoint-every K] [--timing]`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use hair::pipeline::{LoadedScene, RunReport, resume_log, simulate_to_log};
use hair_io::log::{LogCompression, LogOptions};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments of `hair simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Frames to simulate (default: the scene's `frames`).
    #[arg(long)]
    frames: Option<u64>,
    /// Output log (default: the scene's `output`, else run.mcap).
    #[arg(long, conflicts_with = "resume")]
    out: Option<PathBuf>,
    /// Continue the run logged in RUN.mcap (killed mid-way, or finished and
    /// to be extended with --frames) from its newest checkpoint; the scene
    /// must be the one it was run from. The finished log equals an
    /// uninterrupted run's.
    #[arg(long, value_name = "RUN.mcap")]
    resume: Option<PathBuf>,
    /// Store the exact simulation state every K frames and at the last, for
    /// --resume (0: never). A resume follows the interval of the log.
    #[arg(long, value_name = "K", default_value_t = LogOptions::DEFAULT_CHECKPOINT_EVERY)]
    checkpoint_every: u32,
    /// Also log per-frame wall-clock stage times on /hair/timing (makes the
    /// files of identical runs differ; `hair diff` ignores the channel).
    #[arg(long)]
    timing: bool,
    /// Also log every K-th frame's positions as a `foxglove.PointCloud` on
    /// /hair/points, for Foxglove's 3D panel (0 = none).
    #[arg(long, value_name = "K", default_value_t = 0)]
    foxglove_every: u32,
    /// Chunk compression of the log: none, lz4 or zstd. Simulated f32 state
    /// hardly compresses (its low mantissa bits are noise), so the default
    /// is none. A resume follows the log's.
    #[arg(long, value_name = "KIND", default_value = "none")]
    compression: LogCompression,
}

/// A progress bar for `frames` frames (drawn only on a terminal).
pub fn progress_bar(frames: u64) -> ProgressBar {
    let bar = ProgressBar::new(frames);
    if let Ok(style) =
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} frames, {elapsed} (eta {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message("simulating");
    bar
}

/// Prints what a run did, stage by stage.
pub fn print_report(r: &RunReport, out: &std::path::Path) {
    let start = r.resumed.as_ref().map_or(0, |i| i.checkpoint_frame);
    if let Some(i) = &r.resumed {
        match &i.recovered {
            Some(why) => println!(
                "resumed {}: {} frames recovered from the damaged log ({why})",
                out.display(),
                i.frames_read
            ),
            None => println!("resumed {}: {} frames read back", out.display(), i.frames_read),
        }
        for skipped in &i.skipped_checkpoints {
            println!("passed over {skipped}");
        }
        println!(
            "continued from the checkpoint at frame {}; simulated frames {}..={}",
            i.checkpoint_frame,
            i.checkpoint_frame + 1,
            r.frames
        );
    }
    let simulated = r.frames.saturating_sub(start);
    let steps = simulated * u64::from(r.steps_per_frame);
    let vsteps = steps as f64 * r.vertices as f64;
    println!(
        "simulated {} frames x {} steps of {} vertices in {:.2} s ({:.2} M vertex-steps/s)",
        simulated,
        r.steps_per_frame,
        r.vertices,
        r.wall_s,
        vsteps / r.times.wall_s.max(1e-12) / 1e6
    );
    println!("effects: {}", r.effects.join(", "));
    println!("stages that ran: {}", r.stages.join(", "));
    let t = &r.times;
    println!(
        "time by stage (s): grids {:.3}, forces {:.3}, assembly {:.3}, factorisation {:.3}, solve {:.3}, projection {:.3}, checks {:.3}, energies {:.3}, logging {:.3} (writer thread {:.3}, overlapped with the steps)",
        t.grids_s,
        t.forces_s,
        t.assembly_s,
        t.factorisation_s,
        t.solve_s,
        t.projection_s,
        t.checks_s,
        t.energies_s,
        r.logging_s,
        r.log_writer_s
    );
    if let Some(s) = &r.last {
        println!(
            "last frame: kinetic {:.3e} J, max speed {:.3} m/s, max strain {:.2e}, contacts {}",
            s.kinetic_energy_j, s.max_speed_m_s, s.max_strain, s.contacts
        );
    }
    if let (Some(e0), Some(e1)) = (
        r.first_target_energy,
        r.last.as_ref().and_then(|s| s.density_target_energy),
    ) {
        println!(
            "density target: E {e0:.4e} after the first frame, {e1:.4e} after the last ({:.0}% lower)",
            100.0 * (1.0 - e1 / e0.max(f64::MIN_POSITIVE))
        );
    }
    println!(
        "log: {} ({} frames incl. the rest pose; {} checkpoints, {:.2} MB)",
        out.display(),
        r.frames + 1,
        r.checkpoints.0,
        r.checkpoints.1 as f64 / 1e6
    );
}

/// Runs `hair simulate`.
pub fn run(args: Args) -> Result<ExitCode> {
    let loaded = LoadedScene::load(&args.scene)?;
    let options = LogOptions {
        checkpoint_every: args.checkpoint_every,
        timing: args.timing,
        foxglove_points_every: args.foxglove_every,
        compression: args.compression,
        ..LogOptions::default()
    };
    let (report, out) = match &args.resume {
        Some(log) => {
            let bar = progress_bar(args.frames.unwrap_or(loaded.scene.frames));
            let report = resume_log(&loaded, args.frames, log, &options, |f| bar.set_position(f))?;
            bar.finish_and_clear();
            (report, log.clone())
        }
        None => {
            let frames = args.frames.unwrap_or(loaded.scene.frames);
            let out = args
                .out
                .or_else(|| loaded.scene.output.as_ref().map(PathBuf::from))
                .unwrap_or_else(|| PathBuf::from("run.mcap"));
            let bar = progress_bar(frames);
            let report = simulate_to_log(&loaded, frames, &out, &options, |f| bar.set_position(f))?;
            bar.finish_and_clear();
            (report, out)
        }
    };
    print_report(&report, &out);
    if let Some(e) = &report.stopped_by {
        bail!(
            "simulation stopped: {e}; {} good frames are in {}",
            report.frames + 1,
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
