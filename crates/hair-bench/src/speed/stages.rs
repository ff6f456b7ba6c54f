//! The stages of `hair bench speed`, one table each: splatting, the
//! hair-shell SDF, one simulation step by stage, logging and rendering.

use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

use anyhow::Result;
use hair_core::{Groom, TriangleMesh, Vec3};
use hair_grid::{GridGeometry, SparseGrid, splat_density};
use hair_io::log::{FrameLogWriter, LogOptions};
use hair_levelset::{SdfOptions, density_to_sdf, mean_positive_density};
use hair_shade::RenderOptions;

use super::{Subject, THREADS};
use crate::report::{Table, ms, sig};
use crate::step::measure_step_throughput;
use crate::{Effort, best_of, with_threads};

/// The splat cell of a groom: 1/64 of its largest extent.
fn splat_cell(groom: &Groom) -> f32 {
    groom.bounds().extent().max() / 64.0
}

pub(super) fn splatting(subjects: &[Subject], effort: Effort) -> Result<String> {
    let reps = effort.pick(7, 3, 1);
    let mut s = format!(
        "## Splatting\n\n`hair_bench::splat::run_splat_bench` (median of {reps}, clearing included), cell = 1/64 of \
         the groom's largest extent.\n\n"
    );
    for subject in subjects {
        let report =
            crate::splat::run_splat_bench(subject.groom.positions(), splat_cell(&subject.groom), reps)?;
        let _ = write!(s, "### {}\n\n{}\n", subject.name, report.to_markdown());
    }
    Ok(s)
}

pub(super) fn sdf(subjects: &[Subject], effort: Effort) -> Result<String> {
    let reps = effort.pick(3, 2, 1);
    let divisions = effort.pick(96.0, 64.0, 32.0);
    let mut table = Table::new(&[
        "groom",
        "cell (mm)",
        "threads",
        "band voxels",
        "SDF time (ms)",
        "ns / band voxel",
    ]);
    for subject in subjects {
        let cell = subject.groom.bounds().extent().max() / divisions;
        let mut density = SparseGrid::new(GridGeometry::new(Vec3::zeros(), cell)?);
        splat_density(&mut density, subject.groom.positions())?;
        let iso = (0.5 * mean_positive_density(&density)) as f32;
        for threads in THREADS {
            let (t, voxels) = with_threads(threads, || {
                best_of(reps, || {
                    Ok(density_to_sdf(&density, iso, &SdfOptions::default())?.band_voxel_count())
                })
            })??;
            table.row(vec![
                subject.name.into(),
                sig(f64::from(cell) * 1e3),
                threads.to_string(),
                voxels.to_string(),
                ms(t),
                sig(t * 1e9 / voxels.max(1) as f64),
            ]);
        }
    }
    Ok(format!(
        "## Hair-shell SDF\n\n`density_to_sdf` (order 2, band 3 cells, refined init) of the vertex density at iso \
         0.5 x the mean positive density, cell = 1/{divisions} of the largest extent, best of {reps}.\n\n{}\n",
        table.to_markdown()
    ))
}

pub(super) fn simulation(subjects: &[Subject], effort: Effort) -> Result<String> {
    let frames = effort.pick(3, 1, 1);
    let mut table = Table::new(&[
        "groom",
        "solver",
        "threads",
        "steps",
        "M vertex-steps/s",
        "best frame M vertex-steps/s",
        "forces ms/step",
        "assembly ms/step",
        "factorisation ms/step",
        "solve ms/step",
        "collisions ms/step",
        "wall ms/step",
    ]);
    let solvers: Vec<&str> = effort.pick(vec!["banded", "sparse"], vec!["banded"], vec!["banded"]);
    for subject in subjects {
        for solver in &solvers {
            let collider = subject.mesh_path.as_ref().map_or_else(String::new, |p| {
                format!(
                    "[[colliders]]\nkind = \"mesh\"\npath = {:?}\n",
                    p.display().to_string()
                )
            });
            let text = format!(
                "[groom]\npath = \"unused.tfx\"\n[solver]\nsubsteps = {}\nlinear_solver = \"{solver}\"\n{collider}\
                 [[effects]]\nkind = \"gravity\"\n[[effects]]\nkind = \"springs\"\n[[effects]]\nkind = \"drag\"\n\
                 [[effects]]\nkind = \"collisions\"\n",
                subject.substeps
            );
            let scene = hair_sim::Scene::from_toml_str(&text, "<bench speed scene>")?;
            let meshes: Vec<TriangleMesh> = subject.mesh.iter().cloned().collect();
            for threads in THREADS {
                let t = match measure_step_throughput(&scene, &subject.groom, &meshes, threads, frames) {
                    Ok(t) => t,
                    // A blow-up is a result too: say so in the row and go on.
                    Err(e) => {
                        table.row(vec![
                            subject.name.into(),
                            (*solver).into(),
                            threads.to_string(),
                            format!("error: {e}"),
                        ]);
                        continue;
                    }
                };
                let per = |x: f64| ms(x / t.steps.max(1) as f64);
                table.row(vec![
                    subject.name.into(),
                    (*solver).into(),
                    threads.to_string(),
                    t.steps.to_string(),
                    sig(t.vertex_steps_per_s / 1e6),
                    sig(t.best_vertex_steps_per_s / 1e6),
                    per(t.times.forces_s),
                    per(t.times.assembly_s),
                    per(t.times.factorisation_s),
                    per(t.times.solve_s),
                    per(t.times.projection_s),
                    per(t.times.wall_s),
                ]);
            }
        }
    }
    Ok(format!(
        "## One simulation step, by stage\n\n`hair_bench::step::measure_step_throughput`: gravity, springs, drag and \
         collisions with the groom's collider mesh (baked SDF), implicit, one warm-up frame then {frames} frame(s). \
         Stage columns are CPU seconds summed over threads per step (so on 2 threads they can add up to more than \
         the wall time).\n\n{}\n",
        table.to_markdown()
    ))
}

pub(super) fn logging(subjects: &[Subject], out: &Path, effort: Effort) -> Result<String> {
    let frames: u64 = effort.pick(48, 12, 3);
    let mut table = Table::new(&[
        "groom",
        "frames",
        "MB written",
        "write time (ms)",
        "MB/s",
        "ms / frame",
    ]);
    for subject in subjects {
        let path = out.join(format!("speed-{}.mcap", subject.name.to_lowercase()));
        let base = subject.groom.positions();
        // Frames that differ (a small deterministic sway), as a run's do.
        let poses: Vec<Vec<Vec3>> = (0..frames)
            .map(|f| {
                let a = 0.002 * (f as f32 * 0.7).sin();
                base.iter()
                    .enumerate()
                    .map(|(i, p)| p + Vec3::new(a * ((i % 17) as f32 / 17.0), 0.0, a))
                    .collect()
            })
            .collect();
        let velocities = vec![Vec3::zeros(); base.len()];
        let t = Instant::now();
        let mut log = FrameLogWriter::create(&path, &LogOptions::default(), "", &subject.groom)?;
        for (f, pose) in poses.iter().enumerate() {
            log.write_frame(f as u64, f as f64 / 24.0, pose, &velocities)?;
        }
        log.finish()?;
        let secs = t.elapsed().as_secs_f64();
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        // The log is a by-product of the measurement.
        let _ = std::fs::remove_file(&path);
        let mb = bytes as f64 / 1e6;
        table.row(vec![
            subject.name.into(),
            frames.to_string(),
            sig(mb),
            ms(secs),
            sig(mb / secs.max(1e-12)),
            ms(secs / frames as f64),
        ]);
    }
    Ok(format!(
        "## Logging\n\n`hair_io::log::FrameLogWriter` with the default options (uncompressed, one chunk per frame), \
         positions and velocities of every vertex per frame, to the output directory (one thread: the writer \
         is sequential; `hair simulate` runs it on a thread of its own, overlapped with the steps).\n\n{}\n",
        table.to_markdown()
    ))
}

pub(super) fn rendering(subjects: &[Subject], effort: Effort) -> Result<String> {
    let (width, height) = effort.pick((640, 480), (320, 240), (160, 120));
    let mut table = Table::new(&[
        "groom",
        "threads",
        "curves",
        "interpolate (ms)",
        "shadows (ms)",
        "raster (ms)",
        "shading (ms)",
        "render total (ms)",
    ]);
    let options = RenderOptions {
        width,
        height,
        ..RenderOptions::default()
    };
    for subject in subjects {
        // Sintel is dense already: draw its keyhairs; interpolate 4 per keyhair for sparser grooms.
        let per_keyhair = if subject.groom.strand_count() >= 5000 {
            1
        } else {
            4
        };
        for threads in THREADS {
            let (_, r) = crate::render::time_render(
                &subject.groom,
                None,
                subject.mesh.as_ref(),
                per_keyhair,
                &options,
                threads,
            )?;
            table.row(vec![
                subject.name.into(),
                threads.to_string(),
                r.curves.to_string(),
                ms(r.interpolate_s),
                ms(r.render.shadow_s),
                ms(r.render.raster_s),
                ms(r.render.shading_s),
                ms(r.render.total_s),
            ]);
        }
    }
    Ok(format!(
        "## Rendering\n\n`hair_bench::render::time_render`: Kajiya-Kay with deep shadow maps, {width}x{height}, with \
         the collider mesh drawn as the head when present.\n\n{}\n",
        table.to_markdown()
    ))
}
