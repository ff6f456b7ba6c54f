//! Opening a finished log from its summary section: channels, metadata,
//! chunk indexes and the frames each chunk holds, without reading frames.

use mcap::records::{ChunkIndex, MetadataIndex, Record, op};

use super::chunk::{Registry, compression_name};
use super::{CheckpointChunk, ChunkRef, FrameLogReader, MAGIC};
use crate::log::payload::{Topology, decode_topology};
use crate::log::records::{
    FOOTER_AND_MAGIC, SummarySection, footer_summary_start, parse_checked, parse_summary,
};
use crate::log::{CHUNKS_METADATA, STATE_TOPIC, TOPOLOGY_TOPIC};
use crate::{IoError, Location};

/// The two channels every frame log has.
struct CoreChannels {
    state: u16,
    topology: u16,
}

impl FrameLogReader {
    /// Loads summary and indexes; `Ok(false)` when the file has no summary.
    /// Nothing but the summary, the metadata records and one topology
    /// message is read, so opening a long log costs little.
    pub(super) fn load_indexed(&mut self) -> Result<bool, IoError> {
        let Some(summary) = self.read_summary()? else {
            return Ok(false);
        };
        let reg = Registry::of_summary(&summary);
        let core = self.adopt_indexed_channels(&reg)?;
        self.read_indexed_metadata(&summary.metadata_indexes)?;
        let counts = summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let indexes = self.checked_chunk_indexes(&summary.chunk_indexes)?;
        let compression = indexes
            .iter()
            .map(|ci| compression_name(&ci.compression))
            .collect();
        self.topology = self.read_indexed_topology(&indexes, core.topology)?;
        let frame_chunks: Vec<&ChunkIndex> = indexes
            .iter()
            .filter(|ci| ci.message_index_offsets.contains_key(&core.state))
            .collect();
        let stats_count = counts.get(&core.state).copied();
        let per_chunk = self.frames_per_chunk(&frame_chunks, core.state, stats_count)?;
        self.index_frame_chunks(&frame_chunks, &per_chunk, stats_count)?;
        self.index_checkpoint_chunks(&indexes);
        // Chunks holding frames hold only their frames' messages, so their
        // time bounds are the frames'.
        let times = (
            frame_chunks.first().map(|c| c.message_start_time),
            frame_chunks.last().map(|c| c.message_end_time),
        );
        self.describe_channels(&reg, &counts, compression);
        self.finish_summary(times)?;
        Ok(true)
    }

    /// Takes the channel ids from the summary's channel records; a log
    /// without a state or topology channel is not a frame log.
    fn adopt_indexed_channels(&mut self, reg: &Registry) -> Result<CoreChannels, IoError> {
        let state = reg.channel(STATE_TOPIC).ok_or_else(|| {
            self.log_err(
                Location::File,
                format!("no {STATE_TOPIC} channel: not a hair frame log"),
            )
        })?;
        let topology = reg
            .channel(TOPOLOGY_TOPIC)
            .ok_or_else(|| self.log_err(Location::File, format!("no {TOPOLOGY_TOPIC} channel")))?;
        self.state_channel = state;
        self.adopt_optional_channels(reg);
        Ok(CoreChannels { state, topology })
    }

    /// Reads the metadata records the metadata indexes point at.
    fn read_indexed_metadata(&mut self, indexes: &[MetadataIndex]) -> Result<(), IoError> {
        for mi in indexes {
            if mi.length < 9 {
                return Err(self.log_err(Location::Byte(mi.offset), "metadata index too short"));
            }
            let bytes = self.read_exact_at(mi.offset, mi.length)?;
            if bytes[0] != op::METADATA {
                return Err(self.log_err(
                    Location::Byte(mi.offset),
                    "metadata index points at another record",
                ));
            }
            match parse_checked(op::METADATA, &bytes[9..]) {
                Ok(Record::Metadata(m)) => self.add_metadata(m.name, m.metadata),
                Ok(_) => return Err(self.log_err(Location::Byte(mi.offset), "not a metadata record")),
                Err(e) => return Err(self.err(Location::Byte(mi.offset), e)),
            }
        }
        Ok(())
    }

    /// The chunk indexes sorted by offset, each checked to lie in the file.
    fn checked_chunk_indexes(&self, indexes: &[ChunkIndex]) -> Result<Vec<ChunkIndex>, IoError> {
        let mut indexes = indexes.to_vec();
        indexes.sort_by_key(|c| c.chunk_start_offset);
        for ci in &indexes {
            if ci.chunk_start_offset < MAGIC.len() as u64
                || ci.chunk_length < 9
                || ci
                    .chunk_start_offset
                    .checked_add(ci.chunk_length)
                    .is_none_or(|e| e > self.len)
            {
                return Err(self.log_err(
                    Location::Byte(ci.chunk_start_offset),
                    "chunk index points outside the file",
                ));
            }
        }
        Ok(indexes)
    }

    /// The topology message, from the first chunk that indexes one.
    fn read_indexed_topology(&mut self, indexes: &[ChunkIndex], topo: u16) -> Result<Topology, IoError> {
        let topology_chunk = indexes
            .iter()
            .find(|ci| ci.message_index_offsets.contains_key(&topo))
            .ok_or_else(|| self.log_err(Location::File, "no topology message"))?;
        let at = Location::Byte(topology_chunk.chunk_start_offset);
        let msgs = self.chunk_messages(
            topology_chunk.chunk_start_offset,
            topology_chunk.chunk_length,
            |ch, _| ch == topo,
        )?;
        let m = msgs
            .first()
            .ok_or_else(|| self.log_err(at, "no topology message"))?;
        decode_topology(&m.data).map_err(|e| self.log_err(at, e))
    }

    /// Frames per chunk: from the writer's `hair.chunks` record when it
    /// agrees with the chunk index and the statistics' count `stats_count`
    /// (no read per chunk), else from each chunk's message index.
    fn frames_per_chunk(
        &mut self,
        frame_chunks: &[&ChunkIndex],
        state: u16,
        stats_count: Option<u64>,
    ) -> Result<Vec<u64>, IoError> {
        let recorded = self
            .summary
            .metadata
            .get(CHUNKS_METADATA)
            .and_then(|m| m.get("frames"))
            .and_then(|rle| parse_run_lengths(rle))
            .filter(|c| {
                c.len() == frame_chunks.len() && stats_count.is_none_or(|n| n == c.iter().sum::<u64>())
            });
        if let Some(c) = recorded {
            return Ok(c);
        }
        let mut c = Vec::with_capacity(frame_chunks.len());
        for ci in frame_chunks {
            let mi = ci.message_index_offsets[&state];
            c.push(self.message_index_len(mi, state)?);
        }
        Ok(c)
    }

    /// Records where the frames are (chunks without frames are skipped),
    /// checking the total against the statistics' count when there is one.
    fn index_frame_chunks(
        &mut self,
        frame_chunks: &[&ChunkIndex],
        per_chunk: &[u64],
        stats_count: Option<u64>,
    ) -> Result<(), IoError> {
        let mut total = 0u64;
        for (ci, &count) in frame_chunks.iter().zip(per_chunk) {
            if count == 0 {
                continue;
            }
            self.chunks.push(ChunkRef {
                offset: ci.chunk_start_offset,
                length: ci.chunk_length,
                first: total,
                count,
            });
            total += count;
        }
        if let Some(n) = stats_count
            && n != total
        {
            return Err(self.log_err(
                Location::File,
                format!("statistics count {n} frames but the message indexes {total}"),
            ));
        }
        Ok(())
    }

    /// Records the chunks that hold checkpoints, placed among the frame
    /// chunks.
    fn index_checkpoint_chunks(&mut self, indexes: &[ChunkIndex]) {
        if let Some(ck) = self.checkpoint_channel {
            self.checkpoint_chunks = indexes
                .iter()
                .filter(|ci| ci.message_index_offsets.contains_key(&ck))
                .map(|ci| CheckpointChunk::new(ci.chunk_start_offset, ci.chunk_length, &self.chunks))
                .collect();
        }
    }

    /// The summary section, read with every record checked (see
    /// [`records`](crate::log::records)); `Ok(None)` when the file has none.
    fn read_summary(&mut self) -> Result<Option<SummarySection>, IoError> {
        let Some(footer_at) = self.len.checked_sub(FOOTER_AND_MAGIC as u64) else {
            return Err(self.log_err(Location::File, "too short for a footer"));
        };
        let tail = self.read_exact_at(footer_at, FOOTER_AND_MAGIC as u64)?;
        let at = Location::Byte(footer_at);
        let Some((start, crc)) = footer_summary_start(&tail, MAGIC).map_err(|e| self.err(at, e))? else {
            return Ok(None);
        };
        if start < MAGIC.len() as u64 || start > footer_at {
            return Err(self.log_err(at, format!("summary start {start} outside the file")));
        }
        // The CRC covers the summary and the footer up to its CRC field.
        let mut bytes = self.read_exact_at(start, footer_at - start + 1 + 8 + 16)?;
        if crc != 0 && crc32fast::hash(&bytes) != crc {
            return Err(self.log_err(Location::Byte(start), "summary section CRC mismatch"));
        }
        bytes.truncate((footer_at - start) as usize);
        parse_summary(&bytes)
            .map(Some)
            .map_err(|e| self.err(Location::Byte(start), e))
    }

    /// Number of entries of the message index at `offset`, which must
    /// belong to `channel`.
    fn message_index_len(&mut self, offset: u64, channel: u16) -> Result<u64, IoError> {
        let head = self.read_exact_at(offset, 15)?;
        let record_len = u64::from_le_bytes(head[1..9].try_into().unwrap_or_default());
        let id = u16::from_le_bytes([head[9], head[10]]);
        let array_len = u64::from(u32::from_le_bytes([head[11], head[12], head[13], head[14]]));
        if head[0] != op::MESSAGE_INDEX || id != channel || array_len % 16 != 0 || array_len + 6 > record_len
        {
            return Err(self.log_err(Location::Byte(offset), "bad message index"));
        }
        Ok(array_len / 16)
    }
}

/// `"count*frames,count*frames"` run lengths (the `hair.chunks` record) as
/// one frame count per chunk; `None` if malformed or implausibly long.
fn parse_run_lengths(text: &str) -> Option<Vec<u64>> {
    let mut out = Vec::new();
    for run in text.split(',').filter(|r| !r.is_empty()) {
        let (count, frames) = run.split_once('*')?;
        let (count, frames): (usize, u64) = (count.parse().ok()?, frames.parse().ok()?);
        if out.len() + count > 1 << 24 {
            return None;
        }
        out.extend(std::iter::repeat_n(frames, count));
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::parse_run_lengths;

    #[test]
    fn run_lengths_parse_and_refuse_nonsense() {
        assert_eq!(parse_run_lengths("2*3,1*1"), Some(vec![3, 3, 1]));
        assert_eq!(parse_run_lengths(""), Some(vec![]));
        assert_eq!(parse_run_lengths("2*x"), None);
        assert_eq!(parse_run_lengths("3"), None);
        assert_eq!(
            parse_run_lengths("99999999999*1"),
            None,
            "implausible chunk counts are refused"
        );
    }
}
