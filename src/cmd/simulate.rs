//! `hair simulate SCENE.toml [--frames N] [--out RUN.mcap | --resume RUN.mcap]
//! [--checkpoint-every K] [--timing] [--json]`.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Result, bail};
use hair::pipeline::{LoadedScene, RunReport, refuse_overwriting, resume_log, simulate_to_log};
use hair_io::log::{LogCompression, LogOptions};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};

use crate::interrupt::{self, Interrupts};
use crate::output::out;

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
    /// Also log every K-th frame's strands as a `foxglove.SceneUpdate` of
    /// line segments on /hair/scene, the head pose on /tf and the colliders
    /// once on /hair/colliders, for Foxglove's 3D panel (0 = none). A resume
    /// follows the log's.
    #[arg(long, value_name = "K", default_value_t = 0)]
    foxglove_every: u32,
    /// Chunk compression of the log: none, lz4 or zstd. Simulated f32 state
    /// hardly compresses (its low mantissa bits are noise), so the default
    /// is none. A resume follows the log's.
    #[arg(long, value_name = "KIND", default_value = "none")]
    compression: LogCompression,
    /// Print the end-of-run summary as JSON instead of text.
    #[arg(long)]
    json: bool,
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
pub fn print_report(r: &RunReport, out: &std::path::Path) -> Result<()> {
    let start = r.resumed.as_ref().map_or(0, |i| i.checkpoint_frame);
    if let Some(i) = &r.resumed {
        match &i.recovered {
            Some(why) => out!(
                "resumed {}: {} frames recovered from the damaged log ({why})",
                out.display(),
                i.frames_read
            ),
            None => out!("resumed {}: {} frames read back", out.display(), i.frames_read),
        }
        for skipped in &i.skipped_checkpoints {
            out!("passed over {skipped}");
        }
        out!(
            "continued from the checkpoint at frame {}; simulated frames {}..={}",
            i.checkpoint_frame,
            i.checkpoint_frame + 1,
            r.frames
        );
    }
    let simulated = r.frames.saturating_sub(start);
    let steps = simulated * u64::from(r.steps_per_frame);
    let vsteps = steps as f64 * r.vertices as f64;
    out!(
        "simulated {} frames x {} steps of {} vertices in {:.2} s ({:.2} M vertex-steps/s)",
        simulated,
        r.steps_per_frame,
        r.vertices,
        r.wall_s,
        vsteps / r.times.wall_s.max(1e-12) / 1e6
    );
    out!("effects: {}", r.effects.join(", "));
    out!("stages that ran: {}", r.stages.join(", "));
    let t = &r.times;
    out!(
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
    let parts = |v: &mut dyn Iterator<Item = (&str, f64)>| {
        v.map(|(k, x)| format!("{k} {x:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let forces = parts(&mut t.forces_by_effect());
    if !forces.is_empty() {
        out!("forces by effect (s): {forces}");
    }
    if t.grids_s > 0.0 {
        let grids = parts(&mut t.grid_parts.parts().into_iter());
        out!("grids by part (s): {grids}");
    }
    if let Some(s) = &r.last {
        out!(
            "last frame: kinetic {:.3e} J, max speed {:.3} m/s, max strain {:.2e}, contacts {}",
            s.kinetic_energy_j,
            s.max_speed_m_s,
            s.max_strain,
            s.contacts
        );
    }
    if let (Some(e0), Some(e1)) = (
        r.first_target_energy,
        r.last.as_ref().and_then(|s| s.density_target_energy),
    ) {
        out!(
            "density target: E {e0:.4e} after the first frame, {e1:.4e} after the last ({:.0}% lower)",
            100.0 * (1.0 - e1 / e0.max(f64::MIN_POSITIVE))
        );
    }
    out!(
        "log: {} ({} frames incl. the rest pose, {}; {} checkpoints of the exact state, {:.2} MB of it)",
        out.display(),
        r.frames + 1,
        file_size(out).map_or_else(|| "size unknown".into(), |b| format!("{:.2} MB", b as f64 / 1e6)),
        r.checkpoints.0,
        r.checkpoints.1 as f64 / 1e6
    );
    Ok(())
}

/// Bytes of the file at `path`.
fn file_size(path: &Path) -> Option<u64> {
    std::fs::metadata(path).ok().map(|m| m.len())
}

/// The end-of-run summary as JSON (the numbers [`print_report`] prints).
pub fn report_json(r: &RunReport, out: &Path) -> Value {
    let t = &r.times;
    json!({
        "log": out.display().to_string(),
        "log_bytes": file_size(out),
        "frames": r.frames,
        "frames_in_log": r.frames + 1,
        "vertices": r.vertices,
        "steps_per_frame": r.steps_per_frame,
        "effects": r.effects,
        "stages": r.stages,
        "wall_s": r.wall_s,
        "stage_s": {
            "grids": t.grids_s, "forces": t.forces_s, "assembly": t.assembly_s,
            "factorisation": t.factorisation_s, "solve": t.solve_s, "projection": t.projection_s,
            "checks": t.checks_s, "energies": t.energies_s, "logging": r.logging_s,
            "log_writer_thread": r.log_writer_s,
        },
        "forces_by_effect_s": t.forces_by_effect().map(|(k, x)| (k.to_owned(), json!(x))).collect::<serde_json::Map<_, _>>(),
        "grids_by_part_s": t.grid_parts.parts().into_iter()
            .map(|(k, x)| (k.to_owned(), json!(x)))
            .collect::<serde_json::Map<_, _>>(),
        "last_frame": r.last.as_ref().map(|s| json!({
            "kinetic_energy_j": s.kinetic_energy_j, "max_speed_m_s": s.max_speed_m_s,
            "max_strain": s.max_strain, "contacts": s.contacts,
            "density_target_energy": s.density_target_energy,
        })),
        "first_density_target_energy": r.first_target_energy,
        "checkpoints": r.checkpoints.0,
        "checkpoint_bytes": r.checkpoints.1,
        "stopped_by": r.stopped_by.as_ref().map(ToString::to_string),
        "interrupted": r.interrupted,
        "resumed": r.resumed.as_ref().map(|i| json!({
            "frames_read": i.frames_read, "recovered": i.recovered,
            "checkpoint_frame": i.checkpoint_frame, "skipped_checkpoints": i.skipped_checkpoints,
        })),
    })
}

/// Prints the report (text or JSON), then turns a stop into the exit: an
/// interrupt exits `128 + signal` with how to resume, a blow-up is an error.
pub fn conclude(
    r: &RunReport,
    out: &Path,
    json: bool,
    interrupts: &Interrupts,
    resume_hint: &str,
) -> Result<ExitCode> {
    if json {
        out!("{}", serde_json::to_string_pretty(&report_json(r, out))?);
    } else {
        print_report(r, out)?;
    }
    if r.interrupted {
        let signal = interrupts.received().unwrap_or(signal_hook::consts::SIGINT);
        eprintln!(
            "interrupted by {} after frame {}: {} is complete up to it (summary and footer written); continue with `{resume_hint}`",
            interrupt::name(signal),
            r.frames,
            out.display(),
        );
        return Ok(interrupt::exit_code(signal));
    }
    if let Some(e) = &r.stopped_by {
        bail!(
            "simulation stopped: {e}; {} good frames are in {}",
            r.frames + 1,
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs `hair simulate`.
pub fn run(args: Args) -> Result<ExitCode> {
    let loaded = LoadedScene::load(&args.scene)?;
    let options = LogOptions {
        checkpoint_every: args.checkpoint_every,
        timing: args.timing,
        foxglove_every: args.foxglove_every,
        compression: args.compression,
        ..LogOptions::default()
    };
    let out = match &args.resume {
        Some(log) => log.clone(),
        None => args
            .out
            .clone()
            .or_else(|| loaded.scene.output.as_ref().map(PathBuf::from))
            .unwrap_or_else(|| PathBuf::from("run.mcap")),
    };
    refuse_overwriting(&out, &loaded.inputs)?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let interrupts = Interrupts::install()?;
    let frames = args.frames.unwrap_or(loaded.scene.frames);
    let bar = progress_bar(frames);
    let progress = |f| {
        bar.set_position(f);
        match interrupts.received() {
            Some(_) => ControlFlow::Break(()),
            None => ControlFlow::Continue(()),
        }
    };
    let report = match &args.resume {
        Some(log) => resume_log(&loaded, args.frames, log, &options, progress)?,
        None => simulate_to_log(&loaded, frames, &out, &options, progress)?,
    };
    bar.finish_and_clear();
    let hint = format!(
        "hair simulate {} --resume {}",
        args.scene.display(),
        out.display()
    );
    conclude(&report, &out, args.json, &interrupts, &hint)
}
