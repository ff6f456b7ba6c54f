//! `hair simulate SCENE.toml [--frames N] [--out RUN.mcap]`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use hair::pipeline::{LoadedScene, RunReport, simulate_to_log};
use hair_io::log::LogOptions;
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
    #[arg(long)]
    out: Option<PathBuf>,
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
    let steps = r.frames * u64::from(r.steps_per_frame);
    let vsteps = steps as f64 * r.vertices as f64;
    println!(
        "simulated {} frames x {} steps of {} vertices in {:.2} s ({:.2} M vertex-steps/s)",
        r.frames,
        r.steps_per_frame,
        r.vertices,
        r.wall_s,
        vsteps / r.times.wall_s.max(1e-12) / 1e6
    );
    println!("effects: {}", r.effects.join(", "));
    println!("stages that ran: {}", r.stages.join(", "));
    let t = &r.times;
    println!(
        "time by stage (s): grids {:.3}, forces {:.3}, assembly {:.3}, factorisation {:.3}, solve {:.3}, collisions {:.3}, logging {:.3}",
        t.grids_s, t.forces_s, t.assembly_s, t.factorisation_s, t.solve_s, t.collisions_s, r.logging_s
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
        "log: {} ({} frames incl. the rest pose)",
        out.display(),
        r.frames + 1
    );
}

/// Runs `hair simulate`.
pub fn run(args: Args) -> Result<ExitCode> {
    let loaded = LoadedScene::load(&args.scene)?;
    let frames = args.frames.unwrap_or(loaded.scene.frames);
    let out = args
        .out
        .or_else(|| loaded.scene.output.as_ref().map(PathBuf::from))
        .unwrap_or_else(|| PathBuf::from("run.mcap"));
    let bar = progress_bar(frames);
    let report = simulate_to_log(&loaded, frames, &out, &LogOptions::default(), |f| {
        bar.set_position(f)
    })?;
    bar.finish_and_clear();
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
