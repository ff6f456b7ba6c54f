//! Splat throughput (the density of paper eq. 1 and the momentum of the
//! velocity grid, section 5.1), callable from `hair bench speed`, the
//! `splat_report` example and the grid criterion bench.
//!
//! Measures density and density+momentum splats on both backends at 1 and
//! 2 threads, one smoothing pass and the density-target energy and forces
//! (sparse), and the sparse memory when the same points sit in a 10x larger
//! bounding box. Timings are medians over repetitions; on a shared 2-core
//! machine read them as ranges and compare ratios.

use std::time::Instant;

use hair_core::Vec3;

use hair_grid::{
    DenseGrid, Grid, GridError, GridGeometry, SparseGrid, Splatter, VelocityGrid, density_target_energy,
    density_target_forces, splat_density, splat_density_direct,
};

/// A deterministic, strand-ordered, Sintel-like groom: `strands` strands of
/// `per_strand` vertices rooted on the upper part of a 0.1 m sphere and
/// falling outward and down (Sintel is 11,400 x 16 = 182,400 vertices in a
/// box of about 0.22 x 0.28 x 0.26 m).
pub fn shell_cloud(strands: usize, per_strand: usize, seed: u64) -> Vec<Vec3> {
    let mut state = seed ^ 0x9E37_79B9_7F4A_7C15;
    let mut uniform = move || {
        // splitmix64: reproducible without a dependency.
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
    };
    let centre = Vec3::new(0.0, 1.55, 0.0);
    let mut out = Vec::with_capacity(strands * per_strand);
    for _ in 0..strands {
        // Root direction on the sphere above y = -0.3.
        let y = -0.3 + 1.3 * uniform();
        let phi = std::f32::consts::TAU * uniform();
        let r = (1.0 - y * y).max(0.0).sqrt();
        let n = Vec3::new(r * phi.cos(), y, r * phi.sin());
        let mut p = centre + 0.1 * n;
        let length = 0.08 + 0.06 * uniform();
        let seg = length / per_strand.saturating_sub(1).max(1) as f32;
        let mut dir = n;
        for _ in 0..per_strand {
            out.push(p);
            // Bend toward -y (gravity) while keeping off the head.
            dir = (dir + Vec3::new(0.0, -0.35, 0.0)).normalize();
            p += seg * dir;
        }
    }
    out
}

/// One timed configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct SplatBenchRow {
    /// `"splat"`, `"smooth"` (one pass of the filter on density and
    /// momentum) or `"target"` (density-target energy and forces).
    pub op: &'static str,
    /// `"dense"`, `"sparse"`, `"dense-direct"` ([`hair_grid::splat_density_direct`]
    /// on a [`DenseGrid`], 1 thread) or `"flat-direct"`
    /// ([`splat_flat_baseline`], including allocating and zeroing the array).
    pub backend: &'static str,
    /// 1 (density) or 4 (density + momentum).
    pub channels: usize,
    /// Rayon threads.
    pub threads: usize,
    /// Median wall time of one splat, milliseconds.
    pub median_ms: f64,
    /// Points per second at the median.
    pub points_per_s: f64,
}

/// Grid memory for the points as given and inside a 10x larger box.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryRow {
    /// Sparse density grid of the points.
    pub sparse_bytes: usize,
    /// Sparse density grid of the points plus two markers at the corners of
    /// a box 10x larger per axis.
    pub sparse_wide_bytes: usize,
    /// Dense grid of the points' box.
    pub dense_bytes: u64,
    /// Dense grid of the 10x box (computed, not allocated).
    pub dense_wide_bytes: u64,
}

/// Everything [`run_splat_bench`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct SplatBenchReport {
    /// Number of points splatted.
    pub points: usize,
    /// Cell size used.
    pub cell_size: f32,
    /// Active sparse blocks.
    pub active_blocks: usize,
    /// Timed rows.
    pub rows: Vec<SplatBenchRow>,
    /// Memory figures.
    pub memory: MemoryRow,
}

impl SplatBenchReport {
    /// The row of one configuration.
    pub fn row(&self, backend: &str, channels: usize, threads: usize) -> Option<&SplatBenchRow> {
        self.rows
            .iter()
            .find(|r| r.backend == backend && r.channels == channels && r.threads == threads)
    }

    /// Throughput ratio of two rows (`a / b`).
    fn ratio(&self, a: (&str, usize, usize), b: (&str, usize, usize)) -> Option<f64> {
        Some(self.row(a.0, a.1, a.2)?.points_per_s / self.row(b.0, b.1, b.2)?.points_per_s)
    }

    /// A markdown table of the rows, the target ratios and the memory figures.
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "Splat, {} points, cell {} m, {} active blocks\n\n| op | backend | channels | threads | median ms | M points/s |\n|---|---|---|---|---|---|\n",
            self.points, self.cell_size, self.active_blocks
        );
        for r in &self.rows {
            s += &format!(
                "| {} | {} | {} | {} | {:.2} | {:.1} |\n",
                r.op,
                r.backend,
                r.channels,
                r.threads,
                r.median_ms,
                r.points_per_s / 1e6
            );
        }
        s += "\n| ratio | value | target |\n|---|---|---|\n";
        for c in [1, 4] {
            for t in [1, 2] {
                if let Some(x) = self.ratio(("sparse", c, t), ("dense", c, t)) {
                    s += &format!("| sparse / dense, {c} ch, {t} T | {x:.2} | >= 0.7 |\n");
                }
            }
            for b in ["sparse", "dense"] {
                if let Some(x) = self.ratio((b, c, 2), (b, c, 1)) {
                    s += &format!("| 2 T / 1 T, {b}, {c} ch | {x:.2} | >= 1.6 |\n");
                }
            }
        }
        let m = &self.memory;
        s += &format!(
            "| sparse memory, 10x box / own box | {:.3} ({} / {} bytes) | < 1.2 |\n",
            m.sparse_wide_bytes as f64 / m.sparse_bytes as f64,
            m.sparse_wide_bytes,
            m.sparse_bytes
        );
        s += &format!(
            "| dense memory, own box / 10x box | {} / {} bytes | |\n",
            m.dense_bytes, m.dense_wide_bytes
        );
        s
    }
}

fn median_ms(mut samples: Vec<f64>) -> f64 {
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Times clearing the grids and then `splat`, `reps` times (plus one
/// warm-up). Clearing is timed because a simulation pays it every step
/// (both backends now keep cleared blocks and zero them in the splat's
/// parallel gather, so `clear` itself is cheap).
fn time_reps<G: Grid>(
    grids: &mut [G],
    reps: usize,
    mut splat: impl FnMut(&mut [G]) -> Result<(), GridError>,
) -> Result<f64, GridError> {
    let mut samples = Vec::with_capacity(reps);
    for rep in 0..=reps {
        let t = Instant::now();
        grids.iter_mut().for_each(Grid::clear);
        splat(grids)?;
        if rep > 0 {
            samples.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(median_ms(samples))
}

/// The textbook dense splat, as a baseline: one flat C-order `[z][y][x]`
/// array over the points' box, 8 adds per point, one thread. Returns the
/// array's total (so the work cannot be optimised away).
pub fn splat_flat_baseline(geometry: &GridGeometry, points: &[Vec3]) -> Result<f64, GridError> {
    let Some((lo, hi)) = geometry.vertex_bounds(points, 0)? else {
        return Ok(0.0);
    };
    let n: [usize; 3] = std::array::from_fn(|k| (hi[k] - lo[k] + 1) as usize);
    let count = n[0] * n[1] * n[2];
    if count > 1 << 28 {
        return Err(GridError::TooLarge {
            blocks: count.div_ceil(512) as u64,
            bytes: count as u64 * 4,
        });
    }
    let mut data = vec![0f32; count];
    let (sx, sy, sz) = (1, n[0], n[0] * n[1]);
    let offsets = [0, sx, sy, sx + sy, sz, sz + sx, sz + sy, sz + sy + sx];
    for (i, p) in points.iter().enumerate() {
        let c = geometry.try_locate(i, p)?;
        let base = (c.lower[0] - lo[0]) as usize * sx
            + (c.lower[1] - lo[1]) as usize * sy
            + (c.lower[2] - lo[2]) as usize * sz;
        let w = c.weights();
        for k in 0..8 {
            data[base + offsets[k]] += w[k];
        }
    }
    Ok(data.iter().map(|&x| f64::from(x)).sum())
}

/// Times `op` `reps` times (plus one warm-up).
fn time_op(reps: usize, mut op: impl FnMut() -> Result<(), GridError>) -> Result<f64, GridError> {
    let mut samples = Vec::with_capacity(reps);
    for rep in 0..=reps {
        let t = Instant::now();
        op()?;
        if rep > 0 {
            samples.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(median_ms(samples))
}

fn bench_backend<G: Grid>(
    name: &'static str,
    make: impl Fn() -> G,
    points: &[Vec3],
    velocities: &[Vec3],
    reps: usize,
    pools: &[(usize, rayon::ThreadPool)],
    rows: &mut Vec<SplatBenchRow>,
) -> Result<(), GridError> {
    let mut push = |channels, threads, ms| rows.push(row("splat", name, channels, threads, ms, points.len()));
    for (threads, pool) in pools {
        // One splatter per configuration, reused across repetitions as a
        // simulation reuses it across steps.
        let mut splatter = Splatter::new();
        let mut one = [make()];
        let ms = pool.install(|| time_reps(&mut one, reps, |g| splatter.density(&mut g[0], points)))?;
        push(1, *threads, ms);
        let mut four = [make(), make(), make(), make()];
        let ms = pool.install(|| {
            time_reps(&mut four, reps, |g| {
                let (d, m) = g.split_at_mut(1);
                let m: &mut [G; 3] = m.try_into().map_err(|_| GridError::BadVertex([0; 3]))?;
                splatter.momentum(&mut d[0], m, points, velocities)
            })
        })?;
        push(4, *threads, ms);
    }
    Ok(())
}

/// One timed row at `ms` milliseconds for `points` points.
fn row(
    op: &'static str,
    backend: &'static str,
    channels: usize,
    threads: usize,
    ms: f64,
    points: usize,
) -> SplatBenchRow {
    SplatBenchRow {
        op,
        backend,
        channels,
        threads,
        median_ms: ms,
        points_per_s: points as f64 / (ms * 1e-3),
    }
}

/// Pools of 1 and 2 threads (those that can be started).
fn pools() -> Vec<(usize, rayon::ThreadPool)> {
    [1, 2]
        .into_iter()
        .filter_map(|t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .ok()
                .map(|p| (t, p))
        })
        .collect()
}

/// A smooth, strand-coherent velocity per point.
fn velocities(points: &[Vec3]) -> Vec<Vec3> {
    points
        .iter()
        .map(|p| Vec3::new(p.y.sin(), p.z.cos(), 0.5 * p.x))
        .collect()
}

/// Measures splat throughput for `points` at `cell_size` (median of `reps`
/// runs each): density and density+momentum, dense and sparse, on 1 and 2
/// threads, plus the 1-thread direct dense splat and the memory figures.
pub fn run_splat_bench(points: &[Vec3], cell_size: f32, reps: usize) -> Result<SplatBenchReport, GridError> {
    let reps = reps.max(1);
    let geometry = GridGeometry::new(Vec3::zeros(), cell_size)?;
    let velocities = velocities(points);
    let pools = pools();
    let mut rows = Vec::new();
    // Surface an allocation failure once, then build freely.
    let proto = DenseGrid::covering(geometry, points, 1)?;
    let dense = || proto.empty_like();
    bench_backend("dense", dense, points, &velocities, reps, &pools, &mut rows)?;
    let sparse = || SparseGrid::new(geometry);
    bench_backend("sparse", sparse, points, &velocities, reps, &pools, &mut rows)?;
    rows.extend(direct_rows(&geometry, &proto, points, reps)?);
    rows.extend(effect_rows(&geometry, points, &velocities, reps, &pools)?);
    let mut sparse = SparseGrid::new(geometry);
    splat_density(&mut sparse, points)?;
    Ok(SplatBenchReport {
        points: points.len(),
        cell_size,
        active_blocks: sparse.active_block_count(),
        rows,
        memory: memory(&geometry, &sparse, points)?,
    })
}

/// The single-thread baselines: the textbook flat array and the direct
/// dense splat.
fn direct_rows(
    geometry: &GridGeometry,
    proto: &DenseGrid,
    points: &[Vec3],
    reps: usize,
) -> Result<[SplatBenchRow; 2], GridError> {
    let flat = time_op(reps, || splat_flat_baseline(geometry, points).map(|_| ()))?;
    let mut direct = [proto.empty_like()];
    let dense = time_reps(&mut direct, reps, |g| splat_density_direct(&mut g[0], points))?;
    Ok([
        row("splat", "flat-direct", 1, 1, flat, points.len()),
        row("splat", "dense-direct", 1, 1, dense, points.len()),
    ])
}

/// The volumetric effects that consume the grids, on the sparse backend:
/// one smoothing pass of the velocity grid (section 5.1) and the
/// density-target energy and forces (section 5.2) against a shifted copy.
fn effect_rows(
    geometry: &GridGeometry,
    points: &[Vec3],
    velocities: &[Vec3],
    reps: usize,
    pools: &[(usize, rayon::ThreadPool)],
) -> Result<Vec<SplatBenchRow>, GridError> {
    let mut vg = VelocityGrid::new(SparseGrid::new(*geometry));
    vg.splat(points, velocities)?;
    let shifted: Vec<Vec3> = points
        .iter()
        .map(|p| p + Vec3::new(0.003, -0.002, 0.001))
        .collect();
    let mut target = SparseGrid::new(*geometry);
    splat_density(&mut target, &shifted)?;
    let mut rows = Vec::new();
    for (threads, pool) in pools {
        let ms = pool.install(|| time_op(reps, || vg.smoothed(1).map(|_| ())))?;
        rows.push(row("smooth", "sparse", 4, *threads, ms, points.len()));
        let ms = pool.install(|| {
            time_op(reps, || {
                density_target_energy(&vg.density, &target)?;
                density_target_forces(&vg.density, &target, points).map(|_| ())
            })
        })?;
        rows.push(row("target", "sparse", 1, *threads, ms, points.len()));
    }
    Ok(rows)
}

/// Grid memory of `sparse` (the points' density) against the same points
/// plus two markers at the corners of a box 10x larger per axis, and the
/// dense boxes of both.
fn memory(geometry: &GridGeometry, sparse: &SparseGrid, points: &[Vec3]) -> Result<MemoryRow, GridError> {
    let bounds = hair_core::Aabb::from_points(points);
    let ext = bounds.extent();
    let mut wide = points.to_vec();
    wide.push(bounds.min - 4.5 * ext);
    wide.push(bounds.max + 4.5 * ext);
    let mut sparse_wide = SparseGrid::new(*geometry);
    splat_density(&mut sparse_wide, &wide)?;
    let dense_box = |p: &[Vec3]| -> Result<u64, GridError> {
        Ok(geometry
            .vertex_bounds(p, 1)?
            .map_or(0, |(lo, hi)| DenseGrid::bytes_for_box(lo, hi)))
    };
    Ok(MemoryRow {
        sparse_bytes: sparse.memory_bytes(),
        sparse_wide_bytes: sparse_wide.memory_bytes(),
        dense_bytes: dense_box(points)?,
        dense_wide_bytes: dense_box(&wide)?,
    })
}
