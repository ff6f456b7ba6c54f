//! The dense reference backend: every block of a fixed box is allocated up
//! front and found by array arithmetic.

use crate::grid::{BLOCK_LEN, disjoint_mut, fill_fresh};
use crate::{Block, BlockCoord, Grid, GridError, GridGeometry, Vertex, block_of};
use hair_core::Vec3;

/// Dense grid over a fixed box of blocks.
///
/// All memory is allocated at construction; blocks still become *active*
/// when first written, so [`Grid::active_blocks`] and every algorithm behave
/// exactly as on [`crate::SparseGrid`]. Writes outside the box are refused
/// with [`GridError::OutOfBounds`]. [`Grid::clear`] only deactivates blocks;
/// their values are reset when they are activated again (in parallel by the
/// splat), so clearing costs no pass over memory.
#[derive(Clone, Debug)]
pub struct DenseGrid {
    geometry: GridGeometry,
    background: f32,
    bmin: BlockCoord,
    bdims: [i32; 3],
    blocks: Vec<Block>,
    active: Vec<bool>,
    active_count: usize,
}

impl DenseGrid {
    /// A dense grid covering vertices `vmin ..= vmax` (rounded out to whole
    /// blocks), background 0.
    pub fn new(geometry: GridGeometry, vmin: Vertex, vmax: Vertex) -> Result<Self, GridError> {
        Self::with_background(geometry, vmin, vmax, 0.0)
    }

    /// Like [`DenseGrid::new`] with inactive vertices reading as `background`.
    pub fn with_background(
        geometry: GridGeometry,
        vmin: Vertex,
        vmax: Vertex,
        background: f32,
    ) -> Result<Self, GridError> {
        let bmin = block_of(vmin);
        let bmax = block_of(vmax);
        let bdims: [i32; 3] = std::array::from_fn(|k| (bmax[k] - bmin[k] + 1).max(0));
        let n: u64 = bdims.iter().map(|&d| d as u64).product();
        let bytes = n * std::mem::size_of::<Block>() as u64;
        let too_large = GridError::TooLarge { blocks: n, bytes };
        if bytes > isize::MAX as u64 {
            return Err(too_large);
        }
        let mut blocks = Vec::new();
        blocks.try_reserve_exact(n as usize).map_err(|_| too_large)?;
        blocks.resize(n as usize, [background; BLOCK_LEN]);
        Ok(DenseGrid {
            geometry,
            background,
            bmin,
            bdims,
            blocks,
            active: vec![false; n as usize],
            active_count: 0,
        })
    }

    /// A dense grid holding every stencil vertex of `points` plus `pad`
    /// vertices on each side (an empty box for no points).
    pub fn covering(geometry: GridGeometry, points: &[Vec3], pad: i32) -> Result<Self, GridError> {
        match geometry.vertex_bounds(points, pad)? {
            Some((lo, hi)) => Self::new(geometry, lo, hi),
            None => Self::new(geometry, [0; 3], [-1; 3]),
        }
    }

    /// Bytes a dense grid over vertices `vmin ..= vmax` would take, without
    /// allocating it.
    pub fn bytes_for_box(vmin: Vertex, vmax: Vertex) -> u64 {
        let (bmin, bmax) = (block_of(vmin), block_of(vmax));
        (0..3)
            .map(|k| (bmax[k] - bmin[k] + 1).max(0) as u64)
            .product::<u64>()
            * std::mem::size_of::<Block>() as u64
    }

    /// Lowest and highest block of the box (inclusive).
    pub fn block_box(&self) -> (BlockCoord, BlockCoord) {
        (
            self.bmin,
            std::array::from_fn(|k| self.bmin[k] + self.bdims[k] - 1),
        )
    }

    #[inline]
    fn slot(&self, b: BlockCoord) -> Option<usize> {
        let r: [i32; 3] = std::array::from_fn(|k| b[k].wrapping_sub(self.bmin[k]));
        if (0..3).all(|k| (0..self.bdims[k]).contains(&r[k])) {
            Some(((r[2] * self.bdims[1] + r[1]) * self.bdims[0] + r[0]) as usize)
        } else {
            None
        }
    }

    fn out_of_bounds(&self, b: BlockCoord) -> GridError {
        let (min, max) = self.block_box();
        GridError::OutOfBounds { block: b, min, max }
    }

    /// Activates block `b`: its slot, and whether it was inactive (its
    /// values are then stale and must be overwritten).
    fn activate(&mut self, b: BlockCoord) -> Result<(usize, bool), GridError> {
        let i = self.slot(b).ok_or_else(|| self.out_of_bounds(b))?;
        let fresh = !self.active[i];
        if fresh {
            self.active[i] = true;
            self.active_count += 1;
        }
        Ok((i, fresh))
    }
}

impl Grid for DenseGrid {
    fn geometry(&self) -> &GridGeometry {
        &self.geometry
    }

    fn background(&self) -> f32 {
        self.background
    }

    #[inline]
    fn block(&self, b: BlockCoord) -> Option<&Block> {
        self.slot(b).filter(|&i| self.active[i]).map(|i| &self.blocks[i])
    }

    #[inline]
    fn block_mut(&mut self, b: BlockCoord) -> Result<&mut Block, GridError> {
        let (i, fresh) = self.activate(b)?;
        let blk = &mut self.blocks[i];
        if fresh {
            blk.fill(self.background);
        }
        Ok(blk)
    }

    fn activate_blocks(&mut self, keys: &[BlockCoord]) -> Result<Vec<(&mut Block, bool)>, GridError> {
        let mut indices = Vec::with_capacity(keys.len());
        for &b in keys {
            match self.activate(b) {
                Ok(x) => indices.push(x),
                Err(e) => {
                    fill_fresh(&mut self.blocks, &indices, self.background);
                    return Err(e);
                }
            }
        }
        disjoint_mut(&mut self.blocks, &indices, keys, self.background)
    }

    fn active_blocks(&self) -> Vec<BlockCoord> {
        // Slots are laid out z-major, so slot order is the canonical order.
        let [dx, dy, _] = self.bdims;
        (0..self.blocks.len())
            .filter(|&i| self.active[i])
            .map(|i| {
                let i = i as i32;
                [
                    self.bmin[0] + i % dx,
                    self.bmin[1] + (i / dx) % dy,
                    self.bmin[2] + i / (dx * dy),
                ]
            })
            .collect()
    }

    fn active_block_count(&self) -> usize {
        self.active_count
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + self.blocks.capacity() * std::mem::size_of::<Block>()
            + self.active.capacity()
    }

    fn clear(&mut self) {
        // Values stay as they are (inactive blocks read as the background
        // and are refilled when activated): clearing costs no memory pass.
        self.active.fill(false);
        self.active_count = 0;
    }

    fn empty_like(&self) -> Self {
        let n = self.blocks.len();
        DenseGrid {
            geometry: self.geometry,
            background: self.background,
            bmin: self.bmin,
            bdims: self.bdims,
            blocks: vec![[self.background; BLOCK_LEN]; n],
            active: vec![false; n],
            active_count: 0,
        }
    }
}
