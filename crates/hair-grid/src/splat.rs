//! Tent splatting of points into grids (paper eq. 1), in parallel and
//! deterministically.
//!
//! Points are bucketed by block before anything is scattered (CRATES.md 1d:
//! hashing per corner was 4-10x slower than dense); see [`Splatter`].

use hair_core::Vec3;
use rayon::prelude::*;

use crate::hash::{BlockKey, BlockMap};
use crate::{Block, BlockCoord, Grid, GridError, GridGeometry, block_of, local_index};

/// Tile edge: a block plus the `+1` layer the tent stencil reaches.
const TILE: usize = 9;
const TILE_LEN: usize = TILE * TILE * TILE;
/// Tile offsets of the 8 cell corners, in `CellPoint::weights` order.
const CORNER_OFFSETS: [usize; 8] = [0, 1, 9, 10, 81, 82, 90, 91];
/// Points located and sorted per parallel task, about: fewer, larger
/// chunks cut each block's points into fewer pieces (cheaper to merge and
/// to stream through), more chunks balance the threads better.
const CHUNK: usize = 16384;

/// The chunk length for `n` points: about [`CHUNK`], in a number of equal
/// chunks that is a multiple of 4, so 2 or 4 threads get equal shares (the
/// chunking depends on `n` only, never on the thread count).
fn chunk_len(n: usize) -> usize {
    let k = n.div_ceil(CHUNK).next_multiple_of(4).max(1);
    n.div_ceil(k).max(1)
}

/// Bits per axis of a [`sort_key`].
const KEY_BITS: u32 = 21;
const KEY_MASK: u64 = (1 << KEY_BITS) - 1;
/// Bias making block coordinates (`|b| < 2^19 + 1` for located points and
/// their `+1` neighbours) non-negative in a sort key.
const KEY_BIAS: i32 = 1 << 20;

/// A block as a `u64` whose order is the canonical block order (z, then y,
/// then x; [`crate::block_order`]), and in which the neighbour `b + d` of a
/// block is `sort_key(b) + key_offset(d)`.
#[inline]
fn sort_key(b: BlockCoord) -> u64 {
    ((b[2] + KEY_BIAS) as u64) << (2 * KEY_BITS)
        | ((b[1] + KEY_BIAS) as u64) << KEY_BITS
        | (b[0] + KEY_BIAS) as u64
}

/// The block of a [`sort_key`].
#[inline]
fn key_block(k: u64) -> BlockCoord {
    [
        (k & KEY_MASK) as i32 - KEY_BIAS,
        ((k >> KEY_BITS) & KEY_MASK) as i32 - KEY_BIAS,
        (k >> (2 * KEY_BITS)) as i32 - KEY_BIAS,
    ]
}

/// `sort_key(b + (dx, dy, dz)) - sort_key(b)` for `d = dx + 2dy + 4dz`.
#[inline]
fn key_offset(d: usize) -> u64 {
    (d as u64 & 1) | (((d as u64 >> 1) & 1) << KEY_BITS) | ((d as u64 >> 2) << (2 * KEY_BITS))
}

/// The blocks `b + d` a point of block `b` reaches, as a mask over
/// `d = dx + 2dy + 4dz`: every subset of the axes on which its cell's lower
/// corner is on the block's last layer.
#[inline]
fn reach_mask(local: usize) -> u8 {
    let axes = usize::from(local & 7 == 7)
        | (usize::from((local >> 3) & 7 == 7) << 1)
        | (usize::from(local >> 6 == 7) << 2);
    // Subsets of `axes`, precomputed: bit `sub` set when `sub & !axes == 0`.
    const SUBSETS: [u8; 8] = [0x01, 0x03, 0x05, 0x0F, 0x11, 0x33, 0x55, 0xFF];
    SUBSETS[axes]
}

/// A point as the scatter reads it, stored in bucket order so the scatter
/// streams through memory (gathering by index missed the cache on 2 of 3
/// points here: a block is visited by strands from all over the groom).
/// Records are 16 bytes for density and 28 with momentum.
#[derive(Clone, Copy, Default)]
struct Rec<P> {
    frac: [f32; 3],
    local: u32,
    payload: P,
}

/// What a point carries besides its position: nothing (density) or its
/// velocity (momentum channels).
trait Payload: Copy + Default + Send + Sync {
    /// The channel values `[1, ...]`; the first `C` are used.
    fn channels(&self) -> [f32; 4];
    /// The splatter's scratch buffer for records of this payload.
    fn buffer(s: &mut Splatter) -> &mut Vec<Rec<Self>>;
}

impl Payload for () {
    #[inline]
    fn channels(&self) -> [f32; 4] {
        [1.0, 0.0, 0.0, 0.0]
    }
    fn buffer(s: &mut Splatter) -> &mut Vec<Rec<()>> {
        &mut s.sorted_density
    }
}

impl Payload for [f32; 3] {
    #[inline]
    fn channels(&self) -> [f32; 4] {
        [1.0, self[0], self[1], self[2]]
    }
    fn buffer(s: &mut Splatter) -> &mut Vec<Rec<[f32; 3]>> {
        &mut s.sorted_momentum
    }
}

/// A point located in a chunk: its chunk-local bucket and cell.
#[derive(Clone, Copy, Default)]
struct Local {
    bucket: u32,
    local: u32,
    frac: [f32; 3],
}

/// Scratch memory of one chunk of points, reused across splats.
#[derive(Default)]
struct ChunkScratch {
    /// Block sort key to chunk-local bucket id.
    map: BlockMap<u32>,
    /// Per chunk-local bucket: sort key, first point (within the chunk's
    /// slice of the sorted records), point count, reach mask.
    keys: Vec<u64>,
    begin: Vec<u32>,
    counts: Vec<u32>,
    masks: Vec<u8>,
    /// The chunk's points as located.
    located: Vec<Local>,
    /// `(sort key, chunk-local bucket)`, by key.
    order: Vec<(u64, u32)>,
    /// Index of the chunk's first point.
    first: usize,
    /// Set when a point of the chunk could not be located.
    failed: bool,
}

impl ChunkScratch {
    fn memory_bytes(&self) -> usize {
        self.map.allocation_size()
            + self.keys.capacity() * 8
            + self.begin.capacity() * 4
            + self.counts.capacity() * 4
            + self.masks.capacity()
            + self.located.capacity() * std::mem::size_of::<Local>()
            + self.order.capacity() * 12
    }

    /// Locates the chunk's points, numbers its blocks by first appearance
    /// and writes its records into `out` grouped by block (input order
    /// within a block), then lists its blocks by sort key.
    fn sort<P: Payload>(
        &mut self,
        geometry: &GridGeometry,
        points: &[Vec3],
        first: usize,
        payload: &(impl Fn(usize) -> P + Sync),
        out: &mut [Rec<P>],
    ) {
        self.map.clear();
        self.keys.clear();
        self.counts.clear();
        self.masks.clear();
        self.located.clear();
        self.first = first;
        self.failed = false;
        // Strand-ordered points mostly stay in one block: skip the hash then.
        let mut last: Option<(BlockCoord, u32)> = None;
        for p in points {
            let Some(c) = geometry.locate(p) else {
                self.failed = true;
                self.located.push(Local::default());
                continue;
            };
            let block = block_of(c.lower);
            let local = local_index(c.lower);
            let id = match last {
                Some((k, id)) if k == block => id,
                _ => {
                    let next = self.keys.len() as u32;
                    let key = sort_key(block);
                    let id = *self.map.entry(BlockKey(key)).or_insert(next);
                    if id == next {
                        self.keys.push(key);
                        self.counts.push(0);
                        self.masks.push(0);
                    }
                    last = Some((block, id));
                    id
                }
            };
            self.counts[id as usize] += 1;
            self.masks[id as usize] |= reach_mask(local);
            self.located.push(Local {
                bucket: id,
                local: local as u32,
                frac: c.frac,
            });
        }
        if self.failed {
            return;
        }
        // Counting sort of the chunk's points by local bucket.
        self.begin.clear();
        let mut acc = 0u32;
        for &c in &self.counts {
            self.begin.push(acc);
            acc += c;
        }
        let mut fill = std::mem::take(&mut self.order);
        fill.clear();
        // `fill` doubles as the write cursor per bucket (key slot unused).
        fill.extend(self.begin.iter().map(|&b| (0u64, b)));
        for (j, l) in self.located.iter().enumerate() {
            let cursor = &mut fill[l.bucket as usize].1;
            out[*cursor as usize] = Rec {
                frac: l.frac,
                local: l.local,
                payload: payload(first + j),
            };
            *cursor += 1;
        }
        fill.clear();
        fill.extend(self.keys.iter().enumerate().map(|(i, &k)| (k, i as u32)));
        fill.sort_unstable_by_key(|e| e.0);
        self.order = fill;
    }
}

/// One (chunk, bucket) piece of a block's points, in global block order.
#[derive(Clone, Copy)]
struct Piece {
    key: u64,
    chunk: u32,
    bucket: u32,
}

/// Key ranges merged in parallel when numbering the blocks, at most.
const RANGES: usize = 16;
/// Keys sampled per chunk to choose the range boundaries.
const SAMPLES_PER_CHUNK: usize = 64;

/// The blocks of one key range `[lo, hi)`: every chunk's pieces in the
/// range, sorted by (block, chunk), and the runs of equal blocks.
#[derive(Default)]
struct RangeScratch {
    pieces: Vec<Piece>,
    keys: Vec<u64>,
    /// First piece of each block, within this range.
    first: Vec<u32>,
    masks: Vec<u8>,
}

impl RangeScratch {
    fn memory_bytes(&self) -> usize {
        self.pieces.capacity() * std::mem::size_of::<Piece>()
            + self.keys.capacity() * 8
            + self.first.capacity() * 4
            + self.masks.capacity()
    }

    fn merge(&mut self, chunks: &[ChunkScratch], lo: u64, hi: u64) {
        self.pieces.clear();
        for (ci, c) in chunks.iter().enumerate() {
            let a = c.order.partition_point(|e| e.0 < lo);
            let b = c.order.partition_point(|e| e.0 < hi);
            self.pieces
                .extend(c.order[a..b].iter().map(|&(key, bucket)| Piece {
                    key,
                    chunk: ci as u32,
                    bucket,
                }));
        }
        // Sorted runs, one per chunk: a stable sort merges them, keeping
        // equal keys in chunk order.
        self.pieces.sort_by_key(|p| p.key);
        self.keys.clear();
        self.first.clear();
        self.masks.clear();
        for (i, p) in self.pieces.iter().enumerate() {
            let m = chunks[p.chunk as usize].masks[p.bucket as usize];
            match self.keys.last() {
                Some(&k) if k == p.key => {
                    if let Some(last) = self.masks.last_mut() {
                        *last |= m;
                    }
                }
                _ => {
                    self.keys.push(p.key);
                    self.first.push(i as u32);
                    self.masks.push(m);
                }
            }
        }
    }
}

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

    /// Locates every point and groups the points by block: fills `sorted`,
    /// the buckets (`keys`, `first_piece`, `masks`) and their `pieces`.
    fn bucket<P: Payload>(
        &mut self,
        sorted: &mut Vec<Rec<P>>,
        geometry: &GridGeometry,
        points: &[Vec3],
        payload: &(impl Fn(usize) -> P + Sync),
        clock: &mut PhaseClock,
    ) -> Result<(), GridError> {
        let n = points.len();
        let len = chunk_len(n);
        let nc = n.div_ceil(len);
        if self.chunks.len() < nc {
            self.chunks.resize_with(nc, ChunkScratch::default);
        }
        sorted.resize(n, Rec::default());
        self.chunks[..nc]
            .par_iter_mut()
            .zip(sorted.par_chunks_mut(len))
            .zip(points.par_chunks(len))
            .enumerate()
            .for_each(|(ci, ((cs, out), pts))| cs.sort(geometry, pts, ci * len, payload, out));
        clock.lap(&mut self.phases, "locate+sort", true);
        let chunks = &self.chunks[..nc];
        if chunks.iter().any(|c| c.failed) {
            // Report the first bad point, whatever the thread count.
            let i = points
                .iter()
                .position(|p| geometry.locate(p).is_none())
                .unwrap_or(0);
            return Err(geometry
                .try_locate(i, &points[i])
                .err()
                .unwrap_or(GridError::BadVertex([0; 3])));
        }
        // Cut the key space into ranges at sampled keys and merge each
        // range's pieces from every chunk in parallel (by key, then chunk).
        self.splitters.clear();
        for c in chunks {
            let step = c.order.len().div_ceil(SAMPLES_PER_CHUNK).max(1);
            self.splitters.extend(c.order.iter().step_by(step).map(|e| e.0));
        }
        self.splitters.sort_unstable();
        let step = self.splitters.len().div_ceil(RANGES).max(1);
        let mut cuts: Vec<u64> = self.splitters.iter().copied().step_by(step).skip(1).collect();
        cuts.dedup();
        cuts.push(u64::MAX);
        if self.ranges.len() < cuts.len() {
            self.ranges.resize_with(cuts.len(), RangeScratch::default);
        }
        let ranges = &mut self.ranges[..cuts.len()];
        ranges.par_iter_mut().enumerate().for_each(|(r, rs)| {
            let lo = if r == 0 { 0 } else { cuts[r - 1] };
            rs.merge(chunks, lo, cuts[r]);
        });
        clock.lap(&mut self.phases, "merge", true);
        // Concatenate the ranges (in key order).
        self.pieces.clear();
        self.keys.clear();
        self.first_piece.clear();
        self.masks.clear();
        for rs in ranges.iter() {
            let base = self.pieces.len() as u32;
            self.first_piece.extend(rs.first.iter().map(|&f| f + base));
            self.pieces.extend_from_slice(&rs.pieces);
            self.keys.extend_from_slice(&rs.keys);
            self.masks.extend_from_slice(&rs.masks);
        }
        self.first_piece.push(self.pieces.len() as u32);
        clock.lap(&mut self.phases, "concat", false);
        Ok(())
    }

    /// Adds `C` channels of per-point values, tent-weighted, to `C` grids.
    fn splat_channels<G: Grid, P: Payload, const C: usize>(
        &mut self,
        grids: [&mut G; C],
        points_world: &[Vec3],
        payload: impl Fn(usize) -> P + Sync,
    ) -> Result<(), GridError> {
        for g in &grids[1..] {
            check_geometry(grids[0], g)?;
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
#[allow(clippy::type_complexity)]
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

/// Scatters every bucket into its tile (`C` channels, channel-major).
fn scatter_tiles<P: Payload, const C: usize>(
    tiles: &mut Vec<f32>,
    first: &[u32],
    pieces: &[Piece],
    chunks: &[ChunkScratch],
    sorted: &[Rec<P>],
) {
    let nb = first.len().saturating_sub(1);
    tiles.resize(nb * C * TILE_LEN, 0.0);
    tiles[..nb * C * TILE_LEN]
        .par_chunks_mut(C * TILE_LEN)
        .enumerate()
        .for_each(|(b, tile)| {
            tile.fill(0.0);
            for p in &pieces[first[b] as usize..first[b + 1] as usize] {
                let c = &chunks[p.chunk as usize];
                let start = c.first + c.begin[p.bucket as usize] as usize;
                let count = c.counts[p.bucket as usize] as usize;
                for l in &sorted[start..start + count] {
                    let lx = (l.local & 7) as usize;
                    let ly = ((l.local >> 3) & 7) as usize;
                    let lz = (l.local >> 6) as usize;
                    let base = lx + TILE * (ly + TILE * lz);
                    let w = crate::CellPoint {
                        lower: [0; 3],
                        frac: l.frac,
                    }
                    .weights();
                    let v = l.payload.channels();
                    for (c, &vc) in v[..C].iter().enumerate() {
                        let t = &mut tile[c * TILE_LEN..(c + 1) * TILE_LEN];
                        for k in 0..8 {
                            t[base + CORNER_OFFSETS[k]] += w[k] * vc;
                        }
                    }
                }
            }
        });
}

/// The destination blocks (canonical order) and, for each, the bucket
/// reaching it from each offset: a merge of the 8 bucket lists shifted by
/// `d`, each sorted because shifting preserves key order.
fn plan_destinations(keys: &[u64], masks: &[u8], dest: &mut Vec<BlockCoord>, sources: &mut Vec<[u32; 8]>) {
    dest.clear();
    sources.clear();
    let nb = keys.len();
    // Cursor into the bucket list per offset, at the next bucket whose
    // mask has bit d.
    let next = |d: usize, mut i: usize| {
        while i < nb && masks[i] & (1 << d) == 0 {
            i += 1;
        }
        i
    };
    let mut cur: [usize; 8] = std::array::from_fn(|d| next(d, 0));
    loop {
        let mut min = u64::MAX;
        for (d, &i) in cur.iter().enumerate() {
            if i < nb {
                min = min.min(keys[i] + key_offset(d));
            }
        }
        if min == u64::MAX {
            break;
        }
        let mut src = [u32::MAX; 8];
        for (d, i) in cur.iter_mut().enumerate() {
            if *i < nb && keys[*i] + key_offset(d) == min {
                src[d] = *i as u32;
                *i = next(d, *i + 1);
            }
        }
        dest.push(key_block(min));
        sources.push(src);
    }
}

/// Adds the part of a source tile at offset `d` (bit `dx + 2dy + 4dz`) below
/// the destination block to that block: along each axis the tile's layers
/// 0..8 are the source block's own and layer 8 is local 0 of the next.
#[inline]
fn gather(out: &mut Block, tile: &[f32], d: usize) {
    let r = |bit: usize| if d & bit == 0 { (0usize, 8usize) } else { (8, 9) };
    let ((y0, y1), (z0, z1)) = (r(2), r(4));
    for tz in z0..z1 {
        for ty in y0..y1 {
            let trow = &tile[TILE * (ty + TILE * tz)..][..TILE];
            let orow = &mut out[8 * ((ty & 7) + 8 * (tz & 7))..][..8];
            if d & 1 == 0 {
                for (o, t) in orow.iter_mut().zip(&trow[..8]) {
                    *o += t;
                }
            } else {
                orow[0] += trow[8];
            }
        }
    }
}

fn check_geometry<G: Grid>(a: &G, b: &G) -> Result<(), GridError> {
    if a.geometry() == b.geometry() {
        Ok(())
    } else {
        Err(GridError::GeometryMismatch(format!(
            "{:?} vs {:?}",
            a.geometry(),
            b.geometry()
        )))
    }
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

/// Adds density and momentum `w(p_i, v) * v_i` (DESIGN 1.2) of points with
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Block coordinates a splat can meet: located points lie within
    /// `MAX_GRID_COORD` cells, their blocks within `2^19`, destinations one more.
    const EDGE: i32 = (1 << 19) + 1;

    #[test]
    fn sort_keys_follow_canonical_order_and_shift_by_offsets() {
        let coords = [-EDGE, -EDGE + 1, -7, -1, 0, 1, 5, EDGE - 2, EDGE - 1];
        let mut blocks = Vec::new();
        for &z in &coords {
            for &y in &coords {
                for &x in &coords {
                    blocks.push([x, y, z]);
                }
            }
        }
        for &b in &blocks {
            assert_eq!(key_block(sort_key(b)), b);
            for d in 0..8 {
                let n = [
                    b[0] + (d as i32 & 1),
                    b[1] + ((d as i32 >> 1) & 1),
                    b[2] + (d as i32 >> 2),
                ];
                if n.iter().all(|&c| c < EDGE) {
                    assert_eq!(sort_key(n), sort_key(b) + key_offset(d), "{b:?} + {d}");
                }
            }
        }
        let mut by_key = blocks.clone();
        by_key.sort_unstable_by_key(|&b| sort_key(b));
        let mut canonical = blocks;
        canonical.sort_unstable_by_key(crate::block_order);
        assert_eq!(by_key, canonical);
    }

    #[test]
    fn reach_masks_are_the_blocks_the_cell_corners_fall_in() {
        for local in 0..512usize {
            let l = [local & 7, (local >> 3) & 7, local >> 6];
            let mut want = 0u8;
            for corner in 0..8usize {
                let d: usize = (0..3)
                    .map(|a| usize::from(l[a] + ((corner >> a) & 1) == 8) << a)
                    .sum();
                want |= 1 << d;
            }
            assert_eq!(reach_mask(local), want, "local {l:?}");
        }
    }

    #[test]
    fn destination_plan_matches_a_brute_force_search() {
        // Buckets of a small shell with assorted reach masks.
        let mut buckets: Vec<(BlockCoord, u8)> = Vec::new();
        let mut state = 12345u32;
        for z in -3..3 {
            for y in -3..3 {
                for x in -3..3 {
                    state = state.wrapping_mul(1_103_515_245).wrapping_add(12345);
                    if (x * x + y * y + z * z) % 3 == 0 {
                        buckets.push(([x, y, z], reach_mask((state >> 16) as usize % 512)));
                    }
                }
            }
        }
        buckets.sort_unstable_by_key(|b| sort_key(b.0));
        let keys: Vec<u64> = buckets.iter().map(|b| sort_key(b.0)).collect();
        let masks: Vec<u8> = buckets.iter().map(|b| b.1).collect();
        let (mut dest, mut sources) = (Vec::new(), Vec::new());
        plan_destinations(&keys, &masks, &mut dest, &mut sources);
        let mut want: Vec<BlockCoord> = Vec::new();
        for &(b, m) in &buckets {
            for d in 0..8i32 {
                if m & (1 << d) != 0 {
                    want.push([b[0] + (d & 1), b[1] + ((d >> 1) & 1), b[2] + (d >> 2)]);
                }
            }
        }
        want.sort_unstable_by_key(crate::block_order);
        want.dedup();
        assert_eq!(dest, want);
        for (t, src) in dest.iter().zip(&sources) {
            for d in 0..8i32 {
                let from = [t[0] - (d & 1), t[1] - ((d >> 1) & 1), t[2] - (d >> 2)];
                let expect = buckets
                    .iter()
                    .position(|&(b, m)| b == from && m & (1 << d) != 0)
                    .map_or(u32::MAX, |i| i as u32);
                assert_eq!(src[d as usize], expect, "{t:?} from {d}");
            }
        }
    }

    #[test]
    fn chunks_are_equal_and_a_multiple_of_four() {
        assert_eq!(chunk_len(0), 1);
        assert_eq!(chunk_len(3), 1);
        for n in [100usize, 16_384, 65_536, 65_537, 182_400, 1_000_000] {
            let len = chunk_len(n);
            let k = n.div_ceil(len);
            assert!(len <= CHUNK, "n {n}: len {len}");
            assert_eq!(k % 4, 0, "n {n}: {k} chunks of {len}");
            // Only the last chunk is shorter, by less than one point per chunk.
            assert!(n - (k - 1) * len + k >= len, "n {n}: {k} chunks of {len}");
        }
        assert_eq!(chunk_len(182_400), 15_200);
    }
}
