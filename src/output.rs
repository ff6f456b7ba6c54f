//! Standard output that a closed pipe cannot crash. `println!` panics when
//! the reader has gone (`hair diff a b --per-frame | head -1`); here a
//! broken pipe is the reader's choice: the rest of the output is dropped
//! quietly and the command ends with the exit code it would have had. Any
//! other failure (a full disk behind `> file`) is an error.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};

/// Set once the reader of standard output has gone.
static READER_GONE: AtomicBool = AtomicBool::new(false);

/// Writes one line to standard output (see the module docs).
pub fn write_line(line: std::fmt::Arguments) -> Result<()> {
    if READER_GONE.load(Ordering::Relaxed) {
        return Ok(());
    }
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{line}").and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {
            READER_GONE.store(true, Ordering::Relaxed);
            Ok(())
        }
        other => other.context("cannot write to standard output"),
    }
}

/// `println!` through [`write_line`], returning its error with `?`.
macro_rules! out {
    () => {
        $crate::output::write_line(format_args!(""))?
    };
    ($($arg:tt)*) => {
        $crate::output::write_line(format_args!($($arg)*))?
    };
}
pub(crate) use out;
