//! A procedural groom generator for the demo, scenes and tests: hair on an
//! ellipsoidal scalp, deterministic by seed.
//!
//! Conventions: metres, `+y` up, gravity along `-y`, the face looks along
//! [`ScalpParams::face_direction`] (`+z` by default).
//!
//! Each strand of `n` vertices and length `L` (segment `h = L / (n - 1)`):
//!
//! 1. **Root** exactly on the ellipsoid: a direction `u` on the unit sphere,
//!    area-uniform over the cap `u.y >= sin(min_latitude)` and outside the
//!    face cone (angle to the face direction below `face_exclusion_deg` is
//!    rejected), mapped to `root = center + radii * u`.
//! 2. **First segment** along the scalp normal `N = normalize(u / radii)`.
//!    The root and the second vertex are **pinned**: a keyhair's first
//!    segment is kinematic, attached to the head (DESIGN 1.7).
//! 3. **Centreline**: the next segment leans by `tilt_deg` from `N` towards
//!    the comb direction (down and back, projected on the scalp's tangent
//!    plane, jittered per strand), then each step bends towards gravity at
//!    `droop_per_m` radians per metre: `d += droop * h * (g - (g.d) d)`.
//! 4. **Style**: wavy strands add `A sin(2 pi f s + phase)` along the
//!    transported frame's normal, curly ones a helix of radius `A` around
//!    the centreline (`A = amplitude_m`, `f = frequency_per_m`, `s` the arc
//!    length of the centreline), both faded in over the first tenth of the
//!    strand after the pinned segment, so the pinned vertices are untouched.
//!    `length_m` is the centreline's length: waves and curls add arc length.
//! 5. Free vertices that would fall inside the scalp (or within 1% of its
//!    radii of it) are pushed radially out, so no strand starts inside the
//!    head.
//!
//! Every strand draws from its own random stream (seeded from the seed and
//! the strand index), so the first strands of a larger groom are the same
//! strands as those of a smaller one with the same seed.

use std::f32::consts::TAU;

use serde::{Deserialize, Serialize};

use crate::bspline::normalize_or;
use crate::frames::strand_frames;
use crate::{Groom, ParamsError, Vec3};

/// Free vertices keep at least this relative clearance from the scalp: the
/// ellipsoid's implicit value `sum((p - c) / r)^2` stays at or above
/// `(1 + SCALP_CLEARANCE)^2`.
const SCALP_CLEARANCE: f32 = 0.01;
/// At most this many vertices are generated (about 800 MB of positions), so
/// a scene file cannot ask for an allocation that aborts the process.
pub const MAX_GENERATED_VERTICES: usize = 1 << 26;
/// Root sampling gives up after this many rejected directions in a row.
const MAX_ROOT_ATTEMPTS: usize = 10_000;
/// Per-strand jitter of the comb direction about the scalp normal, radians.
const COMB_JITTER: f32 = 0.35;

/// An axis-aligned ellipsoid (a sphere when the radii are equal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Centre.
    pub center: Vec3,
    /// Semi-axis lengths along x, y, z (all positive).
    pub radii: Vec3,
}

impl Ellipsoid {
    /// `sum(((p - c) / r)^2)`: below 1 inside, 1 on the surface, above 1 outside.
    pub fn implicit(&self, p: &Vec3) -> f32 {
        (p - self.center).component_div(&self.radii).norm_squared()
    }

    /// The surface point in unit-sphere direction `u`: `center + radii * u`.
    pub fn surface_point(&self, u: &Vec3) -> Vec3 {
        self.center + self.radii.component_mul(u)
    }

    /// Outward unit normal at the surface point of unit-sphere direction `u`.
    pub fn normal(&self, u: &Vec3) -> Vec3 {
        normalize_or(u.component_div(&self.radii), Vec3::y())
    }

    /// `p` scaled away from the centre so that its implicit value is at
    /// least `(1 + clearance)^2`; points already that far out are unchanged.
    pub fn push_outside(&self, p: &Vec3, clearance: f32) -> Vec3 {
        let f = self.implicit(p);
        let want = (1.0 + clearance) * (1.0 + clearance);
        if f >= want {
            return *p;
        }
        if f > 1e-12 {
            self.center + (p - self.center) * (want / f).sqrt()
        } else {
            // At the centre: any direction will do; go up.
            self.center + Vec3::new(0.0, self.radii.y * (1.0 + clearance), 0.0)
        }
    }
}

/// The scalp and the region of it that grows hair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScalpParams {
    /// Centre of the ellipsoid, metres.
    pub center_m: [f32; 3],
    /// Semi-axes along x, y, z, metres.
    pub radii_m: [f32; 3],
    /// Roots lie at or above this latitude (degrees from the equator,
    /// `-90..90`; 0 covers the upper half).
    pub min_latitude_deg: f32,
    /// The direction the face looks (need not be unit).
    pub face_direction: [f32; 3],
    /// No roots within this angle of the face direction (degrees, `0..180`;
    /// 0 disables the exclusion).
    pub face_exclusion_deg: f32,
}

impl Default for ScalpParams {
    fn default() -> Self {
        Self {
            center_m: [0.0, 0.0, 0.0],
            radii_m: [0.085, 0.1, 0.1],
            min_latitude_deg: 5.0,
            face_direction: [0.0, 0.0, 1.0],
            face_exclusion_deg: 55.0,
        }
    }
}

impl ScalpParams {
    /// The scalp as an [`Ellipsoid`].
    pub fn ellipsoid(&self) -> Ellipsoid {
        Ellipsoid {
            center: Vec3::from(self.center_m),
            radii: Vec3::from(self.radii_m),
        }
    }
}

/// How strands curve around their centreline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HairStyle {
    /// The centreline only.
    #[default]
    Straight,
    /// A planar sine wave across the centreline.
    Wavy,
    /// A helix around the centreline.
    Curly,
}

/// Parameters of [`generate_groom`]. `Default` is a sensible head: a
/// 17 x 20 x 20 cm ellipsoid with 400 strands of 18 cm (plus or minus 15%),
/// combed down and back into a bob.
///
/// In TOML (every field optional):
///
/// ```
/// let p: hair_core::GroomParams = toml::from_str(r#"
///     seed = 7
///     strand_count = 200
///     style = "curly"
///     [scalp]
///     radii_m = [0.1, 0.1, 0.1]
/// "#).unwrap();
/// assert_eq!(p.scalp.radii_m, [0.1; 3]);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroomParams {
    /// Seed of the random streams (a TOML integer, so at most `i64::MAX` in scenes).
    pub seed: u64,
    /// Number of strands.
    pub strand_count: usize,
    /// Vertices per strand (at least 2).
    pub vertices_per_strand: usize,
    /// The scalp.
    pub scalp: ScalpParams,
    /// Centreline length of a strand, metres.
    pub length_m: f32,
    /// Relative length variation: lengths are uniform in `length_m * [1 - j, 1 + j]`, `j in [0, 1)`.
    pub length_jitter: f32,
    /// Straight, wavy or curly.
    pub style: HairStyle,
    /// Wave amplitude or curl radius, metres.
    pub amplitude_m: f32,
    /// Waves or curl turns per metre of centreline.
    pub frequency_per_m: f32,
    /// Lean of the first free segment away from the scalp normal, degrees (`0..=90`).
    pub tilt_deg: f32,
    /// Bend towards gravity, radians per metre of strand.
    pub droop_per_m: f32,
    /// Strand thickness, metres.
    pub thickness_m: f32,
    /// Relative thickness variation, `[0, 1)`.
    pub thickness_jitter: f32,
}

impl Default for GroomParams {
    fn default() -> Self {
        Self {
            seed: 1,
            strand_count: 400,
            vertices_per_strand: 24,
            scalp: ScalpParams::default(),
            length_m: 0.18,
            length_jitter: 0.15,
            style: HairStyle::Straight,
            amplitude_m: 0.008,
            frequency_per_m: 12.0,
            tilt_deg: 70.0,
            droop_per_m: 20.0,
            thickness_m: 1e-4,
            thickness_jitter: 0.2,
        }
    }
}

impl GroomParams {
    /// Checks every field, naming the first one out of range.
    pub fn check(&self) -> Result<(), ParamsError> {
        let s = &self.scalp;
        let finite3 = |v: [f32; 3]| v.iter().all(|c| c.is_finite());
        let checks: [(bool, &'static str, String, &'static str); 14] = [
            (
                self.vertices_per_strand >= 2,
                "vertices_per_strand",
                self.vertices_per_strand.to_string(),
                "a strand needs at least 2 vertices",
            ),
            (
                self.strand_count
                    .checked_mul(self.vertices_per_strand)
                    .is_some_and(|v| v <= MAX_GENERATED_VERTICES),
                "strand_count",
                self.strand_count.to_string(),
                "strand_count * vertices_per_strand must be at most 2^26 (67 M vertices)",
            ),
            (
                finite3(s.center_m),
                "scalp.center_m",
                format!("{:?}", s.center_m),
                "must be finite",
            ),
            (
                s.radii_m.iter().all(|r| r.is_finite() && *r > 0.0),
                "scalp.radii_m",
                format!("{:?}", s.radii_m),
                "must be finite and positive",
            ),
            (
                (-90.0..90.0).contains(&s.min_latitude_deg),
                "scalp.min_latitude_deg",
                s.min_latitude_deg.to_string(),
                "must lie in [-90, 90)",
            ),
            (
                (0.0..180.0).contains(&s.face_exclusion_deg),
                "scalp.face_exclusion_deg",
                s.face_exclusion_deg.to_string(),
                "must lie in [0, 180)",
            ),
            (
                s.face_exclusion_deg == 0.0
                    || (finite3(s.face_direction) && Vec3::from(s.face_direction).norm() > 0.0),
                "scalp.face_direction",
                format!("{:?}", s.face_direction),
                "must be finite and non-zero",
            ),
            (
                self.length_m.is_finite() && self.length_m > 0.0,
                "length_m",
                self.length_m.to_string(),
                "must be finite and positive",
            ),
            (
                (0.0..1.0).contains(&self.length_jitter),
                "length_jitter",
                self.length_jitter.to_string(),
                "must lie in [0, 1)",
            ),
            (
                self.amplitude_m.is_finite() && self.amplitude_m >= 0.0,
                "amplitude_m",
                self.amplitude_m.to_string(),
                "must be finite and non-negative",
            ),
            (
                self.frequency_per_m.is_finite() && self.frequency_per_m >= 0.0,
                "frequency_per_m",
                self.frequency_per_m.to_string(),
                "must be finite and non-negative",
            ),
            (
                (0.0..=90.0).contains(&self.tilt_deg),
                "tilt_deg",
                self.tilt_deg.to_string(),
                "must lie in [0, 90]",
            ),
            (
                self.droop_per_m.is_finite() && self.droop_per_m >= 0.0,
                "droop_per_m",
                self.droop_per_m.to_string(),
                "must be finite and non-negative",
            ),
            (
                self.thickness_m.is_finite()
                    && self.thickness_m > 0.0
                    && (0.0..1.0).contains(&self.thickness_jitter),
                "thickness_m",
                format!("{} (jitter {})", self.thickness_m, self.thickness_jitter),
                "thickness must be finite and positive, its jitter in [0, 1)",
            ),
        ];
        match checks.into_iter().find(|c| !c.0) {
            None => Ok(()),
            Some((_, field, value, reason)) => Err(ParamsError { field, value, reason }),
        }
    }
}

/// Generates the groom described by `params` (see the module docs). Roots and
/// second vertices are pinned; every strand has a thickness. The result
/// passes [`Groom::validate`] with [`Groom::DEFAULT_MIN_SEGMENT`].
pub fn generate_groom(params: &GroomParams) -> Result<Groom, ParamsError> {
    params.check()?;
    let n = params.vertices_per_strand;
    let mut positions = Vec::with_capacity(params.strand_count * n);
    let mut offsets = Vec::with_capacity(params.strand_count + 1);
    let mut thickness = Vec::with_capacity(params.strand_count);
    offsets.push(0u32);
    let mut strand = Vec::with_capacity(n);
    for i in 0..params.strand_count {
        let mut rng = SplitMix64::for_stream(params.seed, i as u64);
        grow_strand(params, &mut rng, &mut strand)?;
        positions.extend_from_slice(&strand);
        // Fits: check() bounded strand_count * vertices_per_strand by 2^26.
        offsets.push(positions.len() as u32);
        thickness.push(params.thickness_m * (1.0 + params.thickness_jitter * rng.symmetric()));
    }
    let pinned = (0..positions.len()).map(|v| v % n < 2).collect();
    // The arrays fit together by construction; the error path is unreachable
    // in practice but stays typed rather than a panic.
    Groom::new(positions, offsets, pinned, Some(thickness)).map_err(|_| ParamsError {
        field: "strand_count",
        value: params.strand_count.to_string(),
        reason: "the generated arrays do not form a groom (a bug in the generator)",
    })
}

/// One strand of `params.vertices_per_strand` vertices into `out`.
fn grow_strand(params: &GroomParams, rng: &mut SplitMix64, out: &mut Vec<Vec3>) -> Result<(), ParamsError> {
    let scalp = params.scalp.ellipsoid();
    let n = params.vertices_per_strand;
    let u = sample_root_direction(&params.scalp, rng)?;
    let length = params.length_m * (1.0 + params.length_jitter * rng.symmetric());
    let h = length / (n - 1) as f32;
    let normal = scalp.normal(&u);
    let gravity = -Vec3::y();

    // Comb direction: down and away from the face, in the tangent plane.
    let face = normalize_or(Vec3::from(params.scalp.face_direction), Vec3::z());
    let comb = gravity - face * 0.5;
    let fallback = crate::Frame::from_tangent(normal, None).normal;
    let comb = normalize_or(comb - normal * normal.dot(&comb), fallback);
    let jitter = COMB_JITTER * rng.symmetric();
    let side = normal.cross(&comb);
    let comb = comb * jitter.cos() + side * jitter.sin();
    let tilt = params.tilt_deg.to_radians();

    out.clear();
    let root = scalp.surface_point(&u);
    out.push(root);
    out.push(root + normal * h);
    let mut d = normalize_or(normal * tilt.cos() + comb * tilt.sin(), normal);
    for _ in 2..n {
        let prev = out[out.len() - 1];
        let p = separate(
            &scalp,
            prev,
            scalp.push_outside(&(prev + d * h), SCALP_CLEARANCE),
            h,
        );
        out.push(p);
        d = normalize_or(p - prev, d);
        d = normalize_or(d + (gravity - d * gravity.dot(&d)) * (params.droop_per_m * h), d);
    }

    if params.style != HairStyle::Straight && params.amplitude_m > 0.0 && n > 2 {
        let frames = strand_frames(out, Some(comb));
        let phase = TAU * rng.next_f32();
        let fade_len = 0.1 * length;
        // Centreline arc length from the root; the fade starts at vertex 1.
        let mut s = h;
        let centre: Vec<Vec3> = out.clone();
        for k in 2..n {
            s += (centre[k] - centre[k - 1]).norm();
            let x = ((s - h) / fade_len).clamp(0.0, 1.0);
            let fade = x * x * (3.0 - 2.0 * x);
            let theta = TAU * params.frequency_per_m * s + phase;
            let f = &frames[k];
            let offset = match params.style {
                HairStyle::Wavy => f.normal * theta.sin(),
                HairStyle::Curly => f.normal * theta.cos() + f.binormal * theta.sin(),
                HairStyle::Straight => Vec3::zeros(),
            };
            let p = scalp.push_outside(
                &(centre[k] + offset * (params.amplitude_m * fade)),
                SCALP_CLEARANCE,
            );
            out[k] = separate(&scalp, out[k - 1], p, h);
        }
    }
    Ok(())
}

/// `p`, nudged outwards when a push onto the scalp brought it too close to
/// the previous vertex (two points pushed along the same ray would coincide).
fn separate(scalp: &Ellipsoid, prev: Vec3, p: Vec3, h: f32) -> Vec3 {
    if (p - prev).norm() >= 0.1 * h {
        return p;
    }
    let out = normalize_or((p - scalp.center).component_div(&scalp.radii), Vec3::y());
    p + out * (0.5 * h)
}

/// A unit-sphere direction, area-uniform over the scalp's hair region.
fn sample_root_direction(scalp: &ScalpParams, rng: &mut SplitMix64) -> Result<Vec3, ParamsError> {
    let y_min = scalp.min_latitude_deg.to_radians().sin();
    let face = normalize_or(Vec3::from(scalp.face_direction), Vec3::z());
    let cos_exclusion = scalp.face_exclusion_deg.to_radians().cos();
    for _ in 0..MAX_ROOT_ATTEMPTS {
        let y = y_min + (1.0 - y_min) * rng.next_f32();
        let phi = TAU * rng.next_f32();
        let r = (1.0 - y * y).max(0.0).sqrt();
        let u = Vec3::new(r * phi.cos(), y, r * phi.sin());
        if scalp.face_exclusion_deg == 0.0 || u.dot(&face) < cos_exclusion {
            return Ok(u);
        }
    }
    Err(ParamsError {
        field: "scalp.face_exclusion_deg",
        value: scalp.face_exclusion_deg.to_string(),
        reason: "the face exclusion leaves (almost) no scalp above min_latitude_deg to grow hair on",
    })
}

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, fast, and good enough to
/// place hair; fixed here so grooms never change with a dependency's version.
#[derive(Debug, Clone)]
struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

    /// An independent stream per `(seed, stream)`: the start state is a
    /// hash of both, so streams do not overlap in practice.
    fn for_stream(seed: u64, stream: u64) -> Self {
        Self {
            state: mix64(seed ^ mix64(stream.wrapping_add(Self::GAMMA))),
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(Self::GAMMA);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)` with 24 random bits.
    fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Uniform in `[-1, 1)`.
    fn symmetric(&mut self) -> f32 {
        2.0 * self.next_f32() - 1.0
    }
}

fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Angle in radians between unit-sphere direction `u` and the face direction.
#[cfg(test)]
fn angle_to_face(scalp: &ScalpParams, u: &Vec3) -> f32 {
    let face = normalize_or(Vec3::from(scalp.face_direction), Vec3::z());
    u.dot(&face).clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(style: HairStyle) -> GroomParams {
        GroomParams {
            strand_count: 150,
            vertices_per_strand: 16,
            style,
            ..GroomParams::default()
        }
    }

    fn bits(g: &Groom) -> Vec<u32> {
        g.positions()
            .iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()))
            .collect()
    }

    #[test]
    fn splitmix_matches_the_reference_sequence() {
        // Reference outputs of SplitMix64 from state 0 (Vigna's splitmix64.c).
        let mut r = SplitMix64 { state: 0 };
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(r.next_u64(), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn generation_is_deterministic_by_seed() {
        let p = small(HairStyle::Curly);
        let a = generate_groom(&p).unwrap();
        let b = generate_groom(&p).unwrap();
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(a.thickness(), b.thickness());
        let c = generate_groom(&GroomParams { seed: 2, ..p.clone() }).unwrap();
        assert_ne!(bits(&a), bits(&c));
        // Per-strand streams: a larger groom starts with the same strands.
        let big = generate_groom(&GroomParams {
            strand_count: 300,
            ..p
        })
        .unwrap();
        assert_eq!(big.positions()[..a.vertex_count()], a.positions()[..]);
    }

    #[test]
    fn every_style_validates_with_the_requested_counts() {
        for style in [HairStyle::Straight, HairStyle::Wavy, HairStyle::Curly] {
            for n in [2, 3, 16, 40] {
                let p = GroomParams {
                    vertices_per_strand: n,
                    ..small(style)
                };
                let g = generate_groom(&p).unwrap();
                g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
                assert_eq!(g.strand_count(), 150);
                assert_eq!(g.vertex_count(), 150 * n);
                assert!(g.strands().all(|s| s.len() == n));
                assert_eq!(g.pinned_count(), 150 * 2);
                assert!(
                    g.strands()
                        .all(|s| s.pinned[0] && s.pinned[1] && s.pinned[2..].iter().all(|p| !p))
                );
                let t = g.thickness().unwrap();
                assert!(t.iter().all(|&t| (0.8e-4..=1.2e-4).contains(&t)));
            }
        }
    }

    #[test]
    fn roots_lie_on_the_scalp_and_the_rest_outside() {
        for style in [HairStyle::Straight, HairStyle::Wavy, HairStyle::Curly] {
            let p = GroomParams {
                droop_per_m: 40.0,
                amplitude_m: 0.02,
                ..small(style)
            };
            let scalp = p.scalp.ellipsoid();
            let g = generate_groom(&p).unwrap();
            for s in g.strands() {
                let f0 = scalp.implicit(&s.positions[0]);
                assert!(
                    (f0 - 1.0).abs() < 1e-5,
                    "strand {} root at implicit {f0}",
                    s.index
                );
                for (k, q) in s.positions.iter().enumerate().skip(1) {
                    assert!(scalp.implicit(q) > 1.0, "strand {} vertex {k} inside", s.index);
                }
                // The pinned first segment leaves along the scalp normal.
                let d = (s.positions[1] - s.positions[0]).normalize();
                let u = (s.positions[0] - scalp.center).component_div(&scalp.radii);
                assert!((d - scalp.normal(&u)).norm() < 1e-4);
            }
        }
    }

    #[test]
    fn roots_stay_in_the_requested_region() {
        let p = small(HairStyle::Straight);
        let scalp = p.scalp.ellipsoid();
        let g = generate_groom(&p).unwrap();
        let y_min = p.scalp.min_latitude_deg.to_radians().sin();
        let mut ys = Vec::new();
        for s in g.strands() {
            let u = (s.positions[0] - scalp.center).component_div(&scalp.radii);
            assert!(u.y >= y_min - 1e-6);
            assert!(angle_to_face(&p.scalp, &u) >= p.scalp.face_exclusion_deg.to_radians() - 1e-5);
            ys.push(u.y);
        }
        // Area-uniform over the cap: some roots low, some high.
        assert!(ys.iter().any(|&y| y < 0.4) && ys.iter().any(|&y| y > 0.8));
    }

    #[test]
    fn hair_droops_below_its_roots() {
        let g = generate_groom(&small(HairStyle::Straight)).unwrap();
        let below = g
            .strands()
            .filter(|s| s.positions[s.len() - 1].y < s.positions[0].y)
            .count();
        assert!(
            below * 10 >= g.strand_count() * 9,
            "{below} of {}",
            g.strand_count()
        );
        // Straight strands keep their centreline length (segments are not
        // stretched; pushes off the scalp only shorten them).
        for s in g.strands() {
            assert!(s.length() <= 0.18 * 1.15 + 1e-4);
        }
    }

    #[test]
    fn curls_add_a_helix_of_the_given_radius() {
        let p = GroomParams {
            vertices_per_strand: 60,
            amplitude_m: 0.01,
            droop_per_m: 0.0,
            tilt_deg: 0.0,
            ..small(HairStyle::Curly)
        };
        let straight = generate_groom(&GroomParams {
            style: HairStyle::Straight,
            ..p.clone()
        })
        .unwrap();
        let curly = generate_groom(&p).unwrap();
        // Away from the scalp, the curly vertex sits amplitude_m from the centreline.
        let mut checked = 0;
        for (s, c) in straight.strands().zip(curly.strands()) {
            for k in 30..60 {
                let d = (c.positions[k] - s.positions[k]).norm();
                assert!(
                    (d - 0.01).abs() < 1e-4,
                    "strand {} vertex {k}: offset {d}",
                    s.index
                );
                checked += 1;
            }
        }
        assert!(checked > 0);
    }

    #[test]
    fn waves_stay_within_the_amplitude_and_reach_it() {
        let p = GroomParams {
            vertices_per_strand: 80,
            amplitude_m: 0.01,
            frequency_per_m: 15.0,
            droop_per_m: 0.0,
            tilt_deg: 0.0,
            ..small(HairStyle::Wavy)
        };
        let straight = generate_groom(&GroomParams {
            style: HairStyle::Straight,
            ..p.clone()
        })
        .unwrap();
        let wavy = generate_groom(&p).unwrap();
        let mut largest = 0.0f32;
        for (s, w) in straight.strands().zip(wavy.strands()) {
            assert_eq!(s.positions[..2], w.positions[..2], "pinned vertices moved");
            let axis = (s.positions[79] - s.positions[0]).normalize();
            for k in 2..80 {
                let d = w.positions[k] - s.positions[k];
                assert!(
                    d.norm() <= 0.01 + 1e-5,
                    "strand {} vertex {k}: {}",
                    s.index,
                    d.norm()
                );
                // Planar waves: the offset is across the (straight) centreline.
                assert!(d.dot(&axis).abs() < 1e-4);
                largest = largest.max(d.norm());
            }
        }
        assert!(largest > 0.0099, "largest offset {largest}");
    }

    #[test]
    fn an_off_centre_elongated_scalp_keeps_roots_on_it() {
        let p = GroomParams {
            scalp: ScalpParams {
                center_m: [0.3, 1.5, -0.2],
                radii_m: [0.05, 0.12, 0.08],
                min_latitude_deg: -30.0,
                face_direction: [1.0, 0.0, 0.0],
                face_exclusion_deg: 30.0,
            },
            amplitude_m: 0.015,
            ..small(HairStyle::Curly)
        };
        let scalp = p.scalp.ellipsoid();
        let g = generate_groom(&p).unwrap();
        g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
        for s in g.strands() {
            assert!((scalp.implicit(&s.positions[0]) - 1.0).abs() < 1e-5);
            assert!(s.positions[1..].iter().all(|q| scalp.implicit(q) > 1.0));
            let u = (s.positions[0] - scalp.center).component_div(&scalp.radii);
            assert!(u.x < 30f32.to_radians().cos() + 1e-5, "root in the face cone");
        }
    }

    #[test]
    fn bad_parameters_name_the_field() {
        let cases: [(GroomParams, &str); 7] = [
            (
                GroomParams {
                    vertices_per_strand: 1,
                    ..Default::default()
                },
                "vertices_per_strand",
            ),
            (
                GroomParams {
                    length_m: f32::NAN,
                    ..Default::default()
                },
                "length_m",
            ),
            (
                GroomParams {
                    tilt_deg: 120.0,
                    ..Default::default()
                },
                "tilt_deg",
            ),
            (
                GroomParams {
                    scalp: ScalpParams {
                        radii_m: [0.1, 0.0, 0.1],
                        ..Default::default()
                    },
                    ..Default::default()
                },
                "scalp.radii_m",
            ),
            (
                GroomParams {
                    strand_count: 10_000_000,
                    ..Default::default()
                },
                "strand_count",
            ),
            (
                GroomParams {
                    strand_count: usize::MAX,
                    ..Default::default()
                },
                "strand_count",
            ),
            (
                GroomParams {
                    scalp: ScalpParams {
                        min_latitude_deg: 60.0,
                        face_exclusion_deg: 179.0,
                        ..Default::default()
                    },
                    ..Default::default()
                },
                "scalp.face_exclusion_deg",
            ),
        ];
        for (p, field) in cases {
            let e = generate_groom(&p).unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().contains(field));
        }
        let empty = generate_groom(&GroomParams {
            strand_count: 0,
            ..Default::default()
        })
        .unwrap();
        assert!(empty.is_empty());
    }

    #[test]
    fn params_round_trip_through_toml_and_reject_unknown_fields() {
        let p = GroomParams {
            style: HairStyle::Wavy,
            seed: 99,
            ..Default::default()
        };
        let text = toml::to_string(&p).unwrap();
        let back: GroomParams = toml::from_str(&text).unwrap();
        assert_eq!(back, p);
        assert!(toml::from_str::<GroomParams>("strand_cont = 3").is_err());
        assert!(toml::from_str::<GroomParams>("[scalp]\nradius = 3").is_err());
        assert!(toml::from_str::<GroomParams>("style = \"frizzy\"").is_err());
        let partial: GroomParams = toml::from_str("length_m = 0.25").unwrap();
        assert_eq!(partial.length_m, 0.25);
        assert_eq!(partial.strand_count, GroomParams::default().strand_count);
    }

    #[test]
    fn push_outside_reaches_the_clearance() {
        let e = ScalpParams::default().ellipsoid();
        for p in [
            Vec3::new(0.01, 0.02, -0.03),
            Vec3::zeros(),
            Vec3::new(0.0, 0.1, 0.0),
        ] {
            let q = e.push_outside(&p, 0.01);
            assert!(e.implicit(&q) >= 1.0201 * (1.0 - 1e-6), "{q:?}");
        }
        let far = Vec3::new(1.0, 1.0, 1.0);
        assert_eq!(e.push_outside(&far, 0.01), far);
    }
}
