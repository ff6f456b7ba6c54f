//! Frame-log fixtures of the log tests: a small groom with a non-trivial
//! topology, deterministic frame states with awkward values, and logs of
//! them written in memory.

use std::collections::BTreeMap;
use std::io::Cursor;

use hair_core::{Groom, Vec3};
use hair_io::log::{FrameLogWriter, LogCompression, LogOptions};

use crate::mutation::Rng;

/// The scene text stored in the fixture logs.
pub const LOG_SCENE: &str = "[solver]\ndt = 0.004\nsubsteps = 4\n\n[groom]\nfile = \"emit001.tfx\"\n";

/// `strands` straight strands of `per_strand` vertices, with thicknesses and
/// an extra pinned vertex, so that the topology is not trivial.
pub fn log_groom(strands: usize, per_strand: usize) -> Groom {
    let g = Groom::from_strands((0..strands).map(|s| {
        (0..per_strand)
            .map(|i| Vec3::new(s as f32 * 0.01, -(i as f32) * 0.005, (s % 7) as f32 * 1e-3))
            .collect::<Vec<_>>()
    }))
    .expect("straight strands form a groom");
    let mut pinned = g.pinned().to_vec();
    pinned[1] = true;
    Groom::new(
        g.positions().to_vec(),
        g.strand_offsets().to_vec(),
        pinned,
        Some((0..strands).map(|s| 1e-4 + s as f32 * 1e-6).collect()),
    )
    .expect("matching arrays")
}

/// Deterministic frame state (positions, velocities), including awkward
/// values (negative zero, subnormals, large magnitudes) whose bits must survive.
pub fn frame_state(g: &Groom, frame: u64) -> (Vec<Vec3>, Vec<Vec3>) {
    let mut rng = Rng(frame * 7919 + 1);
    let mut unit = || (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
    let p: Vec<Vec3> = g
        .positions()
        .iter()
        .map(|p| p + Vec3::new(unit(), unit(), unit()) * 0.01 * frame as f32)
        .collect();
    let mut v: Vec<Vec3> = p.iter().map(|_| Vec3::new(unit(), unit(), unit())).collect();
    v[0] = Vec3::new(-0.0, f32::MIN_POSITIVE / 4.0, 3.0e38);
    (p, v)
}

/// A log of `frames` [`frame_state`]s of `g` at 24 frames per second, with
/// stage flags and, if `stats`, per-frame statistics.
pub fn write_log(g: &Groom, frames: u64, options: &LogOptions, stats: bool) -> Vec<u8> {
    let mut w = FrameLogWriter::new(Cursor::new(Vec::new()), options, LOG_SCENE, g).expect("a log writer");
    let mut stages = BTreeMap::new();
    stages.insert("springs".to_string(), "on".to_string());
    stages.insert("smoothing".to_string(), "off".to_string());
    w.write_stages(&stages).expect("stages written");
    for f in 0..frames {
        let (p, v) = frame_state(g, f);
        let t = f as f64 / 24.0;
        let written = if stats {
            let values = [("energy", f as f64 * 0.5), ("residual", f64::NAN)];
            w.write_frame_with_stats(f, t, &p, &v, &values)
        } else {
            w.write_frame(f, t, &p, &v)
        };
        written.expect("frame written");
    }
    assert_eq!(w.frames_written(), frames);
    w.finish().expect("log finished").into_inner()
}

/// Every compression, one frame and three frames per chunk.
pub fn all_log_options() -> Vec<LogOptions> {
    let mut out = Vec::new();
    for compression in [LogCompression::None, LogCompression::Lz4, LogCompression::Zstd] {
        for frames_per_chunk in [1, 3] {
            out.push(LogOptions {
                compression,
                frames_per_chunk,
                ..Default::default()
            });
        }
    }
    out
}
