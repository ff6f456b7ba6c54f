//! `hair bench accuracy`: each accuracy knob over a range, the error it
//! leaves (measured against a reference computed in the same run) next to
//! the time it costs, written to `accuracy.md` with one SVG and one PNG plot
//! of error against time per knob.
//!
//! Knobs and their error measures, one module each:
//!
//! - `grid`, **grid cell size** `h`: the density the simulation splats
//!   (the groom's vertices, trilinear weights; paper eq. 1) against (a) the
//!   same-`h` splat of the strands resampled finely along their segments
//!   (the density of the curves themselves; this isolates the aliasing of
//!   splatting vertices) and (b) that curve density on the finest grid of
//!   the sweep (aliasing plus the blur of a coarse cell). Both are relative
//!   L1 errors of the density per cubic metre: `sum |rho - rho_ref| / sum
//!   rho_ref`, over the grid nodes (a) or over the nodes of the reference's
//!   active blocks (b).
//! - `level_set`, **level-set order and band width**:
//!   [`crate::sdf::accuracy_rows`], the narrow-band SDF of the hair shell
//!   (section 4.1) against the exact distance of an analytic sphere.
//! - `time_step`, **time step**: final positions of a swinging generated
//!   groom against a Richardson-extrapolated reference (`swing`);
//!   observed order `log2(e(n) / e(2n))`.
//! - `integrator`, **implicit versus explicit**: the same scene with
//!   symplectic Euler at more substeps, against the same reference, with
//!   blow-ups reported.
//! - `solver`, **linear solver**: banded versus sparse Cholesky, time per
//!   step and the largest position difference between them.
//! - `volumetric` (with the `volumetric` feature), **density-target
//!   schedule** (section 5.2, Figure 5) and **velocity smoothing cell**
//!   (section 5.1, Figure 4 crossings).

mod grid;
mod integrator;
mod level_set;
mod solver;
mod swing;
mod time_step;
#[cfg(feature = "volumetric")]
mod volumetric;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;

use crate::Effort;
use crate::plot::Figure;
use crate::report::{Machine, create_out_dir, write_text};

/// What [`run`] wrote.
#[derive(Debug, Clone)]
pub struct AccuracyReport {
    /// The markdown report.
    pub markdown: String,
    /// Files written (report first, then the plots).
    pub files: Vec<PathBuf>,
}

/// One knob's part of the report: its markdown (heading, prose, tables)
/// and its plots.
#[derive(Debug, Clone, Default)]
pub struct Section {
    /// Markdown, starting with a `##` heading.
    pub markdown: String,
    /// The figures of the knob.
    pub figures: Vec<Figure>,
}

/// Runs every knob at `effort` and writes `accuracy.md` and the plots into `out`.
pub fn run(out: &Path, effort: Effort) -> Result<AccuracyReport> {
    create_out_dir(out)?;
    let started = Instant::now();
    let mut md = format!("# Accuracy versus time\n\n{}\n", Machine::detect().header(effort));
    md += "Every error below is measured in this run against a reference also computed in this run; \
           times are wall-clock on the global pool (best of the repetitions where stated).\n\n";
    let mut files = Vec::new();
    for section in sections(effort)? {
        md += &section.markdown;
        for figure in &section.figures {
            files.extend(figure.write(out)?);
        }
    }
    md += &format!(
        "\nTotal time of this report: {:.1} s.\n",
        started.elapsed().as_secs_f64()
    );
    let path = out.join("accuracy.md");
    write_text(&path, &md)?;
    files.insert(0, path);
    Ok(AccuracyReport { markdown: md, files })
}

/// Every knob's section, in report order. The time-step, integrator and
/// solver knobs share one scene and one reference.
fn sections(effort: Effort) -> Result<Vec<Section>> {
    let mut sections = vec![grid::grid_cell_size(effort)?, level_set::level_set(effort)?];
    let scene = swing::SwingScene::for_effort(effort);
    let reference = scene.reference()?;
    let steps = time_step::time_step(&scene, &reference)?;
    let explicit = integrator::explicit_vs_implicit(&scene, &reference, &steps.runs)?;
    sections.push(steps.section);
    sections.push(explicit);
    sections.push(solver::solver_choice(&scene, &reference)?);
    #[cfg(feature = "volumetric")]
    {
        sections.push(volumetric::density_target(effort)?);
        sections.push(volumetric::smoothing_crossings(effort)?);
    }
    Ok(sections)
}
