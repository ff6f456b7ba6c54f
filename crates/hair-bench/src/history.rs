//! The benchmark history file (`docs/benchmarks.md` by default): one
//! section per report kind holding the latest run (its header: date, CPU,
//! threads, load, commit; and its tables), and under `## History` every
//! earlier run, newest first. Recording a run replaces its kind's section
//! and moves the one it replaces to the top of the history, so re-running
//! a report updates the file and nothing measured is lost.
//!
//! Sections are delimited by HTML comments (invisible when the markdown is
//! rendered), so the file can be parsed back exactly; text outside them is
//! kept as the preamble.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

use crate::Effort;
use crate::report::write_text;

/// The default history file, relative to the current directory.
pub const DEFAULT_PATH: &str = "docs/benchmarks.md";

const LATEST: &str = "<!-- hair-bench: latest ";
const PAST: &str = "<!-- hair-bench: past ";
const END: &str = "<!-- hair-bench: end -->";
const HISTORY: &str = "## History";
const PREAMBLE: &str = "# Benchmarks\n\n\
    Written by `hair bench accuracy` and `hair bench speed` (crate hair-bench). Each run replaces the section of \
    its report below and moves the section it replaces under History, newest first. The plots of a run are in \
    its output directory (`--out`, default `out/bench`).\n";

/// Where a run records its report: the file given by `--history` (`none`:
/// nowhere), or without the flag [`DEFAULT_PATH`] under `cwd` for a full
/// run when `cwd/docs` is a directory. Quick and smoke runs (CI and tests)
/// never write the default file: their numbers are not representative.
pub fn target(flag: Option<&str>, effort: Effort, cwd: &Path) -> Option<PathBuf> {
    match flag {
        Some("none") => None,
        Some(file) => Some(PathBuf::from(file)),
        None => (effort == Effort::Full && cwd.join("docs").is_dir()).then(|| cwd.join(DEFAULT_PATH)),
    }
}

/// Records `report` (the markdown of a `kind` report, `accuracy` or
/// `speed`) in the history file at `path`, creating it when absent.
pub fn record(path: &Path, kind: &str, report: &str) -> Result<()> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(e).with_context(|| format!("{}: cannot read the history", path.display())),
    };
    let mut history = History::parse(&text);
    history.record(kind, report);
    write_text(path, &history.render())
}

/// One report's section.
#[derive(Debug, Clone, PartialEq)]
struct Entry {
    kind: String,
    /// Markdown between the markers, without surrounding blank lines.
    body: String,
}

/// The parsed file.
#[derive(Debug, Clone, Default, PartialEq)]
struct History {
    /// Text outside the sections (the title and intro, or a file's own text).
    preamble: String,
    /// The latest section of each kind, in file order.
    latest: Vec<Entry>,
    /// Earlier sections, newest first.
    past: Vec<Entry>,
}

/// Adds `levels` `#` to every markdown heading of `md`.
fn demote(md: &str, levels: usize) -> String {
    let hashes = "#".repeat(levels);
    md.lines()
        .map(|l| {
            if l.starts_with("# ") || l.starts_with("##") {
                format!("{hashes}{l}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The report's date (its `- date:` header line), if any.
fn date_of(md: &str) -> Option<&str> {
    md.lines().find_map(|l| l.strip_prefix("- date: ")).map(str::trim)
}

impl History {
    fn parse(text: &str) -> Self {
        let mut h = Self::default();
        let mut open: Option<(bool, Entry)> = None;
        let mut outside: Vec<String> = Vec::new();
        for line in text.lines() {
            if let Some((latest, mut entry)) = open.take() {
                if line.trim() == END {
                    entry.body = entry.body.trim_matches('\n').to_string();
                    let list = if latest { &mut h.latest } else { &mut h.past };
                    list.push(entry);
                } else {
                    entry.body.push_str(line);
                    entry.body.push('\n');
                    open = Some((latest, entry));
                }
                continue;
            }
            let start = |prefix: &str| {
                line.trim()
                    .strip_prefix(prefix)
                    .and_then(|k| k.strip_suffix("-->"))
                    .map(|k| k.trim().to_string())
            };
            if let Some(kind) = start(LATEST) {
                open = Some((
                    true,
                    Entry {
                        kind,
                        body: String::new(),
                    },
                ));
            } else if let Some(kind) = start(PAST) {
                open = Some((
                    false,
                    Entry {
                        kind,
                        body: String::new(),
                    },
                ));
            } else if line.trim() != HISTORY {
                outside.push(line.to_string());
            }
        }
        // An unterminated section keeps its text as part of the preamble.
        if let Some((_, entry)) = open {
            outside.extend(entry.body.lines().map(str::to_string));
        }
        h.preamble = outside.join("\n").trim().to_string();
        h
    }

    /// Makes `report` the latest `kind` section; the one it replaces goes
    /// to the top of the history, one heading level down and dated.
    fn record(&mut self, kind: &str, report: &str) {
        let body = demote(report.trim(), 1);
        let entry = Entry {
            kind: kind.to_string(),
            body,
        };
        match self.latest.iter_mut().find(|e| e.kind == kind) {
            Some(old) => {
                let previous = std::mem::replace(old, entry);
                self.past.insert(0, Self::to_past(previous));
            }
            None => self.latest.push(entry),
        }
    }

    /// A latest section as a history entry: headings one level further
    /// down, the first one dated.
    fn to_past(entry: Entry) -> Entry {
        let date = date_of(&entry.body).map(str::to_string);
        let mut lines: Vec<String> = demote(&entry.body, 1).lines().map(str::to_string).collect();
        if let (Some(date), Some(first)) = (date, lines.iter_mut().find(|l| l.starts_with('#'))) {
            *first = format!("{first}, {date}");
        }
        Entry {
            kind: entry.kind,
            body: lines.join("\n"),
        }
    }

    fn render(&self) -> String {
        let section = |marker: &str, e: &Entry| format!("{marker}{} -->\n{}\n{END}\n\n", e.kind, e.body);
        let mut out = if self.preamble.is_empty() {
            PREAMBLE.to_string()
        } else {
            format!("{}\n", self.preamble)
        };
        out.push('\n');
        for e in &self.latest {
            out += &section(LATEST, e);
        }
        if !self.past.is_empty() {
            out += &format!("{HISTORY}\n\n");
            for e in &self.past {
                out += &section(PAST, e);
            }
        }
        format!("{}\n", out.trim_end())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(title: &str, date: &str, value: u32) -> String {
        format!("# {title}\n\n- machine: test\n- date: {date}\n\n## Table\n\n| a |\n|---|\n| {value} |\n")
    }

    #[test]
    fn a_new_run_replaces_its_section_and_keeps_the_old_one_newest_first() {
        let mut h = History::parse("");
        h.record(
            "accuracy",
            &report("Accuracy versus time", "2026-01-01 10:00 UTC", 1),
        );
        h.record("speed", &report("Speed", "2026-01-01 11:00 UTC", 2));
        h.record(
            "accuracy",
            &report("Accuracy versus time", "2026-01-02 10:00 UTC", 3),
        );
        h.record(
            "accuracy",
            &report("Accuracy versus time", "2026-01-03 10:00 UTC", 4),
        );
        let text = h.render();
        // Round trip: the rendered file parses back to the same sections.
        let back = History::parse(&text);
        assert_eq!((&back.latest, &back.past), (&h.latest, &h.past));
        assert_eq!(h.latest.len(), 2);
        assert!(
            h.latest[0].body.starts_with("## Accuracy versus time") && h.latest[0].body.contains("| 4 |")
        );
        assert!(
            h.latest[1].body.contains("| 2 |"),
            "the speed section is untouched"
        );
        let past: Vec<&str> = h.past.iter().map(|e| e.body.lines().next().unwrap()).collect();
        assert_eq!(
            past,
            [
                "### Accuracy versus time, 2026-01-02 10:00 UTC",
                "### Accuracy versus time, 2026-01-01 10:00 UTC",
            ]
        );
        assert!(h.past[0].body.contains("#### Table") && h.past[1].body.contains("| 1 |"));
        assert!(text.starts_with("# Benchmarks\n"));
        let history_at = text.find("\n## History\n").unwrap();
        assert!(text.find("| 4 |").unwrap() < history_at && history_at < text.find("| 3 |").unwrap());
    }

    #[test]
    fn the_files_own_text_is_kept() {
        let own = "# Our numbers\n\nSome notes by hand.\n";
        let mut h = History::parse(own);
        h.record("speed", &report("Speed", "2026-01-01 11:00 UTC", 2));
        let text = h.render();
        assert!(text.starts_with(own), "{text}");
        let mut again = History::parse(&text);
        again.record("speed", &report("Speed", "2026-01-02 11:00 UTC", 5));
        let text = again.render();
        assert!(
            text.starts_with(own) && text.contains("| 2 |") && text.contains("| 5 |"),
            "{text}"
        );
    }

    #[test]
    fn only_full_runs_write_the_default_file_unless_asked() {
        let dir = std::env::temp_dir().join(format!("hair-bench-history-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(target(None, Effort::Full, &dir), None, "no docs/ here");
        std::fs::create_dir_all(dir.join("docs")).unwrap();
        assert_eq!(target(None, Effort::Full, &dir), Some(dir.join(DEFAULT_PATH)));
        assert_eq!(target(None, Effort::Quick, &dir), None);
        assert_eq!(target(None, Effort::Smoke, &dir), None);
        assert_eq!(target(Some("none"), Effort::Full, &dir), None);
        let file = dir.join("h.md");
        let flag = file.to_str().unwrap();
        assert_eq!(target(Some(flag), Effort::Quick, &dir), Some(file.clone()));
        record(&file, "speed", &report("Speed", "2026-01-01 11:00 UTC", 2)).unwrap();
        record(&file, "speed", &report("Speed", "2026-01-02 11:00 UTC", 3)).unwrap();
        let text = std::fs::read_to_string(&file).unwrap();
        assert!(
            text.contains("| 3 |") && text.contains("### Speed, 2026-01-01 11:00 UTC"),
            "{text}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
