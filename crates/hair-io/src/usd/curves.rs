//! `BasisCurves` geometry as USD defines it: how many segments and `varying`
//! values a curve of `n` control vertices has, and cubic curves sampled into
//! polylines (a keyhair is a polyline of vertices).
//!
//! Cubic segments (`vstep` = 1 for `bspline` and `catmullRom`) evaluate four
//! consecutive control vertices `P0..P3` at `t` in `[0, 1]`:
//!
//! ```text
//! bspline:    (1/6) [ (1-t)^3, 3t^3 - 6t^2 + 4, -3t^3 + 3t^2 + 3t + 1, t^3 ]
//! catmullRom: (1/2) [ -t^3 + 2t^2 - t, 3t^3 - 5t^2 + 2, -3t^3 + 4t^2 + t, t^3 - t^2 ]
//! ```
//!
//! `nonperiodic` has `n - 3` segments; `pinned` adds the phantom vertices
//! `2 P0 - P1` and `2 Pn-1 - Pn-2` so the curve starts and ends on its end
//! vertices (`n - 1` segments); `periodic` wraps around (`n` segments, and
//! the polyline is closed by repeating its first sample).

/// Curve type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Linear,
    Bspline,
    CatmullRom,
}

/// Wrap mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Wrap {
    Nonperiodic,
    Pinned,
    Periodic,
}

/// The fewest control vertices a curve of this kind and wrap may have.
pub(crate) fn min_vertices(kind: Kind, wrap: Wrap) -> usize {
    match (kind, wrap) {
        (Kind::Linear, _) => 2,
        (_, Wrap::Nonperiodic) => 4,
        (_, Wrap::Pinned) => 2,
        (_, Wrap::Periodic) => 3,
    }
}

/// Segments of a curve of `n >= min_vertices` control vertices.
pub(crate) fn segments(kind: Kind, wrap: Wrap, n: usize) -> usize {
    match (kind, wrap) {
        (Kind::Linear, Wrap::Periodic) => n,
        (Kind::Linear, _) => n - 1,
        (_, Wrap::Nonperiodic) => n - 3,
        (_, Wrap::Pinned) => n - 1,
        (_, Wrap::Periodic) => n,
    }
}

/// Values a `varying` primvar has on the curve: one per segment end
/// (`segments + 1`, or `segments` when periodic).
pub(crate) fn varying_count(kind: Kind, wrap: Wrap, n: usize) -> usize {
    match (kind, wrap) {
        (Kind::Linear, _) => n,
        (_, Wrap::Periodic) => segments(kind, wrap, n),
        _ => segments(kind, wrap, n) + 1,
    }
}

/// Polyline vertices of a curve sampled at `per_segment` points per segment.
pub(crate) fn sampled_count(kind: Kind, wrap: Wrap, n: usize, per_segment: usize) -> usize {
    match kind {
        Kind::Linear => n + usize::from(wrap == Wrap::Periodic),
        _ => segments(kind, wrap, n) * per_segment + 1,
    }
}

fn weights(kind: Kind, t: f64) -> [f64; 4] {
    let (t2, t3) = (t * t, t * t * t);
    match kind {
        Kind::Bspline => {
            let u = 1.0 - t;
            [
                u * u * u / 6.0,
                (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
                (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
                t3 / 6.0,
            ]
        }
        Kind::CatmullRom => [
            0.5 * (-t3 + 2.0 * t2 - t),
            0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
            0.5 * (-3.0 * t3 + 4.0 * t2 + t),
            0.5 * (t3 - t2),
        ],
        Kind::Linear => unreachable!("linear curves are not evaluated"),
    }
}

/// Appends the polyline of control vertices `p` to `out`
/// ([`sampled_count`] vertices).
pub(crate) fn sample(kind: Kind, wrap: Wrap, p: &[[f64; 3]], per_segment: usize, out: &mut Vec<[f64; 3]>) {
    if kind == Kind::Linear {
        out.extend_from_slice(p);
        if wrap == Wrap::Periodic {
            out.push(p[0]);
        }
        return;
    }
    let n = p.len();
    let axpy = |a: [f64; 3], b: [f64; 3], s: f64| [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]];
    let phantom = |a: [f64; 3], b: [f64; 3]| [2.0 * a[0] - b[0], 2.0 * a[1] - b[1], 2.0 * a[2] - b[2]];
    // The control vertex at extended index i (pinned: -1 and n are phantoms).
    let at = |i: isize| -> [f64; 3] {
        match wrap {
            Wrap::Periodic => p[i.rem_euclid(n as isize) as usize],
            Wrap::Pinned if i < 0 => phantom(p[0], p[1]),
            Wrap::Pinned if i as usize >= n => phantom(p[n - 1], p[n - 2]),
            _ => p[i as usize],
        }
    };
    let first = if wrap == Wrap::Pinned { -1 } else { 0 };
    let segs = segments(kind, wrap, n);
    let eval = |s: usize, t: f64| {
        let w = weights(kind, t);
        let base = first + s as isize;
        (0..4).fold([0.0; 3], |acc, k| axpy(acc, at(base + k as isize), w[k]))
    };
    for s in 0..segs {
        for k in 0..per_segment {
            out.push(eval(s, k as f64 / per_segment as f64));
        }
    }
    out.push(eval(segs - 1, 1.0));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12)
    }

    #[test]
    fn pinned_bspline_starts_and_ends_on_its_end_vertices() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 2.0, 0.0],
            [2.0, 0.0, 1.0],
            [3.0, 1.0, 0.0],
            [4.0, 0.0, 0.0],
        ];
        let mut out = Vec::new();
        sample(Kind::Bspline, Wrap::Pinned, &p, 3, &mut out);
        assert_eq!(out.len(), sampled_count(Kind::Bspline, Wrap::Pinned, 5, 3));
        assert!(
            close(out[0], p[0]) && close(*out.last().unwrap(), p[4]),
            "{out:?}"
        );
    }

    #[test]
    fn catmull_rom_passes_through_its_inner_vertices() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 2.0, 0.0],
            [2.0, 0.0, 1.0],
            [3.0, 1.0, 0.0],
            [4.0, 0.0, 0.0],
        ];
        let mut out = Vec::new();
        sample(Kind::CatmullRom, Wrap::Nonperiodic, &p, 1, &mut out);
        assert_eq!(out.len(), 3);
        for (o, q) in out.iter().zip(&p[1..4]) {
            assert!(close(*o, *q), "{o:?} {q:?}");
        }
    }

    #[test]
    fn a_straight_bspline_stays_on_its_line() {
        let p: Vec<[f64; 3]> = (0..6).map(|i| [i as f64, 0.0, 0.0]).collect();
        let mut out = Vec::new();
        sample(Kind::Bspline, Wrap::Nonperiodic, &p, 4, &mut out);
        assert!(out.iter().all(|q| q[1] == 0.0 && q[2] == 0.0));
        assert!(close(out[0], [1.0, 0.0, 0.0]) && close(*out.last().unwrap(), [4.0, 0.0, 0.0]));
    }

    #[test]
    fn periodic_curves_close() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
        let mut out = Vec::new();
        sample(Kind::Bspline, Wrap::Periodic, &p, 2, &mut out);
        assert_eq!(out.len(), 9);
        assert!(close(out[0], out[8]));
        assert_eq!(varying_count(Kind::Bspline, Wrap::Periodic, 4), 4);
    }
}
