//! Interpenetration of hair: how many segments of one set of strands pass
//! within a distance of segments of another. The measure of the paper's
//! Figure 4 (two locks driven through each other, with and without velocity
//! smoothing), shared by the tests and `hair bench accuracy`.

use std::ops::Range;

use hair_core::Groom;

use crate::V3;

/// Closest distance between segments `p0 p1` and `q0 q1` (Ericson 5.1.9).
pub fn segment_distance(p0: V3, p1: V3, q0: V3, q1: V3) -> f64 {
    let (d1, d2, r) = (p1 - p0, q1 - q0, p0 - q0);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let (s, t) = if a <= 1e-18 && e <= 1e-18 {
        (0.0, 0.0)
    } else if a <= 1e-18 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= 1e-18 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let den = a * e - b * b;
            let mut s = if den > 1e-18 {
                ((b * f - c * e) / den).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

/// Segment pairs, one from strands `a` and one from strands `b` of `groom`,
/// closer than `threshold_m`, with positions `x` (one per groom vertex).
/// Deterministic brute force with a bounding-box reject: fine for locks of
/// tens of strands, quadratic in their segment counts.
pub fn close_segment_pairs(
    x: &[V3],
    groom: &Groom,
    a: &Range<usize>,
    b: &Range<usize>,
    threshold_m: f64,
) -> usize {
    let segs = |strands: &Range<usize>| -> Vec<(V3, V3)> {
        strands
            .clone()
            .flat_map(|s| {
                let r = groom.strand_range(s);
                (r.start..r.end - 1).map(|i| (x[i], x[i + 1])).collect::<Vec<_>>()
            })
            .collect()
    };
    let (sa, sb) = (segs(a), segs(b));
    let mut n = 0;
    for &(p0, p1) in &sa {
        for &(q0, q1) in &sb {
            let lo = p0.inf(&p1) - q0.sup(&q1);
            let hi = q0.inf(&q1) - p0.sup(&p1);
            if lo.max() > threshold_m || hi.max() > threshold_m {
                continue;
            }
            if segment_distance(p0, p1, q0, q1) < threshold_m {
                n += 1;
            }
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_of_crossing_parallel_and_point_segments() {
        let o = V3::zeros();
        // Perpendicular segments 1 apart in z.
        let d = segment_distance(
            V3::new(-1.0, 0.0, 0.0),
            V3::new(1.0, 0.0, 0.0),
            V3::new(0.0, -1.0, 1.0),
            V3::new(0.0, 1.0, 1.0),
        );
        assert!((d - 1.0).abs() < 1e-12);
        // Parallel, offset by 2 in y.
        let d = segment_distance(o, V3::x(), V3::new(0.5, 2.0, 0.0), V3::new(1.5, 2.0, 0.0));
        assert!((d - 2.0).abs() < 1e-12);
        // Degenerate (point) segments.
        assert!((segment_distance(o, o, V3::new(3.0, 4.0, 0.0), V3::new(3.0, 4.0, 0.0)) - 5.0).abs() < 1e-12);
    }
}
