//! Streaming every frame of a log in order, one chunk in memory at a time.

use std::collections::VecDeque;

use super::FrameLogReader;
use crate::IoError;
use crate::log::payload::Frame;

impl FrameLogReader {
    /// Iterates over every frame in order, one chunk in memory at a time,
    /// without their checkpoints (no checkpoint chunk is read).
    pub fn frames(&mut self) -> FrameIter<'_> {
        FrameIter {
            reader: self,
            next_chunk: 0,
            next_checkpoint: None,
            pending: VecDeque::new(),
            failed: false,
        }
    }

    /// [`frames`](Self::frames) with each frame's
    /// [`checkpoint`](Frame::checkpoint) filled in (the checkpoint chunks are
    /// read too): what copying a log takes.
    pub fn frames_with_checkpoints(&mut self) -> FrameIter<'_> {
        FrameIter {
            reader: self,
            next_chunk: 0,
            next_checkpoint: Some(0),
            pending: VecDeque::new(),
            failed: false,
        }
    }

    /// Frame chunk `ci` with the checkpoints of the chunks of their own
    /// between it and the frame chunk before, starting the search of the
    /// checkpoint chunks at `*next`.
    fn frames_and_checkpoints(&mut self, ci: usize, next: &mut usize) -> Result<Vec<Frame>, IoError> {
        let mut frames = self.decode_frames(ci, None, true)?;
        let to = self.chunks[ci].offset;
        while let Some(c) = self.checkpoint_chunks.get(*next).copied()
            && c.offset < to
        {
            *next += 1;
            if c.holds_frames {
                continue;
            }
            for (frame, bytes) in self.checkpoints_in(*next - 1)? {
                if let Some(f) = frames.iter_mut().find(|f| f.frame == frame) {
                    f.checkpoint = Some(bytes);
                }
            }
        }
        Ok(frames)
    }
}

/// Iterator over the frames of a log ([`FrameLogReader::frames`]); stops after
/// the first error.
pub struct FrameIter<'a> {
    reader: &'a mut FrameLogReader,
    next_chunk: usize,
    /// With checkpoints: the next checkpoint chunk to look at.
    next_checkpoint: Option<usize>,
    pending: VecDeque<Frame>,
    failed: bool,
}

impl Iterator for FrameIter<'_> {
    type Item = Result<Frame, IoError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        while self.pending.is_empty() {
            if self.next_chunk >= self.reader.chunks.len() {
                return None;
            }
            let got = match self.next_checkpoint.as_mut() {
                Some(next) => self.reader.frames_and_checkpoints(self.next_chunk, next),
                None => self.reader.decode_frames(self.next_chunk, None, false),
            };
            match got {
                Ok(f) => self.pending.extend(f),
                Err(e) => {
                    self.failed = true;
                    return Some(Err(e));
                }
            }
            self.next_chunk += 1;
        }
        self.pending.pop_front().map(Ok)
    }
}
