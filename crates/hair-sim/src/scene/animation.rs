//! Scene keys of a deforming character: how a mesh collider's vertices
//! move (`[colliders.animation]`) and which mesh the roots ride on
//! (`[scalp]`).
//!
//! A mesh collider without `animation` is a rigid body moved by the head
//! keyframes; with one, it deforms, its positions read from the files the
//! animation names and interpolated linearly in time between them. The
//! animation is a tagged table so that other sources (a USD mesh's
//! time-sampled points) slot in as further kinds beside `obj_sequence`.

use serde::Deserialize;

use super::{Invalid, KeyPath};

/// Most frames a mesh sequence may have.
pub const MAX_MESH_FRAMES: u64 = 100_000;

/// How the vertices of a mesh move over time.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum MeshAnimationSpec {
    /// One OBJ file per frame, same topology in every file. The collider's
    /// `path` holds the frame number as a C-style field (`bust.%04d.obj`,
    /// `bust.%d.obj`); frame `f` is at time `start_time_s + (f -
    /// first_frame) / frame_rate`.
    ObjSequence {
        /// First frame number.
        first_frame: u64,
        /// Last frame number (inclusive).
        last_frame: u64,
        /// Mesh frames per second (24).
        #[serde(default = "default_frame_rate")]
        frame_rate: f64,
        /// Time of the first frame, seconds (0).
        #[serde(default)]
        start_time_s: f64,
    },
}

fn default_frame_rate() -> f64 {
    24.0
}

impl MeshAnimationSpec {
    /// The frame numbers and their times, seconds.
    pub fn frames(&self) -> Vec<(u64, f64)> {
        match self {
            Self::ObjSequence {
                first_frame,
                last_frame,
                frame_rate,
                start_time_s,
            } => (*first_frame..=*last_frame)
                .map(|f| (f, start_time_s + (f - first_frame) as f64 / frame_rate))
                .collect(),
        }
    }

    pub(crate) fn check(&self, at: &KeyPath, path: &str) -> Result<(), Invalid> {
        match self {
            Self::ObjSequence {
                first_frame,
                last_frame,
                frame_rate,
                start_time_s,
            } => {
                at.ensure(last_frame >= first_frame, "last_frame", || {
                    format!("must not be before first_frame ({last_frame} < {first_frame})")
                })?;
                at.count("last_frame", last_frame - first_frame + 1, 1, MAX_MESH_FRAMES)
                    .map_err(|_| {
                        at.key("last_frame")
                            .refuse(format!("a sequence has at most {MAX_MESH_FRAMES} frames"))
                    })?;
                at.positive("frame_rate", *frame_rate)?;
                at.finite("start_time_s", &[*start_time_s])?;
                at.ensure(frame_field(path).is_some(), "kind", || {
                    format!("an obj_sequence needs a frame field such as `%04d` in its path, got {path:?}")
                })
            }
        }
    }
}

/// The byte range and zero-padded width of the `%d` / `%0Nd` field of a path.
fn frame_field(pattern: &str) -> Option<(usize, usize, usize)> {
    let start = pattern.find('%')?;
    let rest = &pattern[start + 1..];
    let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
    if rest.as_bytes().get(digits) != Some(&b'd') {
        return None;
    }
    let width = if digits == 0 {
        0
    } else {
        rest[..digits].parse().ok()?
    };
    Some((start, start + 1 + digits + 1, width))
}

/// The path of frame `frame` of a sequence pattern (`bust.%04d.obj`, 7 ->
/// `bust.0007.obj`); the pattern itself when it has no frame field.
pub fn frame_path(pattern: &str, frame: u64) -> String {
    match frame_field(pattern) {
        Some((a, b, width)) => format!("{}{frame:0width$}{}", &pattern[..a], &pattern[b..]),
        None => pattern.to_string(),
    }
}

/// The mesh the strands' roots are bound to (`[scalp]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScalpSpec {
    /// Index of a deforming mesh collider to use as the scalp.
    pub collider: Option<usize>,
    /// A separate scalp mesh, relative to the scene file.
    pub path: Option<String>,
    /// How the separate scalp moves (none: it holds still).
    pub animation: Option<MeshAnimationSpec>,
    /// Farthest a root may be from the scalp at load, metres (5e-3).
    #[serde(default = "default_tolerance")]
    pub tolerance_m: f64,
}

fn default_tolerance() -> f64 {
    5e-3
}

impl ScalpSpec {
    pub(crate) fn check(&self, at: &KeyPath, deforming_colliders: &[usize]) -> Result<(), Invalid> {
        at.positive("tolerance_m", self.tolerance_m)?;
        match (&self.collider, &self.path) {
            (Some(c), None) => {
                at.ensure(self.animation.is_none(), "animation", || {
                    "a collider scalp moves as its collider: give the animation there".into()
                })?;
                at.ensure(deforming_colliders.contains(c), "collider", || {
                    format!(
                        "must be the index of a mesh collider with an `animation` (deforming colliders: {deforming_colliders:?}), got {c}"
                    )
                })
            }
            (None, Some(p)) => {
                at.path("path", p)?;
                match &self.animation {
                    Some(a) => a.check(&at.key("animation"), p),
                    None => Ok(()),
                }
            }
            _ => Err(at.refuse("give exactly one of `collider = INDEX` or `path = MESH`")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_paths_fill_the_field() {
        assert_eq!(frame_path("bust.%04d.obj", 7), "bust.0007.obj");
        assert_eq!(frame_path("a/b_%d.obj", 12), "a/b_12.obj");
        assert_eq!(frame_path("head.obj", 3), "head.obj");
        assert!(frame_field("x%q.obj").is_none());
        let a = MeshAnimationSpec::ObjSequence {
            first_frame: 10,
            last_frame: 12,
            frame_rate: 4.0,
            start_time_s: 1.0,
        };
        assert_eq!(a.frames(), vec![(10, 1.0), (11, 1.25), (12, 1.5)]);
        let at = KeyPath::root().key("colliders").index(0).key("animation");
        assert!(a.check(&at, "bust.obj").is_err());
        assert!(a.check(&at, "bust.%03d.obj").is_ok());
    }
}
