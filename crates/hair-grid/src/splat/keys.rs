//! Block sort keys: a block coordinate packed into a `u64` whose integer
//! order is the canonical block order, so blocks can be sorted and merged as
//! plain integers, and whose neighbour `b + (dx, dy, dz)` is a constant
//! offset away, so the blocks a tent stencil reaches are found without
//! hashing.

use crate::BlockCoord;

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
pub(super) fn sort_key(b: BlockCoord) -> u64 {
    ((b[2] + KEY_BIAS) as u64) << (2 * KEY_BITS)
        | ((b[1] + KEY_BIAS) as u64) << KEY_BITS
        | (b[0] + KEY_BIAS) as u64
}

/// The block of a [`sort_key`].
#[inline]
pub(super) fn key_block(k: u64) -> BlockCoord {
    [
        (k & KEY_MASK) as i32 - KEY_BIAS,
        ((k >> KEY_BITS) & KEY_MASK) as i32 - KEY_BIAS,
        (k >> (2 * KEY_BITS)) as i32 - KEY_BIAS,
    ]
}

/// `sort_key(b + (dx, dy, dz)) - sort_key(b)` for `d = dx + 2dy + 4dz`.
#[inline]
pub(super) fn key_offset(d: usize) -> u64 {
    (d as u64 & 1) | (((d as u64 >> 1) & 1) << KEY_BITS) | ((d as u64 >> 2) << (2 * KEY_BITS))
}

/// The blocks `b + d` a point of block `b` reaches, as a mask over
/// `d = dx + 2dy + 4dz`: every subset of the axes on which its cell's lower
/// corner is on the block's last layer.
#[inline]
pub(super) fn reach_mask(local: usize) -> u8 {
    let axes = usize::from(local & 7 == 7)
        | (usize::from((local >> 3) & 7 == 7) << 1)
        | (usize::from(local >> 6 == 7) << 2);
    // Subsets of `axes`, precomputed: bit `sub` set when `sub & !axes == 0`.
    const SUBSETS: [u8; 8] = [0x01, 0x03, 0x05, 0x0F, 0x11, 0x33, 0x55, 0xFF];
    SUBSETS[axes]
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
}
