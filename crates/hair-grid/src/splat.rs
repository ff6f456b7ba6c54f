//! Tent splatting of points into grids (paper eq. 1), in parallel and
//! deterministically.
//!
//! The method (CRATES.md 1d): points are located in `f64`, bucketed by the
//! block of their cell's lower corner with a counting sort (buckets in order
//! of first appearance, points in input order within a bucket), each bucket
//! is scattered into a private padded 9^3 tile, and each destination block
//! then gathers from the (at most 8) tiles that overlap it in a fixed order.
//! No step's arithmetic depends on the thread count, so 1 and 2 threads give
//! bit-identical grids, and both backends give bit-identical grids because
//! they run the same arithmetic.

use hair_core::Vec3;
use rayon::prelude::*;

use crate::hash::{BlockKey, BlockMap};
use crate::{BlockCoord, Grid, GridError, GridGeometry, block_order};

/// Tile edge: a block plus the `+1` layer the tent stencil reaches.
const TILE: usize = 9;
const TILE_LEN: usize = TILE * TILE * TILE;
/// Tile offsets of the 8 cell corners, in `CellPoint::weights` order.
const CORNER_OFFSETS: [usize; 8] = [0, 1, 9, 10, 81, 82, 90, 91];
/// Points located per parallel task.
const CHUNK: usize = 4096;

/// A point located relative to the block of its cell.
#[derive(Clone, Copy)]
struct Located {
    block: BlockCoord,
    /// `lx + 8 * (ly + 8 * lz)` of the cell's lower corner within the block.
    local: u16,
    frac: [f32; 3],
}

/// Points grouped by block: `order[start[b]..start[b + 1]]` are the indices
/// of the points of bucket `b`, whose block is `keys[b]`.
struct Buckets {
    located: Vec<Located>,
    keys: Vec<BlockCoord>,
    index: BlockMap<u32>,
    start: Vec<u32>,
    order: Vec<u32>,
}

fn locate_all(geometry: &GridGeometry, points: &[Vec3]) -> Result<Vec<Located>, GridError> {
    let located: Vec<Option<Located>> = points
        .par_chunks(CHUNK)
        .flat_map_iter(|chunk| {
            chunk.iter().map(|p| {
                geometry.locate(p).map(|c| Located {
                    block: crate::block_of(c.lower),
                    local: crate::local_index(c.lower) as u16,
                    frac: c.frac,
                })
            })
        })
        .collect();
    // Report the first bad point, whatever the thread count.
    if let Some(i) = located.iter().position(Option::is_none) {
        return Err(geometry
            .try_locate(i, &points[i])
            .err()
            .unwrap_or(GridError::BadVertex([0; 3])));
    }
    Ok(located.into_iter().flatten().collect())
}

fn bucket(geometry: &GridGeometry, points: &[Vec3]) -> Result<Buckets, GridError> {
    let located = locate_all(geometry, points)?;
    let mut index = BlockMap::default();
    let mut keys = Vec::new();
    let mut counts: Vec<u32> = Vec::new();
    let mut bucket_of = Vec::with_capacity(located.len());
    // Strand-ordered points mostly stay in one block: skip the hash then.
    let mut last: Option<(BlockCoord, u32)> = None;
    for l in &located {
        let b = match last {
            Some((k, b)) if k == l.block => b,
            _ => {
                let next = keys.len() as u32;
                let b = *index.entry(BlockKey::new(l.block)).or_insert(next);
                if b == next {
                    keys.push(l.block);
                    counts.push(0);
                }
                last = Some((l.block, b));
                b
            }
        };
        counts[b as usize] += 1;
        bucket_of.push(b);
    }
    let mut start = Vec::with_capacity(keys.len() + 1);
    let mut acc = 0u32;
    start.push(0);
    for c in &counts {
        acc += c;
        start.push(acc);
    }
    let mut fill: Vec<u32> = start[..keys.len()].to_vec();
    let mut order = vec![0u32; located.len()];
    for (i, &b) in bucket_of.iter().enumerate() {
        order[fill[b as usize] as usize] = i as u32;
        fill[b as usize] += 1;
    }
    Ok(Buckets {
        located,
        keys,
        index,
        start,
        order,
    })
}

/// Scatters every bucket into its tile (`C` channels, channel-major) and
/// returns the tiles and, per bucket, the mask of the 8 blocks
/// `key + (dx, dy, dz)` (bit `dx + 2dy + 4dz`) that its tile reaches.
fn scatter_tiles<const C: usize>(
    buckets: &Buckets,
    values: &(impl Fn(usize) -> [f32; C] + Sync),
) -> (Vec<f32>, Vec<u8>) {
    let nb = buckets.keys.len();
    let mut tiles = vec![0f32; nb * C * TILE_LEN];
    let mut masks = vec![0u8; nb];
    tiles
        .par_chunks_mut(C * TILE_LEN)
        .zip(masks.par_iter_mut())
        .enumerate()
        .for_each(|(b, (tile, mask))| {
            let range = buckets.start[b] as usize..buckets.start[b + 1] as usize;
            let mut spill = 0u8;
            for &i in &buckets.order[range] {
                let l = &buckets.located[i as usize];
                let lx = usize::from(l.local & 7);
                let ly = usize::from((l.local >> 3) & 7);
                let lz = usize::from(l.local >> 6);
                let axes = u8::from(lx == 7) | (u8::from(ly == 7) << 1) | (u8::from(lz == 7) << 2);
                spill |= 1 << axes;
                let base = lx + TILE * (ly + TILE * lz);
                let w = crate::CellPoint {
                    lower: [0; 3],
                    frac: l.frac,
                }
                .weights();
                let v = values(i as usize);
                for (c, &vc) in v.iter().enumerate() {
                    let t = &mut tile[c * TILE_LEN..(c + 1) * TILE_LEN];
                    for k in 0..8 {
                        t[base + CORNER_OFFSETS[k]] += w[k] * vc;
                    }
                }
            }
            // A point whose cell touches the +x and +y faces reaches the blocks
            // +x, +y and +x+y: every subset of its spill axes.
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
    (tiles, masks)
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

/// Adds `C` channels of per-point values, tent-weighted, to `C` grids.
fn splat_channels<G: Grid, const C: usize>(
    grids: [&mut G; C],
    points_world: &[Vec3],
    values: impl Fn(usize) -> [f32; C] + Sync,
) -> Result<(), GridError> {
    for g in &grids[1..] {
        check_geometry(grids[0], g)?;
    }
    let buckets = bucket(grids[0].geometry(), points_world)?;
    let (tiles, masks) = scatter_tiles::<C>(&buckets, &values);

    let mut dest: Vec<BlockCoord> = Vec::new();
    for (key, &m) in buckets.keys.iter().zip(&masks) {
        for d in 0..8 {
            if m & (1 << d) != 0 {
                dest.push([key[0] + (d & 1), key[1] + ((d >> 1) & 1), key[2] + (d >> 2)]);
            }
        }
    }
    dest.sort_unstable_by_key(block_order);
    dest.dedup();
    // Sources of each destination, in the fixed order d = 0..8.
    let sources: Vec<[u32; 8]> = dest
        .iter()
        .map(|b| {
            std::array::from_fn(|d| {
                let d = d as i32;
                let src = [b[0] - (d & 1), b[1] - ((d >> 1) & 1), b[2] - (d >> 2)];
                match buckets.index.get(&BlockKey::new(src)) {
                    Some(&s) if masks[s as usize] & (1 << d) != 0 => s,
                    _ => u32::MAX,
                }
            })
        })
        .collect();

    for (c, grid) in grids.into_iter().enumerate() {
        let blocks = grid.blocks_mut(&dest)?;
        blocks
            .into_par_iter()
            .zip(sources.par_iter())
            .for_each(|(out, src)| {
                for (d, &s) in src.iter().enumerate() {
                    if s == u32::MAX {
                        continue;
                    }
                    let tile = &tiles[(s as usize * C + c) * TILE_LEN..][..TILE_LEN];
                    // Along each axis the tile's layers 0..8 land on local 0..8
                    // of the source block and layer 8 on local 0 of the next.
                    let r = |bit: usize| if d & bit == 0 { (0usize, 8usize) } else { (8, 9) };
                    let ((x0, x1), (y0, y1), (z0, z1)) = (r(1), r(2), r(4));
                    for tz in z0..z1 {
                        for ty in y0..y1 {
                            let trow = TILE * (ty + TILE * tz);
                            let orow = 8 * ((ty & 7) + 8 * (tz & 7));
                            for tx in x0..x1 {
                                out[orow + (tx & 7)] += tile[trow + tx];
                            }
                        }
                    }
                }
            });
    }
    Ok(())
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
    splat_channels::<G, 1>([density], points_world, |_| [1.0])
}

/// Adds density and momentum `w(p_i, v) * v_i` (DESIGN 1.2) of points with
/// velocities to four grids in one pass. Velocity is then `momentum /
/// density` where the density is positive ([`crate::VelocityGrid`]).
pub fn splat_momentum<G: Grid>(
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
    splat_channels::<G, 4>([density, mx, my, mz], points_world, |i| {
        let v = velocities[i];
        [1.0, v.x, v.y, v.z]
    })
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
