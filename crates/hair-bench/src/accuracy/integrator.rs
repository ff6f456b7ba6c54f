//! Implicit versus explicit at equal cost: symplectic Euler on the swing
//! scene at doubling substeps until the first stable one, against the same
//! reference, next to the implicit run of nearest wall time.

use anyhow::Result;

use super::Section;
use super::swing::{Reference, Scored, SwingScene, substep_labels, us_per_step};
use crate::plot::{Figure, Series};
use crate::report::{Table, ms, sig};

/// Explicit runs from the smallest substep count, doubling, up to and
/// including the first that does not blow up.
fn explicit_sweep(swing: &SwingScene, reference: &Reference) -> Result<Vec<Scored>> {
    let mut runs = Vec::new();
    for &n in &swing.explicit_substeps {
        let s = Scored::run(swing, reference, n, "explicit", "banded")?;
        let stable = s.ok();
        runs.push(s);
        if stable {
            break;
        }
    }
    Ok(runs)
}

fn explicit_table(explicit: &[Scored]) -> Table {
    let mut table = Table::new(&[
        "substeps",
        "RMS error (mm)",
        "wall time (ms)",
        "us / step",
        "outcome",
    ]);
    for s in explicit {
        table.row(vec![
            s.run.substeps.to_string(),
            if s.ok() { sig(s.rms_m * 1e3) } else { "-".into() },
            ms(s.run.wall_s),
            us_per_step(&s.run),
            s.run.outcome.clone().unwrap_or_else(|| "ok".into()),
        ]);
    }
    table
}

/// Equal cost: for each stable explicit run, the stable implicit run whose
/// wall time is nearest (in ratio).
fn pairs_table(explicit: &[Scored], implicit: &[Scored]) -> Table {
    let mut pairs = Table::new(&[
        "explicit substeps",
        "explicit time (ms)",
        "explicit RMS (mm)",
        "implicit substeps (nearest time)",
        "implicit time (ms)",
        "implicit RMS (mm)",
        "explicit / implicit time",
    ]);
    for exp in explicit.iter().filter(|s| s.ok()) {
        let ratio = |s: &Scored| (s.run.wall_s.max(1e-9) / exp.run.wall_s.max(1e-9)).ln().abs();
        let nearest = implicit
            .iter()
            .filter(|s| s.ok())
            .min_by(|a, b| ratio(a).total_cmp(&ratio(b)));
        if let Some(imp) = nearest {
            pairs.row(vec![
                exp.run.substeps.to_string(),
                ms(exp.run.wall_s),
                sig(exp.rms_m * 1e3),
                imp.run.substeps.to_string(),
                ms(imp.run.wall_s),
                sig(imp.rms_m * 1e3),
                sig(exp.run.wall_s / imp.run.wall_s.max(1e-12)),
            ]);
        }
    }
    pairs
}

/// The sentence on the first stable explicit step, or on none being stable.
fn verdict(swing: &SwingScene, explicit: &[Scored]) -> String {
    match explicit.iter().find(|s| s.ok()).map(|s| s.run.substeps) {
        Some(n) => format!(
            "The first stable explicit setting tried is {n} substeps per frame (a {} us step).",
            sig(1e6 / 24.0 / f64::from(n))
        ),
        None => format!(
            "No explicit setting tried was stable: explicit needs more than {} substeps per frame (a step under \
             {} us) on this hair.",
            swing.explicit_substeps.last().copied().unwrap_or(0),
            sig(1e6 / 24.0 / f64::from(swing.explicit_substeps.last().copied().unwrap_or(1)))
        ),
    }
}

/// The stable runs of `runs` as a labelled series of error against time.
fn stable_series(label: &str, runs: &[Scored]) -> Series {
    let ok: Vec<&Scored> = runs.iter().filter(|s| s.ok()).collect();
    Series::new(label, ok.iter().map(|s| (s.run.wall_s, s.rms_m)).collect())
        .labelled(substep_labels(ok.iter().map(|s| &s.run)))
}

/// The integrator section, pairing the explicit sweep with `implicit`.
pub fn explicit_vs_implicit(
    swing: &SwingScene,
    reference: &Reference,
    implicit: &[Scored],
) -> Result<Section> {
    let explicit = explicit_sweep(swing, reference)?;
    let pairs = pairs_table(&explicit, implicit);
    let blown: Vec<String> = explicit
        .iter()
        .filter(|s| !s.ok())
        .map(|s| s.run.substeps.to_string())
        .collect();
    let markdown = format!(
        "## Implicit versus explicit at equal cost\n\nSame scene and reference as above; explicit is symplectic \
         Euler (forces only, no solve), so its steps are cheaper but must be far smaller: the stiff stretch \
         springs of light hair vertices bound its step. Substeps double from {} and stop at the first stable \
         one. Blew up (hair_sim's BlowUp check) at substeps: {}. {} Explicit errors \
         below the reference's own error (see above) are not resolved.\n\n{}\n{}\n",
        swing.explicit_substeps.first().copied().unwrap_or(0),
        if blown.is_empty() {
            "none".to_string()
        } else {
            blown.join(", ")
        },
        verdict(swing, &explicit),
        explicit_table(&explicit).to_markdown(),
        if pairs.is_empty() {
            String::new()
        } else {
            pairs.to_markdown()
        }
    );
    let series = vec![
        stable_series("implicit (banded)", implicit),
        stable_series("explicit", &explicit),
    ];
    Ok(Section {
        markdown,
        figures: vec![Figure::new(
            "integrator",
            "Implicit vs explicit: error vs time",
            "simulation wall time, s",
            "RMS position error, m",
            series,
        )],
    })
}
