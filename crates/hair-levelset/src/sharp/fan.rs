//! The feature cells' patches rebuilt as fans.
//!
//! In a feature cell the crossings are placed past the kink
//! ([`ShellCells::crossing`]), and each gets the normal of the linear piece
//! it lies on (of the twelve cells around its grid edge and the edge's
//! continuations, the most linear whose interpolant passes nearest it). A
//! crossing plane off the median of those of the same normal, to half a
//! degree, in the feature cells around moves onto it: a crossing next to the
//! kink may sit a few hundredths of a cell off its flat face. The feature
//! point minimises the squared distances to those tangent planes
//! ([`solve_qef`]), and the cell's patch is replaced by a fan from the
//! feature point to its boundary. Fan edges on a face shared by two feature
//! cells are flipped to join the two feature points, so the reconstructed
//! edge runs through them rather than sagging to the cut corner on the grid
//! faces; corners are added by [`super::corner`].

use hair_core::Vec3;
use hair_grid::hash::{BlockKey, BlockMap};

use super::corner::{find_corners, place_corners};
use super::crossing::DIAGONAL_WEIGHT;
use super::detect::nonlinearity;
use super::qef::{Plane, solve_qef};
use super::{ShellCells, add, coefficients, gradient, neighbourhood, to_vec, value};
use crate::shell::{CellRec, Tri, VertexId, cells_around_edge, corner_offset, triangulate_cell_ids};

/// Largest mean squared distance (cells^2) of the crossings from the planes
/// through the feature point: beyond it the normals disagree (noise, or a
/// cell holding two patches) and the cell keeps its triangles.
pub(super) const QEF_RESIDUAL: f32 = 5e-2;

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

/// A feature cell's replacement triangles.
pub(crate) struct FeatureFan {
    /// The cell's index in the cell table.
    pub cell: u32,
    /// Cell-local triangles: the fan, joined fans across shared faces, and
    /// any corner pieces.
    pub tris: Vec<Tri>,
}

/// One triangle of a fan, from the feature point to a patch edge on a cell
/// face.
struct FanTri {
    /// The cell's index in the cell table.
    cell: u32,
    /// Cell-local: the feature point and the edge's two crossings.
    tri: Tri,
    /// The patch edge as its two tetrahedron edges' grid nodes, the lower
    /// first: equal for the two fans on either side of a shared face.
    edge: [i32; 12],
}

/// The fans under construction.
#[derive(Default)]
struct Fans {
    /// Cell-table index of each cell with a fan, in table order.
    cells: Vec<u32>,
    tris: Vec<FanTri>,
}

/// Replacement triangles (cell-local) for the feature cells of `cells`
/// whose crossing planes fix a feature point, in table order.
pub(crate) fn sharpen(cells: &ShellCells<'_>) -> Vec<FeatureFan> {
    let raw_planes = crossing_planes(cells);
    // Each feature cell's crossing planes, each on the consensus plane of
    // its face, in grid coordinates.
    let mut cell_planes: BlockMap<Vec<Plane>> = BlockMap::default();
    let mut fans = Fans::default();
    let mut ids = Vec::new();
    for (i, rec) in cells.table.cells.iter().enumerate() {
        if !cells.feature[i] {
            continue;
        }
        let Some(own) = raw_planes.get(&BlockKey::new(rec.cell)) else {
            continue;
        };
        let planes = consensus_planes(rec.cell, own, &raw_planes);
        cell_planes.insert(
            BlockKey::new(rec.cell),
            planes.iter().map(|(p, n)| (p + to_vec(rec.cell), *n)).collect(),
        );
        fans.add(cells, i, &planes, &mut ids);
    }
    let corners = find_corners(cells, &fans.cells, &cell_planes);
    let slot: BlockMap<usize> = fans
        .cells
        .iter()
        .enumerate()
        .map(|(k, &i)| (BlockKey::new(cells.table.cells[i as usize].cell), k))
        .collect();
    let mut out = fans.join(cells, &slot);
    place_corners(cells, &fans.cells, &slot, &corners, &mut out);
    out
}

/// Each feature cell's crossing planes as found, in grid coordinates: every
/// crossing of its cube edges with the normal of the linear piece it lies on.
fn crossing_planes(cells: &ShellCells<'_>) -> BlockMap<Vec<Plane>> {
    let mut raw_planes: BlockMap<Vec<Plane>> = BlockMap::default();
    for (i, rec) in cells.table.cells.iter().enumerate() {
        if !cells.feature[i] {
            continue;
        }
        let mut planes: Vec<Plane> = Vec::with_capacity(12);
        for &(a, b) in &CUBE_EDGES {
            let (fa, fb) = (rec.f[a], rec.f[b]);
            if (fa > 0.0) == (fb > 0.0) {
                continue;
            }
            let (ins, outs) = if fa > 0.0 { (a, b) } else { (b, a) };
            let p = cells.crossing(i, ins, outs);
            if let Some(n) = piece_normal(cells, rec, a, b, &p) {
                planes.push((p, n));
            }
        }
        raw_planes.insert(
            BlockKey::new(rec.cell),
            planes.iter().map(|(p, n)| (p + to_vec(rec.cell), *n)).collect(),
        );
    }
    raw_planes
}

/// The normal of the linear piece the crossing `p` (local to `rec`) on cube
/// edge `a`-`b` lies on: of the twelve cells around the grid edge and its
/// two continuations, the one whose interpolant is most linear and passes
/// nearest the crossing (a cell holding the kink bends its gradient).
fn piece_normal(cells: &ShellCells<'_>, rec: &CellRec, a: usize, b: usize, p: &Vec3) -> Option<Vec3> {
    let oa = corner_offset(a);
    let axis = (0..3).find(|&k| corner_offset(b)[k] != oa[k]).unwrap_or(0);
    let node = add(rec.cell, oa);
    let mut best: Option<(f32, Vec3)> = None;
    for along in -1..=1 {
        let mut on_line = node;
        on_line[axis] += along;
        for c in cells_around_edge(on_line, axis) {
            let f = cells.corner_values(c);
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
    best.map(|(_, n)| n)
}

/// A feature cell's crossing planes (cell-local), each moved onto the plane
/// most crossings of the same normal in the feature cells around agree on
/// (the median offset): a crossing of a flat face next to the kink may be
/// placed off it by a few hundredths of a cell, which the feature point
/// would follow.
fn consensus_planes(cell: [i32; 3], own: &[Plane], raw_planes: &BlockMap<Vec<Plane>>) -> Vec<Plane> {
    let base = to_vec(cell);
    let mut offsets: Vec<f32> = Vec::new();
    own.iter()
        .map(|(p, n)| {
            offsets.clear();
            for c in neighbourhood(cell) {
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
        .collect()
}

/// The planes' minimum (`convex`: a convex kink) or maximum signed
/// distance at `q`, positive inside.
fn plane_model(planes: &[Plane], q: &Vec3, convex: bool) -> f32 {
    let vals = planes.iter().map(|(p, n)| n.dot(&(q - p)));
    if convex {
        vals.fold(f32::INFINITY, f32::min)
    } else {
        vals.fold(f32::NEG_INFINITY, f32::max)
    }
}

impl Fans {
    /// Adds the fan of feature cell `i` from the feature point of its
    /// (cell-local) crossing `planes`, unless they do not fix one in or
    /// near the cell: one triangle from the point to every patch edge on a
    /// cell face.
    fn add(&mut self, cells: &ShellCells<'_>, i: usize, planes: &[Plane], ids: &mut Vec<[VertexId; 3]>) {
        let rec = &cells.table.cells[i];
        let Some(qef) = solve_qef(planes) else {
            return;
        };
        let x = qef.x;
        if qef.residual > QEF_RESIDUAL || x.iter().any(|&c| !(-0.5..=1.5).contains(&c)) {
            return;
        }
        ids.clear();
        triangulate_cell_ids(&rec.f, ids);
        let key = |v: VertexId| {
            let (a, b) = (
                add(rec.cell, corner_offset(v.0)),
                add(rec.cell, corner_offset(v.1)),
            );
            [a[0], a[1], a[2], b[0], b[1], b[2]]
        };
        self.cells.push(i as u32);
        // The planes' minimum (a convex kink) or maximum (a concave one),
        // whichever agrees with more corner signs; neither on a tie.
        let agree = |convex: bool| {
            (0..8)
                .filter(|&c| {
                    (plane_model(planes, &to_vec(corner_offset(c)), convex) > 0.0) == (rec.f[c] > 0.0)
                })
                .count()
        };
        let (ac, av) = (agree(true), agree(false));
        let model = (ac != av).then_some(ac > av);
        let vertex = |v: VertexId| fan_crossing(cells, i, planes, model, v);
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
                self.tris.push(FanTri {
                    cell: i as u32,
                    tri: [x, vertex(v0), vertex(v1)],
                    edge,
                });
            }
        }
    }

    /// The fan triangles of each fan cell, in the order of `self.cells`,
    /// with fan edges shared by two feature cells flipped to join their
    /// feature points (both cells get both new triangles).
    fn join(&self, cells: &ShellCells<'_>, slot: &BlockMap<usize>) -> Vec<FeatureFan> {
        let partner = self.partners();
        let table = &cells.table.cells;
        let mut out: Vec<FeatureFan> = self
            .cells
            .iter()
            .map(|&i| FeatureFan {
                cell: i,
                tris: Vec::new(),
            })
            .collect();
        for (j, fan) in self.tris.iter().enumerate() {
            let (ci, tri) = (fan.cell, &fan.tri);
            let k = slot[&BlockKey::new(table[ci as usize].cell)];
            let p = partner[j];
            if p == usize::MAX {
                out[k].tris.push(*tri);
                continue;
            }
            if p < j {
                continue;
            }
            let (cj, tri_j) = (self.tris[p].cell, self.tris[p].tri);
            let shift = to_vec(table[cj as usize].cell) - to_vec(table[ci as usize].cell);
            let xj = tri_j[0] + shift;
            let (a, b) = (tri[1], tri[2]);
            let t1 = [tri[0], xj, a];
            let t2 = [tri[0], xj, b];
            out[k].tris.push(t1);
            out[k].tris.push(t2);
            let kj = slot[&BlockKey::new(table[cj as usize].cell)];
            out[kj].tris.push(t1.map(|v| v - shift));
            out[kj].tris.push(t2.map(|v| v - shift));
        }
        out
    }

    /// For each fan triangle, the first triangle of another cell with the
    /// same boundary edge (`usize::MAX` if none), pairing each at most once.
    fn partners(&self) -> Vec<usize> {
        let mut first: std::collections::HashMap<[i32; 12], usize> = std::collections::HashMap::new();
        let mut partner = vec![usize::MAX; self.tris.len()];
        for (j, f) in self.tris.iter().enumerate() {
            match first.get(&f.edge) {
                Some(&i) if self.tris[i].cell != f.cell && partner[i] == usize::MAX => {
                    partner[i] = j;
                    partner[j] = i;
                }
                Some(_) => {}
                None => {
                    first.insert(f.edge, j);
                }
            }
        }
        partner
    }
}

/// A fan vertex: on a face diagonal, the zero along the diagonal of the
/// planes' `model` (see [`plane_model`]), kept within the bracket of the
/// chord's root and the two-line model's (see [`DIAGONAL_WEIGHT`]); the
/// crossing of [`ShellCells::crossing`] elsewhere, without a model, or when
/// the model's signs do not bracket.
fn fan_crossing(
    cells: &ShellCells<'_>,
    i: usize,
    planes: &[Plane],
    model: Option<bool>,
    v: VertexId,
) -> Vec3 {
    let rec = &cells.table.cells[i];
    let fallback = cells.crossing(i, v.0, v.1);
    let (oa, ob) = (corner_offset(v.0), corner_offset(v.1));
    let Some(convex) = model else { return fallback };
    if (0..3).filter(|&k| oa[k] != ob[k]).count() != 2 {
        return fallback;
    }
    let (pa, pb) = (to_vec(oa), to_vec(ob));
    let g = |t: f32| plane_model(planes, &(pa + (pb - pa) * t), convex);
    if !(g(0.0) > 0.0 && g(1.0) <= 0.0) {
        return fallback;
    }
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    let t = 0.5 * (lo + hi);
    let len = (pb - pa).norm_squared();
    let tw = (fallback - pa).dot(&(pb - pa)) / len;
    let tl = (rec.f[v.0] / (rec.f[v.0] - rec.f[v.1])).clamp(0.0, 1.0);
    let ts = tl + (tw - tl) / DIAGONAL_WEIGHT;
    pa + (pb - pa) * t.clamp(tl.min(ts), tl.max(ts))
}
