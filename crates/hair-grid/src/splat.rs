//! Tent splatting of points into grids (paper eq. 1), in parallel and
//! deterministically.
//!
//! Points are bucketed by block before anything is scattered (CRATES.md 1d:
//! hashing per corner was 4-10x slower than dense); see [`Splatter`].

use hair_core::Vec3;
use rayon::prelude::*;

use crate::hash::{BlockKey, BlockMap};
use crate::{Block, BlockCoord, Grid, GridError, GridGeometry, block_of, block_order, local_index};

/// Tile edge: a block plus the `+1` layer the tent stencil reaches.
const TILE: usize = 9;
const TILE_LEN: usize = TILE * TILE * TILE;
/// Tile offsets of the 8 cell corners, in `CellPoint::weights` order.
const CORNER_OFFSETS: [usize; 8] = [0, 1, 9, 10, 81, 82, 90, 91];
/// Points located per parallel task.
const CHUNK: usize = 4096;

/// A point located relative to the block of its cell.
#[derive(Clone, Copy, Default)]
struct Located {
    block: BlockCoord,
    /// `lx + 8 * (ly + 8 * lz)` of the cell's lower corner within the block.
    local: u16,
    frac: [f32; 3],
}

/// A point as the scatter reads it, stored in bucket order so the scatter
/// streams through memory (gathering by index missed the cache on 2 of 3
/// points here: a block is visited by strands from all over the groom).
/// Records are 16 bytes for density and 28 with momentum: the scatter into
/// bucket order is the most memory-bound step.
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

/// What one chunk of points found: its distinct blocks in order of first
/// appearance and how many of its points fall in each.
#[derive(Default)]
struct ChunkBuckets {
    keys: Vec<BlockCoord>,
    counts: Vec<u32>,
    /// Set when a point of the chunk could not be located.
    failed: bool,
}

/// Reusable scratch memory for splatting (located points, the bucket
/// order, per-block tiles). Splatting through one `Splatter` per simulation
/// avoids reallocating (and page-faulting) megabytes every step; the free
/// functions [`splat_density`] and [`splat_momentum`] make a fresh one.
///
/// The method: points are located in `f64` and bucketed by the block of
/// their cell's lower corner with a counting sort done per fixed-size chunk
/// (buckets numbered by first appearance, points kept in input order within
/// a bucket); each bucket is scattered into a private padded 9^3 tile; each
/// destination block then gathers the (at most 8) tiles overlapping it in a
/// fixed order. No arithmetic depends on the thread count, so 1 and 2
/// threads give bit-identical grids, and both backends give bit-identical
/// grids because they run the same arithmetic.
#[derive(Default)]
pub struct Splatter {
    located: Vec<Located>,
    /// Chunk-local bucket of each point.
    local_bucket: Vec<u32>,
    /// Points grouped by bucket, for density and for momentum splats.
    sorted_density: Vec<Rec<()>>,
    sorted_momentum: Vec<Rec<[f32; 3]>>,
    start: Vec<u32>,
    keys: Vec<BlockCoord>,
    index: BlockMap<u32>,
    tiles: Vec<f32>,
    masks: Vec<u8>,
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
            seconds: (now - self.last).as_secs_f64(),
        });
        self.last = now;
    }
}

impl std::fmt::Debug for Splatter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Splatter")
            .field("points", &self.located.len())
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
        self.located.capacity() * std::mem::size_of::<Located>()
            + self.local_bucket.capacity() * 4
            + self.sorted_density.capacity() * std::mem::size_of::<Rec<()>>()
            + self.sorted_momentum.capacity() * std::mem::size_of::<Rec<[f32; 3]>>()
            + self.start.capacity() * 4
            + self.keys.capacity() * std::mem::size_of::<BlockCoord>()
            + self.index.allocation_size()
            + self.tiles.capacity() * 4
            + self.masks.capacity()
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

    /// Locates every point and groups the points by block.
    fn bucket<P: Payload>(
        &mut self,
        sorted: &mut Vec<Rec<P>>,
        geometry: &GridGeometry,
        points: &[Vec3],
        payload: &(impl Fn(usize) -> P + Sync),
        clock: &mut PhaseClock,
    ) -> Result<(), GridError> {
        let n = points.len();
        self.located.resize(n, Located::default());
        self.local_bucket.resize(n, 0);
        // Locate, and bucket within each fixed-size chunk, in parallel.
        let chunks: Vec<ChunkBuckets> = self
            .located
            .par_chunks_mut(CHUNK)
            .zip(self.local_bucket.par_chunks_mut(CHUNK))
            .zip(points.par_chunks(CHUNK))
            .map(|((loc, lb), pts)| {
                let mut cb = ChunkBuckets::default();
                let mut map: BlockMap<u32> = BlockMap::with_capacity_and_hasher(256, Default::default());
                // Strand-ordered points mostly stay in one block: skip the hash then.
                let mut last: Option<(BlockCoord, u32)> = None;
                for ((l, b), p) in loc.iter_mut().zip(lb.iter_mut()).zip(pts) {
                    let Some(c) = geometry.locate(p) else {
                        cb.failed = true;
                        continue;
                    };
                    *l = Located {
                        block: block_of(c.lower),
                        local: local_index(c.lower) as u16,
                        frac: c.frac,
                    };
                    let id = match last {
                        Some((k, id)) if k == l.block => id,
                        _ => {
                            let next = cb.keys.len() as u32;
                            let id = *map.entry(BlockKey::new(l.block)).or_insert(next);
                            if id == next {
                                cb.keys.push(l.block);
                                cb.counts.push(0);
                            }
                            last = Some((l.block, id));
                            id
                        }
                    };
                    cb.counts[id as usize] += 1;
                    *b = id;
                }
                cb
            })
            .collect();
        clock.lap(&mut self.phases, "locate", true);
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
        // Number buckets by first appearance over the chunks in order, and
        // give each (chunk, bucket) pair its place within the bucket.
        self.keys.clear();
        self.index.clear();
        let mut counts: Vec<u32> = Vec::new();
        let mut chunk_offsets: Vec<Vec<u32>> = Vec::with_capacity(chunks.len());
        let mut chunk_global: Vec<Vec<u32>> = Vec::with_capacity(chunks.len());
        for cb in &chunks {
            let mut offs = Vec::with_capacity(cb.keys.len());
            let mut glob = Vec::with_capacity(cb.keys.len());
            for (k, &c) in cb.keys.iter().zip(&cb.counts) {
                let next = self.keys.len() as u32;
                let g = *self.index.entry(BlockKey::new(*k)).or_insert(next);
                if g == next {
                    self.keys.push(*k);
                    counts.push(0);
                }
                offs.push(counts[g as usize]);
                glob.push(g);
                counts[g as usize] += c;
            }
            chunk_offsets.push(offs);
            chunk_global.push(glob);
        }
        self.start.clear();
        self.start.push(0);
        let mut acc = 0u32;
        for c in &counts {
            acc += c;
            self.start.push(acc);
        }
        // Cut the output into one piece per (bucket, chunk) pair, in bucket
        // then chunk order, and hand each chunk its pieces: the chunks then
        // fill disjoint pieces in parallel, in the order a sequential
        // counting sort would.
        // (chunk, local bucket) pairs grouped by global bucket, chunks in
        // order within a bucket: a counting sort over the pairs.
        let nb = self.keys.len();
        let mut pair_start = vec![0u32; nb + 1];
        for glob in &chunk_global {
            for &g in glob {
                pair_start[g as usize + 1] += 1;
            }
        }
        for g in 0..nb {
            pair_start[g + 1] += pair_start[g];
        }
        let mut fill = pair_start.clone();
        let mut pairs = vec![(0u32, 0u32); pair_start[nb] as usize];
        for (ci, glob) in chunk_global.iter().enumerate() {
            for (l, &g) in glob.iter().enumerate() {
                pairs[fill[g as usize] as usize] = (ci as u32, l as u32);
                fill[g as usize] += 1;
            }
        }
        sorted.resize(n, Rec::default());
        let mut pieces: Vec<Vec<std::slice::IterMut<'_, Rec<P>>>> =
            chunks.iter().map(|c| Vec::with_capacity(c.keys.len())).collect();
        // Each chunk's pieces must be indexed by its local bucket id: fill
        // placeholders first, then swap the real pieces in.
        for (p, c) in pieces.iter_mut().zip(&chunks) {
            p.resize_with(c.keys.len(), || [].iter_mut());
        }
        let mut rest: &mut [Rec<P>] = &mut sorted[..n];
        for &(ci, l) in &pairs {
            let count = chunks[ci as usize].counts[l as usize] as usize;
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(count);
            pieces[ci as usize][l as usize] = head.iter_mut();
            rest = tail;
        }
        clock.lap(&mut self.phases, "number", false);
        let located = &self.located;
        self.local_bucket
            .par_chunks(CHUNK)
            .zip(pieces.par_iter_mut())
            .enumerate()
            .for_each(|(ci, (lb, pcs))| {
                for (j, &l) in lb.iter().enumerate() {
                    let i = ci * CHUNK + j;
                    let loc = &located[i];
                    if let Some(slot) = pcs[l as usize].next() {
                        *slot = Rec {
                            frac: loc.frac,
                            local: u32::from(loc.local),
                            payload: payload(i),
                        };
                    }
                }
            });
        clock.lap(&mut self.phases, "fill", true);
        Ok(())
    }

    /// Scatters every bucket into its tile (`C` channels, channel-major) and
    /// records, per bucket, the mask of the 8 blocks `key + (dx, dy, dz)`
    /// (bit `dx + 2dy + 4dz`) that its tile reaches.
    fn scatter_tiles<P: Payload, const C: usize>(&mut self, sorted: &[Rec<P>]) {
        let nb = self.keys.len();
        self.tiles.resize(nb * C * TILE_LEN, 0.0);
        self.masks.resize(nb, 0);
        let start = &self.start;
        self.tiles[..nb * C * TILE_LEN]
            .par_chunks_mut(C * TILE_LEN)
            .zip(self.masks[..nb].par_iter_mut())
            .enumerate()
            .for_each(|(b, (tile, mask))| {
                tile.fill(0.0);
                let mut spill = 0u8;
                for l in &sorted[start[b] as usize..start[b + 1] as usize] {
                    let lx = (l.local & 7) as usize;
                    let ly = ((l.local >> 3) & 7) as usize;
                    let lz = (l.local >> 6) as usize;
                    let axes = u8::from(lx == 7) | (u8::from(ly == 7) << 1) | (u8::from(lz == 7) << 2);
                    spill |= 1 << axes;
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
                // A point whose cell touches the +x and +y faces reaches the
                // blocks +x, +y and +x+y: every subset of its spill axes.
                let mut m = 0u8;
                for s in 0..8u8 {
                    if spill & (1 << s) != 0 {
                        for sub in 0..8u8 {
                            if sub & !s == 0 {
                                m |= 1 << sub;
                            }
                        }
                    }
                }
                *mask = m;
            });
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
        self.bucket(
            &mut sorted,
            grids[0].geometry(),
            points_world,
            &payload,
            &mut clock,
        )?;
        self.scatter_tiles::<P, C>(&sorted);
        *P::buffer(self) = sorted;
        clock.lap(&mut self.phases, "scatter", true);

        let mut dest: Vec<BlockCoord> = Vec::new();
        for (key, &m) in self.keys.iter().zip(&self.masks) {
            for d in 0..8 {
                if m & (1 << d) != 0 {
                    dest.push([key[0] + (d & 1), key[1] + ((d >> 1) & 1), key[2] + (d >> 2)]);
                }
            }
        }
        dest.sort_unstable_by_key(block_order);
        dest.dedup();
        clock.lap(&mut self.phases, "dest", false);
        // Sources of each destination, in the fixed order d = 0..8.
        let (index, masks) = (&self.index, &self.masks);
        let sources: Vec<[u32; 8]> = dest
            .par_iter()
            .map(|b| {
                std::array::from_fn(|d| {
                    let d = d as i32;
                    let src = [b[0] - (d & 1), b[1] - ((d >> 1) & 1), b[2] - (d >> 2)];
                    match index.get(&BlockKey::new(src)) {
                        Some(&s) if masks[s as usize] & (1 << d) != 0 => s,
                        _ => u32::MAX,
                    }
                })
            })
            .collect();
        clock.lap(&mut self.phases, "sources", true);

        let tiles = &self.tiles;
        let phases = &mut self.phases;
        for (c, grid) in grids.into_iter().enumerate() {
            let blocks = grid.blocks_mut(&dest)?;
            clock.lap(phases, "activate", false);
            blocks
                .into_par_iter()
                .zip(sources.par_iter())
                .for_each(|(out, src)| {
                    for (d, &s) in src.iter().enumerate() {
                        if s == u32::MAX {
                            continue;
                        }
                        let tile = &tiles[(s as usize * C + c) * TILE_LEN..][..TILE_LEN];
                        gather(out, tile, d);
                    }
                });
            clock.lap(phases, "gather", true);
        }
        Ok(())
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
