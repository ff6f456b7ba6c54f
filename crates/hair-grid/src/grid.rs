//! The grid trait: a scalar field on grid vertices stored in 8^3 blocks.

use rayon::prelude::*;

use crate::{GridError, GridGeometry, Vertex};

/// Vertices per block edge.
pub const BLOCK_DIM: i32 = 8;
/// Vertices per block (`8^3`).
pub const BLOCK_LEN: usize = 512;
/// One block of values, `x` fastest, then `y`, then `z`
/// (local index `lx + 8 * (ly + 8 * lz)`).
pub type Block = [f32; BLOCK_LEN];
/// Integer coordinates of a block: block `b` holds vertices `8*b .. 8*b + 7`.
pub type BlockCoord = [i32; 3];

/// The block holding vertex `v`.
#[inline]
pub fn block_of(v: Vertex) -> BlockCoord {
    v.map(|c| c >> 3)
}

/// The index of vertex `v` inside its block.
#[inline]
pub fn local_index(v: Vertex) -> usize {
    ((v[0] & 7) | ((v[1] & 7) << 3) | ((v[2] & 7) << 6)) as usize
}

/// The lowest vertex of block `b`.
#[inline]
pub fn block_origin(b: BlockCoord) -> Vertex {
    b.map(|c| c * BLOCK_DIM)
}

/// The vertex at local index `i` of block `b`.
#[inline]
pub fn block_vertex(b: BlockCoord, i: usize) -> Vertex {
    let i = i as i32;
    [
        b[0] * BLOCK_DIM + (i & 7),
        b[1] * BLOCK_DIM + ((i >> 3) & 7),
        b[2] * BLOCK_DIM + (i >> 6),
    ]
}

/// Sort key giving the canonical block order (z, then y, then x), the order
/// of [`Grid::active_blocks`].
#[inline]
pub fn block_order(b: &BlockCoord) -> (i32, i32, i32) {
    (b[2], b[1], b[0])
}

/// A scalar field on the vertices of a [`GridGeometry`], stored in 8^3 blocks.
///
/// Blocks are *active* once written; inactive vertices read as
/// [`Grid::background`]. Every algorithm of the crate (splatting, sampling,
/// smoothing, density targets, export) is written once against this trait;
/// [`crate::DenseGrid`] and [`crate::SparseGrid`] differ only in how a block
/// is found (array arithmetic versus one hash lookup) and what memory they
/// hold, so they give bit-identical results.
pub trait Grid: Send + Sync {
    /// Placement of the grid in world space.
    fn geometry(&self) -> &GridGeometry;

    /// Value of every inactive vertex (0 for densities).
    fn background(&self) -> f32;

    /// The values of block `b`, if it is active.
    fn block(&self, b: BlockCoord) -> Option<&Block>;

    /// The values of block `b`, activating it (filled with the background)
    /// if needed. A dense grid refuses blocks outside its box.
    fn block_mut(&mut self, b: BlockCoord) -> Result<&mut Block, GridError>;

    /// Mutable access to several distinct blocks at once (activating them),
    /// in the order of `keys`, so they can be filled in parallel. Repeated
    /// keys are an error. Newly activated blocks hold the background (filled
    /// in parallel on the current rayon pool).
    fn blocks_mut(&mut self, keys: &[BlockCoord]) -> Result<Vec<&mut Block>, GridError> {
        let bg = self.background();
        Ok(self
            .activate_blocks(keys)?
            .into_par_iter()
            .map(|(blk, fresh)| {
                if fresh {
                    blk.fill(bg);
                }
                blk
            })
            .collect())
    }

    /// Like [`Grid::blocks_mut`], but without initialising newly activated
    /// blocks: each block comes with `true` if it was inactive, and its
    /// values are then unspecified (left from before a [`Grid::clear`]), so
    /// the caller must write every value of it. Lets a caller that
    /// overwrites whole blocks (splatting, filters) skip a serial pass of
    /// zeroing, or do it in parallel while the block is in cache.
    fn activate_blocks(&mut self, keys: &[BlockCoord]) -> Result<Vec<(&mut Block, bool)>, GridError>;

    /// The active blocks in canonical order ([`block_order`]).
    fn active_blocks(&self) -> Vec<BlockCoord>;

    /// Number of active blocks.
    fn active_block_count(&self) -> usize;

    /// Bytes of heap and inline memory held by the grid.
    fn memory_bytes(&self) -> usize;

    /// Deactivates every block (all vertices read as the background again).
    fn clear(&mut self);

    /// An empty grid of the same backend, geometry, background and (for a
    /// dense grid) box.
    fn empty_like(&self) -> Self
    where
        Self: Sized;

    /// Value at vertex `v` (the background when its block is inactive).
    #[inline]
    fn get(&self, v: Vertex) -> f32 {
        self.block(block_of(v))
            .map_or(self.background(), |b| b[local_index(v)])
    }

    /// Sets vertex `v`, activating its block.
    #[inline]
    fn set(&mut self, v: Vertex, value: f32) -> Result<(), GridError> {
        self.block_mut(block_of(v))?[local_index(v)] = value;
        Ok(())
    }

    /// Adds to vertex `v`, activating its block.
    #[inline]
    fn add(&mut self, v: Vertex, value: f32) -> Result<(), GridError> {
        self.block_mut(block_of(v))?[local_index(v)] += value;
        Ok(())
    }

    /// The values at the 8 corners of the cell with lower corner `lower`, in
    /// the corner order of [`crate::CellPoint::weights`]. One block lookup
    /// when the cell lies inside one block (343 of 512 cells), otherwise one
    /// per distinct block the cell touches (2, 4 or 8).
    #[inline]
    fn cell_values(&self, lower: Vertex) -> [f32; 8] {
        let bg = self.background();
        let b0 = block_of(lower);
        let i = local_index(lower);
        // Which axes cross into the next block.
        let cross = [lower[0] & 7 == 7, lower[1] & 7 == 7, lower[2] & 7 == 7];
        if !(cross[0] || cross[1] || cross[2]) {
            return match self.block(b0) {
                None => [bg; 8],
                Some(b) => [
                    b[i],
                    b[i + 1],
                    b[i + 8],
                    b[i + 9],
                    b[i + 64],
                    b[i + 65],
                    b[i + 72],
                    b[i + 73],
                ],
            };
        }
        // The (up to 8) blocks touched, indexed by block offset bits.
        let mut blocks: [Option<&Block>; 8] = [None; 8];
        for (k, slot) in blocks.iter_mut().enumerate() {
            let d = [k & 1, (k >> 1) & 1, k >> 2];
            if (0..3).all(|a| d[a] == 0 || cross[a]) {
                *slot = self.block([b0[0] + d[0] as i32, b0[1] + d[1] as i32, b0[2] + d[2] as i32]);
            }
        }
        let l = [lower[0] & 7, lower[1] & 7, lower[2] & 7];
        std::array::from_fn(|c| {
            let d = [c & 1, (c >> 1) & 1, c >> 2];
            let mut bk = 0;
            let mut local = 0;
            for a in 0..3 {
                let x = l[a] as usize + d[a];
                if x == 8 {
                    bk |= 1 << a;
                } else {
                    local += x << (3 * a);
                }
            }
            blocks[bk].map_or(bg, |b| b[local])
        })
    }

    /// Sum of all values in active blocks, accumulated in `f64` in block order.
    fn total(&self) -> f64 {
        self.active_blocks()
            .iter()
            .filter_map(|&b| self.block(b))
            .map(|blk| blk.iter().map(|&x| f64::from(x)).sum::<f64>())
            .sum()
    }
}

/// Hands out disjoint `&mut` references to `slots[i]` for the `(i, fresh)`
/// pairs of `indices`, in order, each with its `fresh` flag. Shared by both
/// backends' [`Grid::activate_blocks`]. On a repeated slot the fresh blocks
/// are filled with `background` (so no stale values become visible) and
/// the repeated key is the error.
pub(crate) fn disjoint_mut<'a>(
    slots: &'a mut [Block],
    indices: &[(usize, bool)],
    keys: &[BlockCoord],
    background: f32,
) -> Result<Vec<(&'a mut Block, bool)>, GridError> {
    let mut seen = vec![false; slots.len()];
    for (&(i, _), &k) in indices.iter().zip(keys) {
        if std::mem::replace(&mut seen[i], true) {
            fill_fresh(slots, indices, background);
            return Err(GridError::DuplicateBlock(k));
        }
    }
    let mut all: Vec<Option<&'a mut Block>> = slots.iter_mut().map(Some).collect();
    indices
        .iter()
        .zip(keys)
        .map(|(&(i, fresh), &k)| {
            all[i]
                .take()
                .map(|b| (b, fresh))
                .ok_or(GridError::DuplicateBlock(k))
        })
        .collect()
}

/// Fills the fresh blocks of `indices` with `background` (error paths of
/// [`Grid::activate_blocks`]: activated blocks must not expose stale values).
pub(crate) fn fill_fresh(slots: &mut [Block], indices: &[(usize, bool)], background: f32) {
    for &(i, fresh) in indices {
        if fresh {
            slots[i].fill(background);
        }
    }
}

/// A reader that remembers the block it last read from and the seven blocks
/// above it (+x, +y, +z and their combinations), each looked up on first
/// need, for walking points in strand or block order: consecutive hair
/// vertices mostly share a block, and a cell on a block's upper faces reads
/// its neighbours from the cache instead of from the hash. Reads equal
/// [`Grid::cell_values`] exactly.
#[derive(Debug)]
pub struct BlockReader<'a, G: Grid + ?Sized> {
    grid: &'a G,
    background: f32,
    base: Option<BlockCoord>,
    /// Block `base + (k & 1, k >> 1 & 1, k >> 2)` in slot `k`; the outer
    /// `None` until it is looked up.
    slots: [Option<Option<&'a Block>>; 8],
}

impl<'a, G: Grid + ?Sized> BlockReader<'a, G> {
    /// A reader over `grid` with an empty cache.
    pub fn new(grid: &'a G) -> Self {
        BlockReader {
            grid,
            background: grid.background(),
            base: None,
            slots: [None; 8],
        }
    }

    /// The block in slot `k` of the current base.
    #[inline]
    fn slot(&mut self, base: BlockCoord, k: usize) -> Option<&'a Block> {
        if let Some(b) = self.slots[k] {
            return b;
        }
        let d = [k & 1, (k >> 1) & 1, k >> 2].map(|d| d as i32);
        let b = self.grid.block([base[0] + d[0], base[1] + d[1], base[2] + d[2]]);
        self.slots[k] = Some(b);
        b
    }

    /// [`Grid::cell_values`], through the cache.
    #[inline(always)]
    pub fn cell_values(&mut self, lower: Vertex) -> [f32; 8] {
        let base = block_of(lower);
        if self.base != Some(base) {
            self.base = Some(base);
            self.slots = [None; 8];
        }
        let bg = self.background;
        let l = lower.map(|c| (c & 7) as usize);
        if l.iter().all(|&c| c != 7) {
            return match self.slot(base, 0) {
                None => [bg; 8],
                Some(x) => {
                    let i = local_index(lower);
                    [
                        x[i],
                        x[i + 1],
                        x[i + 8],
                        x[i + 9],
                        x[i + 64],
                        x[i + 65],
                        x[i + 72],
                        x[i + 73],
                    ]
                }
            };
        }
        self.straddling(base, l)
    }

    /// [`Self::cell_values`] of a cell on a block's upper faces (a third
    /// of the cells of 8^3 blocks), out of line so that the common case
    /// inlines into its callers.
    #[inline(never)]
    fn straddling(&mut self, base: BlockCoord, l: [usize; 3]) -> [f32; 8] {
        // Per axis, the (neighbour bit, local coordinate) of the lower and
        // upper corner: the upper one is in the next block when l is 7.
        let step = |a: usize| -> [(usize, usize); 2] {
            let up = if l[a] == 7 { (1 << a, 0) } else { (0, l[a] + 1) };
            [(0, l[a]), up]
        };
        let (sx, sy, sz) = (step(0), step(1), step(2));
        let mut out = [self.background; 8];
        for (c, o) in out.iter_mut().enumerate() {
            let (x, y, z) = (sx[c & 1], sy[(c >> 1) & 1], sz[c >> 2]);
            if let Some(b) = self.slot(base, x.0 | y.0 | z.0) {
                *o = b[x.1 | (y.1 << 3) | (z.1 << 6)];
            }
        }
        out
    }
}
