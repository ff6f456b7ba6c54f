//! The minimal procedural groom: strands grown from a sphere's upper
//! hemisphere, roots on a Fibonacci spiral, leaving the scalp along its
//! normal and turning down, optionally curled. Cheaper to describe than
//! [`super::GroomParams`] (no style, tilt or droop), for small scenes and
//! tests.

use serde::Deserialize;

use super::MAX_GENERATED_VERTICES;
use crate::{Groom, ParamsError, Vec3};

type DVec3 = nalgebra::Vector3<f64>;

fn f32v(p: DVec3) -> Vec3 {
    p.cast::<f32>()
}

/// Strands grown from a spherical scalp, the minimal procedural groom (a
/// scene's `[groom.procedural]`): [`sphere_groom`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereGroomParams {
    /// Number of strands.
    pub strands: usize,
    /// Vertices per strand (at least 2).
    #[serde(default = "default_vertices")]
    pub vertices: usize,
    /// Strand length, metres.
    #[serde(default = "default_length")]
    pub length_m: f64,
    /// Scalp sphere centre, metres.
    #[serde(default = "default_center")]
    pub center: [f64; 3],
    /// Scalp sphere radius, metres.
    #[serde(default = "default_radius")]
    pub radius_m: f64,
    /// Curl radius, metres (0 = straight strands).
    #[serde(default)]
    pub curl_radius_m: f64,
    /// Curl turns along the strand.
    #[serde(default)]
    pub curl_turns: f64,
    /// Seed of the root placement.
    #[serde(default)]
    pub seed: u64,
}

fn default_vertices() -> usize {
    16
}
fn default_length() -> f64 {
    0.25
}
fn default_center() -> [f64; 3] {
    [0.0, 1.5, 0.0]
}
fn default_radius() -> f64 {
    0.09
}

impl SphereGroomParams {
    /// Checks the values, naming the first one refused.
    pub fn check(&self) -> Result<(), ParamsError> {
        let finite = |v: f64| v.is_finite();
        let checks: [(bool, &'static str, String, &'static str); 8] = [
            (
                self.strands >= 1,
                "strands",
                self.strands.to_string(),
                "must be at least 1",
            ),
            (
                self.strands
                    .checked_mul(self.vertices.max(2))
                    .is_some_and(|v| v <= MAX_GENERATED_VERTICES),
                "strands",
                self.strands.to_string(),
                "strands * vertices must be at most 2^26 (67 M vertices)",
            ),
            (
                self.vertices >= 2,
                "vertices",
                self.vertices.to_string(),
                "must be at least 2",
            ),
            (
                finite(self.length_m) && self.length_m > 0.0,
                "length_m",
                self.length_m.to_string(),
                "must be finite and > 0",
            ),
            (
                finite(self.radius_m) && self.radius_m > 0.0,
                "radius_m",
                self.radius_m.to_string(),
                "must be finite and > 0",
            ),
            (
                finite(self.curl_radius_m) && self.curl_radius_m >= 0.0,
                "curl_radius_m",
                self.curl_radius_m.to_string(),
                "must be finite and >= 0",
            ),
            (
                finite(self.curl_turns) && self.curl_turns >= 0.0,
                "curl_turns",
                self.curl_turns.to_string(),
                "must be finite and >= 0",
            ),
            (
                self.center.iter().all(|c| c.is_finite()),
                "center",
                format!("{:?}", self.center),
                "must be finite",
            ),
        ];
        match checks.into_iter().find(|c| !c.0) {
            Some((_, field, value, reason)) => Err(ParamsError { field, value, reason }),
            None => Ok(()),
        }
    }
}

/// Strands grown along the outward normal of a spherical scalp (upper
/// hemisphere, roots on a Fibonacci spiral), optionally curled.
pub fn sphere_groom(spec: &SphereGroomParams) -> Result<Groom, ParamsError> {
    spec.check()?;
    let c = DVec3::from(spec.center);
    let n = spec.vertices.max(2);
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let strands: Vec<Vec<Vec3>> = (0..spec.strands)
        .map(|k| {
            // Upper hemisphere: y from 1 down to ~0.
            let y = 1.0 - (k as f64 + 0.5) / spec.strands as f64;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let a = golden * k as f64 + spec.seed as f64 * 0.618;
            let normal = DVec3::new(r * a.cos(), y, r * a.sin());
            let root = c + normal * spec.radius_m;
            // Grow out, then down: a strand leaves the scalp and falls.
            let side = normal
                .cross(&DVec3::y())
                .try_normalize(1e-9)
                .unwrap_or_else(DVec3::x);
            let binormal = normal.cross(&side);
            let seg = spec.length_m / (n - 1) as f64;
            let mut p = root;
            let mut out = Vec::with_capacity(n);
            out.push(f32v(p));
            for i in 1..n {
                let s = i as f64 / (n - 1) as f64;
                let dir = (normal * (1.0 - s) - DVec3::y() * s)
                    .try_normalize(1e-9)
                    .unwrap_or(normal);
                let curl = if spec.curl_radius_m > 0.0 && spec.curl_turns > 0.0 {
                    let ang = std::f64::consts::TAU * spec.curl_turns * s;
                    (side * ang.cos() + binormal * ang.sin())
                        * (spec.curl_radius_m * 2.0 * std::f64::consts::PI * spec.curl_turns / (n - 1) as f64)
                } else {
                    DVec3::zeros()
                };
                p += dir * seg + curl;
                out.push(f32v(p));
            }
            out
        })
        .collect();
    // Valid by construction: positive lengths, two or more vertices, and
    // (checked) fewer than 2^26 vertices.
    Groom::from_strands(strands).map_err(|_| ParamsError {
        field: "strands",
        value: spec.strands.to_string(),
        reason: "strands * vertices must be at most 2^26 (67 M vertices)",
    })
}
