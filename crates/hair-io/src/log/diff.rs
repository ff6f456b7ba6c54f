//! Comparing two frame logs: trajectories frame by frame and scene
//! parameters key by key.

use std::collections::BTreeMap;
use std::path::Path;

use super::{FrameLogReader, Topology};
use crate::IoError;

/// Position deviation between the two logs at one frame. Deviations are
/// Euclidean distances `|p_a - p_b|` per vertex, computed in f64.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameDeviation {
    /// Frame number.
    pub frame: u64,
    /// Largest vertex deviation.
    pub max: f64,
    /// Mean vertex deviation.
    pub mean: f64,
    /// Root mean square vertex deviation.
    pub rms: f64,
    /// Largest velocity difference `|v_a - v_b|`.
    pub max_velocity: f64,
    /// Strand and vertex (index within the strand) of the largest deviation.
    pub max_at: (usize, usize),
}

/// A scene parameter that differs (dotted TOML key; `None` when absent on
/// that side). Values are printed as TOML.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamDiff {
    /// Dotted key, e.g. `solver.dt`.
    pub key: String,
    /// Value in the first log's scene.
    pub a: Option<String>,
    /// Value in the second log's scene.
    pub b: Option<String>,
}

/// The difference between two logs.
#[derive(Debug, Clone, PartialEq)]
pub struct LogDiff {
    /// The tolerance the comparison was made with.
    pub tol: f64,
    /// Frame counts of the two logs.
    pub frames: (u64, u64),
    /// Whether the grooms have the same topology (otherwise no frame is compared).
    pub same_topology: bool,
    /// Per-frame deviations for the frames both logs hold, in order.
    pub per_frame: Vec<FrameDeviation>,
    /// First frame whose largest deviation exceeds `tol`: (frame, strand,
    /// vertex within the strand, deviation).
    pub first_exceeding: Option<(u64, usize, usize, f64)>,
    /// Largest deviation over all frames compared.
    pub max: f64,
    /// Whether positions and velocities of every frame compared are
    /// bit-for-bit equal.
    pub identical: bool,
    /// Scene parameters that differ.
    pub scene: Vec<ParamDiff>,
}

impl LogDiff {
    /// The runs match: same topology and frames, and no position deviation
    /// above the tolerance. Scene differences are reported, not judged.
    pub fn matches(&self) -> bool {
        self.same_topology && self.frames.0 == self.frames.1 && self.first_exceeding.is_none()
    }
}

/// Compares the logs at `a` and `b` with tolerance `tol` (length units of
/// the groom). Reads both streams once, one chunk at a time.
pub fn diff_logs(a: impl AsRef<Path>, b: impl AsRef<Path>, tol: f64) -> Result<LogDiff, IoError> {
    let mut ra = FrameLogReader::open(a)?;
    let mut rb = FrameLogReader::open(b)?;
    diff_readers(&mut ra, &mut rb, tol)
}

/// [`diff_logs`] on open readers.
pub fn diff_readers(a: &mut FrameLogReader, b: &mut FrameLogReader, tol: f64) -> Result<LogDiff, IoError> {
    let scene = diff_scenes(
        a.summary().scene_toml.as_deref().unwrap_or(""),
        b.summary().scene_toml.as_deref().unwrap_or(""),
    );
    let topology: Topology = a.topology().clone();
    let same_topology = topology == *b.topology();
    let mut diff = LogDiff {
        tol,
        frames: (a.frame_count(), b.frame_count()),
        same_topology,
        per_frame: Vec::new(),
        first_exceeding: None,
        max: 0.0,
        identical: same_topology,
        scene,
    };
    if !same_topology {
        return Ok(diff);
    }
    // Align on frame numbers: skip frames only one side holds at the start.
    let (fa, fb) = (
        a.summary().first_frame.unwrap_or(0),
        b.summary().first_frame.unwrap_or(0),
    );
    let start = fa.max(fb);
    let mut ia = a.frames().skip((start - fa) as usize);
    let mut ib = b.frames().skip((start - fb) as usize);
    while let (Some(x), Some(y)) = (ia.next(), ib.next()) {
        let (x, y) = (x?, y?);
        let (mut max, mut sum, mut sum2, mut max_v, mut argmax) = (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
        for (i, (p, q)) in x.positions.iter().zip(&y.positions).enumerate() {
            let d = (p.cast::<f64>() - q.cast::<f64>()).norm();
            if d > max || d.is_nan() {
                max = if d.is_nan() { f64::INFINITY } else { d };
                argmax = i;
            }
            sum += d;
            sum2 += d * d;
        }
        for (p, q) in x.velocities.iter().zip(&y.velocities) {
            max_v = max_v.max((p.cast::<f64>() - q.cast::<f64>()).norm());
        }
        let bits = |v: &[hair_core::Vec3]| {
            v.iter()
                .flat_map(|p| p.iter().map(|c| c.to_bits()))
                .collect::<Vec<_>>()
        };
        if diff.identical
            && (bits(&x.positions) != bits(&y.positions) || bits(&x.velocities) != bits(&y.velocities))
        {
            diff.identical = false;
        }
        let n = x.positions.len().max(1) as f64;
        let strand = topology.strand_of(argmax);
        let vertex = argmax - topology.strand_offsets.get(strand).map_or(0, |&o| o as usize);
        if max > tol && diff.first_exceeding.is_none() {
            diff.first_exceeding = Some((x.frame, strand, vertex, max));
        }
        diff.max = diff.max.max(max);
        diff.per_frame.push(FrameDeviation {
            frame: x.frame,
            max,
            mean: sum / n,
            rms: (sum2 / n).sqrt(),
            max_velocity: max_v,
            max_at: (strand, vertex),
        });
    }
    if diff.frames.0 != diff.frames.1 {
        diff.identical = false;
    }
    Ok(diff)
}

/// Differences between two scene files, key by key (dotted keys of the
/// TOML tables; arrays compared whole). A side that is not valid TOML is
/// compared as one text under the key `<scene text>`.
pub fn diff_scenes(a: &str, b: &str) -> Vec<ParamDiff> {
    match (flatten_toml(a), flatten_toml(b)) {
        (Some(ka), Some(kb)) => {
            let keys: std::collections::BTreeSet<&String> = ka.keys().chain(kb.keys()).collect();
            keys.into_iter()
                .filter(|k| ka.get(*k) != kb.get(*k))
                .map(|k| ParamDiff {
                    key: k.clone(),
                    a: ka.get(k).cloned(),
                    b: kb.get(k).cloned(),
                })
                .collect()
        }
        _ if a == b => Vec::new(),
        _ => vec![ParamDiff {
            key: "<scene text>".into(),
            a: Some(a.into()),
            b: Some(b.into()),
        }],
    }
}

fn flatten_toml(text: &str) -> Option<BTreeMap<String, String>> {
    fn walk(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, String>) {
        for (k, v) in table {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(t) => walk(&key, t, out),
                v => {
                    out.insert(key, v.to_string());
                }
            }
        }
    }
    let table: toml::Table = text.parse().ok()?;
    let mut out = BTreeMap::new();
    walk("", &table, &mut out);
    Some(out)
}
