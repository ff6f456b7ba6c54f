//! The hashed sparse-block backend: 8^3 blocks in an arena, found through one
//! hash table at the top level.

use rayon::prelude::*;

use crate::grid::{BLOCK_LEN, disjoint_mut};
use crate::hash::{BlockKey, BlockMap};
use crate::{Block, BlockCoord, Grid, GridError, GridGeometry, block_order};

/// Sparse grid: only blocks that were written hold memory.
///
/// Blocks live in one `Vec<[f32; 512]>` arena (no box per block) and a
/// hashbrown table maps packed block keys to arena indices
/// ([`crate::hash`]). Within a block, access is array arithmetic: algorithms
/// look a block up once and then work on all its vertices. Clearing keeps
/// the arena's blocks for reuse (their old values are never read: a reused
/// block is refilled or overwritten when activated), so a grid cleared and
/// refilled every step neither allocates nor pays a serial zeroing pass.
#[derive(Debug)]
pub struct SparseGrid {
    geometry: GridGeometry,
    background: f32,
    index: BlockMap<u32>,
    /// Active blocks, by arena index; `blocks[coords.len()..]` are spare.
    coords: Vec<BlockCoord>,
    blocks: Vec<Block>,
}

impl Clone for SparseGrid {
    fn clone(&self) -> Self {
        SparseGrid {
            geometry: self.geometry,
            background: self.background,
            index: self.index.clone(),
            coords: self.coords.clone(),
            blocks: self.blocks[..self.coords.len()].to_vec(),
        }
    }
}

impl SparseGrid {
    /// An empty sparse grid with background 0.
    pub fn new(geometry: GridGeometry) -> Self {
        Self::with_background(geometry, 0.0)
    }

    /// An empty sparse grid whose inactive vertices read as `background`.
    pub fn with_background(geometry: GridGeometry, background: f32) -> Self {
        SparseGrid {
            geometry,
            background,
            index: BlockMap::default(),
            coords: Vec::new(),
            blocks: Vec::new(),
        }
    }

    /// The arena index of block `b` (activated if needed) and whether it
    /// was inactive; a fresh block's values are unspecified.
    fn slot(&mut self, b: BlockCoord) -> (usize, bool) {
        let next = self.coords.len() as u32;
        let i = *self.index.entry(BlockKey::new(b)).or_insert(next);
        let fresh = i == next;
        if fresh {
            self.coords.push(b);
        }
        (i as usize, fresh)
    }

    /// Grows the arena to hold every active block (new blocks hold the
    /// background, written in parallel).
    fn grow_arena(&mut self) {
        let missing = self.coords.len().saturating_sub(self.blocks.len());
        if missing > 0 {
            self.blocks
                .par_extend(rayon::iter::repeat_n([self.background; BLOCK_LEN], missing));
        }
    }

    fn check(b: BlockCoord) -> Result<(), GridError> {
        // Packed keys hold 21 bits per axis.
        if b.iter().all(|&c| (-(1 << 20)..(1 << 20)).contains(&c)) {
            Ok(())
        } else {
            Err(GridError::BadVertex(crate::block_origin(b)))
        }
    }
}

impl Grid for SparseGrid {
    #[inline]
    fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    #[inline]
    fn background(&self) -> f32 {
        self.background
    }

    #[inline]
    fn block(&self, b: BlockCoord) -> Option<&Block> {
        self.index
            .get(&BlockKey::new(b))
            .map(|&i| &self.blocks[i as usize])
    }

    #[inline]
    fn block_mut(&mut self, b: BlockCoord) -> Result<&mut Block, GridError> {
        Self::check(b)?;
        let (i, fresh) = self.slot(b);
        if i >= self.blocks.len() {
            self.blocks.push([self.background; BLOCK_LEN]);
        } else if fresh {
            self.blocks[i].fill(self.background);
        }
        Ok(&mut self.blocks[i])
    }

    fn activate_blocks(&mut self, keys: &[BlockCoord]) -> Result<Vec<(&mut Block, bool)>, GridError> {
        keys.iter().try_for_each(|&b| Self::check(b))?;
        self.index.reserve(keys.len());
        self.coords.reserve(keys.len());
        let indices: Vec<(usize, bool)> = keys.iter().map(|&b| self.slot(b)).collect();
        self.grow_arena();
        disjoint_mut(
            &mut self.blocks[..self.coords.len()],
            &indices,
            keys,
            self.background,
        )
    }

    fn active_blocks(&self) -> Vec<BlockCoord> {
        let mut v = self.coords.clone();
        v.sort_unstable_by_key(block_order);
        v
    }

    fn active_block_count(&self) -> usize {
        self.coords.len()
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.blocks.capacity() * std::mem::size_of::<Block>()
            + self.coords.capacity() * std::mem::size_of::<BlockCoord>()
            + self.index.allocation_size()
    }

    fn clear(&mut self) {
        // The arena's blocks stay as spare blocks for the next activations.
        self.index.clear();
        self.coords.clear();
    }

    fn empty_like(&self) -> Self {
        Self::with_background(self.geometry, self.background)
    }
}
