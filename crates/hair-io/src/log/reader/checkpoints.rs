//! Finding resume checkpoints: the chunks that hold them and the lookups by
//! frame.

use super::{ChunkRef, FrameLogReader};
use crate::log::payload::decode_checkpoint;
use crate::{IoError, Location};

/// A chunk holding checkpoints: one of its own (the writer puts each
/// checkpoint in a chunk just before the chunk its frame starts), or, in a
/// log of an older layout, a frame chunk.
#[derive(Debug, Clone, Copy)]
pub(super) struct CheckpointChunk {
    pub(super) offset: u64,
    pub(super) length: u64,
    /// The ordinal of the frame whose checkpoint it holds (a chunk of its
    /// own: the frame after it, possibly not in a file cut short), or the
    /// chunk's first frame (which any of its frames' it may hold).
    pub(super) min_ordinal: u64,
    /// Whether it is also a frame chunk (older layout).
    pub(super) holds_frames: bool,
}

impl CheckpointChunk {
    /// `offset`/`length` of a chunk with checkpoints, placed among the frame
    /// chunks `frames` (sorted by offset).
    pub(super) fn new(offset: u64, length: u64, frames: &[ChunkRef]) -> Self {
        let i = frames.partition_point(|c| c.offset < offset);
        match frames.get(i) {
            Some(c) if c.offset == offset => Self {
                offset,
                length,
                min_ordinal: c.first,
                holds_frames: true,
            },
            _ => Self {
                offset,
                length,
                min_ordinal: i.checked_sub(1).map_or(0, |p| frames[p].first + frames[p].count),
                holds_frames: false,
            },
        }
    }
}

/// A checkpoint that could not be used: its chunk does not read back (CRC
/// mismatch, a malformed record) or its bytes were refused by the caller.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DamagedCheckpoint {
    /// Byte offset of its chunk.
    pub offset: u64,
    /// The frame it is of, when its chunk could be read.
    pub frame: Option<u64>,
    /// Why it could not be used.
    pub reason: String,
}

/// The checkpoint chunks that may hold a checkpoint of a frame or one
/// before it.
struct CheckpointReach {
    /// The frame's ordinal (0-based over the log).
    ordinal: u64,
    /// How many checkpoint chunks, from the first, may hold one.
    chunks: usize,
}

impl FrameLogReader {
    /// Which checkpoint chunks may hold checkpoints of `frame` or earlier
    /// frames; `None` when `frame` comes before the log's first.
    fn checkpoint_reach(&self, frame: u64) -> Option<CheckpointReach> {
        let ordinal = frame.checked_sub(self.summary.first_frame.unwrap_or(0))?;
        let chunks = self
            .checkpoint_chunks
            .partition_point(|c| c.min_ordinal <= ordinal);
        Some(CheckpointReach { ordinal, chunks })
    }

    /// The newest checkpoint at or before frame `at_or_before`: its frame
    /// number and bytes ([`CHECKPOINT_TOPIC`](crate::log::CHECKPOINT_TOPIC)),
    /// `None` when the log holds none that early. Only checkpoint chunks are
    /// read, from that frame's backwards until one holds a checkpoint.
    pub fn latest_checkpoint(&mut self, at_or_before: u64) -> Result<Option<(u64, Vec<u8>)>, IoError> {
        let Some(reach) = self.checkpoint_reach(at_or_before) else {
            return Ok(None);
        };
        for i in (0..reach.chunks).rev() {
            let best = self
                .checkpoints_in(i)?
                .into_iter()
                .filter(|(frame, _)| *frame <= at_or_before)
                .max_by_key(|(frame, _)| *frame);
            if best.is_some() {
                return Ok(best);
            }
        }
        Ok(None)
    }

    /// The checkpoint written with frame `frame`, `None` when it has none.
    /// Reads only the checkpoint chunks that may hold it (one, for a log
    /// of this writer).
    pub fn checkpoint(&mut self, frame: u64) -> Result<Option<Vec<u8>>, IoError> {
        let Some(reach) = self.checkpoint_reach(frame) else {
            return Ok(None);
        };
        let ordinal = reach.ordinal;
        for i in (0..reach.chunks).rev() {
            // A chunk of its own holds the checkpoint of the frame after it,
            // so one further back holds an earlier frame's.
            let c = self.checkpoint_chunks[i];
            if !c.holds_frames && c.min_ordinal < ordinal {
                break;
            }
            if let Some((_, bytes)) = self.checkpoints_in(i)?.into_iter().find(|(f, _)| *f == frame) {
                return Ok(Some(bytes));
            }
        }
        Ok(None)
    }

    /// Visits every checkpoint of the log in file order, one chunk in memory
    /// at a time; the chunks that do not read back are returned, not fatal.
    pub fn for_each_checkpoint(&mut self, mut visit: impl FnMut(u64, &[u8])) -> Vec<DamagedCheckpoint> {
        let mut damaged = Vec::new();
        for i in 0..self.checkpoint_chunks.len() {
            match self.checkpoints_in(i) {
                Ok(list) => list.iter().for_each(|(frame, bytes)| visit(*frame, bytes)),
                Err(e) => damaged.push(DamagedCheckpoint {
                    offset: self.checkpoint_chunks[i].offset,
                    frame: None,
                    reason: e.to_string(),
                }),
            }
        }
        damaged
    }

    /// The newest checkpoint at or before `at_or_before` that reads back
    /// and that `accept` takes (the caller decodes and checks it there),
    /// with the checkpoints passed over on the way: a run can resume from
    /// the last good one when the newest is damaged.
    pub fn latest_good_checkpoint<T>(
        &mut self,
        at_or_before: u64,
        mut accept: impl FnMut(u64, &[u8]) -> Result<T, String>,
    ) -> (Option<(u64, T)>, Vec<DamagedCheckpoint>) {
        let mut damaged = Vec::new();
        let Some(reach) = self.checkpoint_reach(at_or_before) else {
            return (None, damaged);
        };
        for i in (0..reach.chunks).rev() {
            let offset = self.checkpoint_chunks[i].offset;
            let mut list = match self.checkpoints_in(i) {
                Ok(list) => list,
                Err(e) => {
                    damaged.push(DamagedCheckpoint {
                        offset,
                        frame: None,
                        reason: e.to_string(),
                    });
                    continue;
                }
            };
            list.retain(|(frame, _)| *frame <= at_or_before);
            list.sort_by_key(|c| std::cmp::Reverse(c.0));
            for (frame, bytes) in list {
                match accept(frame, &bytes) {
                    Ok(t) => return (Some((frame, t)), damaged),
                    Err(reason) => damaged.push(DamagedCheckpoint {
                        offset,
                        frame: Some(frame),
                        reason,
                    }),
                }
            }
        }
        (None, damaged)
    }

    /// The checkpoints (frame, bytes) of checkpoint chunk `i`.
    pub(super) fn checkpoints_in(&mut self, i: usize) -> Result<Vec<(u64, Vec<u8>)>, IoError> {
        let Some(channel) = self.checkpoint_channel else {
            return Ok(Vec::new());
        };
        let c = self.checkpoint_chunks[i];
        let msgs = self.chunk_messages(c.offset, c.length, |ch, _| ch == channel)?;
        msgs.into_iter()
            .map(|m| {
                decode_checkpoint(&m.data)
                    .map(|(frame, bytes)| (frame, bytes.to_vec()))
                    .map_err(|e| self.log_err(Location::Byte(c.offset), e))
            })
            .collect()
    }
}
