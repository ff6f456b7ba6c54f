//! `hair bench accuracy`: each accuracy knob over a range, the error it
//! leaves (measured against a reference computed in the same run) next to
//! the time it costs, written to `accuracy.md` with one SVG plot of error
//! against time per knob.
//!
//! Knobs and their error measures:
//!
//! - **grid cell size** `h`: the density the simulation splats (the groom's
//!   vertices, trilinear weights) against (a) the same-`h` splat of the
//!   strands resampled finely along their segments (the density of the
//!   curves themselves; this isolates the aliasing of splatting vertices)
//!   and (b) that curve density on the finest grid of the sweep (aliasing
//!   plus the blur of a coarse cell). Both are relative L1 errors of the
//!   density per cubic metre: `sum |rho - rho_ref| / sum rho_ref`, over the
//!   grid nodes (a) or over the nodes of the reference's active blocks (b).
//! - **level-set order and band width**: `hair_levelset::accuracy_rows`,
//!   the narrow-band SDF against the exact distance of an analytic sphere.
//! - **time step**: final positions of a swinging procedural groom against a
//!   run with many more substeps; observed order `log2(e(n) / e(2n))`.
//! - **implicit versus explicit**: the same scene with symplectic Euler at
//!   more substeps, against the same reference, with blow-ups reported.
//! - **linear solver**: banded versus sparse Cholesky, time per step and the
//!   largest position difference between them.
//! - **density-target schedule** and **velocity smoothing cell** (Figure 4
//!   crossings): see [`super::volumetric`].

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use hair_core::{Groom, GroomParams, Vec3};
use hair_grid::{Grid, GridGeometry, SparseGrid, Splatter};
use hair_levelset::{AccuracyRow, Init, Order, SdfOptions, accuracy_rows, measure_accuracy, report_sphere};
use hair_sim::{Scene, SimError, Simulation, V3};

use super::plot::{Figure, Series};
use super::{Effort, Machine, Table, best_of, create_out_dir, find_data_dir, ms, sig, write_text};

/// What [`run`] wrote.
#[derive(Debug, Clone)]
pub struct AccuracyReport {
    /// The markdown report.
    pub markdown: String,
    /// Files written (report and plots).
    pub files: Vec<std::path::PathBuf>,
}

/// Runs every knob at `effort` and writes `accuracy.md` and the plots into `out`.
pub fn run(out: &Path, effort: Effort) -> Result<AccuracyReport> {
    create_out_dir(out)?;
    let machine = Machine::detect();
    let started = Instant::now();
    let mut md = format!("# Accuracy versus time\n\n{}\n", machine.header(effort));
    md += "Every error below is measured in this run against a reference also computed in this run; \
           times are wall-clock on the global pool (best of the repetitions where stated).\n\n";
    let mut files = Vec::new();
    let mut plot = |stem: &str, title: &str, x: &str, y: &str, series: Labelled| -> Result<()> {
        let figure = Figure {
            guides: series
                .iter()
                .enumerate()
                .filter(|(_, (s, _))| s.label.starts_with("slope"))
                .map(|(i, _)| i)
                .collect(),
            point_labels: series.iter().map(|(_, l)| l.clone()).collect(),
            ..Figure::new(title, x, y, series.into_iter().map(|(s, _)| s).collect())
        };
        files.extend(figure.write(&out.join(stem))?);
        Ok(())
    };

    let (text, series) = grid_cell_size(effort)?;
    md += &text;
    plot(
        "grid_cell_size",
        "Density error vs splat time",
        "splat time, s",
        "relative L1 error",
        series,
    )?;

    let (text, series) = level_set(effort)?;
    md += &text;
    plot(
        "level_set",
        "SDF error vs time (analytic sphere)",
        "SDF build time, s",
        "max |S - exact|, cells",
        series,
    )?;

    let swing = SwingScene::for_effort(effort);
    let reference = swing.reference()?;
    let (text, series, by_step, implicit) = time_step(&swing, &reference)?;
    md += &text;
    plot(
        "time_step",
        "Trajectory error vs time (implicit)",
        "simulation wall time, s",
        "RMS position error, m",
        series,
    )?;
    plot(
        "time_step_order",
        "Trajectory error vs step (implicit)",
        "step h, s",
        "RMS position error, m",
        by_step,
    )?;

    let (text, series) = explicit_vs_implicit(&swing, &reference, &implicit)?;
    md += &text;
    plot(
        "integrator",
        "Implicit vs explicit: error vs time",
        "simulation wall time, s",
        "RMS position error, m",
        series,
    )?;

    let (text, series) = solver_choice(&swing, &reference)?;
    md += &text;
    plot(
        "solver",
        "Banded vs sparse: error vs time",
        "simulation wall time, s",
        "RMS position error, m",
        series,
    )?;

    let (text, series) = super::volumetric::density_target(effort)?;
    let labels = first_column(&text);
    md += &text;
    plot(
        "density_target",
        "Density target: final E vs time",
        "simulation wall time, s",
        "final E / start",
        label_rows(series, &labels, |l| {
            if l.starts_with("single") {
                "1 level".into()
            } else {
                l.split(", ")
                    .nth(1)
                    .unwrap_or(l)
                    .split(" (")
                    .next()
                    .unwrap_or(l)
                    .to_string()
            }
        }),
    )?;

    let (text, series) = super::volumetric::smoothing_crossings(effort)?;
    let labels = first_column(&text);
    md += &text;
    plot(
        "figure4_crossings",
        "Figure 4: lock crossings vs time",
        "simulation wall time, s",
        "crossings (sum over frames)",
        {
            let mut split = split_first(label_rows(series, &labels, |l| match l.parse::<f64>() {
                Ok(mm) => format!("{mm} mm"),
                Err(_) => "no smoothing".into(),
            }));
            if split.len() == 2 {
                split[0].0.label = "smoothing (grid cell)".into();
            }
            split
        },
    )?;

    let _ = writeln!(
        md,
        "\nTotal time of this report: {:.1} s.",
        started.elapsed().as_secs_f64()
    );
    let path = out.join("accuracy.md");
    write_text(&path, &md)?;
    files.insert(0, path);
    Ok(AccuracyReport { markdown: md, files })
}

/// Series with one label per point.
type Labelled = Vec<(Series, Vec<String>)>;

/// The first cells of the body rows of the first markdown table in `md`.
fn first_column(md: &str) -> Vec<String> {
    md.lines()
        .skip_while(|l| !l.starts_with("|---"))
        .skip(1)
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| {
            l.trim_matches('|')
                .split('|')
                .next()
                .map(|c| c.trim().to_string())
        })
        .collect()
}

/// Labels each series' points with the table's row names (shortened by
/// `short`) when there is one row per point; otherwise no labels.
fn label_rows(series: Vec<Series>, rows: &[String], short: impl Fn(&str) -> String) -> Labelled {
    series
        .into_iter()
        .map(|s| {
            let labels = if s.points.len() == rows.len() {
                rows.iter().map(|r| short(r)).collect()
            } else {
                Vec::new()
            };
            (s, labels)
        })
        .collect()
}

/// The first point of a single labelled series as a series of its own,
/// named by its label (the setting without the effect, not a point of the
/// sweep); anything else unchanged.
fn split_first(series: Labelled) -> Labelled {
    match <[(Series, Vec<String>); 1]>::try_from(series) {
        Ok([(s, labels)]) if s.points.len() >= 2 && labels.len() == s.points.len() => {
            let head = (
                Series {
                    label: labels[0].clone(),
                    points: vec![s.points[0]],
                },
                Vec::new(),
            );
            let rest = (
                Series {
                    label: s.label,
                    points: s.points[1..].to_vec(),
                },
                labels[1..].to_vec(),
            );
            vec![rest, head]
        }
        Ok(one) => one.into(),
        Err(many) => many,
    }
}

/// `n=<substeps>` labels of runs.
fn substep_labels<'a>(runs: impl IntoIterator<Item = &'a SimRun>) -> Vec<String> {
    runs.into_iter().map(|r| format!("n={}", r.substeps)).collect()
}

/// The groom of the grid knob: Sintel when the shared data is present (full
/// effort only), otherwise a generated groom; with a description.
fn grid_groom(effort: Effort) -> Result<(Groom, String)> {
    if effort == Effort::Full
        && let Some(dir) = find_data_dir()
    {
        let path = dir
            .join("sintel")
            .join("SintelHairOriginal-sintel_hair.16points.tfx");
        if path.is_file() {
            let groom = hair_io::load_groom(&path)?;
            let text = format!(
                "Sintel ({} strands x {} vertices, {})",
                groom.strand_count(),
                groom.vertex_count() / groom.strand_count().max(1),
                path.display()
            );
            return Ok((groom, text));
        }
    }
    let params = GroomParams {
        strand_count: effort.pick(2000, 400, 100),
        vertices_per_strand: effort.pick(16, 16, 12),
        ..GroomParams::default()
    };
    let groom = hair_core::generate_groom(&params)?;
    let text = format!(
        "generated groom ({} strands x {} vertices, hair_core::generate_groom{})",
        params.strand_count,
        params.vertices_per_strand,
        if effort == Effort::Full {
            "; the shared Sintel data was not found"
        } else {
            ""
        }
    );
    Ok((groom, text))
}

/// The strands resampled at `per_segment` evenly spaced points per segment
/// (segment midpoints of a `per_segment` split), the curve density's samples.
fn resample(groom: &Groom, per_segment: usize) -> Vec<Vec3> {
    let mut out = Vec::new();
    for s in groom.strands() {
        let p = s.positions;
        for w in p.windows(2) {
            for k in 0..per_segment {
                let t = (k as f32 + 0.5) / per_segment as f32;
                out.push(w[0] + t * (w[1] - w[0]));
            }
        }
    }
    out
}

/// Sum of `|a * sa - b * sb|` and of `|b * sb|` over the union of the two
/// grids' active blocks.
fn l1_difference(a: &SparseGrid, sa: f64, b: &SparseGrid, sb: f64) -> (f64, f64) {
    let mut keys = a.active_blocks();
    keys.extend(b.active_blocks());
    keys.sort_unstable_by_key(hair_grid::block_order);
    keys.dedup();
    let (mut diff, mut norm) = (0.0, 0.0);
    for k in keys {
        let (ba, bb) = (a.block(k), b.block(k));
        for i in 0..hair_grid::BLOCK_LEN {
            let va = ba.map_or(0.0, |x| f64::from(x[i])) * sa;
            let vb = bb.map_or(0.0, |x| f64::from(x[i])) * sb;
            diff += (va - vb).abs();
            norm += vb.abs();
        }
    }
    (diff, norm)
}

fn grid_cell_size(effort: Effort) -> Result<(String, Labelled)> {
    let (groom, source) = grid_groom(effort)?;
    let cells_mm: Vec<f32> = effort.pick(
        vec![1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0],
        vec![2.0, 3.0, 4.0, 6.0, 8.0, 16.0],
        vec![4.0, 8.0, 16.0],
    );
    let reps = effort.pick(5, 3, 1);
    let points = groom.positions();
    let max_seg = groom
        .strands()
        .flat_map(|s| s.segment_lengths().collect::<Vec<_>>())
        .fold(0.0f32, f32::max);
    let segments = groom.vertex_count() - groom.strand_count();
    let origin = groom.bounds().min;
    let finest = cells_mm.iter().copied().fold(f32::INFINITY, f32::min) * 1e-3;
    // The curve density on the finest grid, per cubic metre.
    let fine_geometry = GridGeometry::new(origin, finest)?;
    let fine_sub = ((max_seg / (finest / 4.0)).ceil() as usize).clamp(4, 64);
    let mut fine = SparseGrid::new(fine_geometry);
    hair_grid::splat_density(&mut fine, &resample(&groom, fine_sub))?;
    let fine_scale = points.len() as f64 / (fine_sub * segments) as f64 / f64::from(finest).powi(3);

    let mut table = Table::new(&[
        "cell h (mm)",
        "aliasing error (same h)",
        "error vs finest curve density",
        "splat time (ms)",
        "M points/s",
        "active blocks",
    ]);
    let (mut alias, mut total) = (Vec::new(), Vec::new());
    for &h_mm in &cells_mm {
        let h = h_mm * 1e-3;
        let geometry = GridGeometry::new(origin, h)?;
        let mut grid = SparseGrid::new(geometry);
        let mut splatter = Splatter::new();
        let (t, ()) = best_of(reps, || {
            grid.clear();
            splatter.density(&mut grid, points)?;
            Ok(())
        })?;
        let sub = ((max_seg / (h / 8.0)).ceil() as usize).clamp(8, 64);
        let mut curve = SparseGrid::new(geometry);
        hair_grid::splat_density(&mut curve, &resample(&groom, sub))?;
        let (d, n) = l1_difference(&grid, 1.0, &curve, points.len() as f64 / (sub * segments) as f64);
        let aliasing = d / n.max(1e-300);
        // Coarse density (per m^3) sampled at the fine reference's nodes.
        let inv_h3 = 1.0 / f64::from(h).powi(3);
        let (mut diff, mut norm) = (0.0, 0.0);
        for b in fine.active_blocks() {
            let Some(values) = fine.block(b) else { continue };
            for (i, v) in values.iter().enumerate() {
                let p = fine_geometry.vertex_to_world(hair_grid::block_vertex(b, i));
                let coarse = f64::from(hair_grid::sample(&grid, &p).unwrap_or(0.0)) * inv_h3;
                let r = f64::from(*v) * fine_scale;
                diff += (coarse - r).abs();
                norm += r;
            }
        }
        let vs_fine = diff / norm.max(1e-300);
        table.row(vec![
            sig(f64::from(h_mm)),
            sig(aliasing),
            sig(vs_fine),
            ms(t),
            sig(points.len() as f64 / t / 1e6),
            grid.active_block_count().to_string(),
        ]);
        alias.push((t, aliasing));
        total.push((t, vs_fine));
    }
    let text = format!(
        "## Grid cell size\n\nGroom: {source}. Sparse grid, density splat of the vertices (best of {reps}). \
         *Aliasing error*: relative L1 difference between the vertex splat and the splat, at the same h, of the \
         strands resampled at >= 8 points per h along each segment (the curves' own density). *Error vs finest*: \
         the vertex density at h (per m^3, trilinear) against the curve density on the {} mm grid, summed over \
         that grid's active blocks. Small h aliases (vertices far apart compared with h leave holes); large h \
         blurs.\n\n{}\n",
        sig(f64::from(finest) * 1e3),
        table.to_markdown()
    );
    Ok((
        text,
        vec![
            (
                Series {
                    label: "aliasing (same h)".into(),
                    points: alias,
                },
                cells_mm.iter().map(|h| format!("{h} mm")).collect(),
            ),
            (
                Series {
                    label: "vs finest density".into(),
                    points: total,
                },
                Vec::new(),
            ),
        ],
    ))
}

fn level_set(effort: Effort) -> Result<(String, Labelled)> {
    let rows: Vec<AccuracyRow> = if effort == Effort::Smoke {
        let (shape, n, cell) = report_sphere();
        [Order::First, Order::Second]
            .into_iter()
            .map(|order| {
                measure_accuracy(
                    &shape,
                    n,
                    cell,
                    &SdfOptions {
                        band_cells: 3,
                        order,
                        init: Init::Refined,
                    },
                )
            })
            .collect::<Result<_, _>>()?
    } else {
        accuracy_rows()?
    };
    let mut table = Table::new(&[
        "setting",
        "max error (cells)",
        "mean error (cells)",
        "eikonal failures %",
        "band voxels",
        "time (ms)",
        "ns / band voxel",
    ]);
    let (mut first, mut second) = (Vec::new(), Vec::new());
    let (mut first_bands, mut second_bands) = (Vec::new(), Vec::new());
    for r in &rows {
        table.row(vec![
            r.setting.clone(),
            sig(r.max_error_cells),
            sig(r.mean_error_cells),
            sig(r.eikonal_failure_percent),
            r.band_voxels.to_string(),
            ms(r.seconds),
            sig(r.seconds * 1e9 / r.band_voxels.max(1) as f64),
        ]);
        if r.init == Init::Refined {
            let band = r
                .setting
                .split(", ")
                .find(|p| p.starts_with("K="))
                .map_or_else(String::new, |k| format!("band {}", &k[2..]));
            match r.order {
                Order::First => {
                    first.push((r.seconds, r.max_error_cells));
                    first_bands.push(band);
                }
                Order::Second => {
                    second.push((r.seconds, r.max_error_cells));
                    second_bands.push(band);
                }
            }
        }
    }
    let text = format!(
        "## Level-set order and band width\n\n`hair_levelset::accuracy_rows` on its analytic sphere (radius 20.3 cells, \
         64^3 grid): the narrow-band SDF against the exact distance over every band voxel (best of 3 builds).\n\n{}\n",
        table.to_markdown()
    );
    Ok((
        text,
        vec![
            (
                Series {
                    label: "order 1, refined init".into(),
                    points: first,
                },
                first_bands,
            ),
            (
                Series {
                    label: "order 2, refined init".into(),
                    points: second,
                },
                second_bands,
            ),
        ],
    ))
}

/// The scene of the time-step knobs: a generated groom whose head swings
/// 6 cm sideways and back, under gravity, springs and drag (no collider, so
/// the trajectory is smooth and convergence is visible).
struct SwingScene {
    strands: usize,
    vertices: usize,
    frames: u64,
    /// Substeps of the finer of the two reference runs (the other has half).
    reference_substeps: u32,
    implicit_substeps: Vec<u32>,
    explicit_substeps: Vec<u32>,
}

/// How the swing scene's time is cut: frames of `1 / (24 frames_per_24th)`
/// s, each of `substeps` steps (the step is `1 / (24 frames_per_24th
/// substeps)` s).
#[derive(Debug, Clone, Copy)]
struct Split {
    frames_per_24th: u32,
    substeps: u32,
}

/// One run of the swing scene.
#[derive(Debug, Clone)]
struct SimRun {
    /// Steps per 1/24 s.
    substeps: u32,
    positions: Vec<V3>,
    wall_s: f64,
    steps: u64,
    vertices: usize,
    /// The error that stopped the run (a blow-up), if any.
    outcome: Option<String>,
}

impl SwingScene {
    fn for_effort(effort: Effort) -> Self {
        Self {
            strands: effort.pick(100, 20, 10),
            vertices: effort.pick(16, 16, 10),
            frames: effort.pick(12, 6, 6),
            reference_substeps: effort.pick(4096, 1024, 128),
            implicit_substeps: effort.pick(
                (0..=9).map(|k| 1 << k).collect(),
                (0..=8).map(|k| 1 << k).collect(),
                vec![2, 4, 8],
            ),
            // Doubling from 8 until the first stable one.
            explicit_substeps: effort.pick(
                (3..=17).map(|k| 1 << k).collect(),
                (3..=14).map(|k| 1 << k).collect(),
                vec![8, 32, 128],
            ),
        }
    }

    fn toml(&self, split: Split, integrator: &str, linear_solver: &str) -> String {
        format!(
            r#"frames = {frames}
[groom.generator]
seed = 3
strand_count = {strands}
vertices_per_strand = {vertices}
[solver]
dt_s = {dt:?}
substeps = {substeps}
integrator = "{integrator}"
linear_solver = "{linear_solver}"
[[effects]]
kind = "gravity"
[[effects]]
kind = "springs"
[[effects]]
kind = "drag"
[[head.keyframes]]
time_s = 0.0
[[head.keyframes]]
time_s = 0.25
translation = [0.06, 0.0, 0.0]
[[head.keyframes]]
time_s = 0.5
"#,
            frames = self.frames * u64::from(split.frames_per_24th),
            dt = 1.0 / 24.0 / f64::from(split.frames_per_24th),
            substeps = split.substeps,
            strands = self.strands,
            vertices = self.vertices,
        )
    }

    fn run(&self, substeps: u32, integrator: &str, linear_solver: &str) -> Result<SimRun> {
        self.run_split(
            Split {
                frames_per_24th: 1,
                substeps,
            },
            integrator,
            linear_solver,
        )
    }

    /// One run with the frame and step split of `split` (same end time).
    fn run_split(&self, split: Split, integrator: &str, linear_solver: &str) -> Result<SimRun> {
        let scene = Scene::from_toml_str(
            &self.toml(split, integrator, linear_solver),
            "<bench swing scene>",
        )?;
        let groom = scene
            .generate_groom()
            .context("the swing scene has no generator")??;
        let mut sim = Simulation::new(&scene, &groom, &[])?;
        let (mut steps, mut outcome) = (0u64, None);
        let clock = Instant::now();
        for _ in 0..self.frames * u64::from(split.frames_per_24th) {
            match sim.step_frame() {
                Ok(s) => steps += u64::from(s.steps),
                Err(e @ SimError::BlowUp { .. }) => {
                    outcome = Some(e.to_string());
                    break;
                }
                Err(e) => return Err(e.into()),
            }
        }
        let wall_s = clock.elapsed().as_secs_f64();
        Ok(SimRun {
            substeps: split.substeps * split.frames_per_24th,
            positions: sim.positions_f64().to_vec(),
            wall_s,
            steps,
            vertices: groom.vertex_count(),
            outcome,
        })
    }

    /// The reference: Richardson extrapolation `2 x(N) - x(N/2)` of two
    /// fine runs (backward Euler is first order, so this cancels the
    /// reference's own O(h) error), with the RMS gap between the two runs.
    fn reference(&self) -> Result<Reference> {
        let n = self.reference_substeps;
        let fine = self.run(n, "implicit", "banded")?;
        let half = self.run(n / 2, "implicit", "banded")?;
        for r in [&fine, &half] {
            if let Some(e) = &r.outcome {
                anyhow::bail!("the reference run ({} substeps) failed: {e}", r.substeps);
            }
        }
        let (gap, _) = position_error(&fine.positions, &half.positions);
        let positions = fine
            .positions
            .iter()
            .zip(&half.positions)
            .map(|(a, b)| 2.0 * a - b)
            .collect();
        Ok(Reference {
            wall_s: fine.wall_s + half.wall_s,
            positions,
            gap_m: gap,
        })
    }

    fn describe(&self) -> String {
        format!(
            "a generated groom of {} strands x {} vertices whose head swings 6 cm sideways and back over 0.5 s \
             (gravity, springs, drag, no collider), {} frames of 1/24 s (positions compared at t = {} s)",
            self.strands,
            self.vertices,
            self.frames,
            sig(self.frames as f64 / 24.0)
        )
    }
}

/// The extrapolated reference of the time-step knobs.
#[derive(Debug, Clone)]
struct Reference {
    positions: Vec<V3>,
    /// Wall time of both runs, seconds.
    wall_s: f64,
    /// RMS distance between the two runs (about the finer run's own error), metres.
    gap_m: f64,
}

/// Wall microseconds per completed step (`-` when no frame completed).
fn us_per_step(run: &SimRun) -> String {
    if run.steps == 0 {
        "-".into()
    } else {
        sig(run.wall_s * 1e6 / run.steps as f64)
    }
}

/// RMS and largest distance between two position sets, metres.
fn position_error(a: &[V3], b: &[V3]) -> (f64, f64) {
    let (mut sum, mut max) = (0.0, 0.0f64);
    for (p, q) in a.iter().zip(b) {
        let d = (p - q).norm();
        sum += d * d;
        max = max.max(d);
    }
    ((sum / a.len().max(1) as f64).sqrt(), max)
}

/// Runs with their RMS error against the reference, metres.
type ScoredRuns = Vec<(SimRun, f64)>;

/// `log2(e(coarse) / e(fine))` per halving of the step, over runs `i < j`
/// whose substeps differ by a power of two.
fn observed_order(coarse: &(SimRun, f64), fine: &(SimRun, f64)) -> Option<f64> {
    let ratio = f64::from(fine.0.substeps) / f64::from(coarse.0.substeps);
    (coarse.0.outcome.is_none() && fine.0.outcome.is_none() && ratio > 1.0 && fine.1 > 0.0)
        .then(|| (coarse.1 / fine.1).log2() / ratio.log2())
}

/// Time-step table and plots: error against wall time and against the
/// step, and the scored runs (for the explicit comparison).
fn time_step(swing: &SwingScene, reference: &Reference) -> Result<(String, Labelled, Labelled, ScoredRuns)> {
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
    let mut runs: Vec<(SimRun, f64)> = Vec::new();
    for &n in &swing.implicit_substeps {
        let run = swing.run(n, "implicit", "banded")?;
        let (rms, _) = position_error(&run.positions, &reference.positions);
        runs.push((run, rms));
    }
    let doubled = |i: usize, j: usize| runs[j].0.substeps == 2 * runs[i].0.substeps;
    for (i, (run, rms)) in runs.iter().enumerate() {
        let (_, max) = position_error(&run.positions, &reference.positions);
        // log2(e(n/2) / e(n)) against the reference.
        let order = (i >= 1 && doubled(i - 1, i))
            .then(|| observed_order(&runs[i - 1], &runs[i]))
            .flatten();
        // log2(|x(n/2) - x(n)| / |x(n) - x(2n)|): needs no reference.
        let successive =
            (i >= 1 && i + 1 < runs.len() && doubled(i - 1, i) && doubled(i, i + 1)).then(|| {
                let a = position_error(&runs[i - 1].0.positions, &run.positions).0;
                let b = position_error(&run.positions, &runs[i + 1].0.positions).0;
                (a / b).log2()
            });
        let blown = run.outcome.is_some();
        table.row(vec![
            run.substeps.to_string(),
            sig(1e3 / 24.0 / f64::from(run.substeps)),
            if blown { "blew up".into() } else { sig(rms * 1e3) },
            if blown { String::new() } else { sig(max * 1e3) },
            order.map_or(String::new(), sig),
            successive.map_or(String::new(), sig),
            ms(run.wall_s),
            us_per_step(run),
        ]);
    }
    // The asymptotic order: over the finest 4x range of steps.
    let k = runs.len();
    let fine_order = (k >= 3 && doubled(k - 3, k - 2) && doubled(k - 2, k - 1))
        .then(|| observed_order(&runs[k - 3], &runs[k - 1]))
        .flatten();
    // The same order without a reference: successive differences of the
    // three finest runs.
    let fine_successive = (k >= 3 && doubled(k - 3, k - 2) && doubled(k - 2, k - 1)).then(|| {
        let a = position_error(&runs[k - 3].0.positions, &runs[k - 2].0.positions).0;
        let b = position_error(&runs[k - 2].0.positions, &runs[k - 1].0.positions).0;
        (a / b).log2()
    });
    let coarse = runs.first().map_or(f64::NAN, |(_, e)| *e);
    // The same step cut into frames and substeps differently.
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
        let run = swing.run_split(
            Split {
                frames_per_24th: per,
                substeps: mid / per,
            },
            "implicit",
            "banded",
        )?;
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
    let ok: Vec<&(SimRun, f64)> = runs.iter().filter(|(r, _)| r.outcome.is_none()).collect();
    let labels = substep_labels(ok.iter().map(|(r, _)| r));
    let series = vec![(
        Series {
            label: "implicit (banded)".into(),
            points: ok.iter().map(|(r, e)| (r.wall_s, *e)).collect(),
        },
        labels.clone(),
    )];
    let step_s = |r: &SimRun| 1.0 / 24.0 / f64::from(r.substeps);
    let mut by_step = vec![(
        Series {
            label: "measured (n substeps)".into(),
            points: ok.iter().map(|(r, e)| (step_s(r), *e)).collect(),
        },
        labels,
    )];
    if let Some((r, e)) = ok.last() {
        // A first-order guide through the finest run, over a 16x range.
        let h = step_s(r);
        by_step.push((
            Series {
                label: "slope 1 (first order)".into(),
                points: vec![(h, *e), (16.0 * h, 16.0 * e)],
            },
            Vec::new(),
        ));
    }
    let text = format!(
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
        fine_order.map_or("not measured".to_string(), sig),
        fine_successive.map_or("not measured".to_string(), sig),
        table.to_markdown(),
        splits.to_markdown(),
        n = swing.reference_substeps,
        half = swing.reference_substeps / 2,
    );
    Ok((text, series, by_step, runs))
}

fn explicit_vs_implicit(
    swing: &SwingScene,
    reference: &Reference,
    implicit: &[(SimRun, f64)],
) -> Result<(String, Labelled)> {
    let mut table = Table::new(&[
        "substeps",
        "RMS error (mm)",
        "wall time (ms)",
        "us / step",
        "outcome",
    ]);
    let mut explicit: Vec<(SimRun, f64)> = Vec::new();
    for &n in &swing.explicit_substeps {
        let run = swing.run(n, "explicit", "banded")?;
        let (rms, _) = position_error(&run.positions, &reference.positions);
        table.row(vec![
            n.to_string(),
            if run.outcome.is_some() {
                "-".into()
            } else {
                sig(rms * 1e3)
            },
            ms(run.wall_s),
            us_per_step(&run),
            run.outcome.clone().unwrap_or_else(|| "ok".into()),
        ]);
        let stable = run.outcome.is_none();
        explicit.push((run, rms));
        if stable {
            break;
        }
    }
    // Equal cost: for each stable explicit run, the implicit run whose wall
    // time is nearest (in ratio), and the implicit run of nearest error.
    let mut pairs = Table::new(&[
        "explicit substeps",
        "explicit time (ms)",
        "explicit RMS (mm)",
        "implicit substeps (nearest time)",
        "implicit time (ms)",
        "implicit RMS (mm)",
        "explicit / implicit time",
    ]);
    let stable_implicit: Vec<&(SimRun, f64)> = implicit.iter().filter(|(r, _)| r.outcome.is_none()).collect();
    for (exp, exp_rms) in explicit.iter().filter(|(r, _)| r.outcome.is_none()) {
        let ratio = |r: &SimRun| (r.wall_s.max(1e-9) / exp.wall_s.max(1e-9)).ln().abs();
        if let Some((imp, imp_rms)) = stable_implicit
            .iter()
            .copied()
            .min_by(|a, b| ratio(&a.0).total_cmp(&ratio(&b.0)))
        {
            pairs.row(vec![
                exp.substeps.to_string(),
                ms(exp.wall_s),
                sig(exp_rms * 1e3),
                imp.substeps.to_string(),
                ms(imp.wall_s),
                sig(imp_rms * 1e3),
                sig(exp.wall_s / imp.wall_s.max(1e-12)),
            ]);
        }
    }
    let blown: Vec<String> = explicit
        .iter()
        .filter(|(r, _)| r.outcome.is_some())
        .map(|(r, _)| r.substeps.to_string())
        .collect();
    let first_stable = explicit
        .iter()
        .find(|(r, _)| r.outcome.is_none())
        .map(|(r, _)| r.substeps);
    let verdict = match first_stable {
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
    };
    let text = format!(
        "## Implicit versus explicit at equal cost\n\nSame scene and reference as above; explicit is symplectic \
         Euler (forces only, no solve), so its steps are cheaper but must be far smaller: the stiff stretch \
         springs of light hair vertices bound its step. Substeps double from {} and stop at the first stable \
         one. Blew up (hair_sim's BlowUp check) at substeps: {}. {verdict} Explicit errors \
         below the reference's own error (see above) are not resolved.\n\n{}\n{}\n",
        swing.explicit_substeps.first().copied().unwrap_or(0),
        if blown.is_empty() {
            "none".to_string()
        } else {
            blown.join(", ")
        },
        table.to_markdown(),
        if pairs.is_empty() {
            String::new()
        } else {
            pairs.to_markdown()
        }
    );
    let ok = |label: &str, runs: &[(SimRun, f64)]| {
        let runs: Vec<&(SimRun, f64)> = runs.iter().filter(|(r, _)| r.outcome.is_none()).collect();
        (
            Series {
                label: label.into(),
                points: runs.iter().map(|(r, e)| (r.wall_s, *e)).collect(),
            },
            substep_labels(runs.iter().map(|(r, _)| r)),
        )
    };
    Ok((
        text,
        vec![
            ok("implicit (banded)", implicit),
            ok("explicit", explicit.as_slice()),
        ],
    ))
}

fn solver_choice(swing: &SwingScene, reference: &Reference) -> Result<(String, Labelled)> {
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
        for (name, run) in [("banded", &banded), ("sparse", &sparse)] {
            let (rms, _) = position_error(&run.positions, &reference.positions);
            table.row(vec![
                n.to_string(),
                name.to_string(),
                us_per_step(run),
                sig(run.steps as f64 * run.vertices as f64 / run.wall_s.max(1e-12)),
                sig(rms * 1e3),
                sig(gap),
            ]);
            let pts = if name == "banded" {
                &mut banded_pts
            } else {
                &mut sparse_pts
            };
            pts.push((run.wall_s, rms));
        }
    }
    let text = format!(
        "## Linear solver: banded versus sparse\n\nSame scene; per-strand banded Cholesky against one faer sparse \
         Cholesky of the whole system (symbolic factorisation once). Both solve the same linear systems, so the \
         difference between them is round-off; the cost is what differs.\n\n{}\n",
        table.to_markdown()
    );
    Ok((
        text,
        vec![
            (
                Series {
                    label: "banded".into(),
                    points: banded_pts,
                },
                substeps.iter().map(|n| format!("n={n}")).collect(),
            ),
            (
                Series {
                    label: "sparse (faer)".into(),
                    points: sparse_pts,
                },
                Vec::new(),
            ),
        ],
    ))
}
