//! Decoding frames: one by number through the indexes, or a whole chunk's,
//! with their stats, timings, head poses and (older layout) checkpoints.

use super::FrameLogReader;
use super::chunk::{Registry, walk_chunk};
use crate::log::payload::{Frame, StatsMessage, decode_checkpoint, decode_state};
use crate::log::viz::decode_head_transform;
use crate::{ErrorKind, IoError, Location};

impl FrameLogReader {
    /// Frame number `frame` (between `first_frame` and `first_frame +
    /// frames - 1`), located through the chunk and message indexes: only
    /// its chunk is read, so its [`checkpoint`](Frame::checkpoint) is left
    /// empty (read it with [`checkpoint`](Self::checkpoint)).
    pub fn read_frame(&mut self, frame: u64) -> Result<Frame, IoError> {
        let first = self.summary.first_frame.unwrap_or(0);
        let ordinal = frame
            .checked_sub(first)
            .filter(|&o| o < self.summary.frames)
            .ok_or_else(|| {
                self.log_err(
                    Location::File,
                    format!(
                        "frame {frame} is not in the log (frames {first}..{})",
                        first + self.summary.frames
                    ),
                )
            })?;
        let ci = self.chunks.partition_point(|c| c.first + c.count <= ordinal);
        let c = self.chunks[ci];
        let mut frames = self.decode_frames(ci, Some(ordinal - c.first), false)?;
        frames.pop().ok_or_else(|| {
            self.log_err(
                Location::Byte(c.offset),
                "chunk holds fewer frames than its index",
            )
        })
    }

    /// The frames of chunk `ci` (only its `only`-th when given), with their
    /// stats (and, with `with_checkpoints`, checkpoints stored in the chunk
    /// by the older layout), checked against the frame numbers the index implies. States
    /// are decoded straight from the decompressed chunk, without a copy.
    pub(super) fn decode_frames(
        &mut self,
        ci: usize,
        only: Option<u64>,
        with_checkpoints: bool,
    ) -> Result<Vec<Frame>, IoError> {
        let c = self.chunks[ci];
        let at = Location::Byte(c.offset);
        let (state, stats) = (self.state_channel, self.stats_channel);
        let checkpoint = self.checkpoint_channel.filter(|_| with_checkpoints);
        let timing = self.timing_channel;
        let tf = self.tf_channel;
        // The frame whose state came last in the chunk, if it is decoded: a
        // head transform follows its frame's state.
        let mut current: Option<usize> = None;
        let vertices = self.topology.vertex_count();
        let bytes = self.read_chunk(c.offset, c.length)?;
        let first = self.summary.first_frame.unwrap_or(0) + c.first + only.unwrap_or(0);
        let mut frames: Vec<Frame> = Vec::with_capacity(if only.is_some() { 1 } else { c.count as usize });
        walk_chunk(
            &bytes[9..],
            &mut Registry::default(),
            self.chunk_record_limit(),
            |ch, k, data| {
                if ch == state && only.is_some_and(|o| o != k) {
                    current = None;
                } else if ch == state {
                    let f = decode_state(data).map_err(ErrorKind::Log)?;
                    let expected = first + frames.len() as u64;
                    if f.frame != expected || f.positions.len() != vertices {
                        return Err(ErrorKind::Log(format!(
                            "frame {} with {} vertices where frame {expected} with {vertices} was expected",
                            f.frame,
                            f.positions.len(),
                        )));
                    }
                    frames.push(f);
                    current = Some(frames.len() - 1);
                } else if Some(ch) == tf {
                    if let Some(f) = current.and_then(|i| frames.get_mut(i)) {
                        f.head = Some(decode_head_transform(data).map_err(ErrorKind::Log)?);
                    }
                } else if Some(ch) == stats || Some(ch) == timing {
                    let what = if Some(ch) == stats { "stats" } else { "timing" };
                    let s: StatsMessage =
                        serde_json::from_slice(data).map_err(|e| ErrorKind::Log(format!("{what}: {e}")))?;
                    if let Some(f) = frames.iter_mut().rev().find(|f| f.frame == s.frame) {
                        let values = s
                            .values
                            .into_iter()
                            .map(|(k, v)| (k, v.unwrap_or(f64::NAN)))
                            .collect();
                        if Some(ch) == stats {
                            f.stats = values;
                        } else {
                            f.timing = values;
                        }
                    }
                } else if Some(ch) == checkpoint {
                    let (frame, bytes) = decode_checkpoint(data).map_err(ErrorKind::Log)?;
                    if let Some(f) = frames.iter_mut().rev().find(|f| f.frame == frame) {
                        f.checkpoint = Some(bytes.to_vec());
                    }
                }
                Ok(())
            },
        )
        .map_err(|e| self.err(at, e))?;
        let wanted = if only.is_some() { 1 } else { c.count };
        if frames.len() as u64 != wanted {
            return Err(self.log_err(
                at,
                format!("chunk holds {} frames, its index {}", frames.len(), c.count),
            ));
        }
        Ok(frames)
    }

    /// The groom at frame `frame`: the log's topology with that frame's
    /// positions (for export and rendering).
    pub fn groom_at(&mut self, frame: u64) -> Result<hair_core::Groom, IoError> {
        let f = self.read_frame(frame)?;
        self.topology
            .to_groom(f.positions)
            .map_err(|e| self.err(Location::File, e.into()))
    }
}
