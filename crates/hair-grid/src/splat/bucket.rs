//! Grouping points by block before anything is scattered: each chunk of
//! points is located and counting-sorted by block, then the chunks' block
//! lists are merged into one list in canonical block order. Hashing each
//! stencil corner instead would cost a lookup per corner, and as a block is
//! visited by strands from all over the groom, mostly a cache and TLB miss
//! per lookup; bucketed, each block is scattered by one task from
//! contiguous records.

use hair_core::Vec3;
use rayon::prelude::*;

use super::keys::{reach_mask, sort_key};
use super::{PhaseClock, Splatter};
use crate::hash::{BlockKey, BlockMap};
use crate::{BlockCoord, GridError, GridGeometry, block_of, local_index};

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

/// A point as the scatter reads it, stored in bucket order so the scatter
/// streams through memory (gathering by index missed the cache on 2 of 3
/// points here: a block is visited by strands from all over the groom).
/// Records are 16 bytes for density and 28 with momentum.
#[derive(Clone, Copy, Default)]
pub(super) struct Rec<P> {
    pub(super) frac: [f32; 3],
    pub(super) local: u32,
    pub(super) payload: P,
}

/// What a point carries besides its position: nothing (density) or its
/// velocity (momentum channels).
pub(super) trait Payload: Copy + Default + Send + Sync {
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
pub(super) struct ChunkScratch {
    /// Block sort key to chunk-local bucket id.
    map: BlockMap<u32>,
    /// Per chunk-local bucket: sort key, first point (within the chunk's
    /// slice of the sorted records), point count, reach mask.
    keys: Vec<u64>,
    pub(super) begin: Vec<u32>,
    pub(super) counts: Vec<u32>,
    masks: Vec<u8>,
    /// The chunk's points as located.
    located: Vec<Local>,
    /// `(sort key, chunk-local bucket)`, by key.
    order: Vec<(u64, u32)>,
    /// Index of the chunk's first point.
    pub(super) first: usize,
    /// Set when a point of the chunk could not be located.
    failed: bool,
}

impl ChunkScratch {
    pub(super) fn memory_bytes(&self) -> usize {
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
pub(super) struct Piece {
    key: u64,
    pub(super) chunk: u32,
    pub(super) bucket: u32,
}

/// Key ranges merged in parallel when numbering the blocks, at most.
const RANGES: usize = 16;
/// Keys sampled per chunk to choose the range boundaries.
const SAMPLES_PER_CHUNK: usize = 64;

/// The blocks of one key range `[lo, hi)`: every chunk's pieces in the
/// range, sorted by (block, chunk), and the runs of equal blocks.
#[derive(Default)]
pub(super) struct RangeScratch {
    pieces: Vec<Piece>,
    keys: Vec<u64>,
    /// First piece of each block, within this range.
    first: Vec<u32>,
    masks: Vec<u8>,
}

impl RangeScratch {
    pub(super) fn memory_bytes(&self) -> usize {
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

impl Splatter {
    /// Locates every point and groups the points by block: fills `sorted`,
    /// the buckets (`keys`, `first_piece`, `masks`) and their `pieces`.
    pub(super) fn bucket<P: Payload>(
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
}

#[cfg(test)]
mod tests {
    use super::*;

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
