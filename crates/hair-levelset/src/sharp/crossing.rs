//! Where the shell crosses a tetrahedron edge of a cell: by linear
//! interpolation of `f = D - D_iso`, except next to feature cells, where
//! Harten's subcell resolution places the crossing past the kink (the lines
//! extrapolated from beyond either end of the grid edge meet inside it).

use hair_core::Vec3;

use super::{ShellCells, add, to_vec};
use crate::shell::{cells_around_edge, corner_offset};

/// Where the crossing on a face diagonal next to a feature cell goes
/// between the root of the chord (0) and that of [`subcell_crossing`]'s
/// two-line model (1), unless the feature cell's tangent planes place it
/// (within the same bracket). Inside a convex box `f` is concave along the
/// line, so the chord's root lies before the true crossing and the model's
/// after it; next to a corner a third face cuts in and the model overshoots.
/// Chosen on the analytic boxes (axis-aligned and turned), whose worst
/// errors it balances.
pub(super) const DIAGONAL_WEIGHT: f32 = 0.7;

impl ShellCells<'_> {
    /// The crossing (cell-local) on the tetrahedron edge from corner `a`
    /// (`f > 0`) to corner `b` of cell `i` of the table.
    ///
    /// The cells sharing the tetrahedron edge (the four around a grid edge,
    /// the two on either side of a face diagonal) all see the same crossing;
    /// the cell's inner diagonal keeps linear interpolation.
    pub(crate) fn crossing(&self, i: usize, a: usize, b: usize) -> Vec3 {
        let rec = &self.table.cells[i];
        let (oa, ob) = (corner_offset(a), corner_offset(b));
        let (pa, pb) = (to_vec(oa), to_vec(ob));
        let chord = (rec.f[a] / (rec.f[a] - rec.f[b])).clamp(0.0, 1.0);
        let same: [bool; 3] = std::array::from_fn(|k| oa[k] == ob[k]);
        let shared = same.iter().filter(|&&s| s).count();
        let next_to_feature = match shared {
            2 => {
                let axis = (0..3).find(|&k| !same[k]).unwrap_or(0);
                let lo = if oa[axis] < ob[axis] { oa } else { ob };
                cells_around_edge(add(rec.cell, lo), axis)
                    .into_iter()
                    .any(|c| self.is_feature(c))
            }
            1 => {
                let k = (0..3).find(|&k| same[k]).unwrap_or(0);
                let mut other = rec.cell;
                other[k] += if oa[k] == 0 { -1 } else { 1 };
                self.is_feature(rec.cell) || self.is_feature(other)
            }
            _ => false,
        };
        if !next_to_feature {
            return pa + (pb - pa) * chord;
        }
        // Subcell resolution along the grid line through the edge's nodes.
        let na = add(rec.cell, oa);
        let nb = add(rec.cell, ob);
        let na2: [i32; 3] = std::array::from_fn(|k| 2 * na[k] - nb[k]);
        let nc: [i32; 3] = std::array::from_fn(|k| 2 * nb[k] - na[k]);
        let mut t = subcell_crossing(self.field.at(na2), rec.f[a], rec.f[b], self.field.at(nc));
        if shared == 1 {
            // A face diagonal next to a corner may cross three faces' pieces
            // within one cell, which the two-line model does not hold; the
            // crossing lies between the chord's root and the model's.
            t = chord + DIAGONAL_WEIGHT * (t - chord);
        }
        pa + (pb - pa) * t
    }
}

/// The crossing on the grid edge from inside node `a` (`fa > 0`) to the
/// outside node `b` next to it, as a fraction of the edge, when the density
/// has a kink between them (Harten's subcell resolution): the lines
/// extrapolated from beyond either end (`fa2` before `a`, `fc` after `b`)
/// meet in the edge, the density is their minimum or maximum, and its zero
/// is taken; linear interpolation when neither model fits.
fn subcell_crossing(fa2: f32, fa: f32, fb: f32, fc: f32) -> f32 {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
