//! Tent splatting of points into grids (paper eq. 1), in parallel and
//! deterministically: the public entry points and the [`Splatter`] that
//! holds the scratch memory between splats.
//!
//! A splat runs in three stages, one submodule each: points are grouped by
//! block ([`bucket`], keyed by [`keys`]) before anything is scattered, each
//! block's points are tent-weighted into a private tile, and each
//! destination block gathers the tiles overlapping it ([`scatter`]).

mod bucket;
mod keys;
mod scatter;

use hair_core::Vec3;
use rayon::prelude::*;

use crate::{Block, BlockCoord, Grid, GridError};
use bucket::{ChunkScratch, Payload, Piece, RangeScratch, Rec};
use scatter::{TILE_LEN, gather, plan_destinations, scatter_tiles};

/// Reusable scratch memory for splatting (sorted points, per-block tiles,
/// the merge plan). Splatting through one `Splatter` per simulation avoids
/// reallocating (and page-faulting) megabytes every step; the free
/// functions [`splat_density`] and [`splat_momentum`] make a fresh one.
///
/// The method: points are cut into equal chunks (their number depends on
/// the point count only); each chunk (in parallel) locates its points in
/// `f64`, numbers the blocks of their cells' lower corners, counting-sorts
/// its points by block (input order within a block) and lists its blocks
/// by key. The (block, chunk) pieces are merged by key range in parallel,
/// giving the blocks in canonical order with their pieces in chunk order,
/// so each block's points are visited in input order. Each block's points
/// are scattered into a private padded 9^3 tile; meanwhile the destination
/// blocks are planned by merging the 8 shifted block lists (no hashing) and
/// activated; each destination block then gathers the (at most 8) tiles
/// overlapping it in a fixed order. The only serial work left is choosing
/// the key ranges, concatenating them and activating blocks (beside the
/// scatter). No arithmetic depends on the thread count, so 1 and 2 threads
/// give bit-identical grids, and both backends give bit-identical grids
/// because they run the same arithmetic.
#[derive(Default)]
pub struct Splatter {
    chunks: Vec<ChunkScratch>,
    /// Points grouped by chunk, then by block, for density and momentum splats.
    sorted_density: Vec<Rec<()>>,
    sorted_momentum: Vec<Rec<[f32; 3]>>,
    /// Sampled keys and the per-range merges of the chunks' blocks.
    splitters: Vec<u64>,
    ranges: Vec<RangeScratch>,
    /// Every chunk's blocks, sorted by (block, chunk).
    pieces: Vec<Piece>,
    /// Per bucket (distinct block, canonical order): sort key, first piece
    /// (one more entry: the end), reach mask.
    keys: Vec<u64>,
    first_piece: Vec<u32>,
    masks: Vec<u8>,
    tiles: Vec<f32>,
    /// Destination blocks in canonical order and the bucket whose tile
    /// reaches each from offset `d` (`u32::MAX`: none).
    dest: Vec<BlockCoord>,
    sources: Vec<[u32; 8]>,
    phases: Vec<SplatPhase>,
}

/// Wall time of one phase of the last splat ([`Splatter::last_phases`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplatPhase {
    /// Short name of the phase.
    pub name: &'static str,
    /// Whether the phase runs on the rayon pool (false: on the calling
    /// thread only, the serial part that bounds the 2-thread speed-up).
    pub parallel: bool,
    /// Serial work run beside a parallel phase (whose wall time includes
    /// it): it delays the splat only when no other thread is free.
    pub overlapped: bool,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// Records phase wall times.
struct PhaseClock {
    last: std::time::Instant,
}

impl PhaseClock {
    fn start() -> Self {
        PhaseClock {
            last: std::time::Instant::now(),
        }
    }

    fn lap(&mut self, out: &mut Vec<SplatPhase>, name: &'static str, parallel: bool) {
        let now = std::time::Instant::now();
        out.push(SplatPhase {
            name,
            parallel,
            overlapped: false,
            seconds: (now - self.last).as_secs_f64(),
        });
        self.last = now;
    }
}

impl std::fmt::Debug for Splatter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Splatter")
            .field(
                "points",
                &self.sorted_density.len().max(self.sorted_momentum.len()),
            )
            .field("buckets", &self.keys.len())
            .finish()
    }
}

impl Splatter {
    /// A splatter with no scratch memory yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Bytes of scratch memory held.
    pub fn memory_bytes(&self) -> usize {
        self.chunks.iter().map(ChunkScratch::memory_bytes).sum::<usize>()
            + self.chunks.capacity() * std::mem::size_of::<ChunkScratch>()
            + self.sorted_density.capacity() * std::mem::size_of::<Rec<()>>()
            + self.sorted_momentum.capacity() * std::mem::size_of::<Rec<[f32; 3]>>()
            + self.splitters.capacity() * 8
            + self.ranges.iter().map(RangeScratch::memory_bytes).sum::<usize>()
            + self.pieces.capacity() * std::mem::size_of::<Piece>()
            + self.keys.capacity() * 8
            + self.first_piece.capacity() * 4
            + self.masks.capacity()
            + self.tiles.capacity() * 4
            + self.dest.capacity() * std::mem::size_of::<BlockCoord>()
            + self.sources.capacity() * std::mem::size_of::<[u32; 8]>()
    }

    /// The phases of the last successful splat with their wall times, in
    /// order (for profiling: the serial phases bound the parallel speed-up).
    pub fn last_phases(&self) -> &[SplatPhase] {
        &self.phases
    }

    /// Adds the tent-weighted density of `points_world` (paper eq. 1) to
    /// `density`; see [`splat_density`].
    pub fn density<G: Grid>(&mut self, density: &mut G, points_world: &[Vec3]) -> Result<(), GridError> {
        self.splat_channels::<G, (), 1>([density], points_world, |_| ())
    }

    /// Adds density and momentum of points with velocities to four grids in
    /// one pass; see [`splat_momentum`].
    pub fn momentum<G: Grid>(
        &mut self,
        density: &mut G,
        momentum: &mut [G; 3],
        points_world: &[Vec3],
        velocities: &[Vec3],
    ) -> Result<(), GridError> {
        if velocities.len() != points_world.len() {
            return Err(GridError::LengthMismatch {
                what: "velocities",
                got: velocities.len(),
                expected: points_world.len(),
            });
        }
        let [mx, my, mz] = momentum;
        self.splat_channels::<G, [f32; 3], 4>([density, mx, my, mz], points_world, |i| velocities[i].into())
    }
    /// Adds `C` channels of per-point values, tent-weighted, to `C` grids.
    fn splat_channels<G: Grid, P: Payload, const C: usize>(
        &mut self,
        grids: [&mut G; C],
        points_world: &[Vec3],
        payload: impl Fn(usize) -> P + Sync,
    ) -> Result<(), GridError> {
        for g in &grids[1..] {
            grids[0].geometry().check_same(g.geometry())?;
        }
        if points_world.len() >= u32::MAX as usize {
            return Err(GridError::LengthMismatch {
                what: "points",
                got: points_world.len(),
                expected: u32::MAX as usize - 1,
            });
        }
        let mut clock = PhaseClock::start();
        self.phases.clear();
        let mut sorted = std::mem::take(P::buffer(self));
        let result = self.splat_into(grids, &mut sorted, points_world, &payload, &mut clock);
        *P::buffer(self) = sorted;
        result
    }

    /// [`Splatter::splat_channels`] with the record buffer taken out of `self`.
    fn splat_into<G: Grid, P: Payload, const C: usize>(
        &mut self,
        grids: [&mut G; C],
        sorted: &mut Vec<Rec<P>>,
        points_world: &[Vec3],
        payload: &(impl Fn(usize) -> P + Sync),
        clock: &mut PhaseClock,
    ) -> Result<(), GridError> {
        self.bucket(sorted, grids[0].geometry(), points_world, payload, clock)?;
        let backgrounds: [f32; C] = std::array::from_fn(|c| grids[c].background());
        let Splatter {
            chunks,
            pieces,
            keys,
            first_piece,
            masks,
            tiles,
            dest,
            sources,
            phases,
            ..
        } = self;
        // Planning the destinations and activating their blocks is serial
        // (hash inserts for a sparse grid): do it beside the parallel
        // scatter, which the other threads start on meanwhile.
        let ((activated, beside), ()) = rayon::join(
            || {
                let t = std::time::Instant::now();
                plan_destinations(keys, masks, dest, sources);
                let activated = activate_all(grids, dest);
                (activated, t.elapsed().as_secs_f64())
            },
            || scatter_tiles::<P, C>(tiles, first_piece, pieces, chunks, sorted),
        );
        clock.lap(phases, "scatter+dest+activate", true);
        phases.push(SplatPhase {
            name: "dest+activate",
            parallel: false,
            overlapped: true,
            seconds: beside,
        });
        let activated = activated?;
        let tiles = &*tiles;
        activated
            .into_par_iter()
            .zip(sources.par_iter())
            .for_each(|(row, src)| {
                for (c, slot) in row.into_iter().enumerate() {
                    let Some((out, fresh)) = slot else { continue };
                    // Zeroed here rather than when activated: in parallel,
                    // and while the block is in cache for the adds below.
                    if fresh {
                        out.fill(backgrounds[c]);
                    }
                    for (d, &s) in src.iter().enumerate() {
                        if s != u32::MAX {
                            gather(out, &tiles[(s as usize * C + c) * TILE_LEN..][..TILE_LEN], d);
                        }
                    }
                }
            });
        clock.lap(phases, "gather", true);
        Ok(())
    }
}

/// Activates the destination blocks of every grid, as one row of `C`
/// blocks (each with its fresh flag) per destination. On an error the
/// fresh blocks already activated are filled with their background, so no
/// stale value becomes visible.
#[allow(
    clippy::type_complexity,
    reason = "one array of grids and one of their block slots, by channel"
)]
fn activate_all<'g, G: Grid, const C: usize>(
    grids: [&'g mut G; C],
    dest: &[BlockCoord],
) -> Result<Vec<[Option<(&'g mut Block, bool)>; C]>, GridError> {
    let mut per_grid: Vec<(f32, Vec<(&'g mut Block, bool)>)> = Vec::with_capacity(C);
    for g in grids {
        let bg = g.background();
        match g.activate_blocks(dest) {
            Ok(blocks) => per_grid.push((bg, blocks)),
            Err(e) => {
                for (bg, blocks) in per_grid {
                    for (b, fresh) in blocks {
                        if fresh {
                            b.fill(bg);
                        }
                    }
                }
                return Err(e);
            }
        }
    }
    let mut iters: Vec<_> = per_grid.into_iter().map(|(_, b)| b.into_iter()).collect();
    Ok((0..dest.len())
        .map(|_| std::array::from_fn(|c| iters.get_mut(c).and_then(Iterator::next)))
        .collect())
}

/// Adds the tent-weighted density of `points_world` (paper eq. 1) to
/// `density`: each point adds `w(p, v)` to the 8 corners `v` of its cell, the
/// weights summing to 1.
///
/// Runs on the current rayon pool; the result does not depend on its thread
/// count. Fails, naming the first bad point, on non-finite points or points
/// more than [`crate::MAX_GRID_COORD`] cells from the origin, and (dense
/// backend) when a point's stencil leaves the box.
pub fn splat_density<G: Grid>(density: &mut G, points_world: &[Vec3]) -> Result<(), GridError> {
    Splatter::new().density(density, points_world)
}

/// Adds density and momentum `w(p_i, v) * v_i` (paper section 5.1) of points with
/// velocities to four grids in one pass. Points are checked before any grid
/// is written; a dense grid whose box is too small for the stencils fails
/// with [`GridError::OutOfBounds`] and may then hold partial results. Velocity is then `momentum /
/// density` where the density is positive ([`crate::VelocityGrid`]).
pub fn splat_momentum<G: Grid>(
    density: &mut G,
    momentum: &mut [G; 3],
    points_world: &[Vec3],
    velocities: &[Vec3],
) -> Result<(), GridError> {
    Splatter::new().momentum(density, momentum, points_world, velocities)
}

/// The straightforward sequential splat: 8 [`Grid::add`] calls per point.
/// The reference the fast path is tested against, and the baseline of the
/// benchmarks; it sums in a different order, so it agrees to rounding only.
pub fn splat_density_direct<G: Grid>(density: &mut G, points_world: &[Vec3]) -> Result<(), GridError> {
    let geometry = *density.geometry();
    for (i, p) in points_world.iter().enumerate() {
        let c = geometry.try_locate(i, p)?;
        let w = c.weights();
        for (k, wk) in w.iter().enumerate() {
            let k = k as i32;
            density.add(
                [
                    c.lower[0] + (k & 1),
                    c.lower[1] + ((k >> 1) & 1),
                    c.lower[2] + (k >> 2),
                ],
                *wk,
            )?;
        }
    }
    Ok(())
}
