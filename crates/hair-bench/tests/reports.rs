//! The reports of `hair bench accuracy` and `hair bench speed` end to end:
//! each writes its report with a machine header, markdown tables with
//! measured numeric rows and (accuracy) one SVG and one PNG plot per knob,
//! and records it in a history file; a bad output directory is a clear
//! error.

use std::path::{Path, PathBuf};

use hair_bench::{Effort, accuracy, history, speed};

/// The effort the accuracy test runs at: smoke keeps it to seconds (quick
/// is CI's; it runs the same code on larger settings).
const EFFORT: Effort = Effort::Smoke;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_file(&dir);
    dir
}

/// The markdown tables of `md`: each a header row and its body rows, split into cells.
fn tables(md: &str) -> Vec<(Vec<String>, Vec<Vec<String>>)> {
    let cells = |l: &str| -> Vec<String> {
        l.trim()
            .trim_matches('|')
            .split('|')
            .map(|c| c.trim().to_string())
            .collect()
    };
    let lines: Vec<&str> = md.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < lines.len() {
        if lines[i].starts_with('|') && lines[i + 1].starts_with("|---") {
            let header = cells(lines[i]);
            let mut body = Vec::new();
            let mut j = i + 2;
            while j < lines.len() && lines[j].starts_with('|') {
                body.push(cells(lines[j]));
                j += 1;
            }
            out.push((header, body));
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

fn numeric_rows(body: &[Vec<String>]) -> usize {
    body.iter()
        .filter(|r| {
            r.iter()
                .skip(1)
                .any(|c| c.parse::<f64>().is_ok_and(f64::is_finite))
        })
        .count()
}

fn check_header(md: &str) {
    for key in ["- machine: ", "logical CPUs", "- threads: ", "- date: 20"] {
        assert!(md.contains(key), "report header lacks {key:?}:\n{md}");
    }
}

/// The table whose header has a column starting with `column`.
fn table_with<'a>(
    all: &'a [(Vec<String>, Vec<Vec<String>>)],
    column: &str,
) -> &'a (Vec<String>, Vec<Vec<String>>) {
    all.iter()
        .find(|(h, _)| h.iter().any(|c| c.starts_with(column)))
        .unwrap_or_else(|| panic!("no table with a {column:?} column"))
}

#[test]
fn accuracy_report_has_a_measured_table_per_knob_and_plots() {
    let dir = scratch("bench-accuracy");
    let report = accuracy::run(&dir, EFFORT).unwrap();
    let md = std::fs::read_to_string(dir.join("accuracy.md")).unwrap();
    assert_eq!(md, report.markdown);
    assert_eq!(report.files.len(), 1 + 2 * 8, "{:?}", report.files);
    check_header(&md);
    let all = tables(&md);
    for column in [
        "cell h (mm)",
        "setting",
        "substeps",
        "solver",
        "schedule",
        "smoothing cell (mm)",
    ] {
        let (_, body) = table_with(&all, column);
        assert!(
            numeric_rows(body) >= 1,
            "table {column:?} has no numeric row:\n{md}"
        );
    }
    // Density error falls as the cell grows relative to the vertex spacing
    // (aliasing): the first row's error exceeds the last's.
    let (h, body) = table_with(&all, "cell h (mm)");
    let col = h.iter().position(|c| c.starts_with("aliasing")).unwrap();
    let first: f64 = body[0][col].parse().unwrap();
    let last: f64 = body[body.len() - 1][col].parse().unwrap();
    assert!(
        first > last,
        "aliasing error {first} at the smallest cell, {last} at the largest"
    );
    // Banded and sparse solve the same systems.
    let (h, body) = table_with(&all, "solver");
    let col = h
        .iter()
        .position(|c| c.starts_with("largest banded-sparse gap"))
        .unwrap();
    for r in body {
        let gap: f64 = r[col].parse().unwrap();
        assert!(gap < 1e-6, "banded and sparse differ by {gap} m");
    }
    // The density target lowers E under every schedule.
    let (h, body) = table_with(&all, "schedule");
    let col = h.iter().position(|c| c.starts_with("lowest E / start")).unwrap();
    for r in body {
        let ratio: f64 = r[col].split_whitespace().next().unwrap().parse().unwrap();
        assert!(ratio < 1.0, "E never fell: {r:?}");
    }
    // Figure 4: smoothing reduces the crossings of the two locks.
    let (h, body) = table_with(&all, "smoothing cell (mm)");
    let col = h.iter().position(|c| c.starts_with("crossings")).unwrap();
    let without: usize = body[0][col].parse().unwrap();
    assert!(body[0][0].starts_with("none"), "{body:?}");
    for r in &body[1..] {
        let with: usize = r[col].parse().unwrap();
        assert!(
            with < without,
            "smoothing at {} mm: {with} crossings, without: {without}",
            r[0]
        );
    }
    // The step, not how it is cut into frames and substeps, sets the result.
    let (h, body) = table_with(&all, "frames per 1/24 s");
    let col = h.iter().position(|c| c.starts_with("RMS gap")).unwrap();
    assert_eq!(body.len(), 3, "{body:?}");
    for r in body {
        let gap: f64 = r[col].parse().unwrap();
        assert!(gap < 1e-9, "same step, other split: {gap} m apart");
    }
    for plot in [
        "grid_cell_size",
        "level_set",
        "time_step",
        "time_step_order",
        "integrator",
        "solver",
        "density_target",
        "figure4_crossings",
    ] {
        let s = std::fs::read_to_string(dir.join(format!("{plot}.svg"))).unwrap();
        assert!(
            s.starts_with("<svg") && s.contains("<circle"),
            "{plot}.svg has no data points"
        );
        assert!(s.contains("<text"), "{plot}.svg has no text");
        // The PNG twin decodes to the SVG's size.
        let file = std::fs::File::open(dir.join(format!("{plot}.png"))).unwrap();
        let reader = png::Decoder::new(std::io::BufReader::new(file))
            .read_info()
            .unwrap();
        let info = reader.info();
        assert_eq!((info.width, info.height), (640, 440), "{plot}.png");
    }
    // Recorded twice in a history file: the first run moves under History.
    let file = dir.join("history.md");
    history::record(&file, "accuracy", &md).unwrap();
    history::record(&file, "accuracy", &md).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    assert_eq!(text.matches("| cell h (mm) |").count(), 2, "{text}");
    let at = text.find("\n## History\n").expect("a History heading");
    assert!(text[..at].contains("\n## Accuracy versus time\n"), "{text}");
    assert!(text[at..].contains("\n### Accuracy versus time, 20"), "{text}");
}

#[test]
fn speed_report_measures_every_stage_on_one_and_two_threads() {
    let dir = scratch("bench-speed");
    // Quick, so the real grooms are read when ../shared/data is present
    // (smoke runs always use small generated stand-ins).
    let report = speed::run(&dir, Effort::Quick).unwrap();
    let md = std::fs::read_to_string(&report.path).unwrap();
    assert_eq!(md, report.markdown);
    check_header(&md);
    let all = tables(&md);
    for column in [
        "op",
        "band voxels",
        "M vertex-steps/s",
        "MB/s",
        "render total (ms)",
    ] {
        let (h, body) = table_with(&all, column);
        assert!(
            numeric_rows(body) >= 1,
            "table {column:?} has no numeric row:\n{md}"
        );
        if let Some(t) = h.iter().position(|c| c == "threads") {
            for n in ["1", "2"] {
                assert!(
                    body.iter().any(|r| r[t] == n),
                    "table {column:?} has no {n}-thread row"
                );
            }
        }
    }
    // The temporary logs are removed.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn an_unwritable_output_directory_is_a_clear_error() {
    let file = scratch("bench-not-a-dir");
    std::fs::write(&file, "a file").unwrap();
    let out = file.join("sub");
    let e = accuracy::run(&out, EFFORT).unwrap_err();
    assert!(format!("{e:#}").contains("bench-not-a-dir"), "{e:#}");
}
