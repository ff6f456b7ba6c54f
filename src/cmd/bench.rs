//! `hair bench (accuracy|speed) [--out DIR] [--quick] [--history FILE|none]`:
//! the user-facing reports of hair-bench. `accuracy` writes
//! `DIR/accuracy.md` and one SVG and one PNG of error against time (or step)
//! per knob; `speed` writes `DIR/speed.md`. Both then record the report in
//! the history file (see `hair_bench::history`).

use std::path::PathBuf;
use std::process::ExitCode;

use crate::output::out;
use anyhow::{Context, Result};
use clap::ValueEnum;
use hair_bench::{Effort, accuracy, history, speed};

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
    /// History file to record the report in (`none`: do not record).
    /// Default: docs/benchmarks.md when ./docs exists, for full runs only.
    #[arg(long, value_name = "FILE")]
    history: Option<String>,
}

/// Runs the chosen report, records it in the history and prints where it went.
pub fn run(args: Args) -> Result<ExitCode> {
    let effort = match (args.quick, args.smoke) {
        (_, true) => Effort::Smoke,
        (true, false) => Effort::Quick,
        (false, false) => Effort::Full,
    };
    let (kind, markdown) = match args.report {
        Report::Accuracy => {
            let report = accuracy::run(&args.out, effort)?;
            for f in &report.files {
                out!("wrote {}", f.display());
            }
            ("accuracy", report.markdown)
        }
        Report::Speed => {
            let report = speed::run(&args.out, effort)?;
            out!("wrote {}", report.path.display());
            ("speed", report.markdown)
        }
    };
    let cwd = std::env::current_dir().context("cannot read the current directory")?;
    if let Some(path) = history::target(args.history.as_deref(), effort, &cwd) {
        history::record(&path, kind, &markdown)?;
        out!("updated {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
