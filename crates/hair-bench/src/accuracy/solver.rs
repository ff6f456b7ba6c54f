//! The linear solver knob: per-strand banded Cholesky against one faer
//! sparse Cholesky of the whole implicit system, on the swing scene.

use anyhow::Result;

use super::Section;
use super::swing::{Reference, SwingScene, position_error, us_per_step};
use crate::plot::{Figure, Series};
use crate::report::{Table, sig};

/// The solver section: time per step, error and the banded-sparse gap at
/// the first four implicit settings of at least 2 substeps.
pub fn solver_choice(swing: &SwingScene, reference: &Reference) -> Result<Section> {
    let substeps: Vec<u32> = swing
        .implicit_substeps
        .iter()
        .copied()
        .filter(|&n| n >= 2)
        .take(4)
        .collect();
    let mut table = Table::new(&[
        "substeps",
        "solver",
        "us / step",
        "vertex-steps / s",
        "RMS error vs reference (mm)",
        "largest banded-sparse gap (m)",
    ]);
    let (mut banded_pts, mut sparse_pts) = (Vec::new(), Vec::new());
    for &n in &substeps {
        let banded = swing.run(n, "implicit", "banded")?;
        let sparse = swing.run(n, "implicit", "sparse")?;
        let (_, gap) = position_error(&banded.positions, &sparse.positions);
        for (name, run, pts) in [
            ("banded", &banded, &mut banded_pts),
            ("sparse", &sparse, &mut sparse_pts),
        ] {
            let (rms, _) = position_error(&run.positions, &reference.positions);
            table.row(vec![
                n.to_string(),
                name.to_string(),
                us_per_step(run),
                sig(run.steps as f64 * run.vertices as f64 / run.wall_s.max(1e-12)),
                sig(rms * 1e3),
                sig(gap),
            ]);
            pts.push((run.wall_s, rms));
        }
    }
    let markdown = format!(
        "## Linear solver: banded versus sparse\n\nSame scene; per-strand banded Cholesky against one faer sparse \
         Cholesky of the whole system (symbolic factorisation once). Both solve the same linear systems, so the \
         difference between them is round-off; the cost is what differs.\n\n{}\n",
        table.to_markdown()
    );
    let series = vec![
        Series::new("banded", banded_pts).labelled(substeps.iter().map(|n| format!("n={n}")).collect()),
        Series::new("sparse (faer)", sparse_pts),
    ];
    Ok(Section {
        markdown,
        figures: vec![Figure::new(
            "solver",
            "Banded vs sparse: error vs time",
            "simulation wall time, s",
            "RMS position error, m",
            series,
        )],
    })
}
