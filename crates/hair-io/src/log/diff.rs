//! Comparing two frame logs: trajectories frame by frame and scene
//! parameters key by key.

use std::collections::BTreeMap;
use std::path::Path;

use super::{DamagedCheckpoint, Frame, FrameLogReader, Topology};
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

/// How far two logs may be apart and still match.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Largest vertex position deviation, in the groom's length unit.
    pub position: f64,
    /// Largest vertex velocity difference, length unit per second.
    pub velocity: f64,
}

impl Tolerance {
    /// Positions within `tol` and velocities within `tol` per second.
    pub fn both(tol: f64) -> Self {
        Self {
            position: tol,
            velocity: tol,
        }
    }
}

/// The checkpoints (exact simulation states) of two logs, compared at the
/// frames both hold.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CheckpointComparison {
    /// Frames whose checkpoints both logs hold.
    pub compared: u64,
    /// Of those, the frames whose checkpoint bytes differ.
    pub differing: Vec<u64>,
    /// Checkpoints of the first log that do not read back.
    pub damaged_a: Vec<DamagedCheckpoint>,
    /// Checkpoints of the second log that do not read back.
    pub damaged_b: Vec<DamagedCheckpoint>,
}

/// The difference between two logs.
#[derive(Debug, Clone, PartialEq)]
pub struct LogDiff {
    /// The position tolerance the comparison was made with.
    pub tol: f64,
    /// The velocity tolerance.
    pub tol_velocity: f64,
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
    /// First frame whose largest velocity difference exceeds
    /// `tol_velocity`: (frame, strand, vertex within the strand, difference).
    pub first_velocity_exceeding: Option<(u64, usize, usize, f64)>,
    /// Largest velocity difference over all frames compared.
    pub max_velocity: f64,
    /// The checkpoints of both logs.
    pub checkpoints: CheckpointComparison,
    /// Whether positions and velocities of every frame compared are
    /// bit-for-bit equal.
    pub identical: bool,
    /// Scene parameters that differ.
    pub scene: Vec<ParamDiff>,
}

impl LogDiff {
    /// The runs match: same topology and frames, no position or velocity
    /// deviation above its tolerance, and every checkpoint readable. Scene
    /// differences are reported, not judged; checkpoints that differ make
    /// the logs not [`LogDiff::identical`] but may still match.
    pub fn matches(&self) -> bool {
        self.same_topology
            && self.frames.0 == self.frames.1
            && self.first_exceeding.is_none()
            && self.first_velocity_exceeding.is_none()
            && self.checkpoints.damaged_a.is_empty()
            && self.checkpoints.damaged_b.is_empty()
    }
}

/// Compares the logs at `a` and `b` within `tol`. Reads both streams once,
/// one chunk at a time, then their checkpoints, one at a time.
pub fn diff_logs(a: impl AsRef<Path>, b: impl AsRef<Path>, tol: Tolerance) -> Result<LogDiff, IoError> {
    let mut ra = FrameLogReader::open(a)?;
    let mut rb = FrameLogReader::open(b)?;
    diff_readers(&mut ra, &mut rb, tol)
}

/// [`diff_logs`] on open readers.
pub fn diff_readers(
    a: &mut FrameLogReader,
    b: &mut FrameLogReader,
    tol: Tolerance,
) -> Result<LogDiff, IoError> {
    let scene = diff_scenes(
        a.summary().scene_toml.as_deref().unwrap_or(""),
        b.summary().scene_toml.as_deref().unwrap_or(""),
    );
    let topology: Topology = a.topology().clone();
    let same_topology = topology == *b.topology();
    let mut diff = LogDiff {
        tol: tol.position,
        tol_velocity: tol.velocity,
        frames: (a.frame_count(), b.frame_count()),
        same_topology,
        per_frame: Vec::new(),
        first_exceeding: None,
        max: 0.0,
        first_velocity_exceeding: None,
        max_velocity: 0.0,
        checkpoints: compare_checkpoints(a, b),
        identical: same_topology,
        scene,
    };
    let c = &diff.checkpoints;
    if !(c.differing.is_empty() && c.damaged_a.is_empty() && c.damaged_b.is_empty()) {
        diff.identical = false;
    }
    if !same_topology {
        return Ok(diff);
    }
    // Align on frame numbers: skip frames only one side holds at the start.
    let (fa, fb) = (
        a.summary().first_frame.unwrap_or(0),
        b.summary().first_frame.unwrap_or(0),
    );
    let start = fa.max(fb);
    // Each log is decoded on its own thread (two chunks in flight each),
    // the comparison runs here in frame order, so the result does not
    // depend on the scheduling.
    std::thread::scope(|scope| -> Result<(), IoError> {
        let ra = feed(scope, a, start - fa);
        let rb = feed(scope, b, start - fb);
        while let (Ok(x), Ok(y)) = (ra.recv(), rb.recv()) {
            let (x, y) = (x?, y?);
            compare_frame(&x, &y, &topology, &mut diff);
        }
        Ok(())
    })?;
    if diff.frames.0 != diff.frames.1 {
        diff.identical = false;
    }
    Ok(diff)
}

/// The frames of `reader` after the first `skip`, decoded on a thread of `scope`.
fn feed<'scope>(
    scope: &'scope std::thread::Scope<'scope, '_>,
    reader: &'scope mut FrameLogReader,
    skip: u64,
) -> std::sync::mpsc::Receiver<Result<Frame, IoError>> {
    let (tx, rx) = std::sync::mpsc::sync_channel(2);
    scope.spawn(move || {
        for f in reader.frames().skip(skip as usize) {
            if tx.send(f).is_err() {
                break;
            }
        }
    });
    rx
}

/// The distance between two vertex vectors, 0 when they are the same bits
/// (so an infinite or NaN state compares equal to itself).
fn distance(p: &hair_core::Vec3, q: &hair_core::Vec3) -> f64 {
    if p.iter().zip(q.iter()).all(|(a, b)| a.to_bits() == b.to_bits()) {
        return 0.0;
    }
    let d = (p.cast::<f64>() - q.cast::<f64>()).norm();
    // A NaN on one side only is as far as it gets.
    if d.is_nan() { f64::INFINITY } else { d }
}

/// Largest distance between corresponding vectors, and its index.
fn largest(xs: &[hair_core::Vec3], ys: &[hair_core::Vec3]) -> (f64, usize, f64, f64) {
    let (mut max, mut argmax, mut sum, mut sum2) = (0.0f64, 0usize, 0.0f64, 0.0f64);
    for (i, (p, q)) in xs.iter().zip(ys).enumerate() {
        let d = distance(p, q);
        if d > max {
            max = d;
            argmax = i;
        }
        sum += d;
        sum2 += d * d;
    }
    (max, argmax, sum, sum2)
}

/// Adds the deviation of frame `x` from `y` to `diff`.
fn compare_frame(x: &Frame, y: &Frame, topology: &Topology, diff: &mut LogDiff) {
    let (max, argmax, sum, sum2) = largest(&x.positions, &y.positions);
    let (max_v, argmax_v, _, _) = largest(&x.velocities, &y.velocities);
    diff.identical &= max == 0.0 && max_v == 0.0;
    let n = x.positions.len().max(1) as f64;
    let at = |i: usize| {
        let strand = topology.strand_of(i);
        (
            strand,
            i - topology.strand_offsets.get(strand).map_or(0, |&o| o as usize),
        )
    };
    let (strand, vertex) = at(argmax);
    if max > diff.tol && diff.first_exceeding.is_none() {
        diff.first_exceeding = Some((x.frame, strand, vertex, max));
    }
    if max_v > diff.tol_velocity && diff.first_velocity_exceeding.is_none() {
        let (s, v) = at(argmax_v);
        diff.first_velocity_exceeding = Some((x.frame, s, v, max_v));
    }
    diff.max = diff.max.max(max);
    diff.max_velocity = diff.max_velocity.max(max_v);
    diff.per_frame.push(FrameDeviation {
        frame: x.frame,
        max,
        mean: sum / n,
        rms: (sum2 / n).sqrt(),
        max_velocity: max_v,
        max_at: (strand, vertex),
    });
}

/// The checkpoints of both logs, each read once and reduced to a digest of
/// its bytes (one checkpoint in memory at a time), compared by frame.
fn compare_checkpoints(a: &mut FrameLogReader, b: &mut FrameLogReader) -> CheckpointComparison {
    let digests = |r: &mut FrameLogReader| {
        let mut out = BTreeMap::new();
        let damaged = r.for_each_checkpoint(|frame, bytes| {
            out.insert(frame, (bytes.len(), crc32fast::hash(bytes)));
        });
        (out, damaged)
    };
    let (da, damaged_a) = digests(a);
    let (db, damaged_b) = digests(b);
    let mut c = CheckpointComparison {
        damaged_a,
        damaged_b,
        ..CheckpointComparison::default()
    };
    for (frame, digest) in &da {
        if let Some(other) = db.get(frame) {
            c.compared += 1;
            if other != digest {
                c.differing.push(*frame);
            }
        }
    }
    c
}

/// Differences between two scene files, key by key: dotted keys of the
/// TOML tables, and arrays of tables (such as `[[effects]]`) element by
/// element, each named by its `kind` when it has one (`effects[kind=wind].
/// velocity_m_s`; a repeated kind is numbered `kind=wind#2`) and by its
/// index otherwise (`colliders[0].radius_m`). An element on one side only
/// is one difference with the whole table as its value. Other arrays are
/// compared whole. A side that is not valid TOML is compared as one text
/// under the key `<scene text>`.
pub fn diff_scenes(a: &str, b: &str) -> Vec<ParamDiff> {
    match (flatten_toml(a), flatten_toml(b)) {
        (Some((ka, ea)), Some((kb, eb))) => {
            // Elements of arrays of tables present on one side only.
            let lone: Vec<(&String, Option<&String>, Option<&String>)> = ea
                .keys()
                .chain(eb.keys())
                .collect::<std::collections::BTreeSet<_>>()
                .into_iter()
                .filter(|k| ea.contains_key(*k) != eb.contains_key(*k))
                .map(|k| (k, ea.get(k), eb.get(k)))
                .collect();
            let under_lone = |key: &str| {
                lone.iter()
                    .any(|(e, _, _)| key.strip_prefix(e.as_str()).is_some_and(|r| r.starts_with('.')))
            };
            let keys: std::collections::BTreeSet<&String> = ka.keys().chain(kb.keys()).collect();
            let mut out: Vec<ParamDiff> = keys
                .into_iter()
                .filter(|k| ka.get(*k) != kb.get(*k) && !under_lone(k))
                .map(|k| ParamDiff {
                    key: k.clone(),
                    a: ka.get(k).cloned(),
                    b: kb.get(k).cloned(),
                })
                .collect();
            out.extend(lone.into_iter().map(|(k, a, b)| ParamDiff {
                key: k.clone(),
                a: a.cloned(),
                b: b.cloned(),
            }));
            out.sort_by(|x, y| x.key.cmp(&y.key));
            out
        }
        _ if a == b => Vec::new(),
        _ => vec![ParamDiff {
            key: "<scene text>".into(),
            a: Some(a.into()),
            b: Some(b.into()),
        }],
    }
}

/// Leaf values by dotted key, and the elements of arrays of tables (by
/// their key, e.g. `effects[kind=wind]`) as inline TOML.
type Flat = (BTreeMap<String, String>, BTreeMap<String, String>);

fn flatten_toml(text: &str) -> Option<Flat> {
    fn walk(prefix: &str, table: &toml::Table, out: &mut Flat) {
        for (k, v) in table {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(t) => walk(&key, t, out),
                toml::Value::Array(items) if !items.is_empty() && items.iter().all(|x| x.is_table()) => {
                    let mut seen: BTreeMap<&str, usize> = BTreeMap::new();
                    for (i, item) in items.iter().enumerate() {
                        let Some(t) = item.as_table() else { continue };
                        let label = match t.get("kind").and_then(|k| k.as_str()) {
                            Some(kind) => {
                                let n = seen.entry(kind).or_default();
                                *n += 1;
                                if *n == 1 {
                                    format!("kind={kind}")
                                } else {
                                    format!("kind={kind}#{n}")
                                }
                            }
                            None => i.to_string(),
                        };
                        let element = format!("{key}[{label}]");
                        out.1.insert(element.clone(), item.to_string());
                        walk(&element, t, out);
                    }
                }
                v => {
                    out.0.insert(key, v.to_string());
                }
            }
        }
    }
    let table: toml::Table = text.parse().ok()?;
    let mut out = (BTreeMap::new(), BTreeMap::new());
    walk("", &table, &mut out);
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::diff_scenes;

    fn keys(a: &str, b: &str) -> Vec<(String, Option<String>, Option<String>)> {
        diff_scenes(a, b).into_iter().map(|d| (d.key, d.a, d.b)).collect()
    }

    #[test]
    fn effects_are_compared_per_effect_and_parameter() {
        let a = "frames = 3\n[[effects]]\nkind = \"gravity\"\n[[effects]]\nkind = \"wind\"\nspeed_m_s = 3\n";
        let b = "frames = 3\n[[effects]]\nkind = \"gravity\"\n[[effects]]\nkind = \"wind\"\nspeed_m_s = 5\n";
        assert_eq!(
            keys(a, b),
            vec![(
                "effects[kind=wind].speed_m_s".to_string(),
                Some("3".into()),
                Some("5".into())
            )]
        );
        assert!(diff_scenes(a, a).is_empty());
        // Reordering effects of distinct kinds is no difference.
        let c = "frames = 3\n[[effects]]\nkind = \"wind\"\nspeed_m_s = 3\n[[effects]]\nkind = \"gravity\"\n";
        assert!(diff_scenes(a, c).is_empty(), "{:?}", diff_scenes(a, c));
        // An effect on one side only is one difference holding the whole table.
        let d = format!("{a}[[effects]]\nkind = \"drag\"\ncoefficient = 0.5\n");
        let k = keys(a, &d);
        assert_eq!(k.len(), 1, "{k:?}");
        assert_eq!(k[0].0, "effects[kind=drag]");
        assert_eq!(k[0].1, None);
        assert!(
            k[0].2.as_deref().is_some_and(|t| t.contains("coefficient")),
            "{k:?}"
        );
        // A repeated kind is numbered; a table without `kind` by index.
        let e = format!("{a}[[effects]]\nkind = \"wind\"\nspeed_m_s = 1\n[[colliders]]\nradius_m = 1\n");
        let f = format!("{a}[[effects]]\nkind = \"wind\"\nspeed_m_s = 2\n[[colliders]]\nradius_m = 2\n");
        let k: Vec<String> = keys(&e, &f).into_iter().map(|d| d.0).collect();
        assert_eq!(k, vec!["colliders[0].radius_m", "effects[kind=wind#2].speed_m_s"]);
        // Plain arrays stay whole, not-TOML is one text.
        let k = keys("v = [1, 2]\n", "v = [1, 3]\n");
        assert_eq!(k[0].0, "v");
        assert_eq!(keys("v = [", "v = [1").len(), 1);
    }
}
