//! What a log holds ([`LogSummary`]), and the parts of it both ways of
//! opening (indexed and recovered) fill in the same way.

use std::collections::BTreeMap;

use super::FrameLogReader;
use super::chunk::Registry;
use crate::log::payload::state_frame;
use crate::log::{
    CHECKPOINT_TOPIC, FRAMES_METADATA, SCENE_METADATA, STAGES_METADATA, STATS_TOPIC, TF_TOPIC, TIMING_TOPIC,
};
use crate::{IoError, Location};

/// A channel of the log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Channel id.
    pub id: u16,
    /// Topic name.
    pub topic: String,
    /// Schema name (`None` for schemaless channels).
    pub schema: Option<String>,
    /// Message encoding.
    pub message_encoding: String,
    /// Messages on the channel (from the statistics, or counted in recovery).
    pub message_count: u64,
}

/// How a log without a readable summary was recovered.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovery {
    /// Complete frames read back.
    pub frames_recovered: u64,
    /// Bytes from the start of the file that hold the recovered records.
    pub valid_bytes: u64,
    /// Why reading stopped (for example "file ends in the middle of a record").
    pub reason: String,
}

/// What a log holds.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSummary {
    /// Frames in the log (recovered frames for a damaged file).
    pub frames: u64,
    /// Number of the first frame (frames are consecutive), `None` when empty.
    pub first_frame: Option<u64>,
    /// Simulated time of the first and last frame, in seconds (to the ns of
    /// the MCAP log time).
    pub time_range_s: Option<(f64, f64)>,
    /// Strands in the groom.
    pub strand_count: usize,
    /// Vertices in the groom.
    pub vertex_count: usize,
    /// Channels, by id.
    pub channels: Vec<ChannelInfo>,
    /// Chunks holding frames.
    pub chunks: usize,
    /// Chunk compressions used (`"none"`, `"lz4"`, `"zstd"`), sorted.
    pub compression: Vec<String>,
    /// The scene file the run was made from, if logged.
    pub scene_toml: Option<String>,
    /// Which simulation stages ran, if logged.
    pub stages: BTreeMap<String, String>,
    /// Every metadata record, by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Names of the metadata records in file order (each name once, where
    /// it first appears).
    pub metadata_order: Vec<String>,
    /// File size in bytes.
    pub file_len: u64,
    /// Set when the file had no readable summary (a run killed mid-way) and
    /// was read by a linear walk.
    pub recovered: Option<Recovery>,
}

impl LogSummary {
    /// The summary of a log of `file_len` bytes before anything is read.
    pub(super) fn empty(file_len: u64) -> Self {
        Self {
            frames: 0,
            first_frame: None,
            time_range_s: None,
            strand_count: 0,
            vertex_count: 0,
            channels: Vec::new(),
            chunks: 0,
            compression: Vec::new(),
            scene_toml: None,
            stages: BTreeMap::new(),
            metadata: BTreeMap::new(),
            metadata_order: Vec::new(),
            file_len,
            recovered: None,
        }
    }
}

impl FrameLogReader {
    /// Takes the ids of the optional channels from `reg`.
    pub(super) fn adopt_optional_channels(&mut self, reg: &Registry) {
        self.stats_channel = reg.channel(STATS_TOPIC);
        self.checkpoint_channel = reg.channel(CHECKPOINT_TOPIC);
        self.timing_channel = reg.channel(TIMING_TOPIC);
        self.tf_channel = reg.channel(TF_TOPIC);
    }

    /// Lists the channels of `reg` in the summary with their message
    /// `counts`, and the chunk compressions used (each once, sorted).
    pub(super) fn describe_channels(
        &mut self,
        reg: &Registry,
        counts: &BTreeMap<u16, u64>,
        mut compression: Vec<String>,
    ) {
        self.summary.channels = reg
            .channels
            .iter()
            .map(|(&id, c)| ChannelInfo {
                id,
                topic: c.topic.clone(),
                schema: reg.schemas.get(&c.schema_id).cloned(),
                message_encoding: c.message_encoding.clone(),
                message_count: counts.get(&id).copied().unwrap_or(0),
            })
            .collect();
        compression.sort();
        compression.dedup();
        self.summary.compression = compression;
    }

    pub(super) fn add_metadata(&mut self, name: String, map: BTreeMap<String, String>) {
        if !self.summary.metadata.contains_key(&name) {
            self.summary.metadata_order.push(name.clone());
        }
        self.summary.metadata.insert(name, map);
    }

    /// Fills the summary fields common to both paths and checks the first
    /// frame.
    pub(super) fn finish_summary(&mut self, times_ns: (Option<u64>, Option<u64>)) -> Result<(), IoError> {
        let frames = self.chunks.last().map_or(0, |c| c.first + c.count);
        self.summary.frames = frames;
        self.summary.chunks = self.chunks.len();
        self.summary.strand_count = self.topology.strand_count();
        self.summary.vertex_count = self.topology.vertex_count();
        self.summary.scene_toml = self
            .summary
            .metadata
            .get(SCENE_METADATA)
            .and_then(|m| m.get("text"))
            .cloned();
        self.summary.stages = self
            .summary
            .metadata
            .get(STAGES_METADATA)
            .cloned()
            .unwrap_or_default();
        if let (Some(a), Some(b)) = times_ns {
            self.summary.time_range_s = Some((a as f64 * 1e-9, b as f64 * 1e-9));
        }
        if self.chunks.is_empty() {
            return Ok(());
        }
        // The writer records the first frame number as metadata, so opening
        // reads no frame; a log without it has its first chunk decoded.
        let recorded = self
            .summary
            .metadata
            .get(FRAMES_METADATA)
            .and_then(|m| m.get("first_frame"));
        let first = match recorded.and_then(|f| f.parse().ok()) {
            Some(f) => f,
            None => {
                let c = self.chunks[0];
                let state = self.state_channel;
                let msgs = self.chunk_messages(c.offset, c.length, |ch, k| ch == state && k == 0)?;
                msgs.first()
                    .and_then(|m| state_frame(&m.data))
                    .ok_or_else(|| self.log_err(Location::Byte(c.offset), "first chunk has no frame"))?
            }
        };
        self.summary.first_frame = Some(first);
        Ok(())
    }
}
