//! Analytic strands and grooms. Metres, `+y` up, gravity along `-y`.
//!
//! | fixture | shape | pinned |
//! |---|---|---|
//! | [`straight_strand`] | vertical, hanging from the origin | root and second vertex |
//! | [`hanging_chain`] | vertical, hanging from a point (points only) | by the scene |
//! | [`curly_strand`] | a helix going down from its root (points only) | by the scene |
//! | [`parallel_locks`] | two bundles of vertical strands side by side (paper Figure 4) | root and second vertex |
//! | [`sintel_like`] | Sintel-sized straight strands on a 9 cm scalp | by the scene |
//! | [`falling_groom`] | strands falling over the upper back of a sphere head | none |
//! | [`random_walks`] | strand-like random polylines (points only) | - |

use std::ops::Range;

use hair_core::procedural::MAX_GENERATED_VERTICES;
use hair_core::{Groom, GroomError, ParamsError, Vec3};
use hair_sim::V3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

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

/// A straight strand of `vertices` evenly spaced vertices hanging from the
/// origin down to `(0, -length_m, 0)` (the rest state under gravity), its
/// root and second vertex pinned.
pub fn straight_strand(vertices: usize, length_m: f32) -> Result<Groom, ParamsError> {
    check_counts(vertices, length_m)?;
    let h = length_m / (vertices - 1) as f32;
    let points: Vec<Vec3> = (0..vertices)
        .map(|k| Vec3::new(0.0, -h * k as f32, 0.0))
        .collect();
    let pinned = (0..vertices).map(|k| k < 2).collect();
    // One strand with matching arrays: `new` cannot fail.
    Ok(Groom::new(points, vec![0, vertices as u32], pinned, None).unwrap_or_else(|e| unreachable!("{e}")))
}

/// A vertical chain of `n` vertices hanging from `top`, `segment_m` apart
/// (computed in `f64`): the rest state under gravity, or, with soft
/// springs, a chain whose tensions are the weight below each segment.
pub fn hanging_chain(top: V3, n: usize, segment_m: f64) -> Vec<Vec3> {
    (0..n)
        .map(|i| (top - V3::y() * (segment_m * i as f64)).cast::<f32>())
        .collect()
}

/// A helix of `n` vertices starting at `root` and going down, of radius
/// `radius_m` and `turns` turns over a height of `length_m`, vertices evenly
/// spaced in angle (and so in arc length), its axis at `root - radius x`.
/// Its curvature is `r / (r^2 + b^2)` and torsion `b / (r^2 + b^2)` with
/// `b = length / (2 pi turns)`.
pub fn curly_strand(root: V3, n: usize, length_m: f64, radius_m: f64, turns: f64) -> Vec<Vec3> {
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1).max(1) as f64;
            let a = std::f64::consts::TAU * turns * s;
            (root + V3::new(radius_m * (a.cos() - 1.0), -length_m * s, radius_m * a.sin())).cast::<f32>()
        })
        .collect()
}

/// Parameters of [`parallel_locks`].
#[derive(Debug, Clone, PartialEq)]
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

/// Two strands of three vertices each, bent differently (the small groom
/// of the format tests).
pub fn two_strands() -> Groom {
    Groom::from_strands([
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, -1.0, 0.0),
            Vec3::new(0.0, -2.0, 0.5),
        ],
        vec![
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, -0.5, 0.25),
            Vec3::new(1.0, -1.0, 0.0),
        ],
    ])
    .expect("two valid strands")
}

/// A Sintel-sized synthetic groom: `strands` strands of `vertices` vertices,
/// 0.25 m long, on a 9 cm scalp at y = 1.5 m.
pub fn sintel_like(strands: usize, vertices: usize) -> Groom {
    hair_core::sphere_groom(&hair_core::SphereGroomParams {
        strands,
        vertices,
        length_m: 0.25,
        center: [0.0, 1.5, 0.0],
        radius_m: 0.09,
        curl_radius_m: 0.0,
        curl_turns: 0.0,
        seed: 0,
    })
    .expect("a Sintel-like groom of at most 2^26 vertices")
}

/// `strands` strands of `vertices` vertices rooted on the upper back of a
/// sphere (`center`, `radius`) and falling under a bending "gravity", kept
/// outside the sphere; lengths vary with `seed`. Deterministic. Fails only
/// when the vertex count exceeds the groom's `u32` index range.
pub fn falling_groom(
    center: Vec3,
    radius: f32,
    strands: usize,
    vertices: usize,
    seed: u64,
) -> Result<Groom, GroomError> {
    let vertices = vertices.max(2);
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut all = Vec::with_capacity(strands);
    let mut i = 0u64;
    while all.len() < strands {
        // Fibonacci points on the sphere; keep the scalp (top and back, not the face).
        let k = i as f32 + 0.5;
        let y = 1.0 - 2.0 * (k / (3.2 * strands as f32)).min(1.0);
        let r = (1.0 - y * y).max(0.0).sqrt();
        let phi = golden * i as f32;
        let n = Vec3::new(r * phi.cos(), y, r * phi.sin());
        i += 1;
        if i as usize > 4 * strands + 16 {
            break;
        }
        if n.y < -0.25 || (n.z > 0.35 && n.y < 0.55) {
            continue;
        }
        all.push(falling_strand(
            center,
            radius,
            n,
            vertices,
            seed,
            all.len() as u64,
        ));
    }
    Groom::from_strands(all)
}

/// Strand `s` of [`falling_groom`], rooted at the unit direction `n`.
fn falling_strand(center: Vec3, radius: f32, n: Vec3, vertices: usize, seed: u64, s: u64) -> Vec<Vec3> {
    use hair_shade::interpolate::hash01;
    let length = radius * (1.3 + 0.7 * hash01(seed, s, 1));
    let seg = length / (vertices - 1) as f32;
    let wave = 0.25 * hash01(seed, s, 2);
    let mut p = center + n * (radius * 1.01);
    let mut dir = n;
    let mut strand = Vec::with_capacity(vertices);
    strand.push(p);
    for v in 1..vertices {
        let side = n.cross(&Vec3::y());
        let side = if side.norm() > 1e-6 {
            side.normalize()
        } else {
            Vec3::x()
        };
        let sway = side * (wave * (v as f32 * 0.9 + s as f32).sin());
        dir = (dir + Vec3::new(0.0, -0.35, 0.0) + sway * 0.3).normalize();
        let mut q = p + dir * seg;
        let d = q - center;
        let min_r = radius * (1.02 + 0.04 * v as f32 / vertices as f32);
        if d.norm() < min_r {
            q = center + d.normalize() * min_r;
            dir = (q - p).normalize();
        }
        p = q;
        strand.push(p);
    }
    strand
}

/// Strand-like polylines as one point list: `strands` random walks of
/// `per` vertices with steps uniform in `[-step, step)` per axis, roots
/// uniform in the 10 cm cube around the origin.
pub fn random_walks(strands: usize, per: usize, step: f32, seed: u64) -> Vec<Vec3> {
    let mut r = Pcg64::seed_from_u64(seed);
    let mut out = Vec::new();
    for _ in 0..strands {
        let mut p = Vec3::from_fn(|_, _| r.random_range(-0.05f32..0.05));
        for _ in 0..per {
            out.push(p);
            p += Vec3::from_fn(|_, _| r.random_range(-step..step));
        }
    }
    out
}

#[cfg(test)]
mod tests;
