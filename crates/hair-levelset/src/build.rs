//! Density to signed distance: find the shell, initialise the nodes next to
//! it with sub-cell accuracy, march the band, clamp the rest.

use hair_core::Vec3;
use hair_grid::Grid;
use hair_grid::hash::{BlockKey, BlockMap};

use crate::blocks::{BLOCK_LEN, join, split, step};
use crate::exact::{Seeds, propagate, refine_band};
use crate::march::{Arena, HAS_SIGN, INSIDE, KNOWN, NONE, PENDING, TRIAL, march};
use crate::refine::Patch;
use crate::sdf::SdfGrid;
use crate::sharp::{ShellCells, find_feature_cells, sharpen};
use crate::shell::{
    CellTable, Edge, Field, Tri, cells_around_edge, closest_on_triangle, corner_offset, triangulate_cell_ids,
};
use crate::{Init, LevelSetError, SdfOptions, Solver};

/// Largest node coordinate whose packed cell key is unique.
const MAX_NODE_COORD: i32 = 1 << 20;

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

/// The result of the scan over the stored density.
struct Scan {
    edges: Vec<Edge>,
    inside_blocks: Vec<[i32; 3]>,
}

/// Every sign change has an inside end (density > iso), so visiting the
/// inside nodes of the active blocks and looking at their six neighbours
/// finds all of them. Neighbours inside the same block are read from the
/// block directly; only block faces cost a lookup.
fn scan(grid: &dyn Grid, iso: f32) -> Result<Scan, LevelSetError> {
    let mut edges = Vec::new();
    let mut inside_blocks = Vec::new();
    let mut max_density = 0.0f32;
    for key in grid.active_blocks() {
        let Some(block) = grid.block(key) else { continue };
        let mut has_inside = false;
        for (l, &d) in block.iter().enumerate() {
            let ijk = join(key, l);
            if !d.is_finite() {
                return Err(LevelSetError::NonFiniteDensity { index: ijk, value: d });
            }
            max_density = max_density.max(d);
            if d <= iso {
                continue;
            }
            has_inside = true;
            for dir in 0..6 {
                let axis = dir >> 1;
                let c = (l >> (3 * axis)) & 7;
                let stride = 1usize << (3 * axis);
                let dn = match (dir & 1, c) {
                    (0, 1..) => block[l - stride],
                    (1, ..7) => block[l + stride],
                    _ => grid.get(step(ijk, dir)),
                };
                // A non-finite neighbour is reported when the walk reaches it.
                if dn > iso || !dn.is_finite() {
                    continue;
                }
                // Linear interpolation: d > iso >= dn, so d - dn > 0.
                let t = ((d - iso) / (d - dn)).clamp(0.0, 1.0);
                edges.push(if dir & 1 == 1 {
                    Edge {
                        lo: ijk,
                        axis,
                        lo_inside: true,
                        t,
                    }
                } else {
                    Edge {
                        lo: step(ijk, dir),
                        axis,
                        lo_inside: false,
                        t: 1.0 - t,
                    }
                });
            }
        }
        if has_inside {
            inside_blocks.push(key);
        }
    }
    if max_density <= 0.0 {
        return Err(LevelSetError::EmptyGrid);
    }
    if max_density <= iso {
        return Err(LevelSetError::NoShell { iso, max_density });
    }
    Ok(Scan { edges, inside_blocks })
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

/// Per-axis initialisation: each edge end gets its crossing distance, and
/// the axes of one node combine as `1/d^2 = sum 1/d_a^2`.
fn init_axes(arena: &mut Arena, edges: &[Edge]) -> Result<(), LevelSetError> {
    let mut ends: Vec<([i32; 3], usize, bool, f32)> = Vec::with_capacity(2 * edges.len());
    for e in edges {
        ends.push((e.lo, e.axis, e.lo_inside, e.t));
        ends.push((e.hi(), e.axis, !e.lo_inside, 1.0 - e.t));
    }
    ends.sort_unstable_by_key(|e| node_order(e.0));
    let mut i = 0;
    while i < ends.len() {
        let (ijk, _, inside, _) = ends[i];
        let mut d = [f32::INFINITY; 3];
        while i < ends.len() && ends[i].0 == ijk {
            d[ends[i].1] = d[ends[i].1].min(ends[i].3);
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
fn init_triangulated(
    arena: &mut Arena,
    grid: &dyn Grid,
    iso: f32,
    edges: &[Edge],
    refine: bool,
    mut seeds: Option<&mut Seeds>,
    near_features: Option<f32>,
) -> Result<(), LevelSetError> {
    for e in edges {
        mark(arena, e.lo, KNOWN, e.lo_inside)?;
        mark(arena, e.hi(), KNOWN, !e.lo_inside)?;
    }
    let field = Field { grid, iso };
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
    let feature = find_feature_cells(&table, &field, edges);
    let shell = ShellCells {
        table: &table,
        feature: &feature,
        field,
    };
    let cells = &table.cells;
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
    // Sharp edges and corners: feature cells get their own triangles, and
    // the tricubic refinement (which rounds kinks) is skipped near them.
    let sharp = sharpen(&shell);
    let mut feature_tris: BlockMap<usize> = BlockMap::default();
    let mut near_feature: BlockMap<()> = BlockMap::default();
    for (k, fan) in sharp.iter().enumerate() {
        let cell = cells[fan.cell as usize].cell;
        feature_tris.insert(BlockKey::new(cell), k);
        for z in -2..=3 {
            for y in -2..=3 {
                for x in -2..=3 {
                    near_feature.insert(BlockKey::new([cell[0] + x, cell[1] + y, cell[2] + z]), ());
                }
            }
        }
    }
    // Global triangle ids (those of `Seeds::tris`): the cells' own
    // triangles, except in feature cells, whose fans follow.
    let mut cell_base = Vec::with_capacity(cells.len());
    let mut next = 0u32;
    for (rec, &(s, e)) in cells.iter().zip(&ranges) {
        cell_base.push(next);
        if !feature_tris.contains_key(&BlockKey::new(rec.cell)) {
            next += e - s;
        }
    }
    let mut fan_base = Vec::with_capacity(sharp.len());
    for fan in &sharp {
        fan_base.push(next);
        next += fan.tris.len() as u32;
    }
    if near_features.is_some() && sharp.is_empty() {
        seeds = None;
    }
    if let Some(seeds) = seeds.as_deref_mut() {
        seeds.tris.reserve(next as usize);
        for (rec, &(s, e)) in cells.iter().zip(&ranges) {
            if !feature_tris.contains_key(&BlockKey::new(rec.cell)) {
                let start = seeds.tris.len() as u32;
                seeds
                    .tris
                    .extend(tris[s as usize..e as usize].iter().map(|t| (rec.cell, *t)));
                seeds
                    .cells
                    .insert(BlockKey::new(rec.cell), (start, seeds.tris.len() as u32));
            }
        }
        for fan in &sharp {
            let cell = cells[fan.cell as usize].cell;
            let start = seeds.tris.len() as u32;
            seeds.tris.extend(fan.tris.iter().map(|t| (cell, *t)));
            seeds
                .cells
                .insert(BlockKey::new(cell), (start, seeds.tris.len() as u32));
        }
    }
    // Fast marching rounds the distance around sharp features (a cylinder
    // or sphere of a few cells outside a convex edge or corner, stencils
    // reaching across the kink): the nodes within `band + 1` cells of a
    // feature cell (a bit per node of each block) get the exact distance to
    // the triangles instead.
    if let Some(seeds) = seeds.as_deref_mut()
        && let Some(band) = near_features
    {
        let reach = band.ceil() as i32 + 1;
        let mut region: BlockMap<[u64; 8]> = BlockMap::default();
        for fan in &sharp {
            let cell = cells[fan.cell as usize].cell;
            for z in cell[2] - reach..=cell[2] + 1 + reach {
                for y in cell[1] - reach..=cell[1] + 1 + reach {
                    for x in cell[0] - reach..=cell[0] + 1 + reach {
                        let (key, l) = split([x, y, z]);
                        region.entry(BlockKey::new(key)).or_insert([0; 8])[l >> 6] |= 1 << (l & 63);
                    }
                }
            }
        }
        seeds.region = Some(region);
    }
    let mut patch = Patch::new();
    for b in 0..arena.keys.len() {
        let key = arena.keys[b];
        for l in 0..BLOCK_LEN {
            if arena.flags[b][l] & PENDING == 0 {
                continue;
            }
            arena.flags[b][l] &= !PENDING;
            let ijk = join(key, l);
            // The node is corner `c` of the cell at `ijk - offset(c)`; in that
            // cell's local frame it sits at `offset(c)`.
            let mut best = (f32::INFINITY, Vec3::zeros());
            let mut best_id = NONE;
            for c in 0..8 {
                let o = corner_offset(c);
                let cell = [ijk[0] - o[0], ijk[1] - o[1], ijk[2] - o[2]];
                let ck = BlockKey::new(cell);
                let (list, base): (&[Tri], u32) = if let Some(&k) = feature_tris.get(&ck) {
                    (&sharp[k].tris, fan_base[k])
                } else if let Some(i) = table.index_of(cell) {
                    let (s, e) = ranges[i];
                    (&tris[s as usize..e as usize], cell_base[i])
                } else {
                    continue;
                };
                let p = Vec3::new(o[0] as f32, o[1] as f32, o[2] as f32);
                for (j, t) in list.iter().enumerate() {
                    let q = closest_on_triangle(&p, t);
                    let d2 = (p - q).norm_squared();
                    if d2 < best.0 {
                        best = (d2, q + Vec3::new(cell[0] as f32, cell[1] as f32, cell[2] as f32));
                        best_id = base + j as u32;
                    }
                }
            }
            let mut dist = best.0.sqrt();
            if let Some(seeds) = seeds.as_deref_mut() {
                seeds.set(b, l, best_id, dist);
            }
            if refine && dist > 0.0 && !near_feature.contains_key(&BlockKey::new(ijk)) {
                patch.load(grid, key, iso);
                if let Some(d) = patch.refine(ijk, &best.1) {
                    dist = d;
                }
            }
            arena.dist[b][l] = dist;
        }
    }
    if let Some(seeds) = seeds {
        seeds.near_feature = near_feature;
    }
    Ok(())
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

pub(crate) fn build(
    grid: &dyn Grid,
    iso: f32,
    options: &SdfOptions,
    solver: Solver,
) -> Result<SdfGrid, LevelSetError> {
    build_with(grid, iso, options, solver, &mut |_| {})
}

pub(crate) fn build_with(
    grid: &dyn Grid,
    iso: f32,
    options: &SdfOptions,
    solver: Solver,
    hook: &mut dyn FnMut(&mut Arena),
) -> Result<SdfGrid, LevelSetError> {
    if !(iso >= 0.0 && iso.is_finite()) {
        return Err(LevelSetError::InvalidIso { iso });
    }
    if grid.background() > iso || !grid.background().is_finite() {
        return Err(LevelSetError::InsideBackground {
            background: grid.background(),
            iso,
        });
    }
    if options.band_cells == 0 {
        return Err(LevelSetError::ZeroBand { band_cells: 0 });
    }
    let geometry = *grid.geometry();
    // Cells are hashed by their lowest node through hair-grid's packed keys
    // (21 bits per axis); cells lie within one node of the active blocks.
    let source_bounds = active_bounds(grid);
    let reach = MAX_NODE_COORD - 16;
    if let Some((min, max)) = source_bounds
        && (min.iter().any(|&c| c < -reach) || max.iter().any(|&c| c > reach))
    {
        return Err(LevelSetError::GridTooFar { min, max });
    }
    let Scan { edges, inside_blocks } = scan(grid, iso)?;

    let mut arena = Arena::new();
    let band = options.band_cells as f32;
    match solver {
        Solver::FastMarching => {
            match options.init {
                Init::AxisCrossings => init_axes(&mut arena, &edges)?,
                Init::Triangulated | Init::Refined => {
                    let refine = options.init == Init::Refined;
                    let mut seeds = Seeds::default();
                    init_triangulated(
                        &mut arena,
                        grid,
                        iso,
                        &edges,
                        refine,
                        Some(&mut seeds),
                        Some(band),
                    )?;
                    if let Some(region) = seeds.region.take() {
                        propagate(&mut arena, &mut seeds, band, Some(&region))?;
                        if refine {
                            refine_band(&mut arena, &seeds, grid, iso, band);
                        }
                        // Nodes reached by the propagation alone take their sign from the density.
                        for b in 0..arena.keys.len() {
                            let key = arena.keys[b];
                            for l in 0..BLOCK_LEN {
                                let f = arena.flags[b][l];
                                if f & HAS_SIGN == 0 && f & 3 == KNOWN {
                                    let inside = grid.get(join(key, l)) > iso;
                                    arena.flags[b][l] = f | HAS_SIGN | if inside { INSIDE } else { 0 };
                                }
                            }
                        }
                    }
                }
            }
            drop(edges);
            hook(&mut arena);
            march(&mut arena, band, options.order)?;
        }
        Solver::ClosestTriangle => {
            // The per-axis initialisation has no triangles: it is read as
            // the triangulated one, the closest triangles being the point.
            let refine = options.init == Init::Refined;
            let mut seeds = Seeds::default();
            init_triangulated(&mut arena, grid, iso, &edges, refine, Some(&mut seeds), None)?;
            drop(edges);
            hook(&mut arena);
            propagate(&mut arena, &mut seeds, band, None)?;
            if refine {
                refine_band(&mut arena, &seeds, grid, iso, band);
            }
        }
    }

    // Blocks without band nodes have one sign throughout: a block holding
    // both signs has an adjacent pair of opposite sign, i.e. interface nodes.
    let background = band * geometry.cell_size();
    let mut values = Vec::with_capacity(arena.keys.len());
    for (b, &key) in arena.keys.iter().enumerate() {
        let mut v = [background; BLOCK_LEN];
        for (l, out) in v.iter_mut().enumerate() {
            let f = arena.flags[b][l];
            let inside = if f & HAS_SIGN != 0 {
                f & INSIDE != 0
            } else {
                grid.get(join(key, l)) > iso
            };
            let d = arena.dist[b][l];
            let magnitude = if f & 3 == KNOWN && d < band {
                d * geometry.cell_size()
            } else {
                background
            };
            // A node inside by less than the f32 resolution of the distance
            // still reads as inside (`s < 0`), never as a signed zero.
            *out = if inside {
                -magnitude.max(f32::MIN_POSITIVE)
            } else {
                magnitude
            };
        }
        values.push(v);
    }
    let mut inside_tiles = BlockMap::default();
    for k in inside_blocks.into_iter().filter(|k| !arena.contains(k)) {
        inside_tiles.insert(BlockKey::new(k), ());
    }
    Ok(SdfGrid::from_parts(
        geometry,
        options.band_cells,
        iso,
        options.order,
        arena.keys,
        values,
        inside_tiles,
        source_bounds,
    ))
}

/// Inclusive node bounds of the active blocks of a grid.
fn active_bounds(grid: &dyn Grid) -> Option<([i32; 3], [i32; 3])> {
    let blocks = grid.active_blocks();
    let first = *blocks.first()?;
    let (lo, hi) = blocks.iter().fold((first, first), |(lo, hi), k| {
        (
            std::array::from_fn(|a| lo[a].min(k[a])),
            std::array::from_fn(|a| hi[a].max(k[a])),
        )
    });
    Some((join(lo, 0), join(hi, BLOCK_LEN - 1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where the box error comes from: the same march, started once from the
    /// nodes' own initial values and once with every frozen node (and every
    /// node within `radius` cells) set to the exact distance. Returns (max,
    /// mean) error in cells over the band.
    fn box_error_with_exact_values_within(radius: f32) -> (f32, f32) {
        use crate::fixtures::{Shape, dense_density};
        let cell = 1.0f32 / 64.0;
        let shape = Shape::Box {
            center: Vec3::new(0.503, 0.49, 0.511),
            half_extent: Vec3::new(0.3, 0.2, 0.25),
        };
        let density = dense_density(&shape, 64, cell, 8.0).unwrap();
        let geo = *density.geometry();
        let exact = |ijk: [i32; 3]| shape.exact_sdf(&geo.vertex_to_world(ijk)) / cell;
        let sdf = build_with(
            &density,
            8.0,
            &SdfOptions::default(),
            Solver::FastMarching,
            &mut |a: &mut Arena| {
                if radius < 0.0 {
                    return;
                }
                for b in 0..a.keys.len() {
                    for l in 0..BLOCK_LEN {
                        let e = exact(join(a.keys[b], l));
                        if a.flags[b][l] & 3 != 0 {
                            a.dist[b][l] = e.abs();
                        } else if e.abs() < radius {
                            a.dist[b][l] = e.abs();
                            a.flags[b][l] = KNOWN | HAS_SIGN | if e < 0.0 { INSIDE } else { 0 };
                        }
                    }
                }
            },
        )
        .unwrap();
        let (mut max, mut sum, mut n) = (0.0f32, 0.0f64, 0usize);
        sdf.for_each_band_node(|ijk, s| {
            let e = (s / cell - exact(ijk)).abs();
            max = max.max(e);
            sum += f64::from(e);
            n += 1;
        });
        (max, (sum / n as f64) as f32)
    }

    #[test]
    fn box_error_is_the_reconstruction_s_not_the_march() {
        let own = box_error_with_exact_values_within(-1.0);
        let seeds = box_error_with_exact_values_within(0.0);
        println!("box max/mean error (cells): own init {own:?}, exact seeds {seeds:?}");
        // Started from the exact distance at every frozen node (the
        // interface nodes and those near sharp features), the march adds
        // no error of its own: what remains with the field's own values is
        // the reconstructed shell's (face diagonals next to corners).
        assert!(seeds.0 < 1e-3 && seeds.1 < 1e-5, "{seeds:?}");
        assert!(own.0 < 0.1 && own.1 < 0.001, "{own:?}");
    }

    #[test]
    fn axis_combination_is_the_distance_to_the_plane_through_the_crossings() {
        // The plane x/a + y/b + z/c = 1 is at distance 1/sqrt(1/a^2 + 1/b^2 + 1/c^2) from 0.
        let d = combine_axes([0.5, 0.25, f32::INFINITY]);
        assert!((d - 1.0 / (4.0f32 + 16.0).sqrt()).abs() < 1e-7);
        assert_eq!(combine_axes([0.3, f32::INFINITY, f32::INFINITY]), 0.3);
        assert_eq!(combine_axes([0.3, 0.0, 0.7]), 0.0);
    }
}
