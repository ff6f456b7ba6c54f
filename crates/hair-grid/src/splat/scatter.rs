//! The scatter and gather halves of a splat: each bucket's points are
//! tent-weighted into a private padded 9^3 tile (paper eq. 1, the 8 corner
//! weights of a point's cell), then every destination block adds the (at
//! most 8) tiles that overlap it, in a fixed order, so the sums do not
//! depend on the thread count.

use rayon::prelude::*;

use super::bucket::{ChunkScratch, Payload, Piece, Rec};
use super::keys::{key_block, key_offset};
use crate::{Block, BlockCoord};

/// Tile edge: a block plus the `+1` layer the tent stencil reaches.
pub(super) const TILE: usize = 9;
pub(super) const TILE_LEN: usize = TILE * TILE * TILE;
/// Tile offsets of the 8 cell corners, in `CellPoint::weights` order.
const CORNER_OFFSETS: [usize; 8] = [0, 1, 9, 10, 81, 82, 90, 91];

/// Scatters every bucket into its tile (`C` channels, channel-major).
pub(super) fn scatter_tiles<P: Payload, const C: usize>(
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
pub(super) fn plan_destinations(
    keys: &[u64],
    masks: &[u8],
    dest: &mut Vec<BlockCoord>,
    sources: &mut Vec<[u32; 8]>,
) {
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
pub(super) fn gather(out: &mut Block, tile: &[f32], d: usize) {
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

#[cfg(test)]
mod tests {
    use super::super::keys::{reach_mask, sort_key};
    use super::*;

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
}
