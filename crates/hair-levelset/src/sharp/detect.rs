//! Which cells hold a kink of the density (a sharp edge or corner of the
//! shell).
//!
//! Where the density has a kink, the triangles interpolated from node
//! samples cut the corner by up to half a cell. Such cells are found three
//! ways:
//!
//! - by the non-linear part of their trilinear interpolant
//!   ([`FEATURE_NONLINEARITY`]);
//! - per grid edge ([`edge_kink`]): on a crossing edge, the lines through the
//!   two nodes on either side are straight and meet in a kink between them.
//!   This finds the edges the first test misses, such as a box edge lying
//!   within a hundredth of a cell of a grid plane (whose cells score 0.5),
//!   without firing on smooth hair density (no cell of the smoothed Sintel
//!   groom);
//! - from linear pieces on either side ([`pieces_kink`]): the cells of box
//!   edges whose interior bisector lies near a grid plane, where the density
//!   is a symmetric tent across the cell and its interpolant looks linear,
//!   are found by the grid line through the cell's innermost node bending
//!   within the cell and the cells on either side being linear pieces that
//!   meet at an angle.

use hair_core::Vec3;

use super::{coefficients, gradient};
use crate::shell::{CellRec, CellTable, Edge, Field, cells_around_edge, corner_offset};

/// Cells whose trilinear interpolant has a non-linear part above this share
/// of its gradient hold a kink. A smooth distance-like density of curvature
/// radius `R` cells gives about `1 / R`.
const FEATURE_NONLINEARITY: f32 = 0.6;

/// Smallest slope jump across a grid edge, relative to the slope, for
/// [`edge_kink`] (a box edge: 1; the jump of a kink of angle `a` is about
/// `sin a`).
const KINK_JUMP: f32 = 0.3;

/// Largest share of the jump that the second differences beyond the edge
/// may add up to, for [`edge_kink`].
const KINK_STRAIGHT: f32 = 0.25;

/// Cells on either side of a crossing cell whose interpolants are this
/// linear ([`nonlinearity`]) are linear pieces of the density; a smooth
/// density of curvature radius `R` cells scores about `1 / R`, so this
/// admits `R` over 20 cells: the planar faces of a box (0), not the
/// smoothed Sintel and Ratboy densities (no cell of theirs at 2 mm, nor of
/// Sintel at 1 mm, becomes a feature cell by [`pieces_kink`]).
const PIECE_NONLINEARITY: f32 = 0.05;

/// Cells bent more than this ([`nonlinearity`]), and less than
/// [`FEATURE_NONLINEARITY`], are compared with the nearest linear cells
/// on either side ([`pieces_kink`]): a box edge running diagonally through
/// a 2x2 block of cells bends each by 0.45-0.57 on a box at a random
/// rotation. Those bent less are tested only where a grid line through
/// them bends ([`edge_kink`]), which finds the same feature cells on every
/// fixture when run on all cells (37% of Sintel's cells at 2 mm score above
/// this and skip it).
const PIECE_CANDIDATE: f32 = 0.3;

/// Two linear pieces on either side of a cell whose gradients make a
/// larger angle than this (cosine) meet in a kink inside the cell
/// ([`pieces_kink`]). Linear pieces of a smooth density two cells apart
/// turn by about `2 / R` radians, under 0.1 (cosine 0.995) for the pieces
/// [`PIECE_NONLINEARITY`] admits; box faces meet at 90 degrees.
const PIECE_COS: f32 = 0.9;

/// Whether each cell of `table` holds a kink: bent past
/// [`FEATURE_NONLINEARITY`], around a crossing edge that bends
/// ([`edge_kink`]), between linear pieces meeting at an angle
/// ([`pieces_kink`]), or grown from a neighbouring feature cell.
pub(crate) fn find_feature_cells(table: &CellTable, field: &Field<'_>, edges: &[Edge]) -> Vec<bool> {
    let nl: Vec<f32> = table.cells.iter().map(|c| nonlinearity(&c.f)).collect();
    let mut feature: Vec<bool> = nl.iter().map(|&n| n > FEATURE_NONLINEARITY).collect();
    // Crossings are linear, except on grid edges next to a cell with a
    // kink, where subcell resolution locates the face past the kink; every
    // cell around an edge sees the same crossing.
    for e in edges {
        if line_bends(field, e.lo, e.axis, 1, field.at(e.lo), field.at(e.hi())) {
            for cell in cells_around_edge(e.lo, e.axis) {
                if let Some(j) = table.index_of(cell) {
                    feature[j] = true;
                }
            }
        }
    }
    // Kinks the cells' own interpolants do not show, from linear pieces of
    // the density meeting at an angle across the cell.
    for (i, rec) in table.cells.iter().enumerate() {
        if feature[i] || nl[i] > PIECE_CANDIDATE {
            continue;
        }
        feature[i] = tent_kink(table, field, rec);
    }
    for (i, rec) in table.cells.iter().enumerate() {
        if feature[i] || nl[i] <= PIECE_CANDIDATE {
            continue;
        }
        feature[i] = diagonal_kink(table, field, rec);
    }
    grow_features(table, &nl, &mut feature);
    feature
}

/// Whether the grid line through `node` along `axis`, walked in direction
/// `dir` (+-1), bends between `node` (where `f` is `f0`) and the next node
/// (`f1`) and is straight beyond them ([`edge_kink`]); the outer samples are
/// read only when the inner ones show a jump.
fn line_bends(field: &Field<'_>, node: [i32; 3], axis: usize, dir: i32, f0: f32, f1: f32) -> bool {
    let at = |k: i32| {
        let mut q = node;
        q[axis] += k * dir;
        field.at(q)
    };
    let inner = [at(-1), f0, f1, at(2)];
    inner_kink(&inner).is_some() && edge_kink(&[at(-2), inner[0], inner[1], inner[2], inner[3], at(3)])
}

/// A box edge whose interior bisector lies near a grid plane makes the
/// density a symmetric tent across the cell, which reads as linear: the
/// grid line along some axis through the cell's innermost corner must bend
/// within the cell and be straight beyond it ([`edge_kink`], on a grid edge
/// that need not cross the shell), and the two cells on either side along
/// that axis meet at an angle ([`pieces_kink`]).
fn tent_kink(table: &CellTable, field: &Field<'_>, rec: &CellRec) -> bool {
    let top = (0..8).max_by(|&a, &b| rec.f[a].total_cmp(&rec.f[b])).unwrap_or(0);
    let o = corner_offset(top);
    let node = [rec.cell[0] + o[0], rec.cell[1] + o[1], rec.cell[2] + o[2]];
    (0..3).any(|axis| {
        let other = top ^ (1 << axis);
        let dir = if o[axis] == 0 { 1 } else { -1 };
        if !line_bends(field, node, axis, dir, rec.f[top], rec.f[other]) {
            return false;
        }
        let side = |shift: i32| {
            let mut c = rec.cell;
            c[axis] += shift;
            table.corner_values(field, c)
        };
        pieces_kink(&side(-1), &side(1))
    })
}

/// An edge running diagonally through a 2x2 block of cells bends each of
/// them less than [`FEATURE_NONLINEARITY`]: a cell bent more than
/// [`PIECE_CANDIDATE`] is compared with the nearest linear cell within two
/// on either side along each axis ([`pieces_kink`]).
fn diagonal_kink(table: &CellTable, field: &Field<'_>, rec: &CellRec) -> bool {
    (0..3).any(|axis| {
        let linear = |dir: i32| {
            (1..=2).find_map(|k| {
                let mut c = rec.cell;
                c[axis] += k * dir;
                let f = table.corner_values(field, c);
                (nonlinearity(&f) <= PIECE_NONLINEARITY).then_some(f)
            })
        };
        let (Some(lo), Some(hi)) = (linear(-1), linear(1)) else {
            return false;
        };
        pieces_kink(&lo, &hi)
    })
}

/// Cells of an edge that neither test finds (bent less than
/// [`FEATURE_NONLINEARITY`], the cell across the kink not linear): a cell
/// bent more than [`PIECE_CANDIDATE`], next to a feature cell across a face
/// and with a linear cell within two along some axis, is one too.
fn grow_features(table: &CellTable, nl: &[f32], feature: &mut [bool]) {
    let found: &[bool] = feature;
    let grow: Vec<usize> = (0..table.cells.len())
        .filter(|&i| !found[i] && nl[i] > PIECE_CANDIDATE)
        .filter(|&i| {
            let near = |d: usize, k: i32, want: &dyn Fn(usize) -> bool| {
                let mut c = table.cells[i].cell;
                c[d / 2] += if d.is_multiple_of(2) { -k } else { k };
                table.index_of(c).is_some_and(want)
            };
            (0..6).any(|d| near(d, 1, &|j| found[j]))
                && (0..6).any(|d| (1..=2).any(|k| near(d, k, &|j| nl[j] <= PIECE_NONLINEARITY)))
        })
        .collect();
    for i in grow {
        feature[i] = true;
    }
}

/// Whether the cells `lo` and `hi` on either side of a cell along an axis
/// are linear pieces of the density ([`PIECE_NONLINEARITY`]) whose
/// gradients differ by more than [`PIECE_COS`]: the kink lies in the cell
/// between them even where the cell's own interpolant looks linear (a box
/// edge whose inner bisector lies near the cell's mid-plane, the density a
/// symmetric tent across it, sampled at its two flanks).
fn pieces_kink(lo: &[f32; 8], hi: &[f32; 8]) -> bool {
    if nonlinearity(lo) > PIECE_NONLINEARITY || nonlinearity(hi) > PIECE_NONLINEARITY {
        return false;
    }
    let centre = Vec3::repeat(0.5);
    let (a, b) = (
        gradient(&coefficients(lo), &centre),
        gradient(&coefficients(hi), &centre),
    );
    a.dot(&b) < PIECE_COS * a.norm() * b.norm()
}

/// A kink of `f` between the nodes `a` and `b` of a grid line, from six
/// samples `[a - 2, a - 1, a, b, b + 1, b + 2]` along it: the slope jumps
/// between the lines through the two nodes on either side (second
/// differences at `a` and `b`, of one sign, add up to the jump), while the
/// lines themselves are straight (second differences one node further out
/// are small). Smooth data spreads its curvature over all four.
fn edge_kink(s: &[f32; 6]) -> bool {
    let inner = [s[1], s[2], s[3], s[4]];
    inner_kink(&inner).is_some_and(|jump| {
        let d2 = |i: usize| s[i - 1] - 2.0 * s[i] + s[i + 1];
        d2(1).abs() + d2(4).abs() < KINK_STRAIGHT * jump
    })
}

/// The first half of [`edge_kink`] from the four inner samples `[a - 1, a,
/// b, b + 1]`: the slope jump if it is large enough, so that the two outer
/// samples are read only then.
fn inner_kink(s: &[f32; 4]) -> Option<f32> {
    let (da, db) = (s[0] - 2.0 * s[1] + s[2], s[1] - 2.0 * s[2] + s[3]);
    let jump = (da + db).abs();
    let slope = (s[1] - s[0]).abs().max((s[3] - s[2]).abs());
    (da * db >= 0.0 && jump > KINK_JUMP * slope).then_some(jump)
}

/// Non-linear part of a cell's trilinear interpolant relative to its
/// gradient at the centre (infinite for a flat cell).
pub(super) fn nonlinearity(f: &[f32; 8]) -> f32 {
    let c = coefficients(f);
    let g = gradient(&c, &Vec3::repeat(0.5)).norm();
    let nl = c[4].abs() + c[5].abs() + c[6].abs() + c[7].abs();
    if g > 0.0 { nl / g } else { f32::INFINITY }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sharp::to_vec;

    #[test]
    fn edge_kink_finds_a_box_edge_near_a_grid_node_but_not_smooth_or_linear_data() {
        // Along a grid line 0.008 cell inside a box's x face, crossing its y
        // face at 0.56: f = min(0.008, y - 18.56) inside, y - 18.56 outside.
        let f = |y: f32| (y - 18.56f32).min(0.008);
        let line: [f32; 6] = std::array::from_fn(|k| f(16.0 + k as f32));
        assert!(edge_kink(&line), "{line:?}");
        // The same kink anywhere within the edge, either way round.
        for s in [0.01f32, 0.5, 0.99] {
            let g = |x: f32| (x - 2.0 - s).min(0.3 * (x - 2.0 - s));
            let line: [f32; 6] = std::array::from_fn(|k| g(k as f32));
            assert!(edge_kink(&line), "{s}: {line:?}");
            let mut rev = line;
            rev.reverse();
            assert!(edge_kink(&rev), "{s}: {rev:?}");
        }
        // Linear data, a parabola (curvature radius 2 cells), a Gaussian
        // tail like smoothed hair density: no kink.
        let linear: [f32; 6] = std::array::from_fn(|k| 0.7 - 0.4 * k as f32);
        let parabola: [f32; 6] = std::array::from_fn(|k| {
            let x = k as f32 - 2.5;
            1.0 - 0.25 * x * x
        });
        let gauss: [f32; 6] = std::array::from_fn(|k| {
            let x = k as f32 - 1.0;
            (-(x * x) / 8.0).exp() - 0.5
        });
        for smooth in [linear, parabola, gauss] {
            assert!(!edge_kink(&smooth), "{smooth:?}");
        }
    }

    #[test]
    fn pieces_kink_finds_two_planes_meeting_at_an_angle_but_not_a_plane_or_a_sphere() {
        let sample = |f: &dyn Fn(Vec3) -> f32, shift: f32| -> [f32; 8] {
            std::array::from_fn(|c| f(to_vec(corner_offset(c)) + Vec3::new(shift, 0.0, 0.0)))
        };
        // A box edge along z whose interior bisector is the plane x = 0.5:
        // the density is a tent across the cell.
        let tent = |p: Vec3| (0.3 + 0.7 * (p.x - 0.5) - 0.7 * p.y).min(0.3 - 0.7 * (p.x - 0.5) - 0.7 * p.y);
        assert!(pieces_kink(&sample(&tent, -1.0), &sample(&tent, 1.0)));
        let plane = |p: Vec3| 0.3 + 0.2 * p.x - 0.6 * p.y + 0.1 * p.z;
        assert!(!pieces_kink(&sample(&plane, -1.0), &sample(&plane, 1.0)));
        // Spheres of radius 4 (not linear enough) and 40 cells (linear
        // pieces, turned by 0.05 rad).
        for r in [4.0f32, 40.0] {
            let ball = |p: Vec3| r - (p - Vec3::new(0.5, 0.5 - r, 0.5)).norm();
            assert!(!pieces_kink(&sample(&ball, -1.0), &sample(&ball, 1.0)), "{r}");
        }
    }

    #[test]
    fn a_plane_is_linear_and_a_kink_is_not() {
        let plane: [f32; 8] = std::array::from_fn(|c| {
            let o = corner_offset(c);
            0.3 - 0.2 * o[0] as f32 - 0.5 * o[1] as f32 - 0.4 * o[2] as f32
        });
        assert!(nonlinearity(&plane) < 1e-6);
        // f = 0.5 - max(x, y): the inside of a box edge through the cell.
        let kink: [f32; 8] = std::array::from_fn(|c| {
            let o = corner_offset(c);
            0.5 - (o[0].max(o[1]) as f32)
        });
        assert!(nonlinearity(&kink) > FEATURE_NONLINEARITY);
    }
}
