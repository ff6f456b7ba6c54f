//! The grid cell size knob: the vertex density the simulation splats
//! (paper eq. 1) against the density of the curves themselves, at the same
//! cell (aliasing) and on the finest grid of the sweep (aliasing plus blur).

use anyhow::Result;
use hair_core::{Groom, GroomParams, Vec3};
use hair_grid::{Grid, GridGeometry, SparseGrid, Splatter};

use super::Section;
use crate::data::{SINTEL_GROOM, data_file};
use crate::plot::{Figure, Series};
use crate::report::{Table, ms, sig};
use crate::{Effort, best_of};

/// The groom of the grid knob: Sintel when the shared data is present (full
/// effort only), otherwise a generated groom; with a description.
fn grid_groom(effort: Effort) -> Result<(Groom, String)> {
    if effort == Effort::Full
        && let Some(path) = data_file(SINTEL_GROOM)
    {
        let groom = hair_io::load_groom(&path)?;
        let text = format!(
            "Sintel ({} strands x {} vertices, {})",
            groom.strand_count(),
            groom.vertex_count() / groom.strand_count().max(1),
            path.display()
        );
        return Ok((groom, text));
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

/// The groom's curves, as the knob needs them: vertices, the longest
/// segment (how finely to resample), the segment count and the origin.
struct Curves {
    groom: Groom,
    max_segment: f32,
    segments: usize,
    origin: Vec3,
}

impl Curves {
    fn new(groom: Groom) -> Self {
        let max_segment = groom
            .strands()
            .flat_map(|s| s.segment_lengths().collect::<Vec<_>>())
            .fold(0.0f32, f32::max);
        Self {
            max_segment,
            segments: groom.vertex_count() - groom.strand_count(),
            origin: groom.bounds().min,
            groom,
        }
    }

    fn points(&self) -> &[Vec3] {
        self.groom.positions()
    }

    /// The curve density at cell `h`: the strands resampled at `per_h`
    /// points per cell or more (within bounds), splatted, and the factor
    /// that scales it to the vertex splat's total.
    fn density(&self, h: f32, per_h: f32, bounds: (usize, usize)) -> Result<(SparseGrid, f64)> {
        let sub = ((self.max_segment / (h / per_h)).ceil() as usize).clamp(bounds.0, bounds.1);
        let mut grid = SparseGrid::new(GridGeometry::new(self.origin, h)?);
        hair_grid::splat_density(&mut grid, &resample(&self.groom, sub))?;
        Ok((grid, self.points().len() as f64 / (sub * self.segments) as f64))
    }
}

/// The finest grid's curve density, per cubic metre: the reference of the
/// "error vs finest" column.
struct FineReference {
    grid: SparseGrid,
    /// Multiplies a node value into density per cubic metre.
    scale: f64,
}

impl FineReference {
    fn new(curves: &Curves, finest: f32) -> Result<Self> {
        let (grid, scale) = curves.density(finest, 4.0, (4, 64))?;
        Ok(Self {
            grid,
            scale: scale / f64::from(finest).powi(3),
        })
    }

    /// Relative L1 error of `coarse` (a vertex splat at cell `h`, sampled
    /// trilinearly, per cubic metre) at this grid's nodes.
    fn error_of(&self, coarse: &SparseGrid, h: f32) -> f64 {
        let geometry = *self.grid.geometry();
        let inv_h3 = 1.0 / f64::from(h).powi(3);
        let (mut diff, mut norm) = (0.0, 0.0);
        for b in self.grid.active_blocks() {
            let Some(values) = self.grid.block(b) else {
                continue;
            };
            for (i, v) in values.iter().enumerate() {
                let p = geometry.vertex_to_world(hair_grid::block_vertex(b, i));
                let c = f64::from(hair_grid::sample(coarse, &p).unwrap_or(0.0)) * inv_h3;
                let r = f64::from(*v) * self.scale;
                diff += (c - r).abs();
                norm += r;
            }
        }
        diff / norm.max(1e-300)
    }
}

/// One cell size of the sweep.
struct CellRow {
    h_mm: f32,
    splat_s: f64,
    aliasing: f64,
    vs_finest: f64,
    active_blocks: usize,
}

/// Splats the vertices at `h_mm` (best of `reps`) and scores the result.
fn measure_cell(curves: &Curves, fine: &FineReference, h_mm: f32, reps: usize) -> Result<CellRow> {
    let h = h_mm * 1e-3;
    let mut grid = SparseGrid::new(GridGeometry::new(curves.origin, h)?);
    let mut splatter = Splatter::new();
    let (splat_s, ()) = best_of(reps, || {
        grid.clear();
        splatter.density(&mut grid, curves.points())?;
        Ok(())
    })?;
    let (curve, scale) = curves.density(h, 8.0, (8, 64))?;
    let (d, n) = l1_difference(&grid, 1.0, &curve, scale);
    Ok(CellRow {
        h_mm,
        splat_s,
        aliasing: d / n.max(1e-300),
        vs_finest: fine.error_of(&grid, h),
        active_blocks: grid.active_block_count(),
    })
}

/// The grid cell size section: table and the error-against-time plot.
pub fn grid_cell_size(effort: Effort) -> Result<Section> {
    let (groom, source) = grid_groom(effort)?;
    let cells_mm: Vec<f32> = effort.pick(
        vec![1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0],
        vec![2.0, 3.0, 4.0, 6.0, 8.0, 16.0],
        vec![4.0, 8.0, 16.0],
    );
    let reps = effort.pick(5, 3, 1);
    let curves = Curves::new(groom);
    let finest = cells_mm.iter().copied().fold(f32::INFINITY, f32::min) * 1e-3;
    let fine = FineReference::new(&curves, finest)?;
    let rows = cells_mm
        .iter()
        .map(|&h| measure_cell(&curves, &fine, h, reps))
        .collect::<Result<Vec<_>>>()?;
    let mut table = Table::new(&[
        "cell h (mm)",
        "aliasing error (same h)",
        "error vs finest curve density",
        "splat time (ms)",
        "M points/s",
        "active blocks",
    ]);
    let points = curves.points().len() as f64;
    for r in &rows {
        table.row(vec![
            sig(f64::from(r.h_mm)),
            sig(r.aliasing),
            sig(r.vs_finest),
            ms(r.splat_s),
            sig(points / r.splat_s / 1e6),
            r.active_blocks.to_string(),
        ]);
    }
    let markdown = format!(
        "## Grid cell size\n\nGroom: {source}. Sparse grid, density splat of the vertices (best of {reps}). \
         *Aliasing error*: relative L1 difference between the vertex splat and the splat, at the same h, of the \
         strands resampled at >= 8 points per h along each segment (the curves' own density). *Error vs finest*: \
         the vertex density at h (per m^3, trilinear) against the curve density on the {} mm grid, summed over \
         that grid's active blocks. Small h aliases (vertices far apart compared with h leave holes); large h \
         blurs.\n\n{}\n",
        sig(f64::from(finest) * 1e3),
        table.to_markdown()
    );
    let series = vec![
        Series::new(
            "aliasing (same h)",
            rows.iter().map(|r| (r.splat_s, r.aliasing)).collect(),
        )
        .labelled(rows.iter().map(|r| format!("{} mm", r.h_mm)).collect()),
        Series::new(
            "vs finest density",
            rows.iter().map(|r| (r.splat_s, r.vs_finest)).collect(),
        ),
    ];
    Ok(Section {
        markdown,
        figures: vec![Figure::new(
            "grid_cell_size",
            "Density error vs splat time",
            "splat time, s",
            "relative L1 error",
            series,
        )],
    })
}
