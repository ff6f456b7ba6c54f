//! Signals during a run. Ctrl-C (SIGINT) and SIGTERM ask the frame loop to
//! stop: the frame in flight is finished and logged, the log is closed with
//! its summary and footer (so a reader's indexed path reads it whole), and
//! the process exits `128 + signal` (130, 143) saying how to resume. A second
//! signal while the first is being honoured exits at once. SIGXFSZ (a
//! file-size limit reached) would kill the process with no message; with a
//! handler installed the write fails with `EFBIG` instead, and that is
//! reported as the error it is.

use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use anyhow::{Context, Result};
use signal_hook::consts::{SIGINT, SIGTERM, SIGXFSZ};

/// Makes a write past a file-size limit fail with an error instead of
/// killing the process.
pub fn report_file_size_limits() -> Result<()> {
    signal_hook::flag::register(SIGXFSZ, Arc::new(AtomicBool::new(false)))
        .context("cannot install the SIGXFSZ handler")?;
    Ok(())
}

/// The SIGINT and SIGTERM handlers of a run.
pub struct Interrupts {
    /// The number of the first signal received, 0 before any.
    received: Arc<AtomicUsize>,
}

impl Interrupts {
    /// Installs the handlers (for the rest of the process).
    pub fn install() -> Result<Self> {
        let received = Arc::new(AtomicUsize::new(0));
        let any = Arc::new(AtomicBool::new(false));
        for signal in [SIGINT, SIGTERM] {
            // Registered before the flag is set, so it sees the flag as the
            // previous signal left it: the second signal exits at once.
            signal_hook::flag::register_conditional_shutdown(signal, 128 + signal, Arc::clone(&any))
                .and_then(|_| signal_hook::flag::register(signal, Arc::clone(&any)))
                .and_then(|_| {
                    signal_hook::flag::register_usize(signal, Arc::clone(&received), signal as usize)
                })
                .with_context(|| format!("cannot install the handler of signal {signal}"))?;
        }
        Ok(Self { received })
    }

    /// The signal received, if any.
    pub fn received(&self) -> Option<i32> {
        match self.received.load(Ordering::SeqCst) {
            0 => None,
            s => i32::try_from(s).ok(),
        }
    }
}

/// The signal's name, for messages.
pub fn name(signal: i32) -> &'static str {
    match signal {
        SIGINT => "SIGINT (Ctrl-C)",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// The exit code of a process stopped by `signal`: `128 + signal`, as a
/// shell reports a process the signal killed.
pub fn exit_code(signal: i32) -> ExitCode {
    ExitCode::from(u8::try_from(128 + signal).unwrap_or(u8::MAX))
}
