//! Sharp edges and corners of the shell (Kobbelt et al. 2001, "Feature
//! sensitive surface extraction from volume data"; Ju et al. 2002, dual
//! contouring).
//!
//! Where the density has a kink (the shell's convex edges and corners), the
//! triangles interpolated from node samples cut the corner by up to half a
//! cell. Such cells are found two ways: by the non-linear part of their
//! trilinear interpolant ([`FEATURE_NONLINEARITY`]), and per grid edge
//! ([`edge_kink`]): on a crossing edge, the lines through the two nodes on
//! either side are straight and meet in a kink between them. The second
//! finds the edges the first misses, such as a box edge lying within a
//! hundredth of a cell of a grid plane (whose cells score 0.5), without
//! firing on smooth hair density (no cell of the smoothed Sintel groom).
//! A third test ([`pieces_kink`]) finds the cells of box edges whose
//! interior bisector lies near a grid plane, where the density is a
//! symmetric tent across the cell and its interpolant looks linear: the
//! grid line through the cell's innermost node bends within the cell, and
//! the cells on either side are linear pieces meeting at an angle.
//!
//! In those cells the crossings are placed past the kink (Harten's subcell
//! resolution, [`subcell_crossing`]), each gets the normal of the linear
//! piece it lies on (of the twelve cells around its grid edge and the edge's
//! continuations, the most linear whose interpolant passes nearest it), the
//! feature point minimises the squared distances to the tangent planes of
//! the crossings (a quadric error function solved by a truncated eigen
//! decomposition; a plane off the median of those of the same normal, to
//! half a degree, in the feature cells around moves onto it: a crossing
//! next to the kink may sit a few hundredths of a cell off its flat face),
//! and the cell's patch is replaced by a fan from the
//! feature point to its boundary. Fan edges on a face shared by two feature
//! cells are flipped to join the two feature points, so the reconstructed
//! edge runs through them rather than sagging to the cut corner on the grid
//! faces. Where the crossing planes of the feature cells around a feature
//! cell fix a point (three distinct faces), that corner's three face
//! pieces are added to the cell's triangles: a corner often lies in a cell
//! whose own crossings see only two of its faces, or none.

use hair_core::Vec3;
use hair_grid::hash::{BlockKey, BlockMap};

use crate::shell::{Tri, corner_offset, triangulate_cell_ids};

/// A cell whose corners straddle the iso value.
pub(crate) struct CellRec {
    /// Lowest node.
    pub cell: [i32; 3],
    /// `density - iso` at the corners.
    pub f: [f32; 8],
}

/// Cells whose trilinear interpolant has a non-linear part above this share
/// of its gradient hold a kink. A smooth distance-like density of curvature
/// radius `R` cells gives about `1 / R`.
pub(crate) const FEATURE_NONLINEARITY: f32 = 0.6;

/// Smallest slope jump across a grid edge, relative to the slope, for
/// [`edge_kink`] (a box edge: 1; the jump of a kink of angle `a` is about
/// `sin a`).
pub(crate) const KINK_JUMP: f32 = 0.3;

/// Largest share of the jump that the second differences beyond the edge
/// may add up to, for [`edge_kink`].
pub(crate) const KINK_STRAIGHT: f32 = 0.25;

/// Cells on either side of a crossing cell whose interpolants are this
/// linear ([`nonlinearity`]) are linear pieces of the density; a smooth
/// density of curvature radius `R` cells scores about `1 / R`, so this
/// admits `R` over 20 cells: the planar faces of a box (0), not the
/// smoothed Sintel and Ratboy densities (no cell of theirs at 2 mm, nor of
/// Sintel at 1 mm, becomes a feature cell by [`pieces_kink`]).
pub(crate) const PIECE_NONLINEARITY: f32 = 0.05;

/// Cells bent more than this ([`nonlinearity`]), and less than
/// [`FEATURE_NONLINEARITY`], are compared with the nearest linear cells
/// on either side ([`pieces_kink`]): a box edge running diagonally through
/// a 2x2 block of cells bends each by 0.45-0.57 on a box at a random
/// rotation. Those bent less are tested only where a grid line through
/// them bends ([`edge_kink`]), which finds the same feature cells on every
/// fixture when run on all cells (37% of Sintel's cells at 2 mm score above
/// this and skip it).
pub(crate) const PIECE_CANDIDATE: f32 = 0.3;

/// Two linear pieces on either side of a cell whose gradients make a
/// larger angle than this (cosine) meet in a kink inside the cell
/// ([`pieces_kink`]). Linear pieces of a smooth density two cells apart
/// turn by about `2 / R` radians, under 0.1 (cosine 0.995) for the pieces
/// [`PIECE_NONLINEARITY`] admits; box faces meet at 90 degrees.
pub(crate) const PIECE_COS: f32 = 0.9;

/// Whether the cells `lo` and `hi` on either side of a cell along an axis
/// are linear pieces of the density ([`PIECE_NONLINEARITY`]) whose
/// gradients differ by more than [`PIECE_COS`]: the kink lies in the cell
/// between them even where the cell's own interpolant looks linear (a box
/// edge whose inner bisector lies near the cell's mid-plane, the density a
/// symmetric tent across it, sampled at its two flanks).
pub(crate) fn pieces_kink(lo: &[f32; 8], hi: &[f32; 8]) -> bool {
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

/// Where the crossing on a face diagonal next to a feature cell goes
/// between the root of the chord (0) and that of [`subcell_crossing`]'s
/// two-line model (1), unless the feature cell's tangent planes place it
/// (within the same bracket). Inside a convex box `f` is concave along the
/// line, so the chord's root lies before the true crossing and the model's
/// after it; next to a corner a third face cuts in and the model overshoots.
/// Chosen on the analytic boxes (axis-aligned and turned), whose worst
/// errors it balances.
pub(crate) const DIAGONAL_WEIGHT: f32 = 0.7;

/// Largest mean squared distance (cells^2) of the crossings from the planes
/// through the feature point: beyond it the normals disagree (noise, or a
/// cell holding two patches) and the cell keeps its triangles.
const QEF_RESIDUAL: f32 = 5e-2;

/// Crossing planes of the feature cells around whose normals agree this
/// closely (cosine; half a degree) are read as one flat face, and a
/// crossing plane off their median offset moves onto it. Wider (1.5
/// degrees) also moves planes on the cylinders' curved sides and rounds
/// them (tilted cylinder eikonal 0.33 -> 0.35%).
const PLANE_COS: f32 = 0.99996;

/// A crossing plane within this many cells of the median stays (the
/// median of a few near-equal offsets is no better than the plane's own).
const PLANE_KEEP: f32 = 0.005;

/// Largest shift (cells) of a crossing plane onto the median one: a plane
/// farther off is another face or noise, not a misplaced crossing.
const PLANE_SHIFT: f32 = 0.1;

/// Trilinear coefficients `[c, cx, cy, cz, cxy, cxz, cyz, cxyz]`.
fn coefficients(f: &[f32; 8]) -> [f32; 8] {
    [
        f[0],
        f[1] - f[0],
        f[2] - f[0],
        f[4] - f[0],
        f[3] - f[2] - f[1] + f[0],
        f[5] - f[4] - f[1] + f[0],
        f[6] - f[4] - f[2] + f[0],
        f[7] - f[6] - f[5] + f[4] - f[3] + f[2] + f[1] - f[0],
    ]
}

fn gradient(c: &[f32; 8], p: &Vec3) -> Vec3 {
    Vec3::new(
        c[1] + c[4] * p.y + c[5] * p.z + c[7] * p.y * p.z,
        c[2] + c[4] * p.x + c[6] * p.z + c[7] * p.x * p.z,
        c[3] + c[5] * p.x + c[6] * p.y + c[7] * p.x * p.y,
    )
}

fn value(c: &[f32; 8], p: &Vec3) -> f32 {
    c[0] + c[1] * p.x
        + c[2] * p.y
        + c[3] * p.z
        + c[4] * p.x * p.y
        + c[5] * p.x * p.z
        + c[6] * p.y * p.z
        + c[7] * p.x * p.y * p.z
}

/// A kink of `f` between the nodes `a` and `b` of a grid line, from six
/// samples `[a - 2, a - 1, a, b, b + 1, b + 2]` along it: the slope jumps
/// between the lines through the two nodes on either side (second
/// differences at `a` and `b`, of one sign, add up to the jump), while the
/// lines themselves are straight (second differences one node further out
/// are small). Smooth data spreads its curvature over all four.
pub(crate) fn edge_kink(s: &[f32; 6]) -> bool {
    let inner = [s[1], s[2], s[3], s[4]];
    inner_kink(&inner).is_some_and(|jump| {
        let d2 = |i: usize| s[i - 1] - 2.0 * s[i] + s[i + 1];
        d2(1).abs() + d2(4).abs() < KINK_STRAIGHT * jump
    })
}

/// The first half of [`edge_kink`] from the four inner samples `[a - 1, a,
/// b, b + 1]`: the slope jump if it is large enough, so that the two outer
/// samples are read only then.
pub(crate) fn inner_kink(s: &[f32; 4]) -> Option<f32> {
    let (da, db) = (s[0] - 2.0 * s[1] + s[2], s[1] - 2.0 * s[2] + s[3]);
    let jump = (da + db).abs();
    let slope = (s[1] - s[0]).abs().max((s[3] - s[2]).abs());
    (da * db >= 0.0 && jump > KINK_JUMP * slope).then_some(jump)
}

/// Non-linear part of a cell's trilinear interpolant relative to its
/// gradient at the centre (infinite for a flat cell).
pub(crate) fn nonlinearity(f: &[f32; 8]) -> f32 {
    let c = coefficients(f);
    let g = gradient(&c, &Vec3::repeat(0.5)).norm();
    let nl = c[4].abs() + c[5].abs() + c[6].abs() + c[7].abs();
    if g > 0.0 { nl / g } else { f32::INFINITY }
}

/// Eigen decomposition of a symmetric 3x3 matrix by cyclic Jacobi rotations:
/// (eigenvalues, eigenvectors as columns).
#[allow(clippy::needless_range_loop)]
fn symmetric_eigen(mut a: [[f64; 3]; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..20 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        if off < 1e-14 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() < 1e-18 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in &mut v {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2]], v)
}

/// The point minimising `sum (n_i . (x - p_i))^2`, nearest the mass point
/// along directions the planes do not fix; with the mean squared residual.
fn solve_qef(planes: &[(Vec3, Vec3)]) -> Option<(Vec3, f32)> {
    solve_qef_rank(planes).map(|(x, r, _)| (x, r))
}

/// [`solve_qef`] with the number of directions the planes fix (3 at a
/// corner, 2 along an edge).
#[allow(clippy::needless_range_loop)]
fn solve_qef_rank(planes: &[(Vec3, Vec3)]) -> Option<(Vec3, f32, usize)> {
    if planes.len() < 2 {
        return None;
    }
    let m = planes.iter().fold(Vec3::zeros(), |s, (p, _)| s + p) / planes.len() as f32;
    let mut a = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for (p, n) in planes {
        let d = f64::from(n.dot(&(p - m)));
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] += f64::from(n[i] * n[j]);
            }
            r[i] += f64::from(n[i]) * d;
        }
    }
    let (lambda, v) = symmetric_eigen(a);
    let lmax = lambda.iter().cloned().fold(0.0, f64::max);
    let mut x = [0.0f64; 3];
    let mut rank = 0;
    for k in 0..3 {
        if lambda[k] < 0.1 * lmax || lambda[k] <= 0.0 {
            continue;
        }
        rank += 1;
        let u = [v[0][k], v[1][k], v[2][k]];
        let c = (u[0] * r[0] + u[1] * r[1] + u[2] * r[2]) / lambda[k];
        for i in 0..3 {
            x[i] += c * u[i];
        }
    }
    let x = m + Vec3::new(x[0] as f32, x[1] as f32, x[2] as f32);
    let residual = planes.iter().map(|(p, n)| n.dot(&(x - p)).powi(2)).sum::<f32>() / planes.len() as f32;
    x.iter().all(|c| c.is_finite()).then_some((x, residual, rank))
}

/// Up to three distinct normals among `planes`, greedy by support: the
/// normal with the most planes within 25 degrees first, then the best
/// supported of those farther than that from the ones taken, each averaged
/// over the planes within 25 degrees. A crossing next to a corner whose
/// normal came from a bent cell is one plane among dozens: taken as the
/// farthest from the others, it made a corner of the wrong faces (L rot
/// seed 9, pieces 0.46 cell off the shell).
fn distinct_normals(planes: &[(Vec3, Vec3)]) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::with_capacity(3);
    while out.len() < 3 {
        let seed = planes
            .iter()
            .filter(|(_, n)| out.iter().all(|m| m.dot(n) <= 0.9))
            .map(|(_, n)| (planes.iter().filter(|(_, m)| m.dot(n) > 0.9).count(), n))
            .max_by_key(|(count, _)| *count)
            .map(|(_, n)| n);
        let Some(seed) = seed else { break };
        let sum = planes
            .iter()
            .filter(|(_, n)| n.dot(seed) > 0.9)
            .fold(Vec3::zeros(), |s, (_, n)| s + n);
        out.push(sum.normalize());
    }
    out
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

/// The crossing on the grid edge from inside node `a` (`fa > 0`) to the
/// outside node `b` next to it, as a fraction of the edge, when the density
/// has a kink between them (Harten's subcell resolution): the lines
/// extrapolated from beyond either end (`fa2` before `a`, `fc` after `b`)
/// meet in the edge, the density is their minimum or maximum, and its zero
/// is taken; linear interpolation when neither model fits.
pub(crate) fn subcell_crossing(fa2: f32, fa: f32, fb: f32, fc: f32) -> f32 {
    let lin = (fa / (fa - fb)).clamp(0.0, 1.0);
    if !(fa2.is_finite() && fc.is_finite()) {
        return lin;
    }
    let l = |x: f32| fa + (fa - fa2) * x;
    let r = |x: f32| fb + (fc - fb) * (x - 1.0);
    let model: fn(f32, f32) -> f32 = if l(0.0) <= r(0.0) && r(1.0) <= l(1.0) {
        f32::min
    } else if l(0.0) >= r(0.0) && r(1.0) >= l(1.0) {
        f32::max
    } else {
        return lin;
    };
    let mut roots = [f32::NAN; 2];
    if fa != fa2 {
        roots[0] = -fa / (fa - fa2);
    }
    if fc != fb {
        roots[1] = 1.0 - fb / (fc - fb);
    }
    let tol = 1e-5 * (fa.abs() + fb.abs());
    roots
        .into_iter()
        .filter(|x| (0.0..=1.0).contains(x) && model(l(*x), r(*x)).abs() <= tol)
        .min_by(f32::total_cmp)
        .unwrap_or(lin)
}

/// Cube edges as corner pairs.
const CUBE_EDGES: [(usize, usize); 12] = [
    (0, 1),
    (2, 3),
    (4, 5),
    (6, 7),
    (0, 2),
    (1, 3),
    (4, 6),
    (5, 7),
    (0, 4),
    (1, 5),
    (2, 6),
    (3, 7),
];

fn add(a: [i32; 3], b: [i32; 3]) -> [i32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn to_vec(a: [i32; 3]) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}

/// Replacement triangles (cell-local) for the feature cells among `cells`,
/// as `(index into cells, triangles)`, in the order of `cells`.
pub(crate) fn sharpen(
    cells: &[CellRec],
    feature: &[bool],
    cell_f: &dyn Fn([i32; 3]) -> [f32; 8],
    pos: &dyn Fn(usize, usize, usize) -> Vec3,
) -> Vec<(u32, Vec<Tri>)> {
    // Fans: (cell index, triangle, key of its boundary edge).
    let mut fans: Vec<(u32, Tri, [i32; 12])> = Vec::new();
    let mut points: Vec<(u32, Vec3)> = Vec::new();
    let mut ids = Vec::new();
    // Each feature cell's crossing planes (each on the consensus plane of
    // its face, see below), in grid coordinates.
    let mut cell_planes: BlockMap<Vec<(Vec3, Vec3)>> = BlockMap::default();
    // Each feature cell's crossing planes as found, in grid coordinates.
    let mut raw_planes: BlockMap<Vec<(Vec3, Vec3)>> = BlockMap::default();
    for (i, rec) in cells.iter().enumerate() {
        if !feature[i] {
            continue;
        }
        let mut planes: Vec<(Vec3, Vec3)> = Vec::with_capacity(12);
        for &(a, b) in &CUBE_EDGES {
            let (fa, fb) = (rec.f[a], rec.f[b]);
            if (fa > 0.0) == (fb > 0.0) {
                continue;
            }
            let (ins, outs) = if fa > 0.0 { (a, b) } else { (b, a) };
            let p = pos(i, ins, outs);
            // The normal of the linear piece the crossing lies on: of the
            // twelve cells around the grid edge and its two continuations,
            // the one whose interpolant is most linear and passes nearest
            // the crossing (a cell holding the kink bends its gradient).
            let oa = corner_offset(a);
            let axis = (0..3).find(|&k| corner_offset(b)[k] != oa[k]).unwrap_or(0);
            let node = add(rec.cell, oa);
            let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
            let mut best: Option<(f32, Vec3)> = None;
            for along in -1..=1 {
                for o in 0..4 {
                    let mut c = node;
                    c[axis] += along;
                    c[u] -= o & 1;
                    c[w] -= o >> 1;
                    let f = cell_f(c);
                    let coef = coefficients(&f);
                    let local = p + to_vec(rec.cell) - to_vec(c);
                    let g = gradient(&coef, &local);
                    let gn = g.norm();
                    if gn.is_nan() || gn <= 1e-12 {
                        continue;
                    }
                    let score = nonlinearity(&f) + value(&coef, &local).abs() / gn;
                    if best.is_none_or(|(v, _)| score < v) {
                        best = Some((score, g / gn));
                    }
                }
            }
            if let Some((_, n)) = best {
                planes.push((p, n));
            }
        }
        raw_planes.insert(
            BlockKey::new(rec.cell),
            planes.iter().map(|(p, n)| (p + to_vec(rec.cell), *n)).collect(),
        );
    }
    for (i, rec) in cells.iter().enumerate() {
        if !feature[i] {
            continue;
        }
        // A crossing of a flat face lies on the plane most crossings of the
        // same normal in the feature cells around agree on (the median
        // offset): a crossing next to the kink may be placed off it by a
        // few hundredths of a cell, which the feature point would follow.
        let Some(own) = raw_planes.get(&BlockKey::new(rec.cell)) else {
            continue;
        };
        let base = to_vec(rec.cell);
        let mut offsets: Vec<f32> = Vec::new();
        let planes: Vec<(Vec3, Vec3)> = own
            .iter()
            .map(|(p, n)| {
                offsets.clear();
                for o in 0..27 {
                    let c = [
                        rec.cell[0] + o % 3 - 1,
                        rec.cell[1] + (o / 3) % 3 - 1,
                        rec.cell[2] + o / 9 - 1,
                    ];
                    if let Some(list) = raw_planes.get(&BlockKey::new(c)) {
                        offsets.extend(
                            list.iter()
                                .filter(|(_, m)| m.dot(n) > PLANE_COS)
                                .map(|(q, _)| n.dot(&(q - base))),
                        );
                    }
                }
                offsets.sort_by(f32::total_cmp);
                let Some(&median) = offsets.get(offsets.len() / 2) else {
                    return (p - base, *n);
                };
                let own = n.dot(&(p - base));
                let shift = (own - median).abs();
                let q = if offsets.len() >= 3 && shift > PLANE_KEEP && shift < PLANE_SHIFT {
                    p + n * (median - own)
                } else {
                    *p
                };
                (q - base, *n)
            })
            .collect();
        cell_planes.insert(
            BlockKey::new(rec.cell),
            planes.iter().map(|(p, n)| (p + to_vec(rec.cell), *n)).collect(),
        );
        let Some((x, residual)) = solve_qef(&planes) else {
            continue;
        };
        if residual > QEF_RESIDUAL || x.iter().any(|&c| !(-0.5..=1.5).contains(&c)) {
            continue;
        }
        ids.clear();
        triangulate_cell_ids(&rec.f, &mut ids);
        let key = |v: (usize, usize)| {
            let (a, b) = (
                add(rec.cell, corner_offset(v.0)),
                add(rec.cell, corner_offset(v.1)),
            );
            [a[0], a[1], a[2], b[0], b[1], b[2]]
        };
        points.push((i as u32, x));
        // The fan's crossings on face diagonals, from the planes: the zero
        // along the diagonal of their minimum (a convex kink) or maximum (a
        // concave one), whichever agrees with more corner signs; the
        // crossing of `pos` when neither does or the signs do not bracket.
        let plane_model = |q: &Vec3, convex: bool| {
            let vals = planes.iter().map(|(p, n)| n.dot(&(q - p)));
            if convex {
                vals.fold(f32::INFINITY, f32::min)
            } else {
                vals.fold(f32::NEG_INFINITY, f32::max)
            }
        };
        let agree = |convex: bool| {
            (0..8)
                .filter(|&c| (plane_model(&to_vec(corner_offset(c)), convex) > 0.0) == (rec.f[c] > 0.0))
                .count()
        };
        let (ac, av) = (agree(true), agree(false));
        let model = (ac != av).then_some(ac > av);
        let vertex = |v: (usize, usize)| -> Vec3 {
            let fallback = pos(i, v.0, v.1);
            let (oa, ob) = (corner_offset(v.0), corner_offset(v.1));
            let Some(convex) = model else { return fallback };
            if (0..3).filter(|&k| oa[k] != ob[k]).count() != 2 {
                return fallback;
            }
            let (pa, pb) = (to_vec(oa), to_vec(ob));
            let g = |t: f32| plane_model(&(pa + (pb - pa) * t), convex);
            if !(g(0.0) > 0.0 && g(1.0) <= 0.0) {
                return fallback;
            }
            let (mut lo, mut hi) = (0.0f32, 1.0f32);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if g(mid) > 0.0 { lo = mid } else { hi = mid }
            }
            // Kept within the bracket of the chord's root and the two-line
            // model's (see `DIAGONAL_WEIGHT`).
            let t = 0.5 * (lo + hi);
            let len = (pb - pa).norm_squared();
            let tw = (fallback - pa).dot(&(pb - pa)) / len;
            let tl = (rec.f[v.0] / (rec.f[v.0] - rec.f[v.1])).clamp(0.0, 1.0);
            let ts = tl + (tw - tl) / DIAGONAL_WEIGHT;
            pa + (pb - pa) * t.clamp(tl.min(ts), tl.max(ts))
        };
        for t in ids.iter() {
            for e in 0..3 {
                let (v0, v1) = (t[e], t[(e + 1) % 3]);
                // A patch edge on a cell face: all four corners share a coordinate.
                let on_face = (0..3).any(|k| {
                    let c = [v0.0, v0.1, v1.0, v1.1].map(|q| corner_offset(q)[k]);
                    c.iter().all(|&x| x == c[0])
                });
                if !on_face {
                    continue;
                }
                let (k0, k1) = (key(v0), key(v1));
                let (lo, hi) = if k0 <= k1 { (k0, k1) } else { (k1, k0) };
                let mut edge = [0i32; 12];
                edge[..6].copy_from_slice(&lo);
                edge[6..].copy_from_slice(&hi);
                fans.push((i as u32, [x, vertex(v0), vertex(v1)], edge));
            }
        }
    }
    // Corners: where the crossing planes of the feature cells around a fan
    // cell fix a point (three distinct faces), that is a corner of the
    // shell, often in a cell whose own crossings do not see all three
    // faces, or in one with no crossing at all (the tip between its
    // nodes). The three faces' pieces next to it are added to the fan
    // cell's triangles, for a convex or concave corner as the corner signs
    // of the cells around agree; one per cell holding a corner.
    let mut corners: Vec<(usize, Vec3, [Vec3; 3], bool, f32)> = Vec::new();
    let mut corner_slot: BlockMap<usize> = BlockMap::default();
    let mut around: Vec<(Vec3, Vec3)> = Vec::new();
    for (k, (i, _)) in points.iter().enumerate() {
        let base = cells[*i as usize].cell;
        around.clear();
        for o in 0..27 {
            let c = [
                base[0] + o % 3 - 1,
                base[1] + (o / 3) % 3 - 1,
                base[2] + o / 9 - 1,
            ];
            if let Some(list) = cell_planes.get(&BlockKey::new(c)) {
                around.extend_from_slice(list);
            }
        }
        let Some((x, residual, 3)) = solve_qef_rank(&around) else {
            continue;
        };
        let local = x - to_vec(base);
        if residual > QEF_RESIDUAL || local.iter().any(|&c| !(-1.0..=2.0).contains(&c)) {
            continue;
        }
        let normals = distinct_normals(&around);
        let Ok(normals) = <[Vec3; 3]>::try_from(normals) else {
            continue;
        };
        // Convex (min of the planes) or concave (max), by the signs of
        // the nodes of the 3x3x3 cells around.
        let (mut convex, mut concave, mut total) = (0, 0, 0);
        for o in 0..27 {
            let c = [
                base[0] + o % 3 - 1,
                base[1] + (o / 3) % 3 - 1,
                base[2] + o / 9 - 1,
            ];
            let f = cell_f(c);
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
            continue;
        }
        let key = BlockKey::new(x.map(|c| c.floor() as i32).into());
        let entry = (k, x, normals, convex > concave, residual);
        match corner_slot.get(&key) {
            Some(&j) if corners[j].4 <= residual => {}
            Some(&j) => corners[j] = entry,
            None => {
                corner_slot.insert(key, corners.len());
                corners.push(entry);
            }
        }
    }
    // Flip fan edges shared by two feature cells.
    let mut first: std::collections::HashMap<[i32; 12], usize> = std::collections::HashMap::new();
    let mut partner = vec![usize::MAX; fans.len()];
    for (j, f) in fans.iter().enumerate() {
        match first.get(&f.2) {
            Some(&i) if fans[i].0 != f.0 && partner[i] == usize::MAX => {
                partner[i] = j;
                partner[j] = i;
            }
            Some(_) => {}
            None => {
                first.insert(f.2, j);
            }
        }
    }
    let slot: BlockMap<usize> = points
        .iter()
        .enumerate()
        .map(|(k, (i, _))| (BlockKey::new(cells[*i as usize].cell), k))
        .collect();
    let mut out: Vec<(u32, Vec<Tri>)> = points.iter().map(|(i, _)| (*i, Vec::new())).collect();
    for (j, (ci, tri, _)) in fans.iter().enumerate() {
        let k = slot[&BlockKey::new(cells[*ci as usize].cell)];
        let p = partner[j];
        if p == usize::MAX {
            out[k].1.push(*tri);
            continue;
        }
        if p < j {
            continue;
        }
        let (cj, tri_j) = (fans[p].0, fans[p].1);
        let shift = to_vec(cells[cj as usize].cell) - to_vec(cells[*ci as usize].cell);
        let xj = tri_j[0] + shift;
        let (a, b) = (tri[1], tri[2]);
        let t1 = [tri[0], xj, a];
        let t2 = [tri[0], xj, b];
        out[k].1.push(t1);
        out[k].1.push(t2);
        let kj = slot[&BlockKey::new(cells[cj as usize].cell)];
        out[kj].1.push(t1.map(|v| v - shift));
        out[kj].1.push(t2.map(|v| v - shift));
    }
    // A convex corner whose faces the density confirms (the far corners of
    // their pieces [`CORNER_CHECK`] cells out lie on the shell) goes to the
    // fan cell holding it, where the nodes around pick its pieces as their
    // closest triangles and the propagation spreads them; any other to the
    // fan cell whose neighbourhood found it.
    let f_at = |p: &Vec3| {
        let c: [i32; 3] = p.map(|v| v.floor() as i32).into();
        value(&coefficients(&cell_f(c)), &(p - to_vec(c)))
    };
    for (k, x, normals, convex, _) in &corners {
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
        let base = to_vec(cells[points[target].0 as usize].cell);
        out[target]
            .1
            .extend(corner_patch(&(x - base), normals, *convex, CORNER_PATCH));
    }
    out
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn qef_finds_the_corner_of_three_planes_and_the_edge_point_nearest_the_mass_point() {
        let planes = [
            (Vec3::new(0.7, 0.2, 0.1), Vec3::x()),
            (Vec3::new(0.1, 0.6, 0.3), Vec3::y()),
            (Vec3::new(0.3, 0.1, 0.4), Vec3::z()),
        ];
        let (x, r) = solve_qef(&planes).unwrap();
        assert!((x - Vec3::new(0.7, 0.6, 0.4)).norm() < 1e-5 && r < 1e-10, "{x}");
        // Two planes: the edge x = 0.7, y = 0.6, z at the mass point's.
        let (x, _) = solve_qef(&planes[..2]).unwrap();
        assert!((x - Vec3::new(0.7, 0.6, 0.2)).norm() < 1e-5, "{x}");
    }

    #[test]
    fn subcell_crossing_finds_the_face_past_a_kink_and_keeps_linear_data() {
        // Inside a box corner: constant 0.16 (another face is nearer) until
        // the kink, then the face at 0.39; outside, slope -1.
        assert!((subcell_crossing(0.16, 0.16, -0.61, -1.61) - 0.39).abs() < 1e-6);
        // Linear data: the same as interpolation.
        assert!((subcell_crossing(1.3, 0.3, -0.7, -1.7) - 0.3).abs() < 1e-6);
        // Missing neighbours: linear interpolation.
        assert!((subcell_crossing(f32::NAN, 0.16, -0.61, -1.61) - 0.16 / 0.77).abs() < 1e-6);
    }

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
