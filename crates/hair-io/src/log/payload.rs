//! Encoding and decoding of the topology and state messages (layouts in the
//! module docs).

use hair_core::{Groom, GroomError, Vec3};

use super::viz::HeadPose;

/// The parts of a groom that do not change during a run: strand offsets,
/// pinned flags and thicknesses.
#[derive(Debug, Clone, PartialEq)]
pub struct Topology {
    /// `strands + 1` offsets into the vertex arrays.
    pub strand_offsets: Vec<u32>,
    /// Per-vertex pinned flags.
    pub pinned: Vec<bool>,
    /// Per-strand thickness, when the groom has one.
    pub thickness: Option<Vec<f32>>,
}

impl Topology {
    /// The topology of `groom`.
    pub fn of(groom: &Groom) -> Self {
        Self {
            strand_offsets: groom.strand_offsets().to_vec(),
            pinned: groom.pinned().to_vec(),
            thickness: groom.thickness().map(<[f32]>::to_vec),
        }
    }

    /// Number of strands.
    pub fn strand_count(&self) -> usize {
        self.strand_offsets.len().saturating_sub(1)
    }

    /// Number of vertices.
    pub fn vertex_count(&self) -> usize {
        self.pinned.len()
    }

    /// The strand holding vertex `v` (vertex index over the whole groom).
    pub fn strand_of(&self, v: usize) -> usize {
        self.strand_offsets
            .partition_point(|&o| o as usize <= v)
            .saturating_sub(1)
    }

    /// A groom of this topology at the given positions (for example a frame's).
    pub fn to_groom(&self, positions: Vec<Vec3>) -> Result<Groom, GroomError> {
        Groom::new(
            positions,
            self.strand_offsets.clone(),
            self.pinned.clone(),
            self.thickness.clone(),
        )
    }
}

/// One frame read back from a log.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number.
    pub frame: u64,
    /// Simulated time in seconds.
    pub time_s: f64,
    /// Vertex positions, exactly as written.
    pub positions: Vec<Vec3>,
    /// Vertex velocities, exactly as written.
    pub velocities: Vec<Vec3>,
    /// The frame's statistics (name, value), sorted by name; empty when none
    /// were logged.
    pub stats: Vec<(String, f64)>,
    /// The frame's wall-clock timings (name, seconds) from
    /// [`TIMING_TOPIC`](super::TIMING_TOPIC), sorted by name; empty when none.
    pub timing: Vec<(String, f64)>,
    /// The frame's checkpoint bytes ([`CHECKPOINT_TOPIC`](super::CHECKPOINT_TOPIC)), if one was
    /// written, as read by [`FrameLogReader::frames_with_checkpoints`](super::FrameLogReader::frames_with_checkpoints);
    /// `read_frame` and `frames` leave it `None` (checkpoints live in chunks of their own).
    pub checkpoint: Option<Vec<u8>>,
    /// The head pose of the frame's [`TF_TOPIC`](super::TF_TOPIC)
    /// transform, if one was written (every `foxglove_every`-th frame).
    pub head: Option<HeadPose>,
}

/// Everything logged for one frame, for [`FrameLogWriter::write_record`](super::FrameLogWriter::write_record).
#[derive(Debug, Clone, Copy)]
pub struct FrameRecord<'a> {
    /// Frame number (consecutive from the first).
    pub frame: u64,
    /// Simulated time, seconds.
    pub time_s: f64,
    /// Vertex positions.
    pub positions: &'a [Vec3],
    /// Vertex velocities.
    pub velocities: &'a [Vec3],
    /// Statistics (name, value) on [`STATS_TOPIC`](super::STATS_TOPIC); empty writes none.
    pub stats: &'a [(&'a str, f64)],
    /// Wall-clock timings (name, seconds) on [`TIMING_TOPIC`](super::TIMING_TOPIC);
    /// empty writes none. Kept apart from `stats` because they differ between
    /// identical runs.
    pub timing: &'a [(&'a str, f64)],
    /// Opaque resume state for this frame on [`CHECKPOINT_TOPIC`](super::CHECKPOINT_TOPIC).
    pub checkpoint: Option<&'a [u8]>,
    /// The head's pose, logged as the `world` → `head` transform on the
    /// frames that get a Foxglove scene update; `None` logs none.
    pub head: Option<HeadPose>,
}

impl<'a> FrameRecord<'a> {
    /// A record of the state alone.
    pub fn new(frame: u64, time_s: f64, positions: &'a [Vec3], velocities: &'a [Vec3]) -> Self {
        Self {
            frame,
            time_s,
            positions,
            velocities,
            stats: &[],
            timing: &[],
            checkpoint: None,
            head: None,
        }
    }
}

/// Checkpoint message: `u64 frame` then the caller's bytes.
pub(crate) fn encode_checkpoint(buf: &mut Vec<u8>, frame: u64, bytes: &[u8]) {
    buf.clear();
    buf.extend_from_slice(&frame.to_le_bytes());
    buf.extend_from_slice(bytes);
}

/// Frame number and bytes of a checkpoint message.
pub(crate) fn decode_checkpoint(b: &[u8]) -> Result<(u64, &[u8]), String> {
    match u64_at(b, 0) {
        Some(f) => Ok((f, &b[8..])),
        None => Err(format!(
            "checkpoint message of {} bytes has no frame number",
            b.len()
        )),
    }
}

pub(crate) const STATE_HEADER_LEN: usize = 24;

pub(crate) fn encode_topology(t: &Topology) -> Vec<u8> {
    let mut b = Vec::with_capacity(16 + 4 * t.strand_offsets.len() + t.pinned.len());
    let flags = u32::from(t.thickness.is_some());
    for v in [1, t.strand_count() as u32, t.vertex_count() as u32, flags] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for o in &t.strand_offsets {
        b.extend_from_slice(&o.to_le_bytes());
    }
    b.extend(t.pinned.iter().map(|&p| u8::from(p)));
    for x in t.thickness.iter().flatten() {
        b.extend_from_slice(&x.to_le_bytes());
    }
    b
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
}

/// Decodes a topology message; the error says what is inconsistent.
pub(crate) fn decode_topology(b: &[u8]) -> Result<Topology, String> {
    let short = || format!("topology message of {} bytes is too short", b.len());
    let layout = u32_at(b, 0).ok_or_else(short)?;
    if layout != 1 {
        return Err(format!("unknown topology layout {layout}"));
    }
    let strands = u64::from(u32_at(b, 4).ok_or_else(short)?);
    let vertices = u64::from(u32_at(b, 8).ok_or_else(short)?);
    let flags = u32_at(b, 12).ok_or_else(short)?;
    let thick = flags & 1 != 0;
    let expected = 16 + 4 * (strands + 1) + vertices + if thick { 4 * strands } else { 0 };
    if expected != b.len() as u64 {
        return Err(format!(
            "topology of {strands} strands and {vertices} vertices needs {expected} bytes, message has {}",
            b.len()
        ));
    }
    let mut at = 16;
    let strand_offsets: Vec<u32> = (0..=strands)
        .map(|i| u32_at(b, at + 4 * i as usize).unwrap_or(0))
        .collect();
    at += 4 * (strands as usize + 1);
    let pinned: Vec<bool> = b[at..at + vertices as usize].iter().map(|&p| p != 0).collect();
    at += vertices as usize;
    let thickness = thick.then(|| {
        b[at..]
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    });
    let t = Topology {
        strand_offsets,
        pinned,
        thickness,
    };
    // Groom::new checks offsets against the vertex count.
    t.to_groom(vec![Vec3::zeros(); t.vertex_count()])
        .map_err(|e| e.to_string())?;
    Ok(t)
}

pub(crate) fn encode_state(
    buf: &mut Vec<u8>,
    frame: u64,
    time_s: f64,
    positions: &[Vec3],
    velocities: &[Vec3],
) {
    buf.clear();
    buf.resize(STATE_HEADER_LEN + 12 * (positions.len() + velocities.len()), 0);
    buf[0..8].copy_from_slice(&frame.to_le_bytes());
    buf[8..16].copy_from_slice(&time_s.to_le_bytes());
    buf[16..20].copy_from_slice(&(positions.len() as u32).to_le_bytes());
    for (out, v) in buf[STATE_HEADER_LEN..]
        .chunks_exact_mut(12)
        .zip(positions.iter().chain(velocities))
    {
        out[0..4].copy_from_slice(&v.x.to_le_bytes());
        out[4..8].copy_from_slice(&v.y.to_le_bytes());
        out[8..12].copy_from_slice(&v.z.to_le_bytes());
    }
}

/// Frame number of a state message, from its header only.
pub(crate) fn state_frame(b: &[u8]) -> Option<u64> {
    u64_at(b, 0)
}

/// Decodes a state message; the error says what is inconsistent.
pub(crate) fn decode_state(b: &[u8]) -> Result<Frame, String> {
    let short = || format!("state message of {} bytes is shorter than its header", b.len());
    if b.len() < STATE_HEADER_LEN {
        return Err(short());
    }
    let frame = u64_at(b, 0).ok_or_else(short)?;
    let time_s = f64::from_bits(u64_at(b, 8).ok_or_else(short)?);
    let n = u32_at(b, 16).ok_or_else(short)? as usize;
    if (b.len() - STATE_HEADER_LEN) as u64 != 24 * n as u64 {
        return Err(format!(
            "state of frame {frame} announces {n} vertices but holds {} bytes of them",
            b.len() - STATE_HEADER_LEN
        ));
    }
    let vecs = |bytes: &[u8]| -> Vec<Vec3> {
        bytes
            .chunks_exact(12)
            .map(|c| {
                let f = |i: usize| f32::from_le_bytes([c[i], c[i + 1], c[i + 2], c[i + 3]]);
                Vec3::new(f(0), f(4), f(8))
            })
            .collect()
    };
    let (p, v) = b[STATE_HEADER_LEN..].split_at(12 * n);
    Ok(Frame {
        frame,
        time_s,
        positions: vecs(p),
        velocities: vecs(v),
        stats: Vec::new(),
        timing: Vec::new(),
        checkpoint: None,
        head: None,
    })
}

/// The JSON of a stats message.
#[derive(serde::Serialize, serde::Deserialize)]
pub(crate) struct StatsMessage {
    pub frame: u64,
    pub time_s: f64,
    pub values: std::collections::BTreeMap<String, Option<f64>>,
}

/// JSON Schema of [`StatsMessage`], so that MCAP tools can plot it.
pub(crate) const STATS_JSON_SCHEMA: &str = r#"{"type":"object","title":"hair.FrameStats","properties":{"frame":{"type":"integer"},"time_s":{"type":"number"},"values":{"type":"object","additionalProperties":{"type":["number","null"]}}}}"#;

/// Text stored as the checkpoint schema's data.
pub(crate) const CHECKPOINT_LAYOUT_DOC: &str = "hair.Checkpoint, little-endian: u64 frame; u8 state[] \
(opaque to hair-io; the hair crate stores its versioned f64 simulation state, see hair::checkpoint)\n";

/// JSON Schema of the timing messages (same shape as the stats).
pub(crate) const TIMING_JSON_SCHEMA: &str = r#"{"type":"object","title":"hair.FrameTiming","properties":{"frame":{"type":"integer"},"time_s":{"type":"number"},"values":{"type":"object","additionalProperties":{"type":["number","null"]}}}}"#;

/// Text stored as the state schema's data.
pub(crate) const STATE_LAYOUT_DOC: &str = "hair.State, little-endian: u64 frame; f64 time_s; u32 vertex_count; \
u32 reserved = 0; f32 positions[vertex_count][3]; f32 velocities[vertex_count][3]\n";

/// Text stored as the topology schema's data.
pub(crate) const TOPOLOGY_LAYOUT_DOC: &str = "hair.Topology, little-endian: u32 layout = 1; u32 strand_count; \
u32 vertex_count; u32 flags (bit 0: thickness); u32 strand_offsets[strand_count + 1]; u8 pinned[vertex_count]; \
f32 thickness[strand_count] if flags & 1\n";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topology_round_trip_and_inconsistent_sizes() {
        let t = Topology {
            strand_offsets: vec![0, 2, 5],
            pinned: vec![true, false, true, false, false],
            thickness: Some(vec![0.5, 0.25]),
        };
        let b = encode_topology(&t);
        assert_eq!(decode_topology(&b).unwrap(), t);
        assert_eq!(t.strand_of(0), 0);
        assert_eq!(t.strand_of(1), 0);
        assert_eq!(t.strand_of(2), 1);
        assert_eq!(t.strand_of(4), 1);
        assert!(decode_topology(&b[..b.len() - 1]).is_err());
        let mut bad = b.clone();
        bad[16 + 4] = 9; // offset 1 = 9 > 5 vertices
        assert!(decode_topology(&bad).is_err());
    }

    #[test]
    fn state_round_trip_and_length_check() {
        let p = [
            Vec3::new(1.0, -0.0, f32::NAN),
            Vec3::new(f32::MIN_POSITIVE, 2.0, 3.0),
        ];
        let v = [Vec3::zeros(), Vec3::new(-1.0, 1e30, 0.5)];
        let mut b = Vec::new();
        encode_state(&mut b, 7, 0.25, &p, &v);
        assert_eq!(b.len(), STATE_HEADER_LEN + 48);
        let f = decode_state(&b).unwrap();
        assert_eq!((f.frame, f.time_s), (7, 0.25));
        let bits = |v: &[Vec3]| {
            v.iter()
                .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&f.positions), bits(&p));
        assert_eq!(bits(&f.velocities), bits(&v));
        assert!(decode_state(&b[..b.len() - 12]).is_err());
        assert!(decode_state(&b[..10]).is_err());
    }
}
