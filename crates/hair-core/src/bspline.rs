//! Uniform cubic B-splines over a keyhair's control hull (the paper treats
//! each keyhair as "the control hull of a B-spline"; render hairs are drawn as
//! these curves for shading, paper section 4).
//!
//! For a hull `P_0 .. P_{m-1}` (`m >= 2`) the curve has `m - 1` segments, one
//! per hull segment. Segment `i` blends `P_{i-1}, P_i, P_{i+1}, P_{i+2}`:
//!
//! ```text
//! C_i(u) = b0(u) P_{i-1} + b1(u) P_i + b2(u) P_{i+1} + b3(u) P_{i+2},   u in [0, 1]
//! b0 = (1 - u)^3 / 6          b1 = (3u^3 - 6u^2 + 4) / 6
//! b2 = (-3u^3 + 3u^2 + 3u + 1) / 6          b3 = u^3 / 6
//! ```
//!
//! **End interpolation** uses phantom points reflected through the ends,
//! `P_{-1} = 2 P_0 - P_1` and `P_m = 2 P_{m-1} - P_{m-2}`. Then `C(0) = P_0`,
//! `C'(0) = P_1 - P_0` (the curve leaves the root along the kinematic first
//! segment, paper section 5), the curvature vanishes at both ends, and `C(1) =
//! P_{m-1}`. Tripling the end points would interpolate too, but makes the end
//! tangent vanish. Evaluation is written relative to the nearest hull point so
//! that the ends come out bit-exact, not just to rounding.
//!
//! The global parameter `t in [0, 1]` maps to `x = t (m - 1)`, segment
//! `i = min(floor(x), m - 2)`, local `u = x - i`: control vertex `k` sits at
//! `t = k / (m - 1)` in parameter (not in arc length).
//!
//! [`resample`] places points evenly in **arc length** along the curve.

use crate::{Groom, GroomError, SplineError, StrandRef, Vec3};

/// Curve samples per segment in the arc-length table used by resampling.
/// The table is linear in between, so spacing errors are second order in
/// `1 / ARC_SAMPLES_PER_SEGMENT`.
const ARC_SAMPLES_PER_SEGMENT: usize = 32;

/// A uniform cubic B-spline borrowing its control hull. Cheap to build.
#[derive(Debug, Clone, Copy)]
pub struct BSplineCurve<'a> {
    hull: &'a [Vec3],
}

impl<'a> BSplineCurve<'a> {
    /// The curve of a control hull of at least two points.
    pub fn new(hull: &'a [Vec3]) -> Result<Self, SplineError> {
        Self::for_strand(hull, 0)
    }

    /// The curve of strand `strand`, whose index is named in the error.
    fn for_strand(hull: &'a [Vec3], strand: usize) -> Result<Self, SplineError> {
        if hull.len() < 2 {
            return Err(SplineError::TooFewControlPoints {
                strand,
                count: hull.len(),
            });
        }
        Ok(Self { hull })
    }

    /// The control hull.
    pub fn hull(&self) -> &'a [Vec3] {
        self.hull
    }

    /// Number of curve segments (`hull.len() - 1`).
    pub fn segment_count(&self) -> usize {
        self.hull.len() - 1
    }

    /// Hull point `k`, with the reflected phantom points at `k = -1` and
    /// `k = m`, expressed relative to hull point `anchor`. Written as
    /// differences so that the blend at an end sums to exactly zero.
    fn relative(&self, k: isize, anchor: usize) -> Vec3 {
        let p = self.hull;
        let m = p.len();
        let a = p[anchor];
        if k < 0 {
            (p[0] - a) - (p[1] - p[0])
        } else if k as usize >= m {
            (p[m - 1] - a) + (p[m - 1] - p[m - 2])
        } else {
            p[k as usize] - a
        }
    }

    /// The four blended points of segment `seg` relative to `anchor`.
    fn window(&self, seg: usize, anchor: usize) -> [Vec3; 4] {
        let i = seg as isize;
        [-1, 0, 1, 2].map(|d| self.relative(i + d, anchor))
    }

    /// Position on segment `seg` (clamped to `0..segment_count()`) at local
    /// parameter `u` (clamped to `[0, 1]`).
    pub fn point_on_segment(&self, seg: usize, u: f32) -> Vec3 {
        let seg = seg.min(self.segment_count() - 1);
        let u = clamp_unit(u);
        // Anchor at the nearer hull point: exact ends, small offsets elsewhere.
        let anchor = if u < 0.5 { seg } else { seg + 1 };
        let w = basis(u);
        let q = self.window(seg, anchor);
        self.hull[anchor] + (q[0] * w[0] + q[1] * w[1] + q[2] * w[2] + q[3] * w[3])
    }

    /// Derivative `dC/du` on segment `seg` at local parameter `u` (both clamped).
    /// Multiply by `segment_count()` for `dC/dt`.
    pub fn derivative_on_segment(&self, seg: usize, u: f32) -> Vec3 {
        let seg = seg.min(self.segment_count() - 1);
        let w = basis_derivative(clamp_unit(u));
        // The derivative weights sum to zero, so any anchor gives the same value.
        let q = self.window(seg, seg);
        q[0] * w[0] + q[1] * w[1] + q[2] * w[2] + q[3] * w[3]
    }

    /// Segment index and local parameter of global parameter `t` (clamped to
    /// `[0, 1]`; NaN maps to 0).
    pub fn locate(&self, t: f32) -> (usize, f32) {
        let segs = self.segment_count();
        let x = clamp_unit(t) * segs as f32;
        let seg = (x.floor() as usize).min(segs - 1);
        (seg, x - seg as f32)
    }

    /// Position at global parameter `t in [0, 1]`: `P_0` at 0, the tip at 1, exactly.
    pub fn point(&self, t: f32) -> Vec3 {
        let (seg, u) = self.locate(t);
        self.point_on_segment(seg, u)
    }

    /// Derivative `dC/dt` at global parameter `t`.
    pub fn derivative(&self, t: f32) -> Vec3 {
        let (seg, u) = self.locate(t);
        self.derivative_on_segment(seg, u) * self.segment_count() as f32
    }

    /// Unit tangent at global parameter `t`. Where the derivative vanishes
    /// (coincident control points) it falls back to the chord from root to
    /// tip, and to `+x` when the whole hull is one point, so it is always
    /// finite for a finite hull.
    pub fn tangent(&self, t: f32) -> Vec3 {
        let chord = self.hull[self.hull.len() - 1] - self.hull[0];
        normalize_or(self.derivative(t), normalize_or(chord, Vec3::x()))
    }

    /// Arc length of the curve, from the same table [`resample`] uses.
    pub fn arc_length(&self) -> f32 {
        let table = self.arc_table();
        table.last().map_or(0.0, |&(_, s)| s)
    }

    /// `(t, cumulative length)` at `ARC_SAMPLES_PER_SEGMENT` points per segment.
    fn arc_table(&self) -> Vec<(f32, f32)> {
        let segs = self.segment_count();
        let n = segs * ARC_SAMPLES_PER_SEGMENT;
        let mut table = Vec::with_capacity(n + 1);
        let mut s = 0.0f32;
        table.push((0.0, 0.0));
        for seg in 0..segs {
            // Lengths only need differences, so one window (anchored at the
            // segment's first hull point) serves the whole segment.
            let q = self.window(seg, seg);
            let mut prev = Vec3::zeros();
            for j in 0..=ARC_SAMPLES_PER_SEGMENT {
                let w = basis(j as f32 / ARC_SAMPLES_PER_SEGMENT as f32);
                let p = q[0] * w[0] + q[1] * w[1] + q[2] * w[2] + q[3] * w[3];
                if j > 0 {
                    s += (p - prev).norm();
                    let t = (seg * ARC_SAMPLES_PER_SEGMENT + j) as f32 / n as f32;
                    table.push((t, s));
                }
                prev = p;
            }
        }
        table
    }

    /// `n` points on the curve evenly spaced in arc length, root and tip
    /// included exactly. Inverting the arc length uses a table of
    /// `32 * segment_count()` samples, linear in between; each point is then
    /// evaluated on the curve itself. A curve of zero length (all hull points
    /// equal) is sampled evenly in parameter instead.
    pub fn resample(&self, n: usize) -> Result<Vec<Vec3>, SplineError> {
        Ok(self
            .resample_parameters(n)?
            .into_iter()
            .map(|t| self.point(t))
            .collect())
    }

    /// The global parameters of [`BSplineCurve::resample`]'s points.
    pub fn resample_parameters(&self, n: usize) -> Result<Vec<f32>, SplineError> {
        if n < 2 {
            return Err(SplineError::TooFewSamples { requested: n });
        }
        let table = self.arc_table();
        let total = table.last().map_or(0.0, |&(_, s)| s);
        let last = (n - 1) as f32;
        if !(total > 0.0 && total.is_finite()) {
            return Ok((0..n).map(|j| j as f32 / last).collect());
        }
        let mut ts = Vec::with_capacity(n);
        ts.push(0.0);
        for j in 1..n - 1 {
            let target = total * (j as f32 / last);
            // First table entry at or past the target; entry 0 has s = 0 < target.
            let hi = table
                .partition_point(|&(_, s)| s < target)
                .clamp(1, table.len() - 1);
            let (t0, s0) = table[hi - 1];
            let (t1, s1) = table[hi];
            let f = if s1 > s0 { (target - s0) / (s1 - s0) } else { 0.0 };
            ts.push(t0 + (t1 - t0) * f);
        }
        ts.push(1.0);
        Ok(ts)
    }
}

/// `n` points evenly spaced in arc length along a strand's B-spline, root and
/// tip exact (see [`BSplineCurve::resample`]).
pub fn resample(strand: StrandRef<'_>, n: usize) -> Result<Vec<Vec3>, SplineError> {
    BSplineCurve::for_strand(strand.positions, strand.index)?.resample(n)
}

/// Every strand of `groom` resampled to `n` points (see [`resample`]).
///
/// Thickness is kept. The root and tip keep their pinned flags; every other
/// new vertex is pinned when the control vertex nearest to it in parameter is
/// (so a pinned first segment stays pinned near the root).
pub fn resample_groom(groom: &Groom, n: usize) -> Result<Groom, SplineError> {
    if n < 2 {
        return Err(SplineError::TooFewSamples { requested: n });
    }
    let mut positions = Vec::with_capacity(groom.strand_count() * n);
    let mut pinned = Vec::with_capacity(groom.strand_count() * n);
    let mut offsets = Vec::with_capacity(groom.strand_count() + 1);
    offsets.push(0u32);
    for s in groom.strands() {
        let curve = BSplineCurve::for_strand(s.positions, s.index)?;
        let ts = curve.resample_parameters(n)?;
        let segs = curve.segment_count();
        for (j, &t) in ts.iter().enumerate() {
            positions.push(curve.point(t));
            let nearest = if j == 0 {
                0
            } else if j == n - 1 {
                segs
            } else {
                ((t * segs as f32).round() as usize).min(segs)
            };
            pinned.push(s.pinned[nearest]);
        }
        let end = u32::try_from(positions.len()).map_err(|_| GroomError::BadOffsets {
            reason: "more than u32::MAX vertices after resampling".into(),
        })?;
        offsets.push(end);
    }
    let thickness = groom.thickness().map(<[f32]>::to_vec);
    Ok(Groom::new(positions, offsets, pinned, thickness)?)
}

fn clamp_unit(u: f32) -> f32 {
    // `f32::clamp` keeps NaN; map it to 0 so evaluation stays finite.
    if u.is_nan() { 0.0 } else { u.clamp(0.0, 1.0) }
}

fn basis(u: f32) -> [f32; 4] {
    let v = 1.0 - u;
    [
        v * v * v / 6.0,
        ((3.0 * u - 6.0) * u * u + 4.0) / 6.0,
        (((-3.0 * u + 3.0) * u + 3.0) * u + 1.0) / 6.0,
        u * u * u / 6.0,
    ]
}

fn basis_derivative(u: f32) -> [f32; 4] {
    let v = 1.0 - u;
    [
        -v * v / 2.0,
        (3.0 * u - 4.0) * u / 2.0,
        ((-3.0 * u + 2.0) * u + 1.0) / 2.0,
        u * u / 2.0,
    ]
}

/// `v / |v|`, or `None` when `v` is zero, tiny or not finite.
pub(crate) fn try_normalize(v: Vec3) -> Option<Vec3> {
    let len = v.norm();
    // Above 1e-18 the division cannot overflow, and a finite length means
    // finite components.
    (len.is_finite() && len > 1e-18).then(|| v / len)
}

/// `v / |v|`, or `fallback` when `v` is zero, tiny or not finite.
pub(crate) fn normalize_or(v: Vec3, fallback: Vec3) -> Vec3 {
    try_normalize(v).unwrap_or(fallback)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wiggly_hull() -> Vec<Vec3> {
        (0..9)
            .map(|k| {
                let a = k as f32 * 0.7;
                Vec3::new(
                    a.cos() * 0.03,
                    -0.02 * k as f32,
                    a.sin() * 0.03 + 0.001 * (k * k) as f32,
                )
            })
            .collect()
    }

    #[test]
    fn basis_is_a_partition_of_unity_with_zero_sum_derivative() {
        for i in 0..=20 {
            let u = i as f32 / 20.0;
            let s: f32 = basis(u).iter().sum();
            let d: f32 = basis_derivative(u).iter().sum();
            assert!((s - 1.0).abs() < 1e-6, "u={u}: sum {s}");
            assert!(d.abs() < 1e-6, "u={u}: derivative sum {d}");
        }
    }

    #[test]
    fn endpoints_are_interpolated_exactly() {
        let hull = wiggly_hull();
        let c = BSplineCurve::new(&hull).unwrap();
        assert_eq!(c.point(0.0), hull[0]);
        assert_eq!(c.point(1.0), hull[hull.len() - 1]);
        assert_eq!(c.point_on_segment(0, 0.0), hull[0]);
        // Far from the origin, where rounding is coarse, the ends stay exact.
        let far: Vec<Vec3> = hull
            .iter()
            .map(|p| p + Vec3::new(1234.5, -987.25, 3.0e3))
            .collect();
        let cf = BSplineCurve::new(&far).unwrap();
        assert_eq!(cf.point(0.0), far[0]);
        assert_eq!(cf.point(1.0), far[far.len() - 1]);
        assert_eq!(cf.resample(7).unwrap()[6], far[far.len() - 1]);
        // Two-point hull: one segment, both ends on the control points.
        let two = [Vec3::new(0.3, 0.1, -0.2), Vec3::new(-0.1, 0.7, 0.05)];
        let c2 = BSplineCurve::new(&two).unwrap();
        assert_eq!(c2.point(0.0), two[0]);
        assert_eq!(c2.point(1.0), two[1]);
    }

    #[test]
    fn end_tangents_follow_the_end_hull_segments() {
        let hull = wiggly_hull();
        let c = BSplineCurve::new(&hull).unwrap();
        let m = hull.len();
        let d0 = c.derivative_on_segment(0, 0.0);
        let d1 = c.derivative_on_segment(m - 2, 1.0);
        assert!((d0 - (hull[1] - hull[0])).norm() < 1e-6, "{d0:?}");
        assert!((d1 - (hull[m - 1] - hull[m - 2])).norm() < 1e-6, "{d1:?}");
    }

    #[test]
    fn curve_is_continuous_across_segments_and_matches_finite_differences() {
        let hull = wiggly_hull();
        let c = BSplineCurve::new(&hull).unwrap();
        for seg in 0..c.segment_count() - 1 {
            let a = c.point_on_segment(seg, 1.0);
            let b = c.point_on_segment(seg + 1, 0.0);
            assert!((a - b).norm() < 1e-6, "C0 break at {seg}");
            let da = c.derivative_on_segment(seg, 1.0);
            let db = c.derivative_on_segment(seg + 1, 0.0);
            assert!((da - db).norm() < 1e-5, "C1 break at {seg}");
        }
        for i in 1..40 {
            let t = i as f32 / 40.0 + 0.003;
            let h = 1e-3;
            let fd = (c.point(t + h) - c.point(t - h)) / (2.0 * h);
            let d = c.derivative(t);
            assert!(
                (fd - d).norm() < 2e-3 * d.norm().max(1e-3),
                "t={t}: {fd:?} vs {d:?}"
            );
        }
    }

    #[test]
    fn straight_hull_gives_a_straight_curve() {
        // Uneven spacing on a line: the curve stays on the line and is monotone.
        let dir = Vec3::new(1.0, -2.0, 0.5).normalize();
        let along = [0.0, 0.01, 0.05, 0.06, 0.2, 0.21];
        let origin = Vec3::new(0.1, 0.2, 0.3);
        let hull: Vec<Vec3> = along.iter().map(|&a| origin + dir * a).collect();
        let c = BSplineCurve::new(&hull).unwrap();
        let mut last = -1.0;
        for i in 0..=200 {
            let p = c.point(i as f32 / 200.0) - origin;
            let a = p.dot(&dir);
            assert!((p - dir * a).norm() < 1e-6, "off the line at {i}");
            assert!(a >= last - 1e-7, "not monotone at {i}");
            last = a;
            assert!((c.tangent(i as f32 / 200.0) - dir).norm() < 1e-5);
        }
        assert!((c.arc_length() - 0.21).abs() < 1e-5);
        let r = c.resample(8).unwrap();
        for w in r.windows(2) {
            assert!(
                ((w[1] - w[0]).norm() - 0.03).abs() < 2e-4,
                "uneven: {}",
                (w[1] - w[0]).norm()
            );
        }
    }

    #[test]
    fn resampling_preserves_length_and_spaces_points_evenly() {
        // Quarter circles of radius 0.1 as a 12-point hull.
        let hull: Vec<Vec3> = (0..12)
            .map(|k| {
                let a = k as f32 * 0.25;
                Vec3::new(0.1 * a.cos(), 0.1 * a.sin(), 0.01 * k as f32)
            })
            .collect();
        let c = BSplineCurve::new(&hull).unwrap();
        let length = c.arc_length();
        // A much finer direct sum over the curve as the reference length.
        let fine: f32 = (0..20_000)
            .map(|i| (c.point((i + 1) as f32 / 20_000.0) - c.point(i as f32 / 20_000.0)).norm())
            .sum();
        assert!((length - fine).abs() / fine < 1e-4, "{length} vs {fine}");
        let pts = c.resample(200).unwrap();
        assert_eq!(pts.len(), 200);
        assert_eq!(pts[0], hull[0]);
        assert_eq!(pts[199], hull[11]);
        let polyline: f32 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        assert!((polyline - fine).abs() / fine < 1e-3, "{polyline} vs {fine}");
        let seg: Vec<f32> = pts.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let (lo, hi) = seg
            .iter()
            .fold((f32::MAX, 0.0f32), |(a, b), &s| (a.min(s), b.max(s)));
        assert!(hi / lo < 1.01, "spacing ratio {}", hi / lo);
    }

    #[test]
    fn tangents_are_finite_even_for_degenerate_hulls() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let cases = [
            vec![p, p],
            vec![p, p, p, p],
            vec![p, p, p + Vec3::y(), p + Vec3::y()],
            wiggly_hull(),
        ];
        for hull in &cases {
            let c = BSplineCurve::new(hull).unwrap();
            for i in 0..=50 {
                let t = c.tangent(i as f32 / 50.0);
                assert!(t.iter().all(|x| x.is_finite()));
                assert!((t.norm() - 1.0).abs() < 1e-5);
            }
            let r = c.resample(5).unwrap();
            assert!(r.iter().flatten().all(|x| x.is_finite()));
        }
        let c = BSplineCurve::new(&cases[3]).unwrap();
        assert!(c.point(f32::NAN).iter().all(|x| x.is_finite()));
        assert_eq!(c.point(-3.0), c.point(0.0));
        assert_eq!(c.point(7.0), c.point(1.0));
    }

    #[test]
    fn bad_counts_are_typed_errors() {
        assert_eq!(
            BSplineCurve::new(&[Vec3::zeros()]).unwrap_err(),
            SplineError::TooFewControlPoints { strand: 0, count: 1 }
        );
        let g = Groom::from_strands([vec![Vec3::zeros(), Vec3::x()], vec![Vec3::y()]]).unwrap();
        assert_eq!(
            resample_groom(&g, 4).unwrap_err(),
            SplineError::TooFewControlPoints { strand: 1, count: 1 }
        );
        assert_eq!(
            resample(g.strand(0), 1).unwrap_err(),
            SplineError::TooFewSamples { requested: 1 }
        );
    }

    fn hull_strategy() -> impl proptest::strategy::Strategy<Value = Vec<Vec3>> {
        use proptest::prelude::*;
        prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 2..24)
            .prop_map(|v| v.into_iter().map(|(x, y, z)| Vec3::new(x, y, z)).collect())
    }

    proptest::proptest! {
        #[test]
        fn random_hulls_resample_finitely_with_exact_ends(hull in hull_strategy(), n in 2usize..50) {
            let c = BSplineCurve::new(&hull).unwrap();
            let pts = c.resample(n).unwrap();
            proptest::prop_assert_eq!(pts.len(), n);
            proptest::prop_assert_eq!(pts[0], hull[0]);
            proptest::prop_assert_eq!(pts[n - 1], hull[hull.len() - 1]);
            proptest::prop_assert!(pts.iter().flatten().all(|x| x.is_finite()));
            // The curve is no shorter than its chord, and its resampled
            // polyline no longer than the curve (up to the table's rounding).
            let chord = (hull[hull.len() - 1] - hull[0]).norm();
            let length = c.arc_length();
            let polyline: f32 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            proptest::prop_assert!(length >= chord * (1.0 - 1e-5));
            proptest::prop_assert!(polyline <= length * (1.0 + 1e-4) + 1e-6);
            for i in 0..=20 {
                let t = c.tangent(i as f32 / 20.0);
                proptest::prop_assert!((t.norm() - 1.0).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn groom_resampling_keeps_topology_flags_and_thickness() {
        let hull = wiggly_hull();
        let m = hull.len();
        let mut pinned = vec![false; 2 * m];
        pinned[0] = true;
        pinned[1] = true;
        pinned[m] = true;
        let positions: Vec<Vec3> = hull.iter().chain(hull.iter()).map(|p| p + Vec3::x()).collect();
        let g = Groom::new(
            positions,
            vec![0, m as u32, 2 * m as u32],
            pinned,
            Some(vec![1e-4, 2e-4]),
        )
        .unwrap();
        let r = resample_groom(&g, 33).unwrap();
        assert_eq!(r.strand_count(), 2);
        assert_eq!(r.vertex_count(), 66);
        assert_eq!(r.thickness(), Some(&[1e-4f32, 2e-4][..]));
        r.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
        let s0 = r.strand(0);
        assert_eq!(s0.positions[0], g.strand(0).positions[0]);
        assert_eq!(s0.positions[32], g.strand(0).positions[m - 1]);
        // Hull vertex 1 sits at t = 1/8, i.e. near resampled vertex 4 of 33.
        assert!(s0.pinned[0] && s0.pinned[2] && !s0.pinned[10] && !s0.pinned[32]);
        let s1 = r.strand(1);
        assert!(s1.pinned[0] && !s1.pinned[3]);
    }
}
