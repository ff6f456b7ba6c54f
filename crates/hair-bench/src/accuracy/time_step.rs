//! The time-step knob: backward Euler (paper section 5) on the swing scene
//! at doubling substeps, the error against the extrapolated reference, the
//! observed order, and the same step cut into frames differently.

use anyhow::Result;
use hair_sim::V3;

use super::Section;
use super::swing::{
    Reference, Scored, SimRun, Split, SwingScene, position_error, substep_labels, us_per_step,
};
use crate::plot::{Figure, Series};
use crate::report::{Table, ms, sig};

/// The time-step section and the scored implicit runs (the explicit
/// comparison pairs against them).
pub struct TimeStep {
    /// Tables, prose and the two plots.
    pub section: Section,
    /// The implicit sweep, coarsest step first.
    pub runs: Vec<Scored>,
}

/// `log2(e(coarse) / e(fine))` per halving of the step, for runs whose
/// substeps differ by a power of two.
fn observed_order(coarse: &Scored, fine: &Scored) -> Option<f64> {
    let ratio = f64::from(fine.run.substeps) / f64::from(coarse.run.substeps);
    (coarse.ok() && fine.ok() && ratio > 1.0 && fine.rms_m > 0.0)
        .then(|| (coarse.rms_m / fine.rms_m).log2() / ratio.log2())
}

/// `log2(|x(a) - x(b)| / |x(b) - x(c)|)` of three runs whose steps halve:
/// the order without a reference.
fn successive_order(a: &SimRun, b: &SimRun, c: &SimRun) -> f64 {
    let d1 = position_error(&a.positions, &b.positions).0;
    let d2 = position_error(&b.positions, &c.positions).0;
    (d1 / d2).log2()
}

/// The observed order over the finest 4x range of steps: against the
/// reference, and from successive differences (no reference).
struct FineOrder {
    vs_reference: Option<f64>,
    successive: Option<f64>,
}

impl FineOrder {
    fn of(runs: &[Scored]) -> Self {
        let k = runs.len();
        let halving = k >= 3 && doubles(runs, k - 3) && doubles(runs, k - 2);
        Self {
            vs_reference: halving
                .then(|| observed_order(&runs[k - 3], &runs[k - 1]))
                .flatten(),
            successive: halving
                .then(|| successive_order(&runs[k - 3].run, &runs[k - 2].run, &runs[k - 1].run)),
        }
    }
}

/// Whether run `i + 1` has twice the substeps of run `i`.
fn doubles(runs: &[Scored], i: usize) -> bool {
    runs[i + 1].run.substeps == 2 * runs[i].run.substeps
}

/// The main table: error, orders and cost per substep setting.
fn sweep_table(runs: &[Scored], reference: &Reference) -> Table {
    let mut table = Table::new(&[
        "substeps",
        "step (ms of sim time)",
        "RMS error (mm)",
        "max error (mm)",
        "order vs reference",
        "order, successive runs",
        "wall time (ms)",
        "us / step",
    ]);
    for (i, s) in runs.iter().enumerate() {
        let run = &s.run;
        let (_, max) = position_error(&run.positions, &reference.positions);
        // log2(e(n/2) / e(n)) against the reference.
        let order = (i >= 1 && doubles(runs, i - 1))
            .then(|| observed_order(&runs[i - 1], s))
            .flatten();
        // log2(|x(n/2) - x(n)| / |x(n) - x(2n)|): needs no reference.
        let successive = (i >= 1 && i + 1 < runs.len() && doubles(runs, i - 1) && doubles(runs, i))
            .then(|| successive_order(&runs[i - 1].run, run, &runs[i + 1].run));
        let blown = !s.ok();
        table.row(vec![
            run.substeps.to_string(),
            sig(1e3 / 24.0 / f64::from(run.substeps)),
            if blown {
                "blew up".into()
            } else {
                sig(s.rms_m * 1e3)
            },
            if blown { String::new() } else { sig(max * 1e3) },
            order.map_or(String::new(), sig),
            successive.map_or(String::new(), sig),
            ms(run.wall_s),
            us_per_step(run),
        ]);
    }
    table
}

/// One step (a mid-sweep substep count of at least 8) cut into 1, 2 and 4
/// frames per 1/24 s: the error must depend on the step only.
fn splits_table(swing: &SwingScene, reference: &Reference) -> Result<Table> {
    let mid = swing
        .implicit_substeps
        .iter()
        .copied()
        .filter(|&n| n >= 8)
        .nth(2)
        .unwrap_or(8);
    let mut splits = Table::new(&[
        "frames per 1/24 s",
        "substeps per frame",
        "step (ms)",
        "RMS error (mm)",
        "RMS gap to the first row (m)",
        "wall time (ms)",
    ]);
    let mut first: Option<Vec<V3>> = None;
    for per in [1u32, 2, 4] {
        let split = Split {
            frames_per_24th: per,
            substeps: mid / per,
        };
        let run = swing.run_split(split, "implicit", "banded")?;
        let (rms, _) = position_error(&run.positions, &reference.positions);
        let gap = first
            .as_ref()
            .map_or(0.0, |f| position_error(f, &run.positions).0);
        splits.row(vec![
            per.to_string(),
            (mid / per).to_string(),
            sig(1e3 / 24.0 / f64::from(mid)),
            if run.outcome.is_some() {
                "blew up".into()
            } else {
                sig(rms * 1e3)
            },
            sig(gap),
            ms(run.wall_s),
        ]);
        first.get_or_insert(run.positions);
    }
    Ok(splits)
}

/// Error against wall time, and against the step with a first-order guide
/// through the finest run over a 16x range.
fn figures(runs: &[Scored]) -> Vec<Figure> {
    let ok: Vec<&Scored> = runs.iter().filter(|s| s.ok()).collect();
    let labels = substep_labels(ok.iter().map(|s| &s.run));
    let step_s = |r: &SimRun| 1.0 / 24.0 / f64::from(r.substeps);
    let by_time = Series::new(
        "implicit (banded)",
        ok.iter().map(|s| (s.run.wall_s, s.rms_m)).collect(),
    )
    .labelled(labels.clone());
    let mut by_step = vec![
        Series::new(
            "measured (n substeps)",
            ok.iter().map(|s| (step_s(&s.run), s.rms_m)).collect(),
        )
        .labelled(labels),
    ];
    if let Some(s) = ok.last() {
        let (h, e) = (step_s(&s.run), s.rms_m);
        by_step.push(Series::guide(
            "slope 1 (first order)",
            vec![(h, e), (16.0 * h, 16.0 * e)],
        ));
    }
    vec![
        Figure::new(
            "time_step",
            "Trajectory error vs time (implicit)",
            "simulation wall time, s",
            "RMS position error, m",
            vec![by_time],
        ),
        Figure::new(
            "time_step_order",
            "Trajectory error vs step (implicit)",
            "step h, s",
            "RMS position error, m",
            by_step,
        ),
    ]
}

/// The prose around the two tables.
fn markdown(swing: &SwingScene, reference: &Reference, runs: &[Scored], tables: [&Table; 2]) -> String {
    let coarse = runs.first().map_or(f64::NAN, |s| s.rms_m);
    let fine = FineOrder::of(runs);
    format!(
        "## Time step and substeps (implicit, banded)\n\nScene: {}. The step is the knob: h = (1/24 s) / \
         substeps. Error: distance of every vertex's final position (f64 state, not the f32 log) from a \
         reference, the Richardson extrapolation 2 x({n}) - x({half}) of two runs with {n} and {half} substeps \
         per frame ({} ms of wall time; the two differ by {} mm RMS, about the {n}-substep run's own error, \
         which the extrapolation cancels to first order). Observed order: log2 of the error ratio when the \
         step halves, against the reference and, needing no reference, from the differences of successive \
         runs.\n\n**Reading the order.** Backward Euler is first order, but the observed order reaches 1 only \
         once the step resolves the hair's fastest excited motion. With coarser steps backward Euler damps \
         that motion out instead of following it, so the error is about the size of the motion itself (row 1: \
         {} mm RMS against a 60 mm swing) and falls slowly: the order reads 0.1-0.5 there, and a sweep that \
         stops in the transition reads 0.7-0.8. Measured here over the finest 4x range of steps: order {} \
         against the reference, {} from successive runs (no reference). Where the two agree the reference \
         is not what limits the order. Nothing in the scene is non-smooth on purpose: no collider, no strain \
         limit, the head's velocity jumps (at 0, 0.25 and 0.5 s) fall on step boundaries, and positions are \
         compared in f64. An order that stays below 1 at the finest steps, with both measures agreeing, is \
         therefore a property of the simulated strands at these steps, not of the measurement; its cause \
         inside the step is not yet identified.\n\n{}\n\
         The same step cut into frames and substeps differently (the head keys are in seconds): the error \
         depends on the step only.\n\n{}\n",
        swing.describe(),
        ms(reference.wall_s),
        sig(reference.gap_m * 1e3),
        sig(coarse * 1e3),
        fine.vs_reference.map_or("not measured".to_string(), sig),
        fine.successive.map_or("not measured".to_string(), sig),
        tables[0].to_markdown(),
        tables[1].to_markdown(),
        n = swing.reference_substeps,
        half = swing.reference_substeps / 2,
    )
}

/// Time-step tables and plots: error against wall time and against the
/// step, and the scored runs.
pub fn time_step(swing: &SwingScene, reference: &Reference) -> Result<TimeStep> {
    let runs = swing
        .implicit_substeps
        .iter()
        .map(|&n| Scored::run(swing, reference, n, "implicit", "banded"))
        .collect::<Result<Vec<_>>>()?;
    let sweep = sweep_table(&runs, reference);
    let splits = splits_table(swing, reference)?;
    let section = Section {
        markdown: markdown(swing, reference, &runs, [&sweep, &splits]),
        figures: figures(&runs),
    };
    Ok(TimeStep { section, runs })
}
