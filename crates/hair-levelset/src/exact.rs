//! The exact distance to the reconstructed shell by closest-triangle
//! propagation (Batty's SDFGen, `make_level_set3`), the second solver.
//!
//! The triangles are those of the initialisation (marching tetrahedra, with
//! the sharp-feature fans of the `sharp` module). The nodes next to the shell know
//! their closest triangle; from there each node offers its triangle to its
//! 26 neighbours, which keep it when it is nearer than the one they have.
//! The waves run until no node changes (a fixed point of SDFGen's sweeps,
//! however many passes that takes), only while the distance stays within
//! one cell beyond the band, so the work follows the band. Distances are to
//! the triangles themselves, so away from the initialised nodes they carry
//! no error from a discrete update, only the shell's reconstruction error.
//!
//! The waves are processed in a fixed order (seeds in arena order, each wave
//! in the order its nodes were reached), ties keep the triangle already
//! held: the result does not depend on the thread count.

use hair_core::Vec3;
use hair_grid::hash::{BlockKey, BlockMap};

use hair_grid::Grid;

use crate::LevelSetError;
use crate::blocks::{BLOCK_LEN, join, split, step};
use crate::march::{Arena, KNOWN, NONE, PENDING};
use crate::refine::Patch;
use crate::shell::{Tri, closest_on_triangle};

/// Triangles of the shell and each arena node's closest one so far.
#[derive(Default)]
pub(crate) struct Seeds {
    /// Triangles in the frame of their cell (its lowest node).
    pub tris: Vec<([i32; 3], Tri)>,
    /// Global id range of the triangles of each cell holding some.
    pub cells: BlockMap<(u32, u32)>,
    /// Cells within a few cells of a sharp-feature cell: closest points on
    /// triangles of these cells are not refined (the tricubic rounds kinks).
    pub near_feature: BlockMap<()>,
    /// For fast marching: the nodes near sharp features (a bit per node of
    /// each 8^3 block), where the exact distance replaces the march.
    pub region: Option<BlockMap<[u64; 8]>>,
    /// Closest triangle of each node of each arena block (`NONE` if none).
    owner: Vec<[u32; BLOCK_LEN]>,
    /// Distance in cells from each node to its closest triangle.
    tdist: Vec<[f32; BLOCK_LEN]>,
}

/// Node `ijk` relative to the lowest node of `cell`, in that cell's frame.
fn local(ijk: [i32; 3], cell: [i32; 3]) -> Vec3 {
    Vec3::new(
        (ijk[0] - cell[0]) as f32,
        (ijk[1] - cell[1]) as f32,
        (ijk[2] - cell[2]) as f32,
    )
}

/// The grid position of a node.
fn position(ijk: [i32; 3]) -> Vec3 {
    Vec3::new(ijk[0] as f32, ijk[1] as f32, ijk[2] as f32)
}

impl Seeds {
    fn grow(&mut self, blocks: usize) {
        while self.owner.len() < blocks {
            self.owner.push([NONE; BLOCK_LEN]);
            self.tdist.push([f32::INFINITY; BLOCK_LEN]);
        }
    }

    /// Records the closest triangle `tri` of node `l` of block `b`, at `dist` cells.
    pub(crate) fn set(&mut self, b: usize, l: usize, tri: u32, dist: f32) {
        self.grow(b + 1);
        self.owner[b][l] = tri;
        self.tdist[b][l] = dist;
    }

    /// The point of triangle `t` closest to node `ijk`, in grid coordinates.
    fn closest_point(&self, ijk: [i32; 3], t: u32) -> Vec3 {
        let (cell, tri) = &self.tris[t as usize];
        closest_on_triangle(&local(ijk, *cell), tri) + position(*cell)
    }

    /// Distance in cells from node `ijk` to triangle `t`.
    #[inline]
    fn distance(&self, ijk: [i32; 3], t: u32) -> f32 {
        let (cell, tri) = &self.tris[t as usize];
        let p = local(ijk, *cell);
        (p - closest_on_triangle(&p, tri)).norm()
    }

    /// The nearest triangle to node `ijk` among those of the cells around
    /// its closest point on `t` (at distance `d`): the eight cells around the
    /// grid node nearest that point, or the 4^3 with `near_feature`, moving
    /// on while a nearer triangle turns up (at most four searches, each
    /// place searched once: a move within its cells changes nothing).
    fn search_around(&self, ijk: [i32; 3], mut t: u32, mut d: f32, near_feature: bool) -> (u32, f32) {
        let mut searched = None;
        for _ in 0..4 {
            let q = self.closest_point(ijk, t);
            let g = [q.x.round() as i32, q.y.round() as i32, q.z.round() as i32];
            if searched == Some(g) {
                break;
            }
            searched = Some(g);
            let mut moved = false;
            let (cells, span) = if near_feature { (64, 4) } else { (8, 2) };
            for n in 0..cells {
                let c = [
                    g[0] + span / 2 - 1 - n % span,
                    g[1] + span / 2 - 1 - (n / span) % span,
                    g[2] + span / 2 - 1 - n / (span * span),
                ];
                let Some(&(s, e)) = self.cells.get(&BlockKey::new(c)) else {
                    continue;
                };
                for u in s..e {
                    let du = self.distance(ijk, u);
                    if du < d {
                        (t, d, moved) = (u, du, true);
                    }
                }
            }
            if !moved {
                break;
            }
        }
        (t, d)
    }
}

/// The nodes a propagation may reach: every node, or those of a region (a
/// bit per node of each 8^3 block).
#[derive(Clone, Copy)]
struct Reach<'a>(Option<&'a BlockMap<[u64; 8]>>);

impl Reach<'_> {
    #[inline]
    fn allows(&self, key: [i32; 3], l: usize) -> bool {
        self.0.is_none_or(|r| {
            r.get(&BlockKey::new(key))
                .is_some_and(|m| m[l >> 6] >> (l & 63) & 1 != 0)
        })
    }
}

/// Propagates closest triangles from the seeded nodes to every node within
/// `band` cells of the shell (and a cell beyond, as a path for the waves),
/// and marks every node reached as known at its distance to its triangle.
/// Seeds keep the (possibly refined) distance of the initialisation unless
/// a nearer triangle turns up.
///
/// With a `region` (a bit per node of each 8^3 block), only its nodes are
/// reached: the exact distance where fast marching would round (next to
/// sharp features), the march doing the rest.
pub(crate) fn propagate(
    arena: &mut Arena,
    seeds: &mut Seeds,
    band: f32,
    region: Option<&BlockMap<[u64; 8]>>,
) -> Result<(), LevelSetError> {
    let reach = Reach(region);
    seeds.grow(arena.keys.len());
    let wave = first_wave(arena, seeds, reach);
    spread(arena, seeds, band + 1.0, reach, wave)?;
    polish(arena, seeds, band, reach);
    for (b, owner) in seeds.owner.iter().enumerate() {
        for (l, &t) in owner.iter().enumerate() {
            if t != NONE && reach.allows(arena.keys[b], l) {
                let f = &mut arena.flags[b][l];
                *f = (*f & !3) | KNOWN;
            }
        }
    }
    Ok(())
}

/// The seeded nodes within reach, in arena order, flagged `PENDING`.
fn first_wave(arena: &mut Arena, seeds: &Seeds, reach: Reach<'_>) -> Vec<u32> {
    let mut wave: Vec<u32> = Vec::new();
    for (b, owner) in seeds.owner.iter().enumerate() {
        for (l, &t) in owner.iter().enumerate() {
            if t != NONE && reach.allows(arena.keys[b], l) {
                arena.flags[b][l] |= PENDING;
                wave.push((b as u32) << 9 | l as u32);
            }
        }
    }
    wave
}

/// Waves of closest triangles: each node of a wave offers its triangle to
/// its six face neighbours within reach, which keep it when it is nearer
/// than theirs and join the next wave; while the distance stays under
/// `limit` cells, until no node changes.
fn spread(
    arena: &mut Arena,
    seeds: &mut Seeds,
    limit: f32,
    reach: Reach<'_>,
    mut wave: Vec<u32>,
) -> Result<(), LevelSetError> {
    let mut next: Vec<u32> = Vec::new();
    while !wave.is_empty() {
        for &id in &wave {
            let (b, l) = ((id >> 9) as usize, (id & 511) as usize);
            arena.flags[b][l] &= !PENDING;
            let t = seeds.owner[b][l];
            if seeds.tdist[b][l] >= limit {
                continue;
            }
            let ijk = join(arena.keys[b], l);
            for dir in 0..6 {
                let q = step(ijk, dir);
                let d = seeds.distance(q, t);
                let (qk, ql) = split(q);
                if d >= limit || !reach.allows(qk, ql) {
                    continue;
                }
                let m = arena.node(q)?;
                seeds.grow(arena.keys.len());
                let (mb, ml) = ((m >> 9) as usize, (m & 511) as usize);
                if seeds.owner[mb][ml] == t || d >= seeds.tdist[mb][ml] {
                    continue;
                }
                seeds.owner[mb][ml] = t;
                seeds.tdist[mb][ml] = d;
                arena.dist[mb][ml] = d;
                if arena.flags[mb][ml] & PENDING == 0 {
                    arena.flags[mb][ml] |= PENDING;
                    next.push(m);
                }
            }
        }
        std::mem::swap(&mut wave, &mut next);
        next.clear();
    }
    Ok(())
}

/// A node's closest triangle need not be any neighbour's (on a finely cut
/// shell the neighbours' feet are a cell apart, and many triangles are
/// nobody's closest), so each node within the band also searches the
/// triangles of the cells around its closest point
/// ([`Seeds::search_around`]).
fn polish(arena: &mut Arena, seeds: &mut Seeds, band: f32, reach: Reach<'_>) {
    for b in 0..seeds.owner.len() {
        for l in 0..BLOCK_LEN {
            let t = seeds.owner[b][l];
            if t != NONE && !reach.allows(arena.keys[b], l) {
                continue;
            }
            if t == NONE || seeds.tdist[b][l] >= band {
                continue;
            }
            // Within a cell of the shell the closest point lies in one of the
            // node's eight cells, all of which the initialisation searched;
            // except next to sharp features, whose triangles (fans joining
            // the feature points of neighbouring cells, a corner's face
            // pieces) reach beyond their cell: there the search is over the
            // 4^3 cells around the closest point.
            let near_feature = seeds
                .near_feature
                .contains_key(&BlockKey::new(seeds.tris[t as usize].0));
            if seeds.tdist[b][l] < 1.0 && !near_feature {
                continue;
            }
            let start = seeds.tdist[b][l];
            let (t, d) = seeds.search_around(join(arena.keys[b], l), t, start, near_feature);
            if d < start {
                seeds.owner[b][l] = t;
                seeds.tdist[b][l] = d;
                arena.dist[b][l] = d;
            }
        }
    }
}

/// Chopp's refinement (the `refine` module) of every band node not refined at
/// initialisation: its closest point on its triangle is moved onto the iso
/// surface of the tricubic interpolant, removing the chord error of flat
/// triangles on a curved shell, except for triangles near sharp features.
pub(crate) fn refine_band(arena: &mut Arena, seeds: &Seeds, grid: &dyn Grid, iso: f32, band: f32) {
    // Closest points lie within `band + 0.5` cells of their node.
    let mut patch = Patch::with_margin(band.ceil() as i32 + 3);
    for b in 0..seeds.owner.len().min(arena.keys.len()) {
        let key = arena.keys[b];
        for l in 0..BLOCK_LEN {
            let t = seeds.owner[b][l];
            let d = seeds.tdist[b][l];
            // A seed already refined holds a distance other than its triangle's.
            if t == NONE || d >= band || d == 0.0 || arena.dist[b][l].to_bits() != d.to_bits() {
                continue;
            }
            let (cell, tri) = &seeds.tris[t as usize];
            if seeds.near_feature.contains_key(&BlockKey::new(*cell)) {
                continue;
            }
            let ijk = join(key, l);
            let start = closest_on_triangle(&local(ijk, *cell), tri) + position(*cell);
            patch.load(grid, key, iso);
            if let Some(r) = patch.refine(ijk, &start) {
                arena.dist[b][l] = r;
            }
        }
    }
}
