//! 8^3 block addressing shared by the marching arena and the stored SDF.
//!
//! A node `[x, y, z]` lives in block `[x >> 3, y >> 3, z >> 3]` at local index
//! `(x & 7) + 8 (y & 7) + 64 (z & 7)`; arithmetic shifts make this work for
//! negative indices too.

/// Nodes per block edge.
pub(crate) const BLOCK_DIM: i32 = 8;
/// Nodes per block.
pub(crate) const BLOCK_LEN: usize = 512;

/// The block key and local index of a node.
#[inline]
pub(crate) fn split(ijk: [i32; 3]) -> ([i32; 3], usize) {
    (
        [ijk[0] >> 3, ijk[1] >> 3, ijk[2] >> 3],
        ((ijk[0] & 7) | ((ijk[1] & 7) << 3) | ((ijk[2] & 7) << 6)) as usize,
    )
}

/// The node at `local` inside block `key`.
#[inline]
pub(crate) fn join(key: [i32; 3], local: usize) -> [i32; 3] {
    let l = local as i32;
    [
        key[0] * BLOCK_DIM + (l & 7),
        key[1] * BLOCK_DIM + ((l >> 3) & 7),
        key[2] * BLOCK_DIM + (l >> 6),
    ]
}

/// Unit steps for the six face directions, in the order -x, +x, -y, +y, -z, +z.
pub(crate) const DIRS: [[i32; 3]; 6] = [
    [-1, 0, 0],
    [1, 0, 0],
    [0, -1, 0],
    [0, 1, 0],
    [0, 0, -1],
    [0, 0, 1],
];

#[inline]
pub(crate) fn step(ijk: [i32; 3], dir: usize) -> [i32; 3] {
    let d = DIRS[dir];
    [ijk[0] + d[0], ijk[1] + d[1], ijk[2] + d[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_join_round_trip_including_negative_indices() {
        for ijk in [[0, 0, 0], [7, 8, 9], [-1, -8, -9], [-17, 23, -64], [100, -3, 5]] {
            let (key, local) = split(ijk);
            assert!(local < BLOCK_LEN);
            assert_eq!(join(key, local), ijk);
        }
        assert_eq!(split([-1, 0, 0]).0, [-1, 0, 0]);
        assert_eq!(split([-8, 0, 0]).0, [-1, 0, 0]);
        assert_eq!(split([-9, 0, 0]).0, [-2, 0, 0]);
    }
}
