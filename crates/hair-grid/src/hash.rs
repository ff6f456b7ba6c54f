//! The hash of packed block keys used by every block table in the crate.
//!
//! Block coordinates are packed into one `u64` (21 bits per axis) and mixed
//! with the splitmix64 finalizer. hashbrown takes the bucket index
//! from the low bits of the hash and a 7-bit tag from the top bits, so both
//! ends must depend on every key bit: an identity or plain multiplicative
//! hash leaves the tags constant on packed keys, and lookups then degrade to
//! long probe sequences (about 5x slower lookups). The tests check the
//! bucket and tag spread on shell-shaped key sets, as hair produces.

use std::hash::{BuildHasher, Hash, Hasher};

use crate::BlockCoord;

const AXIS_BITS: u32 = 21;
const AXIS_MASK: u64 = (1 << AXIS_BITS) - 1;

/// Packs block coordinates into one `u64`, 21 bits per axis (two's complement,
/// so coordinates in `[-2^20, 2^20)` are distinct).
#[inline]
pub fn pack_block_key(b: BlockCoord) -> u64 {
    (b[0] as u64 & AXIS_MASK)
        | ((b[1] as u64 & AXIS_MASK) << AXIS_BITS)
        | ((b[2] as u64 & AXIS_MASK) << (2 * AXIS_BITS))
}

/// Mixes a packed key with the splitmix64 finalizer (xor-shift, multiply,
/// twice): every output bit depends on every key bit. One folded multiply
/// was tried first and clumped the low bits of the ~350 blocks of Sintel at
/// 4 mm cells (chi-square 6 per degree of freedom; see the tests).
#[inline]
pub fn mix_block_key(k: u64) -> u64 {
    let mut z = k ^ 0x243F_6A88_85A3_08D3;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A block coordinate as a hash-table key (stored packed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BlockKey(pub u64);

impl BlockKey {
    /// The key of block `b`.
    #[inline]
    pub fn new(b: BlockCoord) -> Self {
        BlockKey(pack_block_key(b))
    }
}

impl Hash for BlockKey {
    #[inline]
    fn hash<H: Hasher>(&self, state: &mut H) {
        state.write_u64(self.0);
    }
}

/// Builds [`BlockHasher`]s (stateless, so every table hashes alike and runs
/// are reproducible).
#[derive(Clone, Copy, Debug, Default)]
pub struct BlockHashBuilder;

impl BuildHasher for BlockHashBuilder {
    type Hasher = BlockHasher;
    #[inline]
    fn build_hasher(&self) -> BlockHasher {
        BlockHasher(0)
    }
}

/// Hasher for [`BlockKey`]: one [`mix_block_key`] per `write_u64`.
#[derive(Clone, Copy, Debug, Default)]
pub struct BlockHasher(u64);

impl Hasher for BlockHasher {
    #[inline]
    fn finish(&self) -> u64 {
        self.0
    }

    #[inline]
    fn write_u64(&mut self, k: u64) {
        self.0 = mix_block_key(self.0.rotate_left(5) ^ k);
    }

    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }
}

/// A hash map from block keys, hashed with [`BlockHashBuilder`].
pub type BlockMap<V> = hashbrown::HashMap<BlockKey, V, BlockHashBuilder>;

/// How evenly a hash spreads a key set over what hashbrown uses: chi-square
/// per degree of freedom (about 1 for a uniform spread, much larger for a
/// clumped one).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HashSpread {
    /// Over 16-bucket probe groups of a table sized as hashbrown sizes it
    /// (low hash bits).
    pub groups: f64,
    /// Over the 128 values of the 7-bit tag (top hash bits).
    pub tags: f64,
}

fn chi2_per_dof(counts: &[u32]) -> f64 {
    let n: u64 = counts.iter().map(|&c| u64::from(c)).sum();
    let e = n as f64 / counts.len() as f64;
    let chi: f64 = counts.iter().map(|&c| (f64::from(c) - e).powi(2) / e).sum();
    chi / (counts.len() - 1) as f64
}

/// Measures how `hash` (applied to packed keys) spreads `keys`, for tests
/// with real key patterns and for diagnosing a slow table.
pub fn hash_spread(keys: &[BlockCoord], hash: impl Fn(u64) -> u64) -> HashSpread {
    // hashbrown sizes its table to the next power of two >= 8/7 * n.
    let buckets = (keys.len() * 8 / 7).next_power_of_two().max(32);
    let groups = buckets / 16;
    let mut per_group = vec![0u32; groups];
    let mut per_tag = vec![0u32; 128];
    for b in keys {
        let h = hash(pack_block_key(*b));
        per_group[(h as usize & (buckets - 1)) / 16] += 1;
        per_tag[(h >> 57) as usize] += 1;
    }
    HashSpread {
        groups: chi2_per_dof(&per_group),
        tags: chi2_per_dof(&per_tag),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Blocks of a spherical shell of radius `r` blocks, about `thickness` thick.
    pub(crate) fn shell_blocks(r: f64, thickness: f64, centre: BlockCoord) -> Vec<BlockCoord> {
        let n = (r + thickness).ceil() as i32 + 1;
        let mut out = Vec::new();
        for z in -n..=n {
            for y in -n..=n {
                for x in -n..=n {
                    let d = f64::from(x * x + y * y + z * z).sqrt();
                    if (d - r).abs() <= thickness / 2.0 {
                        out.push([x + centre[0], y + centre[1], z + centre[2]]);
                    }
                }
            }
        }
        out
    }

    #[test]
    fn packed_keys_are_distinct_for_negative_and_large_coordinates() {
        let a = pack_block_key([-1, 0, 0]);
        let b = pack_block_key([(1 << 20) - 1, 0, 0]);
        let c = pack_block_key([0, -1, 0]);
        assert_ne!(a, b);
        assert_ne!(a, c);
        assert_ne!(
            pack_block_key([-(1 << 20), 5, -7]),
            pack_block_key([(1 << 20) - 1, 5, -7])
        );
    }

    #[test]
    fn hash_spreads_shell_keys_over_buckets_and_tags() {
        // Hair-like block sets: thin shells at the origin and far from it,
        // and a flat slab (one z layer), the worst case for packed keys.
        let mut cases = vec![
            shell_blocks(14.0, 2.0, [0, 0, 0]),
            shell_blocks(30.0, 1.0, [1250, -1250, 700]),
            shell_blocks(8.0, 3.0, [-5, -5, -5]),
        ];
        cases.push((0..64).flat_map(|y| (0..64).map(move |x| [x, y, 3])).collect());
        for keys in &cases {
            let HashSpread { groups, tags } = hash_spread(keys, mix_block_key);
            // A uniform hash gives about 1; allow a wide margin for noise.
            assert!(
                groups < 3.0,
                "{} keys: bucket-group chi2/dof {groups}",
                keys.len()
            );
            assert!(tags < 3.0, "{} keys: tag chi2/dof {tags}", keys.len());
        }
    }

    #[test]
    fn identity_hash_fails_the_spread_check() {
        // The check above must be able to fail: the identity on packed keys
        // puts every tag in bin 0 (the failure mode measured as 5x slower).
        let keys = shell_blocks(14.0, 2.0, [0, 0, 0]);
        let tags = hash_spread(&keys, |k| k).tags;
        assert!(tags > 50.0, "identity tags chi2/dof {tags}");
    }

    #[test]
    fn map_finds_every_shell_key() {
        let keys = shell_blocks(20.0, 2.0, [3, -900, 17]);
        let mut map = BlockMap::default();
        for (i, b) in keys.iter().enumerate() {
            map.insert(BlockKey::new(*b), i);
        }
        assert_eq!(map.len(), keys.len());
        for (i, b) in keys.iter().enumerate() {
            assert_eq!(map.get(&BlockKey::new(*b)), Some(&i));
        }
    }
}
