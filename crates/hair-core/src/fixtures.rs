//! Analytic grooms for tests and benchmarks, in one place (like OpenVDB's
//! `createLevelSetSphere`). Metres, `+y` up, gravity along `-y`.
//!
//! | fixture | shape | pinned |
//! |---|---|---|
//! | [`straight_strand`] | vertical, hanging from the origin | root and second vertex |
//! | [`hanging_chain`] | horizontal along `+x` from the origin, to be released | root only |
//! | [`helix_strand`] | curly helix around the `-y` axis | root and second vertex |
//! | [`parallel_locks`] | two bundles of vertical strands side by side (paper Figure 4) | root and second vertex |

use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::procedural::MAX_GENERATED_VERTICES;
use crate::{Groom, ParamsError, Vec3};

/// The golden angle, radians: consecutive Vogel-spiral points are this far apart.
const GOLDEN_ANGLE: f32 = 2.399_963_2;

fn check_counts(vertices: usize, length_m: f32) -> Result<(), ParamsError> {
    if vertices < 2 {
        return Err(ParamsError {
            field: "vertices",
            value: vertices.to_string(),
            reason: "a strand needs at least 2 vertices",
        });
    }
    positive("length_m", length_m)
}

fn positive(field: &'static str, v: f32) -> Result<(), ParamsError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ParamsError {
            field,
            value: v.to_string(),
            reason: "must be finite and positive",
        })
    }
}

/// One strand as a groom, with the given vertices pinned at its start.
fn single(points: Vec<Vec3>, pinned_prefix: usize) -> Groom {
    let n = points.len();
    let pinned = (0..n).map(|k| k < pinned_prefix).collect();
    // One strand with matching arrays: `new` cannot fail.
    Groom::new(points, vec![0, n as u32], pinned, None).unwrap_or_else(|e| unreachable!("{e}"))
}

/// A straight strand of `vertices` evenly spaced vertices hanging from the
/// origin down to `(0, -length_m, 0)`: the rest state under gravity.
pub fn straight_strand(vertices: usize, length_m: f32) -> Result<Groom, ParamsError> {
    check_counts(vertices, length_m)?;
    let h = length_m / (vertices - 1) as f32;
    Ok(single(
        (0..vertices)
            .map(|k| Vec3::new(0.0, -h * k as f32, 0.0))
            .collect(),
        2,
    ))
}

/// A horizontal chain from the origin to `(length_m, 0, 0)` with only the
/// root pinned: released under gravity it swings down and comes to rest as
/// a vertical chain (energy and damping tests).
pub fn hanging_chain(vertices: usize, length_m: f32) -> Result<Groom, ParamsError> {
    check_counts(vertices, length_m)?;
    let h = length_m / (vertices - 1) as f32;
    Ok(single(
        (0..vertices).map(|k| Vec3::new(h * k as f32, 0.0, 0.0)).collect(),
        1,
    ))
}

/// A helix of `turns` turns, radius `radius_m` and pitch `pitch_m` (drop per
/// turn) around the `-y` axis, starting at `(radius_m, 0, 0)`:
/// `p(th) = (r cos th, -pitch th / 2 pi, r sin th)`, vertices evenly spaced
/// in `th` (and so in arc length). Its curvature is `r / (r^2 + b^2)` and
/// torsion `b / (r^2 + b^2)` with `b = pitch / 2 pi`.
pub fn helix_strand(vertices: usize, radius_m: f32, pitch_m: f32, turns: f32) -> Result<Groom, ParamsError> {
    check_counts(vertices, 1.0)?;
    positive("radius_m", radius_m)?;
    positive("pitch_m", pitch_m)?;
    positive("turns", turns)?;
    let b = pitch_m / std::f32::consts::TAU;
    let th_max = std::f32::consts::TAU * turns;
    let points = (0..vertices)
        .map(|k| {
            let th = th_max * k as f32 / (vertices - 1) as f32;
            Vec3::new(radius_m * th.cos(), -b * th, radius_m * th.sin())
        })
        .collect();
    Ok(single(points, 2))
}

/// Parameters of [`parallel_locks`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocksParams {
    /// Strands in each lock.
    pub strands_per_lock: usize,
    /// Vertices per strand.
    pub vertices: usize,
    /// Strand length, metres.
    pub length_m: f32,
    /// Radius of the disc each lock's roots lie on, metres.
    pub lock_radius_m: f32,
    /// Distance between the two locks' axes, metres.
    pub separation_m: f32,
}

impl Default for LocksParams {
    fn default() -> Self {
        Self {
            strands_per_lock: 32,
            vertices: 16,
            length_m: 0.2,
            lock_radius_m: 0.01,
            separation_m: 0.04,
        }
    }
}

/// Two locks of hair and which strands belong to which.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoLocks {
    /// Both locks, lock A's strands first.
    pub groom: Groom,
    /// Strand indices of lock A (centred at `x = -separation / 2`).
    pub lock_a: Range<usize>,
    /// Strand indices of lock B (centred at `x = +separation / 2`).
    pub lock_b: Range<usize>,
}

/// Two locks of straight vertical strands hanging side by side, the setting
/// of the paper's Figure 4 (interpenetrating locks, with and without velocity
/// smoothing): give them opposite velocities along `x` and they pass
/// through each other. Roots lie on discs in the `y = 0` plane, placed on a
/// Vogel spiral (even, deterministic, no seed).
pub fn parallel_locks(params: &LocksParams) -> Result<TwoLocks, ParamsError> {
    check_counts(params.vertices, params.length_m)?;
    positive("lock_radius_m", params.lock_radius_m)?;
    if !(params.separation_m.is_finite() && params.separation_m >= 0.0) {
        return Err(ParamsError {
            field: "separation_m",
            value: params.separation_m.to_string(),
            reason: "must be finite and non-negative",
        });
    }
    let count = params.strands_per_lock;
    if count
        .checked_mul(2 * params.vertices)
        .is_none_or(|v| v > MAX_GENERATED_VERTICES)
    {
        return Err(ParamsError {
            field: "strands_per_lock",
            value: count.to_string(),
            reason: "2 * strands_per_lock * vertices must be at most 2^26",
        });
    }
    let h = params.length_m / (params.vertices - 1) as f32;
    let mut strands = Vec::with_capacity(2 * count);
    for centre_x in [-0.5 * params.separation_m, 0.5 * params.separation_m] {
        for i in 0..count {
            let r = params.lock_radius_m * ((i as f32 + 0.5) / count as f32).sqrt();
            let a = GOLDEN_ANGLE * i as f32;
            let root = Vec3::new(centre_x + r * a.cos(), 0.0, r * a.sin());
            strands.push(
                (0..params.vertices)
                    .map(|k| root - Vec3::y() * (h * k as f32))
                    .collect::<Vec<_>>(),
            );
        }
    }
    let mut groom = Groom::from_strands(&strands).map_err(|_| ParamsError {
        field: "strands_per_lock",
        value: count.to_string(),
        reason: "the locks do not form a groom (a bug in the fixture)",
    })?;
    for s in 0..groom.strand_count() {
        let second = groom.strand_range(s).start + 1;
        groom.pinned_mut()[second] = true;
    }
    Ok(TwoLocks {
        groom,
        lock_a: 0..count,
        lock_b: count..2 * count,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_strand_hangs_straight_down() {
        let g = straight_strand(11, 0.2).unwrap();
        g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
        let s = g.strand(0);
        assert_eq!(s.len(), 11);
        assert!((s.positions[10] - Vec3::new(0.0, -0.2, 0.0)).norm() < 1e-6);
        assert!(s.segment_lengths().all(|l| (l - 0.02).abs() < 1e-6));
        assert_eq!(g.pinned_count(), 2);
        assert!(s.pinned[0] && s.pinned[1]);
    }

    #[test]
    fn hanging_chain_is_horizontal_with_only_the_root_pinned() {
        let g = hanging_chain(5, 0.4).unwrap();
        g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
        assert_eq!(g.pinned(), &[true, false, false, false, false]);
        assert!(g.positions().iter().all(|p| p.y == 0.0 && p.z == 0.0));
        assert!((g.strand(0).length() - 0.4).abs() < 1e-6);
    }

    #[test]
    fn helix_has_the_analytic_radius_and_length() {
        let (r, pitch, turns) = (0.01f32, 0.03f32, 2.0f32);
        let g = helix_strand(400, r, pitch, turns).unwrap();
        g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
        for p in g.positions() {
            assert!(((p.x * p.x + p.z * p.z).sqrt() - r).abs() < 1e-6);
        }
        // Arc length of a helix: turns * sqrt((2 pi r)^2 + pitch^2).
        let exact = turns * ((std::f32::consts::TAU * r).powi(2) + pitch * pitch).sqrt();
        let l = g.strand(0).length();
        assert!((l - exact).abs() / exact < 1e-4, "{l} vs {exact}");
        assert!((g.positions()[399].y + pitch * turns).abs() < 1e-5);
    }

    #[test]
    fn parallel_locks_are_two_separate_bundles() {
        let p = LocksParams::default();
        let locks = parallel_locks(&p).unwrap();
        let g = &locks.groom;
        g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
        assert_eq!(g.strand_count(), 64);
        assert_eq!(g.pinned_count(), 128);
        for (range, centre) in [(locks.lock_a.clone(), -0.02f32), (locks.lock_b.clone(), 0.02)] {
            assert_eq!(range.len(), 32);
            for i in range {
                let root = g.strand(i).positions[0];
                let d = ((root.x - centre).powi(2) + root.z.powi(2)).sqrt();
                assert!(d <= p.lock_radius_m + 1e-6, "strand {i} outside its lock");
            }
        }
        // Roots are distinct.
        let roots: Vec<Vec3> = g.strands().map(|s| s.positions[0]).collect();
        for i in 0..roots.len() {
            for j in i + 1..roots.len() {
                assert!((roots[i] - roots[j]).norm() > 1e-4);
            }
        }
    }

    #[test]
    fn fixtures_reject_bad_parameters() {
        assert_eq!(straight_strand(1, 0.1).unwrap_err().field, "vertices");
        assert_eq!(hanging_chain(4, -1.0).unwrap_err().field, "length_m");
        assert_eq!(
            helix_strand(10, 0.01, f32::NAN, 1.0).unwrap_err().field,
            "pitch_m"
        );
        let bad = LocksParams {
            separation_m: f32::INFINITY,
            ..Default::default()
        };
        assert_eq!(parallel_locks(&bad).unwrap_err().field, "separation_m");
        let huge = LocksParams {
            strands_per_lock: 1 << 40,
            ..Default::default()
        };
        assert_eq!(parallel_locks(&huge).unwrap_err().field, "strands_per_lock");
    }
}
