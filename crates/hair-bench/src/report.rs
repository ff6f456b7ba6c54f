//! What every report shares: the machine header, markdown tables, number
//! formatting and output files.

use std::path::Path;
use std::process::Command;
use std::time::{SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result};

use crate::Effort;

/// The machine a report ran on.
#[derive(Debug, Clone)]
pub struct Machine {
    /// CPU model from `/proc/cpuinfo` (`"unknown"` elsewhere).
    pub cpu: String,
    /// Logical CPUs available to this process.
    pub cpus: usize,
    /// Threads of the global rayon pool.
    pub threads: usize,
    /// UTC date and time the report started, `YYYY-MM-DD HH:MM UTC`.
    pub date: String,
    /// The 1, 5 and 15 minute load averages from `/proc/loadavg` when the
    /// report started (other work on the machine slows every row).
    pub load: String,
    /// The commit of the working directory's git checkout (short hash,
    /// `+ uncommitted changes` when the tracked files differ from it), or
    /// `None` outside a checkout or without git.
    pub commit: Option<String>,
}

impl Machine {
    /// Reads the machine description now.
    pub fn detect() -> Self {
        let cpu = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| {
                t.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, v)| v.trim().to_string())
            })
            .unwrap_or_else(|| "unknown".to_string());
        let cpus = std::thread::available_parallelism().map_or(1, usize::from);
        Self {
            cpu,
            cpus,
            threads: rayon::current_num_threads(),
            date: utc_now(),
            load: std::fs::read_to_string("/proc/loadavg")
                .ok()
                .map(|t| t.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
                .unwrap_or_else(|| "unknown".to_string()),
            commit: git_commit(),
        }
    }

    /// The report header lines (markdown).
    pub fn header(&self, effort: Effort) -> String {
        let commit = self
            .commit
            .as_ref()
            .map_or_else(String::new, |c| format!("- commit: {c}\n"));
        format!(
            "- machine: {} ({} logical CPUs), load average at start {}\n- threads: {} (rayon global pool; rows that name a thread count use their own pool)\n- date: {}\n- effort: {}\n- build: {}\n{commit}",
            self.cpu,
            self.cpus,
            self.load,
            self.threads,
            self.date,
            effort.name(),
            if cfg!(debug_assertions) {
                "debug (timings are not representative)"
            } else {
                "release"
            }
        )
    }
}

/// The current UTC time as `YYYY-MM-DD HH:MM UTC` (civil-from-days, no
/// time-zone database needed).
pub fn utc_now() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Howard Hinnant's days-to-civil algorithm.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

/// The short hash of `HEAD` in the current directory's checkout, marked
/// when tracked files have uncommitted changes; `None` without git.
fn git_commit() -> Option<String> {
    let git = |args: &[&str]| {
        Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    let hash = git(&["rev-parse", "--short=12", "HEAD"])?;
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
    Some(if dirty {
        format!("{hash} + uncommitted changes")
    } else {
        hash
    })
}

/// A markdown table built row by row.
#[derive(Debug, Clone, Default)]
pub struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    /// A table with these column names.
    pub fn new(header: &[&str]) -> Self {
        Self {
            header: header.iter().map(ToString::to_string).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (missing cells are left empty).
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// True when no row was added.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The table as markdown.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("| {} |\n|", self.header.join(" | "));
        s += &"---|".repeat(self.header.len());
        s.push('\n');
        for r in &self.rows {
            let mut cells = r.clone();
            cells.resize(self.header.len(), String::new());
            s += &format!("| {} |\n", cells.join(" | "));
        }
        s
    }
}

/// A number in 3 significant digits, scientific when very small or large.
pub fn sig(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 {
        "0".to_string()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{x:.2e}")
    } else {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.digits$}")
    }
}

/// Milliseconds from seconds, 3 significant digits.
pub fn ms(seconds: f64) -> String {
    sig(seconds * 1e3)
}

/// Creates `dir` (and parents).
pub fn create_out_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("{}: cannot create the output directory", dir.display()))
}

/// Writes `text` to `path`.
pub fn write_text(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("{}: cannot write", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(sig(1234.6), "1235");
        assert_eq!(sig(12.345), "12.3");
        assert_eq!(sig(0.012345), "0.0123");
        assert_eq!(sig(1.5e-5), "1.50e-5");
        assert_eq!(sig(0.0), "0");
    }

    #[test]
    fn table_pads_short_rows() {
        let mut t = Table::new(&["a", "b"]);
        t.row(vec!["1".into()]);
        assert_eq!(t.to_markdown(), "| a | b |\n|---|---|\n| 1 |  |\n");
    }

    #[test]
    fn date_is_well_formed() {
        let d = utc_now();
        assert_eq!(d.len(), "2026-01-01 00:00 UTC".len(), "{d}");
        assert!(d.starts_with("20"), "{d}");
    }
}
