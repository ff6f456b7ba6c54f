//! Narrow-band fast marching on a block arena.
//!
//! The arena allocates 8^3 blocks on demand (only where the band goes) and
//! links each block to its six face neighbours, so a stencil step is an index
//! computation, never a hash lookup; hashing happens only when a block is
//! created. Distances are unsigned and in cells while marching; the sign of
//! every node is a flag. Both sides of the shell march together from the
//! frozen interface nodes.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use hair_grid::hash::{BlockKey, BlockMap};

use crate::LevelSetError;
#[cfg(test)]
use crate::blocks::join;
use crate::blocks::{BLOCK_LEN, split, step};

/// Marker for "no block" in the link table and "no node" for ids.
pub(crate) const NONE: u32 = u32::MAX;
/// At most 2^23 blocks, so a node id `block << 9 | local` fits in a `u32`.
const MAX_BLOCKS: usize = 1 << 23;
/// Block coordinates must fit hair-grid's packed keys (21 bits per axis).
const MAX_BLOCK_COORD: i32 = 1 << 20;

pub(crate) const FAR: u8 = 0;
pub(crate) const TRIAL: u8 = 1;
pub(crate) const KNOWN: u8 = 2;
const STATE: u8 = 3;
/// The node's sign is known (set for every node the march touched).
pub(crate) const HAS_SIGN: u8 = 4;
/// The node is inside the shell (density above the iso value).
pub(crate) const INSIDE: u8 = 8;
/// The node awaits its initial distance (used only while initialising).
pub(crate) const PENDING: u8 = 16;

/// Accuracy of the upwind difference in the eikonal update.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Order {
    /// First-order upwind differences.
    First,
    /// Second-order upwind differences where two upwind nodes are known
    /// (Sethian's scheme), falling back to first order elsewhere.
    #[default]
    Second,
}

/// Blocks of marching state, linked to their face neighbours.
pub(crate) struct Arena {
    /// Block keys in allocation order.
    pub keys: Vec<[i32; 3]>,
    lookup: BlockMap<u32>,
    /// Face neighbours of each block, in `blocks::DIRS` order.
    links: Vec<[u32; 6]>,
    /// Unsigned distance in cells; infinite where not yet reached.
    pub dist: Vec<[f32; BLOCK_LEN]>,
    pub flags: Vec<[u8; BLOCK_LEN]>,
    /// The block of the last `node` call.
    last: Option<([i32; 3], u32)>,
}

/// Local-index stride and the local coordinate's shift for each axis.
const STRIDE: [u32; 3] = [1, 8, 64];
const SHIFT: [u32; 3] = [0, 3, 6];

impl Arena {
    pub(crate) fn new() -> Self {
        Self {
            keys: Vec::new(),
            lookup: BlockMap::default(),
            links: Vec::new(),
            dist: Vec::new(),
            flags: Vec::new(),
            last: None,
        }
    }

    /// The block with this key, created (and linked) if absent.
    pub(crate) fn block(&mut self, key: [i32; 3]) -> Result<u32, LevelSetError> {
        if let Some(&b) = self.lookup.get(&BlockKey::new(key)) {
            return Ok(b);
        }
        if self.keys.len() >= MAX_BLOCKS
            || key
                .iter()
                .any(|c| !(-MAX_BLOCK_COORD..MAX_BLOCK_COORD).contains(c))
        {
            return Err(LevelSetError::BandTooLarge {
                blocks: self.keys.len(),
            });
        }
        let b = self.keys.len() as u32;
        let mut links = [NONE; 6];
        for (dir, link) in links.iter_mut().enumerate() {
            if let Some(&nb) = self.lookup.get(&BlockKey::new(step(key, dir))) {
                *link = nb;
                // The neighbour sees this block in the opposite direction.
                self.links[nb as usize][dir ^ 1] = b;
            }
        }
        self.keys.push(key);
        self.lookup.insert(BlockKey::new(key), b);
        self.links.push(links);
        self.dist.push([f32::INFINITY; BLOCK_LEN]);
        self.flags.push([FAR; BLOCK_LEN]);
        Ok(b)
    }

    /// The id of a node, creating its block if absent.
    pub(crate) fn node(&mut self, ijk: [i32; 3]) -> Result<u32, LevelSetError> {
        let (key, local) = split(ijk);
        // Consecutive requests mostly hit the same block: skip the hash then.
        let b = match self.last {
            Some((k, b)) if k == key => b,
            _ => {
                let b = self.block(key)?;
                self.last = Some((key, b));
                b
            }
        };
        Ok(b << 9 | local as u32)
    }

    /// The grid index of a node id.
    #[cfg(test)]
    pub(crate) fn ijk(&self, id: u32) -> [i32; 3] {
        join(self.keys[(id >> 9) as usize], (id & 511) as usize)
    }

    /// The face neighbour of `id` in direction `dir`, or `NONE` if its block does not exist.
    #[inline]
    fn neighbor(&self, id: u32, dir: usize) -> u32 {
        let axis = dir >> 1;
        let local = id & 511;
        let c = (local >> SHIFT[axis]) & 7;
        if dir & 1 == 0 {
            if c > 0 {
                id - STRIDE[axis]
            } else {
                let nb = self.links[(id >> 9) as usize][dir];
                if nb == NONE {
                    NONE
                } else {
                    nb << 9 | (local + 7 * STRIDE[axis])
                }
            }
        } else if c < 7 {
            id + STRIDE[axis]
        } else {
            let nb = self.links[(id >> 9) as usize][dir];
            if nb == NONE {
                NONE
            } else {
                nb << 9 | (local - 7 * STRIDE[axis])
            }
        }
    }

    /// Like `neighbor`, but creates the block when it is missing.
    fn neighbor_or_create(&mut self, id: u32, dir: usize) -> Result<u32, LevelSetError> {
        let n = self.neighbor(id, dir);
        if n != NONE {
            return Ok(n);
        }
        let key = step(self.keys[(id >> 9) as usize], dir);
        self.block(key)?;
        Ok(self.neighbor(id, dir))
    }

    #[inline]
    pub(crate) fn flag(&self, id: u32) -> u8 {
        self.flags[(id >> 9) as usize][(id & 511) as usize]
    }

    #[inline]
    fn set_flag(&mut self, id: u32, f: u8) {
        self.flags[(id >> 9) as usize][(id & 511) as usize] = f;
    }

    #[inline]
    pub(crate) fn dist(&self, id: u32) -> f32 {
        self.dist[(id >> 9) as usize][(id & 511) as usize]
    }

    #[inline]
    pub(crate) fn set_dist(&mut self, id: u32, d: f32) {
        self.dist[(id >> 9) as usize][(id & 511) as usize] = d;
    }

    /// The value of known node `m` as seen from a node whose `INSIDE` flag is
    /// `inside`: the unsigned distance, negated across the shell, so that
    /// second-order stencils reaching over the interface see a smooth signed
    /// function rather than a kink.
    #[inline]
    fn known_value(&self, m: u32, inside: u8) -> Option<f32> {
        if m == NONE {
            return None;
        }
        let f = self.flag(m);
        if f & STATE != KNOWN {
            return None;
        }
        let d = self.dist(m);
        Some(if f & INSIDE == inside { d } else { -d })
    }

    /// Whether a block with this key exists.
    pub(crate) fn contains(&self, key: &[i32; 3]) -> bool {
        self.lookup.contains_key(&BlockKey::new(*key))
    }
}

/// Solves `sum_a c_a^2 (T - tau_a)^2 = 1` for the larger root, if real.
#[inline]
fn quadratic(terms: &[(f32, f32)]) -> Option<f32> {
    let (mut a, mut b, mut c) = (0.0f32, 0.0f32, -1.0f32);
    for &(c2, tau) in terms {
        a += c2;
        b += c2 * tau;
        c += c2 * tau * tau;
    }
    let disc = b * b - a * c;
    if disc < 0.0 {
        None
    } else {
        Some((b + disc.sqrt()) / a)
    }
}

/// The eikonal update of one node from its known neighbours (cells, h = 1).
///
/// Per axis the upwind neighbour is the known one with the smaller value
/// `t1`. First order uses `(T - t1)`; second order, when the node beyond it is
/// also known with `t2 <= t1`, uses `(3 T - 4 t1 + t2) / 2 = 1.5 (T - (4 t1 - t2) / 3)`.
/// Axes join in increasing `t1` while the solution exceeds the next `t1`.
fn update(arena: &Arena, id: u32, order: Order) -> f32 {
    let inside = arena.flag(id) & INSIDE;
    let mut axes = [(f32::INFINITY, f32::INFINITY); 3];
    let mut count = 0;
    for axis in 0..3 {
        let mut best = (f32::INFINITY, f32::INFINITY);
        for dir in [2 * axis, 2 * axis + 1] {
            let m = arena.neighbor(id, dir);
            let Some(t1) = arena.known_value(m, inside) else {
                continue;
            };
            if t1 > best.0 {
                continue;
            }
            let t2 = match order {
                Order::First => f32::INFINITY,
                Order::Second => match arena.known_value(arena.neighbor(m, dir), inside) {
                    Some(t2) if t2 <= t1 => t2,
                    _ => f32::INFINITY,
                },
            };
            if t1 < best.0 || t2 < best.1 {
                best = (t1, t2);
            }
        }
        if best.0.is_finite() {
            axes[count] = best;
            count += 1;
        }
    }
    axes[..count].sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    if order == Order::Second && count > 1 {
        // Colliding fronts (inside a corner, on the medial axis): each axis's
        // upwind pair `t1 - t2` is the slope of the front that reached it.
        // One front has `sum_a (t1 - t2)^2 ~ 1`; axes that would push the
        // sum well past it come from another front and are left out, so the
        // node takes the nearer front instead of a blend that cuts the corner.
        let mut kept = 1;
        let slope2 = |a: &(f32, f32)| if a.1.is_finite() { (a.0 - a.1).powi(2) } else { 0.0 };
        let mut sum = slope2(&axes[0]);
        for m in 1..count {
            let s2 = slope2(&axes[m]);
            if axes[m].1.is_finite() && sum + s2 > FRONT_SLOPE2 {
                continue;
            }
            sum += s2;
            axes[kept] = axes[m];
            kept += 1;
        }
        count = kept;
    }
    let axes = &mut axes[..count];
    if order == Order::Second
        && axes.iter().any(|a| a.1.is_finite())
        && let Some(t) = solve_sorted_checked(axes)
    {
        return t;
    }
    solve_sorted(axes, false).unwrap_or(f32::INFINITY)
}

/// Largest `sum_a (t1 - t2)^2` over the axes of one update: a single front
/// has about 1 (its `|grad S|^2`).
const FRONT_SLOPE2: f32 = 1.5;

/// Adds axes in increasing `t1` until the root no longer exceeds the next one.
fn solve_sorted(axes: &[(f32, f32)], second: bool) -> Option<f32> {
    let mut terms = [(0.0f32, 0.0f32); 3];
    let mut result = None;
    for m in 0..axes.len() {
        let (t1, t2) = axes[m];
        terms[m] = if second && t2.is_finite() {
            (2.25, (4.0 * t1 - t2) / 3.0)
        } else {
            (1.0, t1)
        };
        let t = quadratic(&terms[..=m])?;
        result = Some(t);
        if m + 1 == axes.len() || t <= axes[m + 1].0 {
            break;
        }
    }
    result
}

/// The second-order root, rejected if it is not upwind of every axis it used.
fn solve_sorted_checked(axes: &[(f32, f32)]) -> Option<f32> {
    let t = solve_sorted(axes, true)?;
    let used_max = axes
        .iter()
        .map(|a| a.0)
        .filter(|&t1| t1 < t)
        .fold(f32::NEG_INFINITY, f32::max);
    (t >= used_max && t >= axes[0].0).then_some(t)
}

/// Packs a queue entry: non-negative `f32` bit patterns order like the
/// values, and the node id breaks ties deterministically.
#[inline]
fn entry(t: f32, id: u32) -> Reverse<u64> {
    Reverse(((t.to_bits() as u64) << 32) | id as u64)
}

/// Buckets per cell of distance in [`Queue`].
const BUCKETS_PER_CELL: f32 = 16.0;

/// An exact min-queue for values in `[0, band)`: entries wait in buckets
/// 1/16 cell wide, and only the current bucket is a binary heap. Pops come
/// out in the same order as from one global heap (every later bucket holds
/// larger values), but the heap stays small enough for the cache; a global
/// heap of a million entries spent most of the march in cache misses.
struct Queue {
    buckets: Vec<Vec<Reverse<u64>>>,
    current: usize,
    heap: BinaryHeap<Reverse<u64>>,
}

impl Queue {
    fn new(band: f32) -> Self {
        let n = (band * BUCKETS_PER_CELL).ceil() as usize + 1;
        Self {
            buckets: vec![Vec::new(); n],
            current: 0,
            heap: BinaryHeap::new(),
        }
    }

    /// Queues `id` at value `t`; values at or beyond the band are dropped,
    /// since they would never be accepted.
    #[inline]
    fn push(&mut self, t: f32, id: u32, band: f32) {
        if t.is_nan() || t >= band {
            return;
        }
        let b = ((t * BUCKETS_PER_CELL) as usize).min(self.buckets.len() - 1);
        if b <= self.current {
            self.heap.push(entry(t, id));
        } else {
            self.buckets[b].push(entry(t, id));
        }
    }

    fn pop(&mut self) -> Option<(f32, u32)> {
        loop {
            if let Some(Reverse(e)) = self.heap.pop() {
                return Some((f32::from_bits((e >> 32) as u32), e as u32));
            }
            self.current += 1;
            let next = std::mem::take(self.buckets.get_mut(self.current)?);
            self.heap = BinaryHeap::from(next);
        }
    }
}

/// Marches outward from every `KNOWN` node (and from `TRIAL` nodes holding
/// an initial guess) until the front passes `band` cells. Nodes never
/// accepted keep `TRIAL`/`FAR` and are clamped by the caller.
pub(crate) fn march(arena: &mut Arena, band: f32, order: Order) -> Result<(), LevelSetError> {
    let mut queue = Queue::new(band);
    for id in 0..arena.keys.len() as u32 * 512 {
        match arena.flag(id) & STATE {
            KNOWN => relax_neighbors(arena, &mut queue, id, order, band)?,
            TRIAL => queue.push(arena.dist(id), id, band),
            _ => {}
        }
    }
    while let Some((t, id)) = queue.pop() {
        let f = arena.flag(id);
        if f & STATE == KNOWN || t > arena.dist(id) {
            continue;
        }
        arena.set_flag(id, (f & !STATE) | KNOWN);
        relax_neighbors(arena, &mut queue, id, order, band)?;
    }
    Ok(())
}

fn relax_neighbors(
    arena: &mut Arena,
    queue: &mut Queue,
    id: u32,
    order: Order,
    band: f32,
) -> Result<(), LevelSetError> {
    let sign = arena.flag(id) & (HAS_SIGN | INSIDE);
    for dir in 0..6 {
        let n = arena.neighbor_or_create(id, dir)?;
        let f = arena.flag(n);
        if f & STATE == KNOWN {
            continue;
        }
        // A node that is not frozen has no neighbour across the shell (those
        // are all interface nodes), so it takes the sign of whoever reaches it.
        if f & HAS_SIGN == 0 {
            arena.set_flag(n, f | sign);
        }
        let t = update(arena, n, order);
        if t < arena.dist(n) {
            arena.set_dist(n, t);
            let f = arena.flag(n);
            arena.set_flag(n, (f & !STATE) | TRIAL);
            queue.push(t, n, band);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_cross_block_faces_both_ways() {
        let mut a = Arena::new();
        let id = a.node([7, 0, 0]).unwrap();
        assert_eq!(a.neighbor(id, 1), NONE);
        let right = a.node([8, 0, 0]).unwrap();
        assert_eq!(a.neighbor(id, 1), right);
        assert_eq!(a.neighbor(right, 0), id);
        let below = a.node([-1, -1, -1]).unwrap();
        let origin = a.node([0, -1, -1]).unwrap();
        assert_eq!(a.neighbor(origin, 0), below);
        assert_eq!(a.ijk(below), [-1, -1, -1]);
        for dir in 0..6 {
            let n = a.neighbor_or_create(id, dir).unwrap();
            assert_eq!(a.ijk(n), step([7, 0, 0], dir));
            assert_eq!(a.neighbor(n, dir ^ 1), id);
        }
    }

    #[test]
    fn bucket_queue_pops_in_global_heap_order_and_drops_values_past_the_band() {
        let band = 3.0;
        let mut q = Queue::new(band);
        let mut reference = Vec::new();
        let mut x = 0x9e37_79b9u32;
        let push = |q: &mut Queue, reference: &mut Vec<(u32, u32)>, t: f32, id: u32| {
            q.push(t, id, band);
            if t < band {
                reference.push((t.to_bits(), id));
            }
        };
        for id in 0..2000u32 {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            let t = (x % 4000) as f32 / 1000.0;
            push(&mut q, &mut reference, t, id);
        }
        // Ties between ids, and pushes into the current bucket while popping.
        push(&mut q, &mut reference, 0.5, 5000);
        push(&mut q, &mut reference, 0.5, 4999);
        reference.sort_unstable();
        let mut popped = Vec::new();
        while let Some((t, id)) = q.pop() {
            popped.push((t.to_bits(), id));
            if id == 7 {
                q.push(t + 0.01, 9000, band);
                reference.push(((t + 0.01).to_bits(), 9000));
                reference.sort_unstable();
            }
        }
        assert_eq!(popped, reference);
        assert!(popped.iter().all(|&(t, _)| f32::from_bits(t) < band));
    }

    #[test]
    fn fronts_from_three_faces_of_an_inside_corner_are_not_blended() {
        // A node inside a box corner, 1.39, 1.44 and 1.296 cells from its
        // x, y and z faces: each axis sees its own face (unit slope across
        // the shell). Blending them gives 0.95; the distance is 1.296.
        let mut a = Arena::new();
        for (axis, d) in [(0, 1.39f32), (1, 1.44), (2, 1.296)] {
            let mut p = [0; 3];
            p[axis] = -1;
            let id = a.node(p).unwrap();
            a.set_dist(id, d - 1.0);
            a.set_flag(id, KNOWN | HAS_SIGN | INSIDE);
            p[axis] = -2;
            let id = a.node(p).unwrap();
            a.set_dist(id, 2.0 - d);
            a.set_flag(id, KNOWN | HAS_SIGN);
        }
        let id = a.node([0, 0, 0]).unwrap();
        a.set_flag(id, HAS_SIGN | INSIDE);
        let t = update(&a, id, Order::Second);
        assert!((t - 1.296).abs() < 1e-4, "{t}");
    }

    #[test]
    fn update_is_exact_for_a_plane_in_one_two_and_three_axes() {
        // Known values of the plane distance n.x with n along 1, 2 and 3 axes.
        for n in [[1.0f32, 0.0, 0.0], [0.6, 0.8, 0.0], [0.48, 0.6, 0.64]] {
            let mut a = Arena::new();
            let plane = |p: [i32; 3]| n[0] * p[0] as f32 + n[1] * p[1] as f32 + n[2] * p[2] as f32;
            for z in -3..=0 {
                for y in -3..=0 {
                    for x in -3..=0 {
                        if [x, y, z] != [0, 0, 0] {
                            let id = a.node([x, y, z]).unwrap();
                            a.set_dist(id, plane([x, y, z]) + 10.0);
                            a.set_flag(id, KNOWN | HAS_SIGN);
                        }
                    }
                }
            }
            let id = a.node([0, 0, 0]).unwrap();
            a.set_flag(id, HAS_SIGN);
            let exact = 10.0;
            let first = update(&a, id, Order::First);
            let second = update(&a, id, Order::Second);
            // Upwind differences of either order are exact on linear functions.
            assert!((second - exact).abs() < 1e-4, "{n:?}: second order {second}");
            assert!((first - exact).abs() < 1e-4, "{n:?}: first order {first}");
        }
    }
}
