//! What a procedural groom is made of: the scalp region, the style and
//! the per-strand parameters, as TOML-deserialisable structs with their
//! range checks.

use serde::{Deserialize, Serialize};

use super::MAX_GENERATED_VERTICES;
use crate::{Ellipsoid, ParamsError, Vec3};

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

/// Parameters of [`generate_groom`](super::generate_groom). `Default` is a sensible head: a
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate_groom;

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
}
