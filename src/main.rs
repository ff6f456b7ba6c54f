//! The `hair` command-line tool: simulate, inspect, grid, render and compare
//! hair. The commands and flags are documented in the README.
//!
//! Errors go to stderr with the file, position and reason; the exit code is 2
//! for an error, 1 when `hair diff` finds runs that differ, 0 otherwise.

mod cmd;
mod interrupt;
mod output;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Volumetric hair simulation and shading (Petrovic, Henne, Anderson).
#[derive(Parser)]
#[command(name = "hair", version, about, long_about = None)]
struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the built-in scene end to end: simulate, log, render, summarise.
    Demo(cmd::demo::Args),
    /// Print counts, bounds and statistics of a groom, mesh, scene or MCAP log.
    Inspect(cmd::inspect::Args),
    /// Splat a groom into a density grid; optionally build the hair-shell SDF.
    Grid(cmd::grid::Args),
    /// Simulate a scene file and log every frame to MCAP.
    Simulate(cmd::simulate::Args),
    /// Render a groom or a frame of a log to PNG.
    Render(cmd::render::Args),
    /// Compare two logs frame by frame (exit 0 match, 1 differ, 2 error).
    Diff(cmd::diff::Args),
    /// Summarise a log, report one frame, export frames (USD, OBJ, cyHair).
    Replay(cmd::replay::Args),
    /// Accuracy-versus-time or speed report (writes DIR/accuracy.md or DIR/speed.md).
    Bench(cmd::bench::Args),
}

/// Most worker threads `--threads` may ask for (each has its own stack and
/// scratch memory; results never depend on the count).
const MAX_THREADS: usize = 256;

fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Err(e) = interrupt::report_file_size_limits() {
        eprintln!("error: {}", error_chain(&e));
        return ExitCode::from(2);
    }
    if let Some(n) = cli.threads {
        if !(1..=MAX_THREADS).contains(&n) {
            eprintln!("error: --threads {n}: must be in 1..={MAX_THREADS}");
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(n).build_global() {
            eprintln!("error: cannot start {n} threads: {e}");
            return ExitCode::from(2);
        }
    }
    let result = match cli.command {
        Command::Demo(a) => cmd::demo::run(a),
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Grid(a) => cmd::grid::run(a),
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Diff(a) => cmd::diff::run(a),
        Command::Replay(a) => cmd::replay::run(a),
        Command::Bench(a) => cmd::bench::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", error_chain(&e));
            ExitCode::from(2)
        }
    }
}

/// The error and its causes, skipping causes whose text the message already
/// holds (typed library errors often print their source themselves).
fn error_chain(e: &anyhow::Error) -> String {
    let mut text = e.to_string();
    for cause in e.chain().skip(1) {
        let c = cause.to_string();
        if !text.contains(&c) {
            text = format!("{text}: {c}");
        }
    }
    text
}
