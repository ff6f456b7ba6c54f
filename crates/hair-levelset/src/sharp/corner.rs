//! Corners of the shell: where the crossing planes of the feature cells
//! around a fan cell fix a point (three distinct faces), that corner's three
//! face pieces are added to a fan cell's triangles. A corner often lies in a
//! cell whose own crossings see only two of its faces, or none (the tip
//! between its nodes).

use hair_core::Vec3;
use hair_grid::hash::{BlockKey, BlockMap};

use super::fan::{FeatureFan, QEF_RESIDUAL};
use super::qef::{Plane, distinct_normals, solve_qef};
use super::{ShellCells, add, coefficients, neighbourhood, to_vec, value};
use crate::shell::{Tri, corner_offset};

/// Side (cells) of the face pieces added at a corner: 0.5 and 0.75 give
/// the same max errors on the generalisation fixtures, 1.0 and 1.5 larger
/// ones (box rot seed 3: 0.12 and 0.16 cell against 0.10; L rot seed 9:
/// 0.16 and 0.19 against 0.15), the pieces overshooting where the corner
/// or its normals are off.
const CORNER_PATCH: f32 = 0.5;

/// How far out (cells) along a corner's faces the density is read to
/// confirm them ([`CORNER_CHECK_TOL`]).
const CORNER_CHECK: f32 = 1.5;

/// Largest `|f|` (density minus iso; about cells on the fixtures) of the
/// trilinear interpolant at the far corners of a corner's face pieces of
/// side [`CORNER_CHECK`]: 0.06 on the boxes' corners, 0.7-1.4 at a corner
/// of an L rotated at random where three faces meet in a saddle.
const CORNER_CHECK_TOL: f32 = 0.2;

/// A corner of the shell found around a fan cell.
pub(super) struct Corner {
    /// The fan (index into the fan cells) whose neighbourhood found it.
    fan: usize,
    /// The corner, in grid coordinates.
    x: Vec3,
    /// Its three faces' unit normals, into the solid.
    normals: [Vec3; 3],
    /// Convex (the solid the intersection of the faces' half-spaces) or
    /// concave (their union).
    convex: bool,
    /// Mean squared distance of the planes around from `x`.
    residual: f32,
}

/// The corners around the fan cells (`fan_cells`, table indices), one per
/// grid cell holding a corner (the best fitting), from the crossing planes
/// `cell_planes` of the feature cells (grid coordinates); a corner's
/// convexity comes from the corner signs of the cells around agreeing.
pub(super) fn find_corners(
    cells: &ShellCells<'_>,
    fan_cells: &[u32],
    cell_planes: &BlockMap<Vec<Plane>>,
) -> Vec<Corner> {
    let mut corners: Vec<Corner> = Vec::new();
    let mut corner_slot: BlockMap<usize> = BlockMap::default();
    let mut around: Vec<Plane> = Vec::new();
    for (k, &i) in fan_cells.iter().enumerate() {
        let base = cells.table.cells[i as usize].cell;
        around.clear();
        for c in neighbourhood(base) {
            if let Some(list) = cell_planes.get(&BlockKey::new(c)) {
                around.extend_from_slice(list);
            }
        }
        let Some(entry) = corner_at(cells, k, base, &around) else {
            continue;
        };
        let key = BlockKey::new(entry.x.map(|c| c.floor() as i32).into());
        match corner_slot.get(&key) {
            Some(&j) if corners[j].residual <= entry.residual => {}
            Some(&j) => corners[j] = entry,
            None => {
                corner_slot.insert(key, corners.len());
                corners.push(entry);
            }
        }
    }
    corners
}

/// The corner fixed by the planes `around` the fan cell `base` (fan `k`),
/// if they fix a point within a cell of it, fit it, have three distinct
/// normals, and the nodes around agree on its convexity.
fn corner_at(cells: &ShellCells<'_>, k: usize, base: [i32; 3], around: &[Plane]) -> Option<Corner> {
    let qef = solve_qef(around)?;
    if qef.rank != 3 {
        return None;
    }
    let (x, residual) = (qef.x, qef.residual);
    let local = x - to_vec(base);
    if residual > QEF_RESIDUAL || local.iter().any(|&c| !(-1.0..=2.0).contains(&c)) {
        return None;
    }
    let normals = <[Vec3; 3]>::try_from(distinct_normals(around)).ok()?;
    let convex = convexity(cells, base, &x, &normals)?;
    Some(Corner {
        fan: k,
        x,
        normals,
        convex,
        residual,
    })
}

/// Convex (`true`: the node is inside when it is inside all three faces'
/// planes) or concave (inside any), by the signs of the nodes of the 3x3x3
/// cells around `base`; `None` on a tie or when fewer than 95% agree.
fn convexity(cells: &ShellCells<'_>, base: [i32; 3], x: &Vec3, normals: &[Vec3; 3]) -> Option<bool> {
    let (mut convex, mut concave, mut total) = (0, 0, 0);
    for c in neighbourhood(base) {
        let f = cells.corner_values(c);
        for (corner, &fc) in f.iter().enumerate() {
            let q = to_vec(add(c, corner_offset(corner))) - x;
            let d = normals.map(|n| n.dot(&q));
            let inside = fc > 0.0;
            convex += ((d.iter().cloned().fold(f32::INFINITY, f32::min) > 0.0) == inside) as usize;
            concave += ((d.iter().cloned().fold(f32::NEG_INFINITY, f32::max) > 0.0) == inside) as usize;
            total += 1;
        }
    }
    let best = convex.max(concave);
    if convex == concave || best * 20 < total * 19 {
        return None;
    }
    Some(convex > concave)
}

/// Adds each corner's face pieces to a fan's triangles: a convex corner
/// whose faces the density confirms (the far corners of their pieces
/// [`CORNER_CHECK`] cells out lie on the shell) to the fan cell holding it,
/// where the nodes around pick its pieces as their closest triangles and the
/// propagation spreads them; any other to the fan whose neighbourhood
/// found it.
pub(super) fn place_corners(
    cells: &ShellCells<'_>,
    fan_cells: &[u32],
    slot: &BlockMap<usize>,
    corners: &[Corner],
    out: &mut [FeatureFan],
) {
    let f_at = |p: &Vec3| {
        let c: [i32; 3] = p.map(|v| v.floor() as i32).into();
        value(&coefficients(&cells.corner_values(c)), &(p - to_vec(c)))
    };
    for corner in corners {
        let Corner {
            fan: k,
            x,
            normals,
            convex,
            ..
        } = corner;
        let mut target = *k;
        if *convex {
            let check = corner_patch(x, normals, true, CORNER_CHECK);
            let own: [i32; 3] = x.map(|c| c.floor() as i32).into();
            if !check.is_empty()
                && check
                    .iter()
                    .step_by(2)
                    .all(|t| f_at(&t[2]).abs() < CORNER_CHECK_TOL)
                && let Some(&j) = slot.get(&BlockKey::new(own))
            {
                target = j;
            }
        }
        let base = to_vec(cells.table.cells[fan_cells[target] as usize].cell);
        out[target]
            .tris
            .extend(corner_patch(&(x - base), normals, *convex, CORNER_PATCH));
    }
}

/// The surface near a corner `x` where three planes (unit `normals`, along
/// the density's gradient, into the solid) meet: on each plane, the
/// parallelogram of side `len` spanned by the edges to the other two, for a
/// convex corner (the solid the intersection of the half-spaces) or a
/// concave one (their union).
fn corner_patch(x: &Vec3, normals: &[Vec3; 3], convex: bool, len: f32) -> Vec<Tri> {
    let mut out = Vec::with_capacity(6);
    let edge = |i: usize, j: usize, k: usize| -> Option<Vec3> {
        let d = normals[i].cross(&normals[j]).try_normalize(1e-6)?;
        let s = normals[k].dot(&d);
        let d = if (s > 0.0) == convex { d } else { -d };
        (s.abs() > 0.1).then_some(d * len)
    };
    for i in 0..3 {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        let (Some(a), Some(b)) = (edge(i, j, k), edge(i, k, j)) else {
            return Vec::new();
        };
        out.push([*x, x + a, x + a + b]);
        out.push([*x, x + a + b, x + b]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corner_patch_lies_on_the_three_faces_of_a_convex_or_concave_corner() {
        let x = Vec3::new(0.2, 0.4, 0.6);
        let normals = [Vec3::x(), Vec3::y(), Vec3::z()];
        for convex in [true, false] {
            let tris = corner_patch(&x, &normals, convex, 1.5);
            assert_eq!(tris.len(), 6);
            for t in &tris {
                for v in t {
                    let d = v - x;
                    // On one face, within the patch, on the solid's side of
                    // the other two faces (convex) or outside them (concave).
                    assert!(d.iter().any(|c| c.abs() < 1e-6), "{d}");
                    let sign = if convex { 1.0 } else { -1.0 };
                    assert!(
                        d.iter().all(|c| (-1e-6..=1.5 + 1e-6).contains(&(sign * c))),
                        "{convex} {d}"
                    );
                }
            }
        }
    }
}
