//! Density to signed distance: find the shell, initialise the nodes next to
//! it with sub-cell accuracy, fill the band (fast marching or exact
//! distances to the reconstructed shell), clamp the rest.
//!
//! The field is the signed distance `S` to the hair shell of paper section
//! 4.1, the iso surface `D = D_iso` of the hair density, with `|grad S| = 1`
//! and `S < 0` inside, stored in a narrow band of `K` cells.

use hair_grid::Grid;
use hair_grid::hash::{BlockKey, BlockMap};

use crate::blocks::{BLOCK_LEN, join, step};
use crate::exact::{Seeds, propagate, refine_band};
use crate::init::{init_axes, init_triangulated};
use crate::march::{Arena, HAS_SIGN, INSIDE, KNOWN, march};
use crate::sdf::SdfGrid;
use crate::shell::Edge;
use crate::{Init, LevelSetError, SdfOptions, Solver};

/// Largest node coordinate whose packed cell key is unique.
const MAX_NODE_COORD: i32 = 1 << 20;

/// Inclusive lowest and highest node of a box.
type NodeBounds = ([i32; 3], [i32; 3]);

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

pub(crate) fn build(
    grid: &dyn Grid,
    iso: f32,
    options: &SdfOptions,
    solver: Solver,
) -> Result<SdfGrid, LevelSetError> {
    build_with(grid, iso, options, solver, &mut |_| {})
}

/// [`build`], with `hook` called on the arena once the nodes next to the
/// shell are initialised and before the band is filled (tests use it to
/// swap in exact values).
pub(crate) fn build_with(
    grid: &dyn Grid,
    iso: f32,
    options: &SdfOptions,
    solver: Solver,
    hook: &mut dyn FnMut(&mut Arena),
) -> Result<SdfGrid, LevelSetError> {
    let source_bounds = check_inputs(grid, iso, options)?;
    let Scan { edges, inside_blocks } = scan(grid, iso)?;
    let mut arena = Arena::new();
    let band = options.band_cells as f32;
    let refine = options.init == Init::Refined;
    let exact_seeds = match solver {
        Solver::FastMarching => {
            init_for_march(&mut arena, grid, iso, &edges, options)?;
            None
        }
        Solver::ClosestTriangle => {
            // The per-axis initialisation has no triangles: it is read as
            // the triangulated one, the closest triangles being the point.
            let mut seeds = Seeds::default();
            init_triangulated(&mut arena, grid, iso, &edges, refine, Some(&mut seeds), None)?;
            Some(seeds)
        }
    };
    drop(edges);
    hook(&mut arena);
    match exact_seeds {
        // Fast marching (Sethian) of `|grad S| = 1` from the frozen nodes.
        None => march(&mut arena, band, options.order)?,
        // Every band node at its exact distance to the reconstructed shell.
        Some(mut seeds) => {
            propagate(&mut arena, &mut seeds, band, None)?;
            if refine {
                refine_band(&mut arena, &seeds, grid, iso, band);
            }
        }
    }
    Ok(assemble(arena, grid, iso, options, inside_blocks, source_bounds))
}

/// Rejects an iso value, background or band the field cannot be built for,
/// and grids too far out for the packed cell keys; returns the inclusive
/// node bounds of the active blocks.
fn check_inputs(
    grid: &dyn Grid,
    iso: f32,
    options: &SdfOptions,
) -> Result<Option<NodeBounds>, LevelSetError> {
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
    // Cells are hashed by their lowest node through hair-grid's packed keys
    // (21 bits per axis); cells lie within one node of the active blocks.
    let source_bounds = active_bounds(grid);
    let reach = MAX_NODE_COORD - 16;
    if let Some((min, max)) = source_bounds
        && (min.iter().any(|&c| c < -reach) || max.iter().any(|&c| c > reach))
    {
        return Err(LevelSetError::GridTooFar { min, max });
    }
    Ok(source_bounds)
}

/// The initialisation for [`Solver::FastMarching`]: the nodes next to the
/// shell, and with a triangulated initialisation those near sharp features
/// frozen at their exact distance (the march rounds there).
fn init_for_march(
    arena: &mut Arena,
    grid: &dyn Grid,
    iso: f32,
    edges: &[Edge],
    options: &SdfOptions,
) -> Result<(), LevelSetError> {
    let band = options.band_cells as f32;
    match options.init {
        Init::AxisCrossings => init_axes(arena, edges)?,
        Init::Triangulated | Init::Refined => {
            let refine = options.init == Init::Refined;
            let mut seeds = Seeds::default();
            init_triangulated(arena, grid, iso, edges, refine, Some(&mut seeds), Some(band))?;
            if let Some(region) = seeds.region.take() {
                propagate(arena, &mut seeds, band, Some(&region))?;
                if refine {
                    refine_band(arena, &seeds, grid, iso, band);
                }
                sign_from_density(arena, grid, iso);
            }
        }
    }
    Ok(())
}

/// Nodes reached by the closest-triangle propagation alone (known, no sign
/// yet) take their sign from the density.
fn sign_from_density(arena: &mut Arena, grid: &dyn Grid, iso: f32) {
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

/// The stored field from the filled arena: the known nodes within the band
/// at their signed distance in world units, the other nodes of its blocks
/// clamped to `+-K h`, and the blocks holding inside nodes that the band
/// never reached stored as inside tiles.
fn assemble(
    arena: Arena,
    grid: &dyn Grid,
    iso: f32,
    options: &SdfOptions,
    inside_blocks: Vec<[i32; 3]>,
    source_bounds: Option<NodeBounds>,
) -> SdfGrid {
    let geometry = *grid.geometry();
    let values = signed_values(&arena, grid, iso, options.band_cells as f32, geometry.cell_size());
    // Blocks without band nodes have one sign throughout: a block holding
    // both signs has an adjacent pair of opposite sign, i.e. interface nodes.
    let mut inside_tiles = BlockMap::default();
    for k in inside_blocks.into_iter().filter(|k| !arena.contains(k)) {
        inside_tiles.insert(BlockKey::new(k), ());
    }
    SdfGrid::from_parts(
        geometry,
        options.band_cells,
        iso,
        options.order,
        arena.keys,
        values,
        inside_tiles,
        source_bounds,
    )
}

/// Each arena block's signed values in world units: `-+d h` at the known
/// nodes closer than `band` cells, `+-band h` elsewhere, the sign from the
/// node's flags or else from the density.
fn signed_values(
    arena: &Arena,
    grid: &dyn Grid,
    iso: f32,
    band: f32,
    cell_size: f32,
) -> Vec<[f32; BLOCK_LEN]> {
    let background = band * cell_size;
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
                d * cell_size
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
    values
}

/// Inclusive node bounds of the active blocks of a grid.
fn active_bounds(grid: &dyn Grid) -> Option<NodeBounds> {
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
    use hair_core::Vec3;

    use super::*;

    /// Where the box error comes from: the same march, started once from the
    /// nodes' own initial values and once with every frozen node (and every
    /// node within `radius` cells) set to the exact distance. Returns (max,
    /// mean) error in cells over the band.
    fn box_error_with_exact_values_within(radius: f32) -> (f32, f32) {
        use hair_testkit::shapes::{Shape, dense_density};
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
}
