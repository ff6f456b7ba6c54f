//! Running a command-line binary from integration tests: its exit and
//! output, and its stdout and stderr as one text to search for messages.

use std::path::Path;
use std::process::{Command, Output};

/// Runs `exe` (a test's `env!("CARGO_BIN_EXE_...")`) with `args` to the end.
pub fn run(exe: &str, args: &[&str]) -> Output {
    Command::new(exe)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{exe} does not run: {e}"))
}

/// A run's stdout followed by its stderr.
pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `p` as an argument (test paths are UTF-8).
pub fn arg(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 test path")
}
