//! Sub-cell initialisation: the nodes next to the hair shell (the iso
//! surface `D = D_iso` of paper section 4.1) get their distance to it before
//! the rest of the band is filled, frozen at the ends of the grid edges
//! crossing the shell.
//!
//! - [`init_axes`]: the crossings by linear interpolation along each axis,
//!   combined per node as `1/d^2 = sum_a 1/d_a^2` (exact for a plane).
//! - [`init_triangulated`]: the cells around every crossing edge are
//!   triangulated by marching tetrahedra (with the sharp-feature fans of
//!   [`crate::sharp`] in cells holding a kink), and every corner of those
//!   cells takes its distance to the nearest triangle, optionally refined
//!   onto the tricubic iso surface (Chopp's Newton iteration, the `refine` module).

use hair_core::Vec3;
use hair_grid::Grid;
use hair_grid::hash::{BlockKey, BlockMap};

use crate::LevelSetError;
use crate::blocks::{BLOCK_LEN, join, split};
use crate::exact::Seeds;
use crate::march::{Arena, HAS_SIGN, INSIDE, KNOWN, NONE, PENDING, TRIAL};
use crate::refine::Patch;
use crate::sharp::{FeatureFan, ShellCells, find_feature_cells, sharpen};
use crate::shell::{
    CellTable, Edge, Field, Tri, cells_around_edge, closest_on_triangle, corner_offset, triangulate_cell_ids,
};

/// Sort key putting nodes block by block, z-major, so block allocation order
/// does not depend on the grid backend's walk order.
fn node_order(ijk: [i32; 3]) -> ([i32; 3], usize) {
    let (k, l) = split(ijk);
    ([k[2], k[1], k[0]], l)
}

/// Combines per-axis crossing distances into the distance to the plane
/// through them: `1 / d^2 = sum_a 1 / d_a^2`. Exact for a planar shell.
fn combine_axes(d: [f32; 3]) -> f32 {
    if d.contains(&0.0) {
        return 0.0;
    }
    let inv: f32 = d.iter().filter(|x| x.is_finite()).map(|x| 1.0 / (x * x)).sum();
    1.0 / inv.sqrt()
}

fn set_node(
    arena: &mut Arena,
    ijk: [i32; 3],
    dist: f32,
    state: u8,
    inside: bool,
) -> Result<(), LevelSetError> {
    let id = arena.node(ijk)?;
    arena.set_dist(id, dist);
    arena.flags[(id >> 9) as usize][(id & 511) as usize] = state | HAS_SIGN | if inside { INSIDE } else { 0 };
    Ok(())
}

/// One end of a crossing edge.
struct EdgeEnd {
    node: [i32; 3],
    axis: usize,
    inside: bool,
    /// Distance from `node` to the edge's crossing, in cells.
    t: f32,
}

/// Per-axis initialisation: each edge end gets its crossing distance, and
/// the axes of one node combine as `1/d^2 = sum 1/d_a^2`.
pub(crate) fn init_axes(arena: &mut Arena, edges: &[Edge]) -> Result<(), LevelSetError> {
    let mut ends: Vec<EdgeEnd> = Vec::with_capacity(2 * edges.len());
    for e in edges {
        ends.push(EdgeEnd {
            node: e.lo,
            axis: e.axis,
            inside: e.lo_inside,
            t: e.t,
        });
        ends.push(EdgeEnd {
            node: e.hi(),
            axis: e.axis,
            inside: !e.lo_inside,
            t: 1.0 - e.t,
        });
    }
    ends.sort_unstable_by_key(|e| node_order(e.node));
    let mut i = 0;
    while i < ends.len() {
        let (ijk, inside) = (ends[i].node, ends[i].inside);
        let mut d = [f32::INFINITY; 3];
        while i < ends.len() && ends[i].node == ijk {
            d[ends[i].axis] = d[ends[i].axis].min(ends[i].t);
            i += 1;
        }
        set_node(arena, ijk, combine_axes(d), KNOWN, inside)?;
    }
    Ok(())
}

/// Triangulated initialisation: the cells around every crossing edge are
/// triangulated; the ends of crossing edges are frozen at their distance to
/// those triangles, and the other corners of those cells start as trial
/// nodes with theirs, so the march can still lower them.
///
/// Edges arrive in the grid's canonical block order, the same on every
/// backend, so cells and nodes are numbered in first-seen order without
/// sorting; the arena's flags deduplicate nodes.
///
/// `seeds` receives the triangles and each node's closest one. With
/// `near_features: Some(band)` (fast marching) it is filled only when there
/// are sharp features, and then also gets the region of nodes near them
/// (`Seeds::region`), for which the caller propagates exact distances.
pub(crate) fn init_triangulated(
    arena: &mut Arena,
    grid: &dyn Grid,
    iso: f32,
    edges: &[Edge],
    refine: bool,
    mut seeds: Option<&mut Seeds>,
    near_features: Option<f32>,
) -> Result<(), LevelSetError> {
    let field = Field { grid, iso };
    for e in edges {
        mark(arena, e.lo, KNOWN, e.lo_inside)?;
        mark(arena, e.hi(), KNOWN, !e.lo_inside)?;
    }
    let table = collect_cells(arena, &field, edges)?;
    let feature = find_feature_cells(&table, &field, edges);
    let shell = ShellCells {
        table: &table,
        feature: &feature,
        field,
    };
    let mesh = ShellMesh::build(&shell);
    if near_features.is_some() && mesh.fans.is_empty() {
        seeds = None;
    }
    if let Some(seeds) = seeds.as_deref_mut() {
        mesh.fill_seeds(&table, seeds);
    }
    // Fast marching rounds the distance around sharp features (a cylinder
    // or sphere of a few cells outside a convex edge or corner, stencils
    // reaching across the kink): the nodes near them get the exact distance
    // to the triangles instead.
    if let Some(seeds) = seeds.as_deref_mut()
        && let Some(band) = near_features
    {
        seeds.region = Some(mesh.feature_region(&table, band));
    }
    closest_triangles(arena, &mesh, &table, &field, refine, seeds.as_deref_mut());
    if let Some(seeds) = seeds {
        seeds.near_feature = mesh.near_feature;
    }
    Ok(())
}

/// The cells around the crossing edges, in first-seen order, with their
/// corner values; corners not yet flagged become trial nodes.
fn collect_cells(arena: &mut Arena, field: &Field<'_>, edges: &[Edge]) -> Result<CellTable, LevelSetError> {
    let mut table = CellTable::default();
    for e in edges {
        for cell in cells_around_edge(e.lo, e.axis) {
            table.insert_with(cell, || {
                let mut f = [0.0f32; 8];
                for (k, fk) in f.iter_mut().enumerate() {
                    let d = corner_offset(k);
                    let ijk = [cell[0] + d[0], cell[1] + d[1], cell[2] + d[2]];
                    *fk = field.at(ijk);
                    mark(arena, ijk, TRIAL, *fk > 0.0)?;
                }
                Ok(f)
            })?;
        }
    }
    Ok(table)
}

/// The reconstructed shell around the crossing edges: every cell's own
/// triangles, the fans replacing them in feature cells, and the global
/// triangle numbering of `Seeds::tris` (the cells' own triangles, except in
/// feature cells, whose fans follow).
struct ShellMesh {
    /// Cell-local triangles of every cell of the table, feature cells' too.
    tris: Vec<Tri>,
    /// Range of each cell's triangles in `tris`.
    ranges: Vec<(u32, u32)>,
    /// The feature cells' replacement triangles.
    fans: Vec<FeatureFan>,
    /// The fan of each cell that has one, by cell.
    fan_of: BlockMap<usize>,
    /// Cells within two (three on the high side) of a fan cell: the
    /// tricubic refinement, which rounds kinks, is skipped there.
    near_feature: BlockMap<()>,
    /// Global id of each cell's first own triangle.
    cell_base: Vec<u32>,
    /// Global id of each fan's first triangle.
    fan_base: Vec<u32>,
    /// Number of triangles with a global id.
    count: u32,
}

impl ShellMesh {
    fn build(shell: &ShellCells<'_>) -> Self {
        let cells = &shell.table.cells;
        let mut tris: Vec<Tri> = Vec::new();
        let mut ids = Vec::new();
        let mut ranges = Vec::with_capacity(cells.len());
        for (i, rec) in cells.iter().enumerate() {
            ids.clear();
            triangulate_cell_ids(&rec.f, &mut ids);
            let start = tris.len() as u32;
            tris.extend(ids.iter().map(|t| t.map(|(a, b)| shell.crossing(i, a, b))));
            ranges.push((start, tris.len() as u32));
        }
        // Sharp edges and corners: feature cells get their own triangles.
        let fans = sharpen(shell);
        let mut fan_of: BlockMap<usize> = BlockMap::default();
        let mut near_feature: BlockMap<()> = BlockMap::default();
        for (k, fan) in fans.iter().enumerate() {
            let cell = cells[fan.cell as usize].cell;
            fan_of.insert(BlockKey::new(cell), k);
            for z in -2..=3 {
                for y in -2..=3 {
                    for x in -2..=3 {
                        near_feature.insert(BlockKey::new([cell[0] + x, cell[1] + y, cell[2] + z]), ());
                    }
                }
            }
        }
        let mut cell_base = Vec::with_capacity(cells.len());
        let mut next = 0u32;
        for (rec, &(s, e)) in cells.iter().zip(&ranges) {
            cell_base.push(next);
            if !fan_of.contains_key(&BlockKey::new(rec.cell)) {
                next += e - s;
            }
        }
        let mut fan_base = Vec::with_capacity(fans.len());
        for fan in &fans {
            fan_base.push(next);
            next += fan.tris.len() as u32;
        }
        Self {
            tris,
            ranges,
            fans,
            fan_of,
            near_feature,
            cell_base,
            fan_base,
            count: next,
        }
    }

    /// The triangles standing for the cell with lowest node `cell` (its fan
    /// in a feature cell, else its own) and the global id of the first.
    fn triangles_of(&self, table: &CellTable, cell: [i32; 3]) -> Option<(&[Tri], u32)> {
        if let Some(&k) = self.fan_of.get(&BlockKey::new(cell)) {
            Some((&self.fans[k].tris, self.fan_base[k]))
        } else if let Some(i) = table.index_of(cell) {
            let (s, e) = self.ranges[i];
            Some((&self.tris[s as usize..e as usize], self.cell_base[i]))
        } else {
            None
        }
    }

    /// Hands the triangles, in global id order, and each cell's id range
    /// to the closest-triangle propagation.
    fn fill_seeds(&self, table: &CellTable, seeds: &mut Seeds) {
        let cells = &table.cells;
        seeds.tris.reserve(self.count as usize);
        for (rec, &(s, e)) in cells.iter().zip(&self.ranges) {
            if !self.fan_of.contains_key(&BlockKey::new(rec.cell)) {
                let start = seeds.tris.len() as u32;
                seeds
                    .tris
                    .extend(self.tris[s as usize..e as usize].iter().map(|t| (rec.cell, *t)));
                seeds
                    .cells
                    .insert(BlockKey::new(rec.cell), (start, seeds.tris.len() as u32));
            }
        }
        for fan in &self.fans {
            let cell = cells[fan.cell as usize].cell;
            let start = seeds.tris.len() as u32;
            seeds.tris.extend(fan.tris.iter().map(|t| (cell, *t)));
            seeds
                .cells
                .insert(BlockKey::new(cell), (start, seeds.tris.len() as u32));
        }
    }

    /// The nodes within `band + 1` cells of a fan cell, a bit per node of
    /// each block.
    fn feature_region(&self, table: &CellTable, band: f32) -> BlockMap<[u64; 8]> {
        let reach = band.ceil() as i32 + 1;
        let mut region: BlockMap<[u64; 8]> = BlockMap::default();
        for fan in &self.fans {
            let cell = table.cells[fan.cell as usize].cell;
            for z in cell[2] - reach..=cell[2] + 1 + reach {
                for y in cell[1] - reach..=cell[1] + 1 + reach {
                    for x in cell[0] - reach..=cell[0] + 1 + reach {
                        let (key, l) = split([x, y, z]);
                        region.entry(BlockKey::new(key)).or_insert([0; 8])[l >> 6] |= 1 << (l & 63);
                    }
                }
            }
        }
        region
    }
}

/// A node's nearest triangle among those of its eight cells.
struct Closest {
    /// Squared distance in cells.
    dist2: f32,
    /// The closest point, in grid coordinates.
    point: Vec3,
    /// The triangle's global id (`NONE` if no cell has triangles).
    tri: u32,
}

/// The nearest triangle to node `ijk` among those of its eight cells.
fn closest_triangle(mesh: &ShellMesh, table: &CellTable, ijk: [i32; 3]) -> Closest {
    let mut best = Closest {
        dist2: f32::INFINITY,
        point: Vec3::zeros(),
        tri: NONE,
    };
    // The node is corner `c` of the cell at `ijk - offset(c)`; in that
    // cell's local frame it sits at `offset(c)`.
    for c in 0..8 {
        let o = corner_offset(c);
        let cell = [ijk[0] - o[0], ijk[1] - o[1], ijk[2] - o[2]];
        let Some((list, base)) = mesh.triangles_of(table, cell) else {
            continue;
        };
        let p = Vec3::new(o[0] as f32, o[1] as f32, o[2] as f32);
        for (j, t) in list.iter().enumerate() {
            let q = closest_on_triangle(&p, t);
            let d2 = (p - q).norm_squared();
            if d2 < best.dist2 {
                best = Closest {
                    dist2: d2,
                    point: q + Vec3::new(cell[0] as f32, cell[1] as f32, cell[2] as f32),
                    tri: base + j as u32,
                };
            }
        }
    }
    best
}

/// Every node flagged `PENDING` takes its distance to the nearest triangle
/// (recorded in `seeds`), refined onto the tricubic iso surface with
/// `refine` away from sharp features.
fn closest_triangles(
    arena: &mut Arena,
    mesh: &ShellMesh,
    table: &CellTable,
    field: &Field<'_>,
    refine: bool,
    mut seeds: Option<&mut Seeds>,
) {
    let mut patch = Patch::new();
    for b in 0..arena.keys.len() {
        let key = arena.keys[b];
        for l in 0..BLOCK_LEN {
            if arena.flags[b][l] & PENDING == 0 {
                continue;
            }
            arena.flags[b][l] &= !PENDING;
            let ijk = join(key, l);
            let best = closest_triangle(mesh, table, ijk);
            let mut dist = best.dist2.sqrt();
            if let Some(seeds) = seeds.as_deref_mut() {
                seeds.set(b, l, best.tri, dist);
            }
            if refine && dist > 0.0 && !mesh.near_feature.contains_key(&BlockKey::new(ijk)) {
                patch.load(field.grid, key, field.iso);
                if let Some(d) = patch.refine(ijk, &best.point) {
                    dist = d;
                }
            }
            arena.dist[b][l] = dist;
        }
    }
}

/// Flags a node for initialisation (`PENDING`) with the given state and
/// sign, unless it is already flagged.
fn mark(arena: &mut Arena, ijk: [i32; 3], state: u8, inside: bool) -> Result<(), LevelSetError> {
    let id = arena.node(ijk)?;
    let f = &mut arena.flags[(id >> 9) as usize][(id & 511) as usize];
    if *f & HAS_SIGN == 0 {
        *f = state | PENDING | HAS_SIGN | if inside { INSIDE } else { 0 };
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_combination_is_the_distance_to_the_plane_through_the_crossings() {
        // The plane x/a + y/b + z/c = 1 is at distance 1/sqrt(1/a^2 + 1/b^2 + 1/c^2) from 0.
        let d = combine_axes([0.5, 0.25, f32::INFINITY]);
        assert!((d - 1.0 / (4.0f32 + 16.0).sqrt()).abs() < 1e-7);
        assert_eq!(combine_axes([0.3, f32::INFINITY, f32::INFINITY]), 0.3);
        assert_eq!(combine_axes([0.3, 0.0, 0.7]), 0.0);
    }
}
