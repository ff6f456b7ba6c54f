//! The step's grids (splats, smoothing, sampling, target gradients): the
//! `volumetric` feature.

use std::time::Instant;

use hair_core::{Aabb, Vec3};
use hair_grid::{
    BlockReader, Grid, GridError, GridGeometry, SparseGrid, Splatter, VelocityGrid, collect_located,
    density_target_energy, filter_121_into, interpolate, target_force_at,
};
use rayon::prelude::*;

use super::{
    GridCounters, GridStep, REFINE_PATIENCE, REFINE_TOLERANCE, TargetCell, TargetSchedule, VolumeFields,
    VolumeUse,
};
use crate::SimError;
use crate::transform::V3;

/// Particles per parallel work item of the reductions (fixed, for determinism).
const CHUNK: usize = 4096;

#[derive(Debug, Clone, Copy, PartialEq)]
struct TargetConfig {
    cell_size_m: f64,
    levels: usize,
    coarse_to_fine: bool,
}

impl TargetConfig {
    fn last(&self) -> usize {
        self.levels - 1
    }

    fn cell(&self, level: usize) -> f64 {
        self.cell_size_m * f64::powi(2.0, (self.last() - level.min(self.last())) as i32)
    }

    fn start(&self) -> TargetSchedule {
        TargetSchedule {
            level: if self.coarse_to_fine { 0 } else { self.last() },
            best_energy: f64::INFINITY,
            stalled_steps: 0,
        }
    }
}

/// The stepper's grids and their scratch memory.
#[derive(Debug)]
pub(crate) struct Volume {
    smoothing: Option<(f64, usize)>,
    target: Option<TargetConfig>,
    schedule: TargetSchedule,
    target_points: Option<Vec<Vec3>>,
    target_grids: Vec<Option<SparseGrid>>,
    splatter: Splatter,
    velocity: VelocityGrid<SparseGrid>,
    smooth: VelocityGrid<SparseGrid>,
    scratch: VelocityGrid<SparseGrid>,
    density: SparseGrid,
    x32: Vec<Vec3>,
    v32: Vec<Vec3>,
    /// (block key, particle) pairs of the last step's smoothing grid, kept
    /// to be re-sorted (see [`visit_order`]).
    sample_order: Vec<(u64, u32)>,
    /// The same for the density target's grid when its cell is not the smoothing's.
    target_order: Vec<(u64, u32)>,
    fields: VolumeFields,
    counters: GridCounters,
}

fn geometry(cell_m: f64) -> Result<GridGeometry, SimError> {
    GridGeometry::new(Vec3::zeros(), cell_m as f32).map_err(|e| grid_error("grid", e))
}

fn grid_error(effect: &'static str, e: GridError) -> SimError {
    SimError::Grid {
        effect,
        reason: e.to_string(),
    }
}

/// Refuses, before anything is splatted, points whose box would not fit a
/// grid of `cell_m` grown by `margin_cells` (hair-grid's bound on the box of
/// a grid, the one `hair grid` applies): a groom in centimetres with cells
/// in metres would otherwise take gigabytes and minutes before failing.
fn check_fits(points: &[Vec3], cell_m: f64, margin_cells: f64, effect: &'static str) -> Result<(), SimError> {
    let b = points
        .par_chunks(CHUNK)
        .map(Aabb::from_points)
        .reduce(Aabb::empty, |a, b| a.union(&b));
    if b.is_empty() {
        return Ok(());
    }
    geometry(cell_m)?
        .check_box(b.min, b.max, margin_cells)
        .map_err(|e| grid_error(effect, e))
}

fn positive_cell(v: f64, key: &str) -> Result<(), SimError> {
    if v.is_finite() && v > 0.0 && (v as f32) > 0.0 {
        Ok(())
    } else {
        Err(SimError::Parameter {
            key: key.into(),
            reason: format!("must be finite and > 0, got {v}"),
        })
    }
}

impl Volume {
    /// The grids the effects' uses call for; `None` when no effect uses a grid.
    pub(crate) fn new(uses: &[VolumeUse]) -> Result<Option<Self>, SimError> {
        let mut smoothing = None;
        let mut target = None;
        for u in uses {
            match *u {
                VolumeUse::Smoothing { cell_size_m, passes } => {
                    positive_cell(cell_size_m, "smoothing.cell_size_m")?;
                    if smoothing.replace((cell_size_m, passes)).is_some() {
                        return Err(SimError::Parameter {
                            key: "effects".into(),
                            reason: "at most one `smoothing` effect".into(),
                        });
                    }
                }
                VolumeUse::DensityTarget {
                    cell_size_m,
                    levels,
                    coarse_to_fine,
                } => {
                    positive_cell(cell_size_m, "density_target.cell_size_m")?;
                    if !(1..=16).contains(&levels) {
                        return Err(SimError::Parameter {
                            key: "density_target.levels".into(),
                            reason: format!("must be in 1..=16, got {levels}"),
                        });
                    }
                    let config = TargetConfig {
                        cell_size_m,
                        levels: if coarse_to_fine { levels } else { 1 },
                        coarse_to_fine,
                    };
                    if target.replace(config).is_some() {
                        return Err(SimError::Parameter {
                            key: "effects".into(),
                            reason: "at most one `density_target` effect".into(),
                        });
                    }
                }
            }
        }
        if smoothing.is_none() && target.is_none() {
            return Ok(None);
        }
        let any_cell = smoothing
            .map(|s| s.0)
            .or(target.map(|t| t.cell_size_m))
            .unwrap_or(1.0);
        let g = geometry(any_cell)?;
        let levels = target.map_or(0, |t| t.levels);
        Ok(Some(Self {
            smoothing,
            target,
            schedule: target.map_or(
                TargetSchedule {
                    level: 0,
                    best_energy: f64::INFINITY,
                    stalled_steps: 0,
                },
                |t| t.start(),
            ),
            target_points: None,
            target_grids: vec![None; levels],
            splatter: Splatter::new(),
            velocity: VelocityGrid::new(SparseGrid::new(g)),
            smooth: VelocityGrid::new(SparseGrid::new(g)),
            scratch: VelocityGrid::new(SparseGrid::new(g)),
            density: SparseGrid::new(g),
            x32: Vec::new(),
            v32: Vec::new(),
            sample_order: Vec::new(),
            target_order: Vec::new(),
            fields: VolumeFields {
                smoothing_guard: 1.0,
                ..VolumeFields::default()
            },
            counters: GridCounters::default(),
        }))
    }

    pub(crate) fn fields(&self) -> &VolumeFields {
        &self.fields
    }

    pub(crate) fn counters(&self) -> GridCounters {
        self.counters
    }

    pub(crate) fn has_target(&self) -> bool {
        self.target.is_some()
    }

    pub(crate) fn schedule(&self) -> Option<TargetSchedule> {
        self.target.map(|_| self.schedule)
    }

    pub(crate) fn set_schedule(&mut self, s: Option<TargetSchedule>) {
        if let (Some(t), Some(s)) = (self.target, s) {
            self.schedule = TargetSchedule {
                level: s.level.min(t.last()),
                ..s
            };
        }
    }

    /// Cell size of the current target grid.
    pub(crate) fn target_cell_m(&self) -> Option<f64> {
        self.target.map(|t| t.cell(self.schedule.level))
    }

    /// Sets the target point set (world, metres); drops cached target grids.
    /// Refuses positions `x` whose box no grid of the effects could span
    /// (checked again at every splat, since the hair moves).
    pub(crate) fn check_fits(&mut self, x: &[V3]) -> Result<(), SimError> {
        self.mirror(x, None);
        if let Some((cell, passes)) = self.smoothing {
            check_fits(&self.x32, cell, passes as f64 + 2.0, "smoothing")?;
        }
        if let Some(cfg) = self.target {
            check_fits(&self.x32, cfg.cell(cfg.last()), 2.0, "density_target")?;
        }
        Ok(())
    }

    pub(crate) fn set_target(&mut self, points: &[Vec3]) -> Result<(), SimError> {
        if self.target.is_none() {
            return Err(SimError::Parameter {
                key: "effects".into(),
                reason: "the scene lists no `density_target` effect".into(),
            });
        }
        if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(SimError::Parameter {
                key: "density_target.source".into(),
                reason: format!("target point {i} is not finite: {:?}", points[i]),
            });
        }
        if let Some(cfg) = self.target {
            check_fits(points, cfg.cell(cfg.last()), 2.0, "density_target")?;
        }
        self.target_points = Some(points.to_vec());
        self.target_grids.iter_mut().for_each(|g| *g = None);
        Ok(())
    }

    fn mirror(&mut self, x: &[V3], v: Option<&[V3]>) {
        self.x32.resize(x.len(), Vec3::zeros());
        self.x32
            .par_iter_mut()
            .zip(x.par_iter())
            .for_each(|(o, p)| *o = p.cast());
        if let Some(v) = v {
            self.v32.resize(v.len(), Vec3::zeros());
            self.v32
                .par_iter_mut()
                .zip(v.par_iter())
                .for_each(|(o, p)| *o = p.cast());
        }
    }

    /// Builds the step's grids at the start-of-step state and fills the fields.
    pub(crate) fn prepare(&mut self, x: &[V3], v: &[V3], mass: &[f64]) -> Result<GridStep, SimError> {
        let t0 = Instant::now();
        let mut lap = Lap::start();
        let mut out = GridStep::default();
        if self.target.is_some() && self.target_points.is_none() {
            return Err(missing_target());
        }
        self.mirror(x, self.smoothing.map(|_| v));
        lap.to(&mut out.parts.prepare_s);
        let mut shared_cell = None;
        if let Some((cell, passes)) = self.smoothing {
            // The filter spreads the splat by one cell per pass.
            check_fits(&self.x32, cell, passes as f64 + 2.0, "smoothing")?;
            let g = geometry(cell)?;
            if *self.velocity.density.geometry() != g {
                self.velocity = VelocityGrid::new(SparseGrid::new(g));
                self.smooth = VelocityGrid::new(SparseGrid::new(g));
                self.scratch = VelocityGrid::new(SparseGrid::new(g));
            }
            lap.to(&mut out.parts.prepare_s);
            self.velocity
                .splat_with(&mut self.splatter, &self.x32, &self.v32)
                .map_err(|e| grid_error("smoothing", e))?;
            self.counters.density_splats += 1;
            self.counters.momentum_splats += 1;
            out.density = true;
            out.velocity = true;
            shared_cell = Some(cell as f32);
            lap.to(&mut out.parts.splat_s);
            smooth_into(&self.velocity, passes, &mut self.smooth, &mut self.scratch)
                .map_err(|e| grid_error("smoothing", e))?;
            lap.to(&mut out.parts.smoothing_s);
            let smooth = if passes == 0 { &self.velocity } else { &self.smooth };
            let order = visit_order(&self.velocity.density, 4, &self.x32, &mut self.sample_order);
            let sampled = sample_velocities(smooth, &self.x32, v, order);
            let (targets, guard) = momentum_conserving_targets(sampled, v, mass);
            self.fields.smoothing_target = targets;
            self.fields.smoothing_guard = guard;
            lap.to(&mut out.parts.sampling_s);
        }
        if let Some(cfg) = self.target {
            let level = self.schedule.level;
            let cell = cfg.cell(level);
            let g = geometry(cell)?;
            let Some(points) = self.target_points.as_deref() else {
                return Err(missing_target());
            };
            check_fits(&self.x32, cell, 2.0, "density_target")?;
            lap.to(&mut out.parts.prepare_s);
            if self.target_grids[level].is_none() {
                check_fits(points, cell, 2.0, "density_target")?;
                let mut tg = SparseGrid::new(g);
                self.splatter
                    .density(&mut tg, points)
                    .map_err(|e| grid_error("density_target", e))?;
                self.counters.target_splats += 1;
                self.target_grids[level] = Some(tg);
                lap.to(&mut out.parts.target_build_s);
            }
            let sim: &SparseGrid = if shared_cell == Some(cell as f32) {
                &self.velocity.density
            } else {
                reuse(&mut self.density, g);
                self.splatter
                    .density(&mut self.density, &self.x32)
                    .map_err(|e| grid_error("density_target", e))?;
                self.counters.density_splats += 1;
                lap.to(&mut out.parts.splat_s);
                &self.density
            };
            out.density = true;
            let target = self.target_grids[level].as_ref().ok_or_else(missing_target)?;
            let e = density_target_energy(sim, target).map_err(|e| grid_error("density_target", e))?;
            // The smoothing's block order when the grids agree; no second sort otherwise.
            let order = if shared_cell == Some(cell as f32) {
                visit_order(sim, 4, &self.x32, &mut self.sample_order)
            } else {
                visit_order(sim, 2, &self.x32, &mut self.target_order)
            };
            let (gradient, cells) =
                target_fields(sim, target, &self.x32, order).map_err(|e| grid_error("density_target", e))?;
            self.fields.target_gradient = gradient;
            self.fields.target_cells = cells;
            self.fields.target_grid_cell = g.cell_size();
            self.fields.target_energy = Some(e);
            self.fields.target_cell_m = Some(cell);
            self.advance_schedule(cfg, e);
            lap.to(&mut out.parts.target_s);
        }
        self.counters.steps_with_grids += 1;
        out.seconds = t0.elapsed().as_secs_f64();
        Ok(out)
    }

    fn advance_schedule(&mut self, cfg: TargetConfig, e: f64) {
        let s = &mut self.schedule;
        if !cfg.coarse_to_fine || s.level >= cfg.last() {
            return;
        }
        if e < s.best_energy * (1.0 - REFINE_TOLERANCE) {
            s.best_energy = e;
            s.stalled_steps = 0;
        } else {
            s.stalled_steps += 1;
            if s.stalled_steps >= REFINE_PATIENCE {
                *s = TargetSchedule {
                    level: s.level + 1,
                    best_energy: f64::INFINITY,
                    stalled_steps: 0,
                };
            }
        }
    }

    /// `E` of positions `x` on the finest target grid (one density splat).
    pub(crate) fn finest_energy(&mut self, x: &[V3]) -> Result<Option<f64>, SimError> {
        let Some(cfg) = self.target else {
            return Ok(None);
        };
        let Some(points) = self.target_points.as_deref() else {
            return Ok(None);
        };
        let last = cfg.last();
        let g = geometry(cfg.cell(last))?;
        if self.target_grids[last].is_none() {
            check_fits(points, cfg.cell(last), 2.0, "density_target")?;
            let mut tg = SparseGrid::new(g);
            self.splatter
                .density(&mut tg, points)
                .map_err(|e| grid_error("density_target", e))?;
            self.counters.target_splats += 1;
            self.target_grids[last] = Some(tg);
        }
        self.mirror(x, None);
        check_fits(&self.x32, cfg.cell(last), 2.0, "density_target")?;
        reuse(&mut self.density, g);
        self.splatter
            .density(&mut self.density, &self.x32)
            .map_err(|e| grid_error("density_target", e))?;
        self.counters.report_splats += 1;
        let target = self.target_grids[last].as_ref().ok_or_else(missing_target)?;
        density_target_energy(&self.density, target)
            .map(Some)
            .map_err(|e| grid_error("density_target", e))
    }
}

/// `passes` rounds of `[1, 2, 1] / 4` (x, y, z) on density and momentum of
/// `raw` into `out`, ping-ponging with `tmp`; both keep their memory across
/// steps. The same arithmetic as [`VelocityGrid::smoothed`]. Nothing is
/// written for 0 passes (read `raw`).
fn smooth_into(
    raw: &VelocityGrid<SparseGrid>,
    passes: usize,
    out: &mut VelocityGrid<SparseGrid>,
    tmp: &mut VelocityGrid<SparseGrid>,
) -> Result<(), GridError> {
    if passes == 0 {
        return Ok(());
    }
    let VelocityGrid {
        density: od,
        momentum: om,
    } = out;
    let VelocityGrid {
        density: td,
        momentum: tm,
    } = tmp;
    let [om0, om1, om2] = om;
    let [tm0, tm1, tm2] = tm;
    let channels = [
        (&raw.density, od, td),
        (&raw.momentum[0], om0, tm0),
        (&raw.momentum[1], om1, tm1),
        (&raw.momentum[2], om2, tm2),
    ];
    for (input, o, t) in channels {
        filter_121_into(input, 0, o)?;
        let mut in_out = true;
        for step in 1..3 * passes {
            if in_out {
                filter_121_into(o, step % 3, t)?;
            } else {
                filter_121_into(t, step % 3, o)?;
            }
            in_out = !in_out;
        }
        if !in_out {
            std::mem::swap(o, t);
        }
    }
    Ok(())
}

/// Sort key of the 8^3 block holding `p` (z, then y, then x; points off the
/// grid last).
fn block_key(g: &GridGeometry, p: &Vec3) -> u64 {
    g.locate(p).map_or(u64::MAX, |c| {
        let b = hair_grid::block_of(c.lower).map(|k| (i64::from(k) + (1 << 20)) as u64 & 0x1f_ffff);
        (b[2] << 42) | (b[1] << 21) | b[0]
    })
}

/// Bytes of grid data above which particles are visited in block order: the
/// grids read per particle no longer fit in cache, and reading each block
/// once (after a sort) beats reading the particles in order. Below it the
/// sort and the scattered particle reads cost more than they save: a
/// Sintel groom at 1 cm cells spans about 60 blocks, at 2 mm some 1,600.
const BLOCK_ORDER_MIN_BYTES: usize = 4 << 20;

/// The order to visit the particles `x` in when each reads `grids` grids
/// of `grid`'s geometry and extent: `None` (strand order) for small grids,
/// else `order` sorted by block ([`sort_by_block`]). A choice of speed only:
/// the results do not depend on it.
fn visit_order<'o>(
    grid: &SparseGrid,
    grids: usize,
    x: &[Vec3],
    order: &'o mut Vec<(u64, u32)>,
) -> Option<&'o [(u64, u32)]> {
    let bytes = grids * grid.active_block_count() * std::mem::size_of::<hair_grid::Block>();
    if bytes < BLOCK_ORDER_MIN_BYTES {
        return None;
    }
    sort_by_block(grid.geometry(), x, order);
    Some(order)
}

/// Sorts `order` (block key, particle) by the 8^3 block of `geometry` each
/// particle of `x` falls in. The previous step's order is kept: it is nearly
/// sorted again after a step.
fn sort_by_block(geometry: &GridGeometry, x: &[Vec3], order: &mut Vec<(u64, u32)>) {
    if order.len() != x.len() {
        order.clear();
        order.extend((0..x.len() as u32).map(|i| (0, i)));
    }
    order
        .par_iter_mut()
        .for_each(|(k, i)| *k = block_key(geometry, &x[*i as usize]));
    order.par_sort_unstable();
}

/// `f(state, i)` for each of `n` particles, returned in particle order, with
/// one `init()` state per work item: visited in `order` when given
/// (particles sorted by block, see [`sort_by_block`]), else in strand order.
/// Visiting by block lets the grids' blocks be read once per block from
/// cache instead of once per particle from memory (consecutive vertices of
/// a strand are cells apart: Sintel's 1 cm segments at 2 mm cells), at the
/// price of the sort and of reading the particles out of order. Each result
/// must be a pure function of its particle, so it does not depend on the
/// order or the thread count.
fn map_in_order<S, T: Copy + Send>(
    n: usize,
    order: Option<&[(u64, u32)]>,
    empty: T,
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, usize) -> T + Sync + Send,
) -> Vec<T> {
    let Some(order) = order else {
        let mut out = vec![empty; n];
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
            let mut state = init();
            for (k, o) in out.iter_mut().enumerate() {
                *o = f(&mut state, c * CHUNK + k);
            }
        });
        return out;
    };
    let sorted: Vec<T> = order
        .par_iter()
        .map_init(&init, |s, &(_, i)| f(s, i as usize))
        .collect();
    let mut out = vec![empty; n];
    for (&(_, i), t) in order.iter().zip(sorted) {
        out[i as usize] = t;
    }
    out
}

/// The smoothed grid velocity at every particle (its own velocity where the
/// grid has no density around it), visited in `order` ([`map_in_order`]).
fn sample_velocities(
    grid: &VelocityGrid<SparseGrid>,
    x: &[Vec3],
    v: &[V3],
    order: Option<&[(u64, u32)]>,
) -> Vec<V3> {
    map_in_order(
        x.len(),
        order,
        V3::zeros(),
        || VelocitySampler::new(grid),
        |s, i| s.sample(&x[i]).map_or(v[i], |u| u.cast()),
    )
}

/// The density target's fields at every particle, in `order` (see
/// [`map_in_order`]):
/// `-dE/dP_i` (hair-grid's [`hair_grid::density_target_forces`]) and the
/// particle's [`TargetCell`], both from one read of the particle's cell in
/// each grid. A particle off the grid is an error.
fn target_fields(
    sim: &SparseGrid,
    target: &SparseGrid,
    x: &[Vec3],
    order: Option<&[(u64, u32)]>,
) -> Result<(Vec<V3>, Vec<TargetCell>), GridError> {
    sim.geometry().check_same(target.geometry())?;
    let g = *sim.geometry();
    let inv_h = 1.0 / g.cell_size();
    let fields = map_in_order(
        x.len(),
        order,
        None,
        || (BlockReader::new(sim), BlockReader::new(target)),
        |(rs, rt), i| {
            let c = g.locate(&x[i])?;
            let s = rs.cell_values(c.lower);
            let f = target_force_at(&c, &s, &rt.cell_values(c.lower), inv_h);
            let cell = TargetCell {
                frac: c.frac,
                density: interpolate(&c, &s),
            };
            Some((f.cast(), cell))
        },
    );
    Ok(collect_located(sim, x, fields)?.into_iter().unzip())
}

/// [`VelocityGrid::sample_velocity`] for points visited in block order,
/// through one-block caches ([`BlockReader`]) on the density and the three
/// momentum grids, so consecutive samples in one block skip the four hash
/// lookups (up to 32 when a cell straddles blocks). Same arithmetic,
/// bit-identical.
struct VelocitySampler<'a> {
    geometry: GridGeometry,
    density: BlockReader<'a, SparseGrid>,
    momentum: [BlockReader<'a, SparseGrid>; 3],
}

impl<'a> VelocitySampler<'a> {
    fn new(grid: &'a VelocityGrid<SparseGrid>) -> Self {
        Self {
            geometry: *grid.density.geometry(),
            density: BlockReader::new(&grid.density),
            momentum: grid.momentum.each_ref().map(BlockReader::new),
        }
    }

    #[inline]
    fn sample(&mut self, p_world: &Vec3) -> Option<Vec3> {
        let c = self.geometry.locate(p_world)?;
        let w = c.weights();
        let d = self.density.cell_values(c.lower);
        // Three plain calls rather than an array map, which does not inline.
        let [m0, m1, m2] = &mut self.momentum;
        let m = [
            m0.cell_values(c.lower),
            m1.cell_values(c.lower),
            m2.cell_values(c.lower),
        ];
        hair_grid::corner_velocity(&w, &d, &m)
    }
}

/// A stopwatch whose laps are added to the part they timed.
struct Lap(Instant);

impl Lap {
    fn start() -> Self {
        Self(Instant::now())
    }

    /// Adds the time since the last lap to `part` and starts the next.
    fn to(&mut self, part: &mut f64) {
        let now = Instant::now();
        *part += (now - self.0).as_secs_f64();
        self.0 = now;
    }
}

/// Clears `grid` for geometry `g`, keeping its memory when the geometry is unchanged.
fn reuse(grid: &mut SparseGrid, g: GridGeometry) {
    if *grid.geometry() == g {
        grid.clear();
    } else {
        *grid = SparseGrid::new(g);
    }
}

fn missing_target() -> SimError {
    SimError::Parameter {
        key: "density_target.source".into(),
        reason: "no target density was loaded (the caller must call Simulation::set_density_target)".into(),
    }
}

/// Sums over fixed chunks, in chunk order (bit-identical for any thread count).
fn chunked_sum<T: Sync>(items: &[T], mass: &[f64], f: impl Fn(&T, f64) -> [f64; 4] + Sync) -> [f64; 4] {
    let parts: Vec<[f64; 4]> = items
        .par_chunks(CHUNK)
        .zip(mass.par_chunks(CHUNK))
        .map(|(it, m)| {
            let mut acc = [0.0; 4];
            for (x, &m) in it.iter().zip(m) {
                let v = f(x, m);
                for k in 0..4 {
                    acc[k] += v[k];
                }
            }
            acc
        })
        .collect();
    parts.iter().fold([0.0; 4], |mut a, p| {
        for k in 0..4 {
            a[k] += p[k];
        }
        a
    })
}

/// The drag targets of the velocity smoothing from the sampled grid
/// velocities: shifted by one constant so that `sum m U = sum m v`, and
/// scaled toward the mean velocity if their mass-weighted spread exceeds that
/// of `v` (returns the scale, 1 when the guard is inactive). With these
/// targets the implicit drag step `v⁺ = (v + h r U) / (1 + h r)` conserves
/// momentum and cannot raise kinetic energy.
pub fn momentum_conserving_targets(mut sampled: Vec<V3>, v: &[V3], mass: &[f64]) -> (Vec<V3>, f64) {
    let pv = chunked_sum(v, mass, |v, m| [m * v.x, m * v.y, m * v.z, m]);
    let pu = chunked_sum(&sampled, mass, |u, m| [m * u.x, m * u.y, m * u.z, 0.0]);
    let total_mass = pv[3];
    if total_mass <= 0.0 {
        return (sampled, 1.0);
    }
    let mean = V3::new(pv[0], pv[1], pv[2]) / total_mass;
    let shift = (V3::new(pv[0] - pu[0], pv[1] - pu[1], pv[2] - pu[2])) / total_mass;
    sampled.par_iter_mut().for_each(|u| *u += shift);
    let spread_v = chunked_sum(v, mass, |v, m| [m * (v - mean).norm_squared(), 0.0, 0.0, 0.0])[0];
    let spread_u = chunked_sum(&sampled, mass, |u, m| {
        [m * (u - mean).norm_squared(), 0.0, 0.0, 0.0]
    })[0];
    if spread_u > spread_v && spread_u > 0.0 {
        let beta = (spread_v / spread_u).sqrt();
        sampled
            .par_iter_mut()
            .for_each(|u| *u = mean + (*u - mean) * beta);
        (sampled, beta)
    } else {
        (sampled, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::M3;

    #[test]
    fn targets_keep_momentum_and_spread() {
        let v: Vec<V3> = (0..100)
            .map(|i| V3::new((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos(), 0.1 * i as f64))
            .collect();
        let mass: Vec<f64> = (0..100).map(|i| 1.0 + 0.01 * i as f64).collect();
        // Targets with a momentum defect and a larger spread than v.
        let sampled: Vec<V3> = v.iter().map(|x| x * 3.0 + V3::new(0.5, 0.0, 0.0)).collect();
        let (u, beta) = momentum_conserving_targets(sampled, &v, &mass);
        assert!(beta < 1.0);
        let p = |w: &[V3]| -> V3 { w.iter().zip(&mass).map(|(x, m)| x * *m).sum() };
        assert!((p(&u) - p(&v)).norm() < 1e-9 * p(&v).norm().max(1.0));
        let ke = |w: &[V3]| -> f64 { w.iter().zip(&mass).map(|(x, m)| m * x.norm_squared()).sum() };
        assert!(ke(&u) <= ke(&v) * (1.0 + 1e-12));
    }

    #[test]
    fn cached_sampler_equals_the_grid_crate_sampler_bit_for_bit() {
        // Points in strand order across many blocks, some on block faces, some
        // outside every active block.
        let g = GridGeometry::new(Vec3::zeros(), 0.002).unwrap();
        let pts: Vec<Vec3> = (0..4000)
            .map(|i| {
                let t = i as f32 * 0.37;
                Vec3::new(0.05 * t.sin(), 0.0007 * i as f32 % 0.09, 0.04 * (0.7 * t).cos())
            })
            .collect();
        let vel: Vec<Vec3> = (0..4000)
            .map(|i| Vec3::new((i % 7) as f32 - 3.0, 0.1 * (i % 11) as f32, -0.2))
            .collect();
        let mut grid = VelocityGrid::new(SparseGrid::new(g));
        grid.splat_with(&mut Splatter::new(), &pts[..3000], &vel[..3000])
            .unwrap();
        let mut sampler = VelocitySampler::new(&grid);
        let mut found = 0;
        let mut on_face = 0;
        for p in pts
            .iter()
            .chain([Vec3::new(0.015, 0.015, 0.015), Vec3::new(1.0, 1.0, 1.0)].iter())
        {
            let a = sampler.sample(p);
            let b = grid.sample_velocity(p);
            assert_eq!(
                a.map(|v| v.map(f32::to_bits)),
                b.map(|v| v.map(f32::to_bits)),
                "{p:?}"
            );
            found += usize::from(a.is_some());
            on_face += usize::from(g.locate(p).is_some_and(|c| c.lower.iter().any(|&l| l & 7 == 7)));
        }
        assert!(
            found > 3000 && on_face > 100,
            "{found} found, {on_face} on block faces"
        );
    }

    #[test]
    fn block_order_sampling_equals_sampling_in_particle_order() {
        let g = GridGeometry::new(Vec3::new(0.0, 0.0, 0.0), 0.002).unwrap();
        let pts: Vec<Vec3> = (0..5000)
            .map(|i| {
                let t = i as f32 * 0.77;
                Vec3::new(0.06 * t.sin(), 0.00003 * i as f32, 0.05 * (1.3 * t).cos())
            })
            .collect();
        let vel: Vec<Vec3> = (0..5000)
            .map(|i| Vec3::new(0.01 * (i % 13) as f32, -0.5, 0.2))
            .collect();
        let mut grid = VelocityGrid::new(SparseGrid::new(g));
        grid.splat_with(&mut Splatter::new(), &pts[..4000], &vel[..4000])
            .unwrap();
        let v64: Vec<V3> = (0..5000).map(|i| V3::new(0.0, 1.0 + i as f64, 0.0)).collect();
        let mut order = Vec::new();
        for shift in [0.0, 0.004] {
            // The second pass reuses (and re-sorts) the first pass's order.
            let moved: Vec<Vec3> = pts.iter().map(|p| p + Vec3::new(shift, 0.0, 0.0)).collect();
            sort_by_block(grid.density.geometry(), &moved, &mut order);
            let got = sample_velocities(&grid, &moved, &v64, Some(&order));
            assert_eq!(got, sample_velocities(&grid, &moved, &v64, None));
            let want: Vec<V3> = moved
                .iter()
                .zip(&v64)
                .map(|(p, vi)| grid.sample_velocity(p).map_or(*vi, |u| u.cast()))
                .collect();
            assert_eq!(got, want);
            assert!(
                got.iter().zip(&v64).any(|(a, b)| a == b),
                "some particles see no density"
            );
            assert!(order.windows(2).all(|w| w[0] < w[1]));
        }
    }

    #[test]
    fn reused_smoothing_equals_the_grid_crate_filter() {
        let g = GridGeometry::new(Vec3::zeros(), 0.003).unwrap();
        let pts: Vec<Vec3> = (0..400)
            .map(|i| {
                Vec3::new(
                    (i as f32 * 0.37).sin() * 0.05,
                    i as f32 * 1e-4,
                    (i as f32 * 0.11).cos() * 0.04,
                )
            })
            .collect();
        let vel: Vec<Vec3> = pts.iter().map(|p| Vec3::new(p.y * 10.0, 1.0, -p.x)).collect();
        let mut raw = VelocityGrid::new(SparseGrid::new(g));
        raw.splat(&pts, &vel).unwrap();
        let (mut out, mut tmp) = (
            VelocityGrid::new(SparseGrid::new(g)),
            VelocityGrid::new(SparseGrid::new(g)),
        );
        for passes in [1, 2, 1] {
            smooth_into(&raw, passes, &mut out, &mut tmp).unwrap();
            let reference = raw.smoothed(passes).unwrap();
            for p in &pts {
                assert_eq!(out.sample_velocity(p), reference.sample_velocity(p));
            }
            assert_eq!(out.total_momentum(), reference.total_momentum());
            assert_eq!(
                out.kinetic_energy().to_bits(),
                reference.kinetic_energy().to_bits()
            );
        }
    }

    #[test]
    fn self_stiffness_is_symmetric_psd_and_scales_with_cell() {
        let g = GridGeometry::new(Vec3::zeros(), 0.01).unwrap();
        let c = g.locate(&Vec3::new(0.0123, 0.0371, -0.0052)).unwrap();
        let at = |density| {
            TargetCell {
                frac: c.frac,
                density,
            }
            .stiffness(g.cell_size())
        };
        // An empty grid: the local density is floored at 1.
        let k = at(0.0);
        assert_eq!(k, at(1.0));
        assert!((at(3.0) - k * 3.0).amax() < 1e-12 * k.amax());
        assert_eq!(k, k.transpose());
        let e = k.symmetric_eigenvalues();
        assert!(e.iter().all(|&x| x >= -1e-9), "{e}");
        // Matches the finite-difference Gauss-Newton sum over the 8 corners.
        let mut gn = M3::zeros();
        for corner in 0..8 {
            let bits = [corner & 1, (corner >> 1) & 1, (corner >> 2) & 1];
            let w1 = |a: usize| {
                let f = f64::from(c.frac[a]);
                if bits[a] == 1 { f } else { 1.0 - f }
            };
            let dw1 = |a: usize| if bits[a] == 1 { 1.0 } else { -1.0 };
            let grad = V3::new(
                dw1(0) * w1(1) * w1(2),
                w1(0) * dw1(1) * w1(2),
                w1(0) * w1(1) * dw1(2),
            ) / 0.01;
            gn += grad * grad.transpose();
        }
        assert!((gn - k).amax() < 1e-6 * gn.amax(), "{gn} vs {k}");
    }
}
