//! `hair diff A.mcap B.mcap [--tol T] [--tol-velocity V] [--json]`: exit 0
//! when the runs match (positions within T, velocities within V, every
//! checkpoint readable), 1 when they differ, 2 on error.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::output::out;
use anyhow::{Result, bail};
use hair_io::log::{LogDiff, Tolerance, diff_logs};
use serde_json::json;

/// Arguments of `hair diff`.
#[derive(clap::Args)]
pub struct Args {
    /// First log.
    a: PathBuf,
    /// Second log.
    b: PathBuf,
    /// Largest position deviation (in the groom's length unit) still a match.
    #[arg(long, default_value_t = 0.0)]
    tol: f64,
    /// Largest velocity difference (length unit per second) still a match
    /// (default: the value of --tol).
    #[arg(long, value_name = "V")]
    tol_velocity: Option<f64>,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    /// Also list every frame's deviation in the text output.
    #[arg(long)]
    per_frame: bool,
}

/// Runs `hair diff`.
pub fn run(args: Args) -> Result<ExitCode> {
    let tol_velocity = args.tol_velocity.unwrap_or(args.tol);
    for (flag, v) in [("--tol", args.tol), ("--tol-velocity", tol_velocity)] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("{flag} {v}: must be finite and non-negative");
        }
    }
    let tol = Tolerance {
        position: args.tol,
        velocity: tol_velocity,
    };
    let mut d = diff_logs(&args.a, &args.b, tol)?;
    d.scene.extend(mesh_differences(&args.a, &args.b)?);
    let verdict = if d.matches() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    };
    if args.json {
        let frames: Vec<_> = d
            .per_frame
            .iter()
            .map(|f| {
                json!({ "frame": f.frame, "max": f.max, "mean": f.mean, "rms": f.rms,
                        "max_velocity": f.max_velocity, "max_at": { "strand": f.max_at.0, "vertex": f.max_at.1 } })
            })
            .collect();
        let scene: Vec<_> = d
            .scene
            .iter()
            .map(|p| json!({ "key": p.key, "a": p.a, "b": p.b }))
            .collect();
        let report = json!({
            "a": args.a.display().to_string(),
            "b": args.b.display().to_string(),
            "tol": d.tol,
            "matches": d.matches(),
            "identical": d.identical,
            "same_topology": d.same_topology,
            "frames": [d.frames.0, d.frames.1],
            "max": d.max,
            "first_exceeding": d.first_exceeding.map(|(f, s, v, dev)| json!({
                "frame": f, "strand": s, "vertex": v, "deviation": dev })),
            "tol_velocity": d.tol_velocity,
            "max_velocity": d.max_velocity,
            "first_velocity_exceeding": d.first_velocity_exceeding.map(|(f, s, v, dev)| json!({
                "frame": f, "strand": s, "vertex": v, "difference": dev })),
            "checkpoints": checkpoints_json(&d),
            "scene_differences": scene,
            "per_frame": frames,
        });
        out!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(verdict);
    }
    out!("frames: {} vs {}", d.frames.0, d.frames.1);
    if !d.same_topology {
        out!("the grooms differ in topology; no frame compared");
    }
    out!("largest position deviation: {:e} (tolerance {:e})", d.max, d.tol);
    out!(
        "largest velocity difference: {:e} (tolerance {:e})",
        d.max_velocity,
        d.tol_velocity
    );
    if d.identical {
        out!("every compared frame and checkpoint is bit-for-bit identical");
    }
    if let (Some(first), Some(last)) = (d.per_frame.first(), d.per_frame.last()) {
        let worst = d
            .per_frame
            .iter()
            .max_by(|a, b| a.max.total_cmp(&b.max))
            .unwrap_or(last);
        out!(
            "frames {}..={}: worst frame {} (max {:e}, mean {:e}, rms {:e})",
            first.frame,
            last.frame,
            worst.frame,
            worst.max,
            worst.mean,
            worst.rms
        );
    }
    if args.per_frame {
        out!("{:>7} {:>12} {:>12} {:>12}", "frame", "max", "mean", "rms");
        for f in &d.per_frame {
            out!(
                "{:>7} {:>12.4e} {:>12.4e} {:>12.4e}",
                f.frame,
                f.max,
                f.mean,
                f.rms
            );
        }
    }
    if let Some((f, s, v, dev)) = d.first_exceeding {
        out!("first position beyond tolerance: frame {f}, strand {s}, vertex {v} ({dev:e})");
    }
    if let Some((f, s, v, dev)) = d.first_velocity_exceeding {
        out!("first velocity beyond tolerance: frame {f}, strand {s}, vertex {v} ({dev:e})");
    }
    print_checkpoints(&d)?;
    for p in &d.scene {
        out!(
            "scene differs: {}: {} -> {}",
            p.key,
            p.a.as_deref().unwrap_or("(absent)"),
            p.b.as_deref().unwrap_or("(absent)")
        );
    }
    out!("{}", if d.matches() { "match" } else { "differ" });
    Ok(verdict)
}

/// The checkpoint comparison as JSON.
fn checkpoints_json(d: &LogDiff) -> serde_json::Value {
    let damaged = |list: &[hair_io::log::DamagedCheckpoint]| -> Vec<serde_json::Value> {
        list.iter()
            .map(|c| json!({ "offset": c.offset, "frame": c.frame, "reason": c.reason }))
            .collect()
    };
    let c = &d.checkpoints;
    json!({
        "compared": c.compared,
        "differing_frames": c.differing,
        "damaged_a": damaged(&c.damaged_a),
        "damaged_b": damaged(&c.damaged_b),
    })
}

/// The checkpoint comparison as text.
fn print_checkpoints(d: &LogDiff) -> Result<()> {
    let c = &d.checkpoints;
    if c.compared > 0 {
        out!(
            "checkpoints: {} compared, {} differ{}",
            c.compared,
            c.differing.len(),
            if c.differing.is_empty() {
                String::new()
            } else {
                format!(" (frames {:?})", c.differing)
            }
        );
    }
    for (side, list) in [("first", &c.damaged_a), ("second", &c.damaged_b)] {
        for damaged in list {
            out!(
                "damaged checkpoint in the {side} log at byte {}: {}",
                damaged.offset,
                damaged.reason
            );
        }
    }
    Ok(())
}

/// The meshes of a deforming character whose files differ between the two
/// logs (by the content hashes the runs recorded), as scene differences
/// `meshes."PATH"`.
fn mesh_differences(a: &std::path::Path, b: &std::path::Path) -> Result<Vec<hair_io::log::ParamDiff>> {
    let meshes = |p: &std::path::Path| -> Result<std::collections::BTreeMap<String, String>> {
        let r = hair_io::log::FrameLogReader::open(p)?;
        Ok(r.summary()
            .metadata
            .get(hair_pipeline::MESHES_METADATA)
            .cloned()
            .unwrap_or_default())
    };
    let (ma, mb) = (meshes(a)?, meshes(b)?);
    let keys: std::collections::BTreeSet<&String> = ma.keys().chain(mb.keys()).collect();
    Ok(keys
        .into_iter()
        .filter(|k| ma.get(*k) != mb.get(*k))
        .map(|k| hair_io::log::ParamDiff {
            key: format!("meshes.{k:?} (content hash)"),
            a: ma.get(k).cloned(),
            b: mb.get(k).cloned(),
        })
        .collect())
}
