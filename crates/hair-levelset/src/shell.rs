//! The shell as triangles: marching tetrahedra over the cells whose corners
//! straddle the iso value, with crossings linearly interpolated on the edges.
//!
//! The distance from a node to these triangles is the sub-cell initial value
//! of the fast march. For a planar shell it is exact, like the per-axis
//! formula `1/d^2 = sum 1/d_a^2`, but it stays accurate where the shell cuts
//! only some of a node's axes within one cell, and at edges and corners,
//! where the per-axis formula is off by up to half a cell.

use hair_core::Vec3;
use hair_grid::Grid;
use hair_grid::hash::{BlockKey, BlockMap};

use crate::LevelSetError;
use crate::blocks::step;

/// A triangle in cell-local coordinates (the cell's lowest corner at 0, cell size 1).
pub(crate) type Tri = [Vec3; 3];

/// Corner `c` of a cell sits at offset `(c & 1, c >> 1 & 1, c >> 2)`.
pub(crate) fn corner_offset(c: usize) -> [i32; 3] {
    [(c & 1) as i32, ((c >> 1) & 1) as i32, (c >> 2) as i32]
}

/// The density relative to the iso value, `f = D - D_iso`: positive inside
/// the hair, zero on the shell.
#[derive(Clone, Copy)]
pub(crate) struct Field<'a> {
    pub grid: &'a dyn Grid,
    pub iso: f32,
}

impl Field<'_> {
    /// `f` at a node.
    #[inline]
    pub(crate) fn at(&self, ijk: [i32; 3]) -> f32 {
        self.grid.get(ijk) - self.iso
    }

    /// `f` at the eight corners of the cell whose lowest node is `cell`.
    pub(crate) fn corners(&self, cell: [i32; 3]) -> [f32; 8] {
        std::array::from_fn(|k| {
            let d = corner_offset(k);
            self.at([cell[0] + d[0], cell[1] + d[1], cell[2] + d[2]])
        })
    }
}

/// A grid edge whose two nodes lie on opposite sides of the shell.
pub(crate) struct Edge {
    /// The lower node; the other is `lo + e_axis`.
    pub lo: [i32; 3],
    pub axis: usize,
    pub lo_inside: bool,
    /// Distance from `lo` to the linearly interpolated crossing, in cells.
    pub t: f32,
}

impl Edge {
    pub(crate) fn hi(&self) -> [i32; 3] {
        step(self.lo, 2 * self.axis + 1)
    }
}

/// The four cells (by lowest node) sharing the grid edge from `node` along
/// `axis`: `node` itself, then lowered by one along the next axis, the one
/// after, and both.
pub(crate) fn cells_around_edge(node: [i32; 3], axis: usize) -> [[i32; 3]; 4] {
    let (b, c) = ((axis + 1) % 3, (axis + 2) % 3);
    std::array::from_fn(|o| {
        let mut cell = node;
        cell[b] -= (o & 1) as i32;
        cell[c] -= (o >> 1) as i32;
        cell
    })
}

/// A cell whose corners straddle the iso value.
pub(crate) struct CellRec {
    /// Lowest node.
    pub cell: [i32; 3],
    /// `density - iso` at the corners.
    pub f: [f32; 8],
}

/// The cells around the crossing edges, numbered in first-seen order.
#[derive(Default)]
pub(crate) struct CellTable {
    pub cells: Vec<CellRec>,
    index: BlockMap<u32>,
}

impl CellTable {
    /// The number of the cell whose lowest node is `cell`, if it is one.
    #[inline]
    pub(crate) fn index_of(&self, cell: [i32; 3]) -> Option<usize> {
        self.index.get(&BlockKey::new(cell)).map(|&j| j as usize)
    }

    /// Adds `cell` with the corner values `f()` unless it is there already.
    pub(crate) fn insert_with(
        &mut self,
        cell: [i32; 3],
        f: impl FnOnce() -> Result<[f32; 8], LevelSetError>,
    ) -> Result<(), LevelSetError> {
        let hashbrown::hash_map::Entry::Vacant(slot) = self.index.entry(BlockKey::new(cell)) else {
            return Ok(());
        };
        let f = f()?;
        slot.insert(self.cells.len() as u32);
        self.cells.push(CellRec { cell, f });
        Ok(())
    }

    /// A cell's corner values relative to the iso value, whether or not it
    /// crosses the shell.
    pub(crate) fn corner_values(&self, field: &Field<'_>, cell: [i32; 3]) -> [f32; 8] {
        match self.index_of(cell) {
            Some(j) => self.cells[j].f,
            None => field.corners(cell),
        }
    }
}

#[cfg(test)]
fn corner_pos(c: usize) -> Vec3 {
    let o = corner_offset(c);
    Vec3::new(o[0] as f32, o[1] as f32, o[2] as f32)
}

/// Six tetrahedra around the diagonal from corner 0 to corner 7. The split
/// is the same in every cell, so neighbouring cells agree on shared faces.
const TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 3, 2, 7],
    [0, 2, 6, 7],
    [0, 6, 4, 7],
    [0, 4, 5, 7],
    [0, 5, 1, 7],
];

/// The crossing on the edge from an inside corner `a` (`f > 0`) to an
/// outside corner `b`, by linear interpolation (cell-local).
#[cfg(test)]
pub(crate) fn cross_point(f: &[f32; 8], a: usize, b: usize) -> Vec3 {
    // f(a) > 0 >= f(b), so the denominator is positive.
    let t = (f[a] / (f[a] - f[b])).clamp(0.0, 1.0);
    corner_pos(a) + (corner_pos(b) - corner_pos(a)) * t
}

/// A triangle vertex as the (inside, outside) corner pair of the tetrahedron
/// edge it lies on.
pub(crate) type VertexId = (usize, usize);

/// Appends the shell triangles of one cell given `f = density - iso` at its
/// eight corners, as corner pairs; a corner is inside when `f > 0`.
pub(crate) fn triangulate_cell_ids(f: &[f32; 8], out: &mut Vec<[VertexId; 3]>) {
    for tet in TETS {
        let (mut ins, mut outs) = ([0usize; 4], [0usize; 4]);
        let (mut ni, mut no) = (0, 0);
        for &v in &tet {
            if f[v] > 0.0 {
                ins[ni] = v;
                ni += 1;
            } else {
                outs[no] = v;
                no += 1;
            }
        }
        match ni {
            1 => out.push([(ins[0], outs[0]), (ins[0], outs[1]), (ins[0], outs[2])]),
            3 => out.push([(ins[0], outs[0]), (ins[1], outs[0]), (ins[2], outs[0])]),
            2 => {
                let (a, b, c, d) = (
                    (ins[0], outs[0]),
                    (ins[0], outs[1]),
                    (ins[1], outs[1]),
                    (ins[1], outs[0]),
                );
                out.push([a, b, c]);
                out.push([a, c, d]);
            }
            _ => {}
        }
    }
}

/// Appends the shell triangles of one cell given `f = density - iso` at its
/// eight corners; a corner is inside when `f > 0`.
#[cfg(test)]
pub(crate) fn triangulate_cell(f: &[f32; 8], out: &mut Vec<Tri>) {
    let mut ids = Vec::with_capacity(12);
    triangulate_cell_ids(f, &mut ids);
    out.extend(ids.iter().map(|t| t.map(|(a, b)| cross_point(f, a, b))));
}

/// The point of a segment closest to `p` (an end if the segment is a point).
fn closest_on_segment(p: &Vec3, a: &Vec3, b: &Vec3) -> Vec3 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + ab * t
}

/// The point of a triangle closest to `p` (Ericson, Real-Time Collision
/// Detection 5.1.5); degenerate triangles (crossings landing on a shared
/// corner when an iso value equals a grid value) fall back to their edges.
pub(crate) fn closest_on_triangle(p: &Vec3, [a, b, c]: &Tri) -> Vec3 {
    let ab = b - a;
    let ac = c - a;
    if ab.cross(&ac).norm_squared() <= 1e-12 {
        let q = [
            closest_on_segment(p, a, b),
            closest_on_segment(p, b, c),
            closest_on_segment(p, a, c),
        ];
        return q
            .into_iter()
            .min_by(|x, y| (p - x).norm_squared().total_cmp(&(p - y).norm_squared()))
            .unwrap_or(*a);
    }
    let ap = p - a;
    let (d1, d2) = (ab.dot(&ap), ac.dot(&ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return *a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(&bp), ac.dot(&bp));
    if d3 >= 0.0 && d4 <= d3 {
        return *b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(&cp), ac.dot(&cp));
    if d6 >= 0.0 && d5 <= d6 {
        return *c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Squared distance from `p` to a triangle.
#[cfg(test)]
pub(crate) fn triangle_dist2(p: &Vec3, t: &Tri) -> f32 {
    (p - closest_on_triangle(p, t)).norm_squared()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planar_iso_surface_is_reproduced_in_every_tetrahedron() {
        // f = 0.3 - (0.2 x + 0.5 y + 0.4 z): every triangle lies on the plane f = 0.
        let n = Vec3::new(0.2, 0.5, 0.4);
        let f: [f32; 8] = std::array::from_fn(|c| 0.3 - n.dot(&corner_pos(c)));
        let mut tris = Vec::new();
        triangulate_cell(&f, &mut tris);
        assert!(!tris.is_empty());
        for t in &tris {
            for v in t {
                assert!((0.3 - n.dot(v)).abs() < 1e-6);
            }
        }
        // The distance from corner 0 is the plane distance 0.3 / |n|.
        let d = tris
            .iter()
            .map(|t| triangle_dist2(&Vec3::zeros(), t))
            .fold(f32::INFINITY, f32::min)
            .sqrt();
        assert!((d - 0.3 / n.norm()).abs() < 1e-6, "{d}");
    }

    #[test]
    fn triangle_distance_regions_and_degenerate_triangles() {
        let t = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        assert!((triangle_dist2(&Vec3::new(0.2, 0.2, 0.5), &t) - 0.25).abs() < 1e-6);
        assert!((triangle_dist2(&Vec3::new(-1.0, -1.0, 0.0), &t) - 2.0).abs() < 1e-6);
        assert!((triangle_dist2(&Vec3::new(1.0, 1.0, 0.0), &t) - 0.5).abs() < 1e-6);
        let flat = [Vec3::zeros(), Vec3::zeros(), Vec3::x()];
        assert!((triangle_dist2(&Vec3::new(0.5, 2.0, 0.0), &flat) - 4.0).abs() < 1e-6);
        let point = [Vec3::x(); 3];
        assert!((triangle_dist2(&Vec3::zeros(), &point) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn no_triangles_when_all_corners_agree_and_at_most_two_per_tetrahedron() {
        let mut tris = Vec::new();
        triangulate_cell(&[1.0; 8], &mut tris);
        triangulate_cell(&[0.0; 8], &mut tris);
        assert!(tris.is_empty());
        triangulate_cell(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], &mut tris);
        assert!(tris.len() <= 12);
    }
}
