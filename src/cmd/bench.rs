//! `hair bench (accuracy|speed) [--out DIR] [--quick]`: the user-facing
//! reports of hair-bench. `accuracy` writes `DIR/accuracy.md` and one SVG and one PNG of error against
//! time (or step) per knob; `speed` writes `DIR/speed.md`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::ValueEnum;
use hair_bench::{Effort, accuracy, speed};

/// Which report.
#[derive(Clone, Copy, ValueEnum)]
pub enum Report {
    /// Error against time for each accuracy knob.
    Accuracy,
    /// Throughput of every stage on the real grooms, 1 and 2 threads.
    Speed,
}

/// Arguments of `hair bench`.
#[derive(clap::Args)]
pub struct Args {
    /// The report to run.
    #[arg(value_enum)]
    report: Report,
    /// Output directory.
    #[arg(long, default_value = "out/bench")]
    out: PathBuf,
    /// Fewer, smaller settings (under a minute; CI runs this).
    #[arg(long)]
    quick: bool,
    /// The smallest run that fills every table (for tests; not representative).
    #[arg(long, hide = true, conflicts_with = "quick")]
    smoke: bool,
}

/// Runs the chosen report and prints where it went.
pub fn run(args: Args) -> Result<ExitCode> {
    let effort = match (args.quick, args.smoke) {
        (_, true) => Effort::Smoke,
        (true, false) => Effort::Quick,
        (false, false) => Effort::Full,
    };
    match args.report {
        Report::Accuracy => {
            let report = accuracy::run(&args.out, effort)?;
            for f in &report.files {
                println!("wrote {}", f.display());
            }
        }
        Report::Speed => {
            let report = speed::run(&args.out, effort)?;
            println!("wrote {}", report.path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
