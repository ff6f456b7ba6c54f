//! Uniform cubic B-spline evaluation over a strand's control hull.
//!
//! The hull `p_0 .. p_{n-1}` is extended by the phantom points
//! `p_{-1} = 2 p_0 - p_1` and `p_n = 2 p_{n-1} - p_{n-2}`, so that the curve
//! starts at the root and ends at the tip; span `k` (for `k` in `0..n-1`) is
//!
//! ```text
//! C_k(u) = b0(u) p_{k-1} + b1(u) p_k + b2(u) p_{k+1} + b3(u) p_{k+2},  u in [0, 1]
//! b0 = (1-u)^3/6, b1 = (3u^3 - 6u^2 + 4)/6, b2 = (-3u^3 + 3u^2 + 3u + 1)/6, b3 = u^3/6
//! ```
//!
//! Private to the renderer (hair-core had no B-spline module when this was
//! written); the same basis weights are applied to per-vertex normals.

use hair_core::Vec3;

/// Basis weights and their derivatives at `u`.
#[inline]
pub(crate) fn basis(u: f32) -> ([f32; 4], [f32; 4]) {
    let v = 1.0 - u;
    let u2 = u * u;
    let u3 = u2 * u;
    let w = [
        v * v * v / 6.0,
        (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
        (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0,
        u3 / 6.0,
    ];
    let d = [-0.5 * v * v, 1.5 * u2 - 2.0 * u, -1.5 * u2 + u + 0.5, 0.5 * u2];
    (w, d)
}

/// The extended control point `e` in `-1..=n` of a hull with `n >= 2` points.
#[inline]
pub(crate) fn hull_point(p: &[Vec3], e: isize) -> Vec3 {
    let n = p.len() as isize;
    if e < 0 {
        p[0] * 2.0 - p[1]
    } else if e >= n {
        p[(n - 1) as usize] * 2.0 - p[(n - 2) as usize]
    } else {
        p[e as usize]
    }
}

/// The four control points of span `k`.
#[inline]
pub(crate) fn span_points(p: &[Vec3], k: usize) -> [Vec3; 4] {
    let k = k as isize;
    [hull_point(p, k - 1), hull_point(p, k), hull_point(p, k + 1), hull_point(p, k + 2)]
}

/// Combines four points with weights.
#[inline]
pub(crate) fn combine(c: &[Vec3; 4], w: &[f32; 4]) -> Vec3 {
    c[0] * w[0] + c[1] * w[1] + c[2] * w[2] + c[3] * w[3]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn basis_is_a_partition_of_unity_with_zero_derivative_sum() {
        for i in 0..=10 {
            let (w, d) = basis(i as f32 / 10.0);
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6);
            assert!(d.iter().sum::<f32>().abs() < 1e-6);
        }
    }

    #[test]
    fn curve_interpolates_root_and_tip_and_is_continuous() {
        let p = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.5, 0.0), Vec3::new(2.0, -0.5, 1.0), Vec3::new(3.0, 0.0, 0.0)];
        let (w0, _) = basis(0.0);
        let (w1, _) = basis(1.0);
        assert!((combine(&span_points(&p, 0), &w0) - p[0]).norm() < 1e-6);
        assert!((combine(&span_points(&p, 2), &w1) - p[3]).norm() < 1e-6);
        for k in 0..2 {
            let end = combine(&span_points(&p, k), &w1);
            let start = combine(&span_points(&p, k + 1), &w0);
            assert!((end - start).norm() < 1e-6);
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let p = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.5, 0.0), Vec3::new(2.0, -0.5, 1.0)];
        let c = span_points(&p, 1);
        let (_, d) = basis(0.3);
        let h = 1e-3;
        let fd = (combine(&c, &basis(0.3 + h).0) - combine(&c, &basis(0.3 - h).0)) / (2.0 * h);
        assert!((combine(&c, &d) - fd).norm() < 1e-3);
    }
}
