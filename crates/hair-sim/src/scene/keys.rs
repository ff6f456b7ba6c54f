//! Scene keys and their checks: where a value sits in the scene file
//! (`effects[2].rate_per_s`), the checks every section and effect runs on
//! its values, and the line and column of a key in the text, so that every
//! refused value is reported as `scene.toml:LINE:COL: KEY: REASON`.

use std::fmt;

/// Largest coordinate a scene may place anything at, and a vertex may reach,
/// metres: beyond it `f32` output loses centimetres, and a teleport to
/// `1e308` would log infinite positions.
pub const MAX_COORDINATE_M: f64 = 1.0e6;

/// One step of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(&'static str),
    Index(usize),
}

/// Where a value sits in the scene, as a path from the top table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KeyPath(Vec<Seg>);

/// A value the scene check refused: where it is and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    /// The key of the value.
    pub at: KeyPath,
    /// What is wrong with it.
    pub reason: String,
}

impl KeyPath {
    /// The top table.
    pub fn root() -> Self {
        Self::default()
    }

    /// The path of `key` in this table.
    pub fn key(&self, key: &'static str) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Key(key));
        p
    }

    /// The path of element `index` of this array.
    pub fn index(&self, index: usize) -> Self {
        let mut p = self.clone();
        p.0.push(Seg::Index(index));
        p
    }

    /// Refuses this value itself with `reason`.
    pub fn refuse(&self, reason: impl Into<String>) -> Invalid {
        Invalid {
            at: self.clone(),
            reason: reason.into(),
        }
    }

    /// `Ok` when `ok`, else `key` of this table refused with `reason`.
    pub fn ensure(
        &self,
        ok: bool,
        key: &'static str,
        reason: impl FnOnce() -> String,
    ) -> Result<(), Invalid> {
        if ok {
            Ok(())
        } else {
            Err(self.key(key).refuse(reason()))
        }
    }

    /// `key` must be finite and positive.
    pub fn positive(&self, key: &'static str, v: f64) -> Result<(), Invalid> {
        self.ensure(v.is_finite() && v > 0.0, key, || {
            format!("must be finite and > 0, got {v}")
        })
    }

    /// `key` must be finite and not negative.
    pub fn non_negative(&self, key: &'static str, v: f64) -> Result<(), Invalid> {
        self.ensure(v.is_finite() && v >= 0.0, key, || {
            format!("must be finite and >= 0, got {v}")
        })
    }

    /// Every component of `key` must be finite.
    pub fn finite(&self, key: &'static str, v: &[f64]) -> Result<(), Invalid> {
        self.ensure(v.iter().all(|c| c.is_finite()), key, || {
            format!("must be finite, got {v:?}")
        })
    }

    /// `key` must be a position or offset: finite, every coordinate within
    /// [`MAX_COORDINATE_M`].
    pub fn coordinates(&self, key: &'static str, v: &[f64]) -> Result<(), Invalid> {
        self.ensure(
            v.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE_M),
            key,
            || format!("must be finite and within {MAX_COORDINATE_M:e} m of the origin, got {v:?}"),
        )
    }

    /// `key` must be a count in `lo..=hi`.
    pub fn count(&self, key: &'static str, v: u64, lo: u64, hi: u64) -> Result<(), Invalid> {
        self.ensure((lo..=hi).contains(&v), key, || {
            format!("must be in {lo}..={hi}, got {v}")
        })
    }

    /// `key` must be a finite value in `lo..=hi`, `unit` naming its unit in the message.
    pub fn within(&self, key: &'static str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), Invalid> {
        self.ensure(v.is_finite() && (lo..=hi).contains(&v), key, || {
            format!("must be in {lo}..={hi}{unit}, got {v}")
        })
    }

    /// `key` must be a non-zero quaternion `[w, x, y, z]` (it is normalised on load).
    pub fn quaternion(&self, key: &'static str, q: &[f64; 4]) -> Result<(), Invalid> {
        let n = q.iter().map(|c| c * c).sum::<f64>().sqrt();
        self.ensure(q.iter().all(|c| c.is_finite()) && n > 1e-9, key, || {
            format!("must be a non-zero quaternion [w, x, y, z], got {q:?}")
        })
    }

    /// `key` must name a non-blank path.
    pub fn path(&self, key: &'static str, p: &str) -> Result<(), Invalid> {
        self.ensure(!p.trim().is_empty(), key, || "is empty".into())
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, seg) in self.0.iter().enumerate() {
            match seg {
                Seg::Key(k) if i == 0 => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// 1-based line and column of byte `offset` of `text`.
pub(crate) fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(before.len(), |p| before.len() - p - 1) + 1;
    (line, column)
}

/// The first line at or after byte `from` that defines the key named in
/// backquotes in `message` (or holds it as a quoted value, such as an
/// effect's `kind`). Inside the tables of an array (effects, colliders,
/// events) toml's error span covers the whole table; this narrows it to the
/// named key's line.
pub(crate) fn locate_quoted_key(text: &str, from: usize, message: &str) -> Option<(usize, usize)> {
    let key = message.split('`').nth(1).filter(|k| !k.is_empty())?;
    let first_line = line_column(text, from).0;
    for (i, line) in text.lines().enumerate().skip(first_line.saturating_sub(1)) {
        let t = line.trim_start();
        let defines = t
            .strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='));
        if defines || t.contains(&format!("\"{key}\"")) {
            return Some((i + 1, line.len() - t.len() + 1));
        }
    }
    None
}

/// Line and column of the value at `path` (of the deepest part of it that
/// the text holds: a default value is reported at its table).
pub(crate) fn locate(text: &str, path: &KeyPath) -> Option<(usize, usize)> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let root = toml::de::DeValue::Table(doc.into_inner());
    let mut cur = &root;
    let mut span = None;
    for seg in &path.0 {
        let next = match seg {
            Seg::Key(k) => cur.get(*k),
            Seg::Index(i) => cur.get(*i),
        };
        match next {
            Some(v) => {
                span = Some(v.span());
                cur = v.get_ref();
            }
            None => break,
        }
    }
    span.map(|s| line_column(text, s.start))
}

/// Reads a 3-vector written `[x, y, z]`.
pub(crate) mod vector3 {
    use serde::{Deserialize, Deserializer};

    use crate::transform::V3;

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<V3, D::Error> {
        <[f64; 3]>::deserialize(d).map(V3::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_paths_print_as_in_the_scene_file() {
        let p = KeyPath::root().key("effects").index(2).key("rate_per_s");
        assert_eq!(p.to_string(), "effects[2].rate_per_s");
        assert_eq!(KeyPath::root().key("frames").to_string(), "frames");
    }

    #[test]
    fn checks_name_the_key_and_the_value() {
        let at = KeyPath::root().key("solver");
        let e = at.positive("dt_s", -1.0).unwrap_err();
        assert_eq!(e.at.to_string(), "solver.dt_s");
        assert!(
            e.reason.contains("> 0") && e.reason.contains("-1"),
            "{}",
            e.reason
        );
        assert!(at.non_negative("x", f64::NAN).is_err());
        assert!(at.within("c", 2.0, 1e-4, 1.0, " m").is_err());
        assert!(at.quaternion("q", &[0.0; 4]).is_err());
        assert!(at.path("p", "  ").is_err());
    }
}
