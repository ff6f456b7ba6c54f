//! The exact simulation state as checkpoint bytes, for `hair simulate
//! --resume`.
//!
//! A frame log stores `f32` positions and velocities (enough to replay and
//! diff), but the simulation keeps `f64` state plus the per-vertex
//! penetration still tolerated, the head offset set by teleports and the
//! density target's coarse-to-fine schedule. [`encode`] writes all of
//! [`SimState`] so that [`decode`] and [`crate::Simulation::restore`]
//! continue a run bit-identically. `hair-io` stores the bytes on its
//! checkpoint channel without knowing their layout (it does not depend on
//! `hair-sim`).
//!
//! Layout (little-endian, version 1):
//!
//! ```text
//! u8 magic[8] = "HAIRCKPT"; u32 version = 1; u32 flags (bit 0: schedule);
//! u64 frame; f64 time_s; f64 rotation[4] (quaternion i, j, k, w); f64 translation[3];
//! u64 vertex_count; f64 positions[n][3]; f64 velocities[n][3]; f64 allowed_depth[n];
//! if flags & 1: u64 level; f64 best_energy; u32 stalled_steps; u32 reserved = 0
//! ```
//!
//! Every length is checked: a checkpoint of the wrong size, version or
//! vertex count is refused with the reason, never half-read.
//!
//! ```
//! use hair_sim::checkpoint::{decode, encode};
//! use hair_sim::{RigidTransform, SimState, V3};
//! let s = SimState {
//!     frame: 3,
//!     time_s: 0.125,
//!     head_offset: RigidTransform::default(),
//!     positions: vec![V3::new(1.0, 2.0, 3.0)],
//!     velocities: vec![V3::zeros()],
//!     allowed_depth: vec![0.0],
//!     density_target_schedule: None,
//! };
//! assert_eq!(decode(&encode(&s), 1).unwrap(), s);
//! assert!(decode(&encode(&s), 2).is_err());
//! ```

use crate::volume::TargetSchedule;
use crate::{RigidTransform, SimState, V3};
use nalgebra::{Quaternion, UnitQuaternion};

/// First bytes of a checkpoint.
pub const MAGIC: &[u8; 8] = b"HAIRCKPT";
/// Layout version written by [`encode`].
pub const VERSION: u32 = 1;

const HEADER: usize = 8 + 4 + 4 + 8 + 8 + 8 * 4 + 8 * 3 + 8;
const SCHEDULE: usize = 8 + 8 + 4 + 4;

/// Why checkpoint bytes were refused.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CheckpointError {
    /// Not a checkpoint, or written by a layout this build does not read.
    Format(String),
    /// The size does not match what the header announces.
    Length {
        /// Bytes announced.
        expected: u64,
        /// Bytes present.
        got: u64,
    },
    /// The checkpoint is of another groom.
    VertexCount {
        /// Vertices of the groom.
        expected: usize,
        /// Vertices in the checkpoint.
        got: u64,
    },
}

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Format(why) => write!(f, "not a hair checkpoint of layout {VERSION}: {why}"),
            Self::Length { expected, got } => {
                write!(f, "checkpoint of {got} bytes, its header announces {expected}")
            }
            Self::VertexCount { expected, got } => {
                write!(f, "checkpoint holds {got} vertices, the groom has {expected}")
            }
        }
    }
}

impl std::error::Error for CheckpointError {}

/// The bytes of `state` (layout in the module docs).
pub fn encode(state: &SimState) -> Vec<u8> {
    let n = state.positions.len();
    let schedule = state.density_target_schedule;
    let mut b = Vec::with_capacity(HEADER + 56 * n + SCHEDULE);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&u32::from(schedule.is_some()).to_le_bytes());
    b.extend_from_slice(&state.frame.to_le_bytes());
    let f = |b: &mut Vec<u8>, x: f64| b.extend_from_slice(&x.to_le_bytes());
    f(&mut b, state.time_s);
    for &x in state.head_offset.rotation.coords.iter() {
        f(&mut b, x);
    }
    for &x in state.head_offset.translation.iter() {
        f(&mut b, x);
    }
    b.extend_from_slice(&(n as u64).to_le_bytes());
    for v in state.positions.iter().chain(&state.velocities) {
        for &x in v.iter() {
            f(&mut b, x);
        }
    }
    for &d in &state.allowed_depth {
        f(&mut b, d);
    }
    if let Some(s) = schedule {
        b.extend_from_slice(&(s.level as u64).to_le_bytes());
        f(&mut b, s.best_energy);
        b.extend_from_slice(&s.stalled_steps.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
    }
    b
}

/// Reads `bytes` little-endian values one after another.
struct Cursor<'a>(&'a [u8]);

impl Cursor<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        // Lengths are checked before any read, so this never runs short.
        let (head, tail) = self.0.split_at(N.min(self.0.len()));
        self.0 = tail;
        let mut out = [0u8; N];
        out[..head.len()].copy_from_slice(head);
        out
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn v3(&mut self) -> V3 {
        V3::new(self.f64(), self.f64(), self.f64())
    }
}

/// The state in `bytes`, which must be a checkpoint of a groom of
/// `vertex_count` vertices. Values are restored bit for bit (the rotation
/// is not renormalised).
pub fn decode(bytes: &[u8], vertex_count: usize) -> Result<SimState, CheckpointError> {
    if bytes.len() < HEADER {
        return Err(CheckpointError::Format(format!(
            "{} bytes, shorter than the {HEADER}-byte header",
            bytes.len()
        )));
    }
    if &bytes[..8] != MAGIC {
        return Err(CheckpointError::Format("no HAIRCKPT magic".into()));
    }
    let mut c = Cursor(&bytes[8..]);
    let version = c.u32();
    if version != VERSION {
        return Err(CheckpointError::Format(format!("layout version {version}")));
    }
    let flags = c.u32();
    if flags > 1 {
        return Err(CheckpointError::Format(format!("unknown flags {flags:#x}")));
    }
    let frame = c.u64();
    let time_s = c.f64();
    let q = [c.f64(), c.f64(), c.f64(), c.f64()];
    let translation = c.v3();
    let n = c.u64();
    if n != vertex_count as u64 {
        return Err(CheckpointError::VertexCount {
            expected: vertex_count,
            got: n,
        });
    }
    let schedule_len = if flags & 1 != 0 { SCHEDULE as u64 } else { 0 };
    let expected = (HEADER as u64) + 56 * n + schedule_len;
    if bytes.len() as u64 != expected {
        return Err(CheckpointError::Length {
            expected,
            got: bytes.len() as u64,
        });
    }
    let n = vertex_count;
    let positions: Vec<V3> = (0..n).map(|_| c.v3()).collect();
    let velocities: Vec<V3> = (0..n).map(|_| c.v3()).collect();
    let allowed_depth: Vec<f64> = (0..n).map(|_| c.f64()).collect();
    let density_target_schedule = (flags & 1 != 0).then(|| {
        let level = c.u64() as usize;
        let best_energy = c.f64();
        let stalled_steps = c.u32();
        TargetSchedule {
            level,
            best_energy,
            stalled_steps,
        }
    });
    Ok(SimState {
        frame,
        time_s,
        head_offset: RigidTransform {
            rotation: UnitQuaternion::new_unchecked(Quaternion::new(q[3], q[0], q[1], q[2])),
            translation,
        },
        positions,
        velocities,
        allowed_depth,
        density_target_schedule,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(schedule: bool) -> SimState {
        let rotation = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        SimState {
            frame: 17,
            time_s: 17.0 / 24.0,
            head_offset: RigidTransform {
                rotation,
                translation: V3::new(0.5, -0.0, 1e-300),
            },
            positions: vec![V3::new(1.0, f64::MIN_POSITIVE, -0.0), V3::new(0.1, 0.2, 0.3)],
            velocities: vec![V3::new(f64::MAX, 1e-17, -3.5), V3::zeros()],
            allowed_depth: vec![1e-4, 0.0],
            density_target_schedule: schedule.then_some(TargetSchedule {
                level: 2,
                best_energy: 0.125,
                stalled_steps: 7,
            }),
        }
    }

    fn bits(s: &SimState) -> Vec<u64> {
        let mut out: Vec<u64> = vec![s.frame, s.time_s.to_bits()];
        out.extend(s.head_offset.rotation.coords.iter().map(|x| x.to_bits()));
        out.extend(s.head_offset.translation.iter().map(|x| x.to_bits()));
        for v in s.positions.iter().chain(&s.velocities) {
            out.extend(v.iter().map(|x| x.to_bits()));
        }
        out.extend(s.allowed_depth.iter().map(|x| x.to_bits()));
        out
    }

    #[test]
    fn round_trip_is_bit_exact_with_and_without_schedule() {
        for schedule in [false, true] {
            let s = state(schedule);
            let b = encode(&s);
            assert_eq!(b.len(), HEADER + 56 * 2 + if schedule { SCHEDULE } else { 0 });
            let d = decode(&b, 2).unwrap();
            assert_eq!(bits(&d), bits(&s));
            assert_eq!(d.density_target_schedule, s.density_target_schedule);
        }
    }

    #[test]
    fn damaged_checkpoints_are_refused_with_the_reason() {
        let b = encode(&state(true));
        assert!(matches!(
            decode(&b, 3),
            Err(CheckpointError::VertexCount { expected: 3, got: 2 })
        ));
        for cut in [0, 7, HEADER - 1, HEADER, b.len() - 1] {
            assert!(decode(&b[..cut], 2).is_err(), "cut at {cut}");
        }
        let mut longer = b.clone();
        longer.push(0);
        assert!(matches!(decode(&longer, 2), Err(CheckpointError::Length { .. })));
        let mut v2 = b.clone();
        v2[8] = 2;
        assert!(decode(&v2, 2).unwrap_err().to_string().contains("version 2"));
        let mut flags = b.clone();
        flags[12] = 0; // schedule bytes now unexpected
        assert!(matches!(decode(&flags, 2), Err(CheckpointError::Length { .. })));
        let mut magic = b;
        magic[0] = b'X';
        assert!(decode(&magic, 2).is_err());
    }
}
