//! `hair replay RUN.mcap [--frame N | --frames A..B] [--export OUT.usda|OUT.obj|OUT.hair]`:
//! the run's summary, one frame's statistics, and exports.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use hair_io::log::FrameLogReader;

use super::inspect::{log_summary, print_text, recovery_line};
use super::render::{numbered, parse_range};

/// Arguments of `hair replay`.
#[derive(clap::Args)]
pub struct Args {
    /// A log written by `hair simulate` or `hair demo`.
    log: PathBuf,
    /// Frame to report and export (default: the last).
    #[arg(long, conflicts_with = "frames")]
    frame: Option<u64>,
    /// Export a range `A..B` (B excluded), one file per frame (out.0007.obj).
    #[arg(long, requires = "export")]
    frames: Option<String>,
    /// Export the frame as USD (.usda BasisCurves), OBJ polylines or cyHair.
    #[arg(long)]
    export: Option<PathBuf>,
}

/// Runs `hair replay`.
pub fn run(args: Args) -> Result<ExitCode> {
    let summary = log_summary(&args.log)?;
    print_text(&summary, 0);
    if let Some(line) = recovery_line(&summary) {
        println!("{line}");
    }
    let mut log = FrameLogReader::open(&args.log)?;
    let s = log.summary().clone();
    let Some(first) = s.first_frame else {
        bail!("{}: the log holds no frame", args.log.display());
    };
    let last = first + s.frames - 1;
    let frames: Vec<u64> = match (&args.frames, args.frame) {
        (Some(r), _) => {
            let (a, b) = parse_range(r)?;
            if a < first || b - 1 > last {
                bail!("--frames {r}: the log holds frames {first}..={last}");
            }
            (a..b).collect()
        }
        (None, Some(f)) => vec![f],
        (None, None) => vec![last],
    };
    for &f in &frames {
        let frame = log.read_frame(f)?;
        let groom = log.topology().to_groom(frame.positions.clone())?;
        if frames.len() == 1 {
            let b = groom.bounds();
            let speed = frame.velocities.iter().map(|v| v.norm()).fold(0.0f32, f32::max);
            println!("frame {f} at t = {:.4} s:", frame.time_s);
            println!(
                "  bounds: {:?} .. {:?}",
                [b.min.x, b.min.y, b.min.z],
                [b.max.x, b.max.y, b.max.z]
            );
            println!("  max speed: {speed:.4} m/s");
            for (name, value) in &frame.stats {
                println!("  {name}: {value}");
            }
        }
        if let Some(out) = &args.export {
            let path = if args.frames.is_some() {
                numbered(out, f)
            } else {
                out.clone()
            };
            hair_io::save_groom(&groom, &path)?;
            println!("exported frame {f} to {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
