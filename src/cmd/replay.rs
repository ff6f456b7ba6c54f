//! `hair replay RUN.mcap [--frame N | --frames A..B] [--export OUT.usdc|OUT.usda|OUT.obj|OUT.hair]
//! [--render-hairs K] [--with-head]`: the run's summary, one frame's statistics, and exports:
//! USD as one time-sampled stage ([`super::replay_usd`]), OBJ and cyHair one file per frame.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use hair::pipeline::refuse_overwriting;
use hair_io::log::FrameLogReader;
use hair_sim::Scene;
use serde_json::{Value, json};

use super::inspect::{log_summary, print_text, recovery_line};
use super::render::{numbered, parse_range};
use crate::output::out;

/// Arguments of `hair replay`.
#[derive(clap::Args)]
pub struct Args {
    /// A log written by `hair simulate` or `hair demo`.
    log: PathBuf,
    /// Frame to report and export (default: the last).
    #[arg(long, conflicts_with = "frames")]
    frame: Option<u64>,
    /// Export a range `A..B` (B excluded): into one USD stage, or one OBJ
    /// or cyHair file per frame (out.0007.obj).
    #[arg(long, requires = "export")]
    frames: Option<String>,
    /// Export as USD (.usdc or .usda: one stage with a time sample per
    /// frame, all frames unless --frame or --frames), OBJ polylines or
    /// cyHair (.obj, .hair: the frame).
    #[arg(long)]
    export: Option<PathBuf>,
    /// USD export: K interpolated render hairs per keyhair instead of the keyhairs.
    #[arg(long, default_value_t = 1, requires = "export")]
    render_hairs: usize,
    /// USD export: add the scene's head meshes, moved per frame by its keyframes.
    #[arg(long, requires = "export")]
    with_head: bool,
    /// Print JSON instead of text: the log's summary, each frame's
    /// statistics and the files exported.
    #[arg(long)]
    json: bool,
}

/// Runs `hair replay`.
pub fn run(args: Args) -> Result<ExitCode> {
    let summary = log_summary(&args.log)?;
    if !args.json {
        print_text(&summary, 0)?;
        if let Some(line) = recovery_line(&summary) {
            out!("{line}");
        }
    }
    let mut log = FrameLogReader::open(&args.log)?;
    let s = log.summary().clone();
    let Some(first) = s.first_frame else {
        bail!("{}: the log holds no frame", args.log.display());
    };
    let last = first + s.frames - 1;
    let usd_out = args
        .export
        .as_ref()
        .filter(|p| hair_io::UsdLayerFormat::of_path(p).is_some());
    if usd_out.is_none() && (args.render_hairs > 1 || args.with_head) {
        bail!("--render-hairs and --with-head apply to a USD export (.usdc, .usda)");
    }
    let frames: Vec<u64> = match (&args.frames, args.frame) {
        (Some(r), _) => {
            let (a, b) = parse_range(r)?;
            if a < first || b - 1 > last {
                bail!("--frames {r}: the log holds frames {first}..={last}");
            }
            (a..b).collect()
        }
        (None, Some(f)) => vec![f],
        (None, None) if usd_out.is_some() => (first..=last).collect(),
        (None, None) => vec![last],
    };
    if let Some(out) = usd_out {
        refuse_overwriting(out, std::slice::from_ref(&args.log))?;
        let scene = s
            .scene_toml
            .as_deref()
            .map(|t| Scene::from_toml_str(t, &format!("{}: the scene in the log", args.log.display())))
            .transpose()?;
        let thickness = scene.as_ref().map_or(1e-4, |sc| sc.strands.thickness_m as f32);
        let export = super::replay_usd::UsdExport {
            out,
            frames: &frames,
            render_hairs: args.render_hairs,
            with_head: args.with_head,
            default_width_m: thickness,
        };
        let (curves, vertices) = super::replay_usd::export(&mut log, &args.log, scene.as_ref(), &export)?;
        let (a, b) = (frames[0], frames[frames.len() - 1]);
        if args.json {
            let report = json!({ "log": summary, "exported": {
                "file": out.display().to_string(), "frames": [a, b], "samples": frames.len(),
                "curves": curves, "vertices": vertices, "head": args.with_head } });
            out!("{}", serde_json::to_string_pretty(&report)?);
        } else {
            out!(
                "exported frames {a}..={b} ({} samples, {curves} curves, {vertices} vertices each) to {}",
                frames.len(),
                out.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(out) = &args.export {
        let inputs = [args.log.clone()];
        refuse_overwriting(out, &inputs)?;
        if args.frames.is_some() {
            for &f in &frames {
                refuse_overwriting(&numbered(out, f), &inputs)?;
            }
        }
    }
    // A groom with no thickness of its own was simulated with the scene's
    // strand diameter: exported files carry it (cyHair's header default,
    // 1.0, would draw hair a unit thick).
    let mut topology = log.topology().clone();
    if topology.thickness.is_none()
        && let Some(scene) = s.scene_toml.as_deref()
    {
        let scene = Scene::from_toml_str(scene, &format!("{}: the scene in the log", args.log.display()))?;
        let strands = topology.strand_offsets.len().saturating_sub(1);
        topology.thickness = Some(vec![scene.strands.thickness_m as f32; strands]);
    }
    let mut reported = Vec::new();
    for &f in &frames {
        let frame = log.read_frame(f)?;
        let groom = topology.to_groom(frame.positions.clone())?;
        let b = groom.bounds();
        let speed = frame.velocities.iter().map(|v| v.norm()).fold(0.0f32, f32::max);
        let exported = match &args.export {
            Some(out) => {
                let path = if args.frames.is_some() {
                    numbered(out, f)
                } else {
                    out.clone()
                };
                hair_io::save_groom(&groom, &path)?;
                Some(path)
            }
            None => None,
        };
        if args.json {
            let stats: serde_json::Map<String, Value> =
                frame.stats.iter().map(|(k, v)| (k.clone(), json!(v))).collect();
            reported.push(json!({
                "frame": f,
                "time_s": frame.time_s,
                "bounds": { "min": [b.min.x, b.min.y, b.min.z], "max": [b.max.x, b.max.y, b.max.z] },
                "max_speed_m_s": speed,
                "stats": stats,
                "exported": exported.as_ref().map(|p| p.display().to_string()),
            }));
            continue;
        }
        if frames.len() == 1 {
            out!("frame {f} at t = {:.4} s:", frame.time_s);
            out!(
                "  bounds: {:?} .. {:?}",
                [b.min.x, b.min.y, b.min.z],
                [b.max.x, b.max.y, b.max.z]
            );
            out!("  max speed: {speed:.4} m/s");
            for (name, value) in &frame.stats {
                out!("  {name}: {value}");
            }
        }
        if let Some(path) = exported {
            out!("exported frame {f} to {}", path.display());
        }
    }
    if args.json {
        let report = json!({ "log": summary, "frames": reported });
        out!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(ExitCode::SUCCESS)
}
