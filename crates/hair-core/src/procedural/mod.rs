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
//!    The root and the second vertex are **pinned**: a keyhair's root and
//!    first segment are kinematic, carried by the head's rigid motion
//!    (paper section 5, dynamics).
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
//!
//! This module grows the strands; the scalp's shape is [`Ellipsoid`]
//! (`ellipsoid.rs`), the parameters and their checks are [`GroomParams`]
//! (`params.rs`), and the random streams are in `rng.rs`.

mod ellipsoid;
mod params;
mod rng;
mod sphere;

use std::f32::consts::TAU;

use crate::bspline::normalize_or;
use crate::frames::strand_frames;
use crate::{Groom, ParamsError, Vec3};

pub use ellipsoid::Ellipsoid;
pub use params::{GroomParams, HairStyle, ScalpParams};
use rng::SplitMix64;
pub use sphere::{SphereGroomParams, sphere_groom};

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

    /// Angle in radians between unit-sphere direction `u` and the face direction.
    fn angle_to_face(scalp: &ScalpParams, u: &Vec3) -> f32 {
        let face = normalize_or(Vec3::from(scalp.face_direction), Vec3::z());
        u.dot(&face).clamp(-1.0, 1.0).acos()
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

    /// The groom of `p` and the same groom straight: its centrelines.
    fn styled_and_straight(p: &GroomParams) -> (Groom, Groom) {
        let straight = GroomParams {
            style: HairStyle::Straight,
            ..p.clone()
        };
        (generate_groom(p).unwrap(), generate_groom(&straight).unwrap())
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
        let (curly, straight) = styled_and_straight(&p);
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
        let (wavy, straight) = styled_and_straight(&p);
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
}
