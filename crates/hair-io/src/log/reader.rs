//! Reading frame logs: summary, streaming, random access and recovery of
//! files cut short.

use std::collections::{BTreeMap, HashMap, VecDeque};
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::payload::{
    Frame, StatsMessage, Topology, decode_checkpoint, decode_state, decode_topology, state_frame,
};
use super::records::{
    FOOTER_AND_MAGIC, SummarySection, crc32, footer_summary_start, parse_checked, parse_summary,
};
use super::{
    CHECKPOINT_TOPIC, CHUNKS_METADATA, FRAMES_METADATA, SCENE_METADATA, STAGES_METADATA, STATE_TOPIC,
    STATS_TOPIC, TIMING_TOPIC, TOPOLOGY_TOPIC,
};
use crate::{ErrorKind, IoError, Location};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// Before the vertex count is known (the topology chunk), a record inside a
/// chunk may be at most this many times the compressed chunk, or 16 MiB.
const MAX_CHUNK_RATIO: u64 = 1024;
const MIN_CHUNK_BOUND: u64 = 16 << 20;

/// The largest record inside a chunk of a log of `vertices` vertices: the
/// state (24 bytes per vertex), point cloud (16, base64) or a checkpoint
/// (the `hair` crate's f64 state: 56), plus room for stats.
/// Chunks are decoded record by record under this limit, so a corrupt length
/// cannot make the reader allocate far beyond what the log can hold.
fn record_limit(vertices: usize) -> u64 {
    (1 << 20) + 64 * vertices as u64
}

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

/// Where the frames of one chunk are.
#[derive(Debug, Clone, Copy)]
struct ChunkRef {
    /// Offset and length of the whole chunk record.
    offset: u64,
    length: u64,
    /// Ordinal (0-based over the log) of the chunk's first frame, and count.
    first: u64,
    count: u64,
}

/// A chunk holding checkpoints: one of its own (the writer puts each
/// checkpoint in a chunk just before the chunk its frame starts), or, in a
/// log of an older layout, a frame chunk.
#[derive(Debug, Clone, Copy)]
struct CheckpointChunk {
    offset: u64,
    length: u64,
    /// The ordinal of the frame whose checkpoint it holds (a chunk of its
    /// own: the frame after it, possibly not in a file cut short), or the
    /// chunk's first frame (which any of its frames' it may hold).
    min_ordinal: u64,
    /// Whether it is also a frame chunk (older layout).
    holds_frames: bool,
}

impl CheckpointChunk {
    /// `offset`/`length` of a chunk with checkpoints, placed among the frame
    /// chunks `frames` (sorted by offset).
    fn new(offset: u64, length: u64, frames: &[ChunkRef]) -> Self {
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

/// Read + Seek over a file or bytes in memory.
enum Source {
    File(File),
    Bytes(io::Cursor<Vec<u8>>),
}

impl Read for Source {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            Source::File(f) => f.read(buf),
            Source::Bytes(c) => c.read(buf),
        }
    }
}

impl Seek for Source {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        match self {
            Source::File(f) => f.seek(pos),
            Source::Bytes(c) => c.seek(pos),
        }
    }
}

/// A message decoded from a chunk.
struct Msg {
    channel: u16,
    data: Vec<u8>,
}

/// Reads a frame log. Opening reads the summary and indexes (or, for a file
/// cut short, walks it); frames are decoded on demand.
pub struct FrameLogReader {
    path: PathBuf,
    src: Source,
    len: u64,
    summary: LogSummary,
    topology: Topology,
    chunks: Vec<ChunkRef>,
    /// Chunks holding checkpoints, by offset.
    checkpoint_chunks: Vec<CheckpointChunk>,
    state_channel: u16,
    stats_channel: Option<u16>,
    checkpoint_channel: Option<u16>,
    timing_channel: Option<u16>,
}

/// Channel and schema records seen, by id.
#[derive(Default)]
struct Registry {
    schemas: HashMap<u16, String>,
    channels: BTreeMap<u16, (String, u16, String)>,
}

impl Registry {
    fn add(&mut self, record: &Record<'_>) {
        match record {
            Record::Schema { header, .. } => {
                self.schemas.insert(header.id, header.name.clone());
            }
            Record::Channel(c) => {
                self.channels
                    .insert(c.id, (c.topic.clone(), c.schema_id, c.message_encoding.clone()));
            }
            _ => {}
        }
    }

    fn channel(&self, topic: &str) -> Option<u16> {
        self.channels
            .iter()
            .find(|(_, (t, _, _))| t == topic)
            .map(|(&id, _)| id)
    }
}

impl FrameLogReader {
    /// Opens a log file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, IoError> {
        let path = path.as_ref();
        let fail = |e: io::Error| IoError::new(path, Location::File, e.into());
        let file = File::open(path).map_err(fail)?;
        let len = file.metadata().map_err(fail)?.len();
        Self::init(path, Source::File(file), len)
    }

    /// Reads a log held in memory; `name` names it in errors.
    pub fn from_bytes(bytes: Vec<u8>, name: &Path) -> Result<Self, IoError> {
        let len = bytes.len() as u64;
        Self::init(name, Source::Bytes(io::Cursor::new(bytes)), len)
    }

    fn init(path: &Path, mut src: Source, len: u64) -> Result<Self, IoError> {
        let mut magic = [0u8; 8];
        let got =
            read_up_to(&mut src, 0, &mut magic).map_err(|e| IoError::new(path, Location::File, e.into()))?;
        if got < MAGIC.len() {
            return Err(IoError::new(
                path,
                Location::Byte(0),
                ErrorKind::Truncated {
                    what: "MCAP magic",
                    needed: MAGIC.len() as u64,
                    available: got as u64,
                },
            ));
        }
        if magic != MAGIC {
            return Err(IoError::new(
                path,
                Location::Byte(0),
                ErrorKind::BadMagic {
                    expected: "the MCAP magic \\x89MCAP0\\r\\n",
                    found: format!("{:?}", String::from_utf8_lossy(&magic)),
                },
            ));
        }
        let mut reader = Self {
            path: path.to_path_buf(),
            src,
            len,
            summary: LogSummary {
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
                file_len: len,
                recovered: None,
            },
            topology: Topology {
                strand_offsets: vec![0],
                pinned: Vec::new(),
                thickness: None,
            },
            chunks: Vec::new(),
            checkpoint_chunks: Vec::new(),
            state_channel: 0,
            stats_channel: None,
            checkpoint_channel: None,
            timing_channel: None,
        };
        match reader.load_indexed() {
            Ok(true) => Ok(reader),
            Ok(false) => {
                reader.recover("no summary section (the run did not finish)".into())?;
                Ok(reader)
            }
            Err(e) => {
                // Forget whatever the indexed path gathered before it failed.
                reader.chunks.clear();
                reader.checkpoint_chunks.clear();
                reader.summary.metadata.clear();
                reader.summary.metadata_order.clear();
                reader.summary.channels.clear();
                reader.stats_channel = None;
                reader.checkpoint_channel = None;
                reader.timing_channel = None;
                reader.recover(format!("summary unreadable ({e})"))?;
                Ok(reader)
            }
        }
    }

    fn err(&self, at: Location, kind: ErrorKind) -> IoError {
        IoError::new(&self.path, at, kind)
    }

    fn log_err(&self, at: Location, msg: impl Into<String>) -> IoError {
        self.err(at, ErrorKind::Log(msg.into()))
    }

    /// Reads `len` bytes at `offset`, after checking they lie in the file.
    fn read_exact_at(&mut self, offset: u64, len: u64) -> Result<Vec<u8>, IoError> {
        if offset.checked_add(len).is_none_or(|end| end > self.len) {
            return Err(self.err(
                Location::Byte(offset),
                ErrorKind::Truncated {
                    what: "indexed record",
                    needed: len,
                    available: self.len.saturating_sub(offset),
                },
            ));
        }
        let mut buf = vec![0u8; len as usize];
        let io = |e: io::Error| IoError::new(&self.path, Location::Byte(offset), e.into());
        self.src.seek(SeekFrom::Start(offset)).map_err(io)?;
        self.src.read_exact(&mut buf).map_err(io)?;
        Ok(buf)
    }

    /// Loads summary and indexes; `Ok(false)` when the file has no summary.
    fn load_indexed(&mut self) -> Result<bool, IoError> {
        let Some(summary) = self.read_summary()? else {
            return Ok(false);
        };
        let mut reg = Registry::default();
        for (id, name) in &summary.schemas {
            reg.schemas.insert(*id, name.clone());
        }
        for (id, schema, topic, encoding) in &summary.channels {
            reg.channels
                .insert(*id, (topic.clone(), *schema, encoding.clone()));
        }
        let state = reg.channel(STATE_TOPIC).ok_or_else(|| {
            self.log_err(
                Location::File,
                format!("no {STATE_TOPIC} channel: not a hair frame log"),
            )
        })?;
        let topo = reg
            .channel(TOPOLOGY_TOPIC)
            .ok_or_else(|| self.log_err(Location::File, format!("no {TOPOLOGY_TOPIC} channel")))?;
        self.state_channel = state;
        self.stats_channel = reg.channel(STATS_TOPIC);
        self.checkpoint_channel = reg.channel(CHECKPOINT_TOPIC);
        self.timing_channel = reg.channel(TIMING_TOPIC);

        for mi in &summary.metadata_indexes {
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
        let counts = summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();

        let mut indexes = summary.chunk_indexes.clone();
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
        let mut compression: Vec<String> = indexes
            .iter()
            .map(|ci| compression_name(&ci.compression))
            .collect();
        compression.sort();
        compression.dedup();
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
        self.topology = decode_topology(&m.data).map_err(|e| self.log_err(at, e))?;

        // Frames per chunk: from the writer's `hair.chunks` record when it
        // agrees with the chunk index (no read per chunk), else from each
        // chunk's message index.
        let frame_chunks: Vec<&mcap::records::ChunkIndex> = indexes
            .iter()
            .filter(|ci| ci.message_index_offsets.contains_key(&state))
            .collect();
        let recorded = self
            .summary
            .metadata
            .get(CHUNKS_METADATA)
            .and_then(|m| m.get("frames"))
            .and_then(|rle| parse_run_lengths(rle))
            .filter(|c| {
                c.len() == frame_chunks.len()
                    && counts.get(&state).is_none_or(|&n| n == c.iter().sum::<u64>())
            });
        let per_chunk = match recorded {
            Some(c) => c,
            None => {
                let mut c = Vec::with_capacity(frame_chunks.len());
                for ci in &frame_chunks {
                    let mi = ci.message_index_offsets[&state];
                    c.push(self.message_index_len(mi, state)?);
                }
                c
            }
        };
        let mut total = 0u64;
        for (ci, &count) in frame_chunks.iter().zip(&per_chunk) {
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
        if let Some(&n) = counts.get(&state)
            && n != total
        {
            return Err(self.log_err(
                Location::File,
                format!("statistics count {n} frames but the message indexes {total}"),
            ));
        }
        if let Some(ck) = self.checkpoint_channel {
            self.checkpoint_chunks = indexes
                .iter()
                .filter(|ci| ci.message_index_offsets.contains_key(&ck))
                .map(|ci| CheckpointChunk::new(ci.chunk_start_offset, ci.chunk_length, &self.chunks))
                .collect();
        }
        // Chunks holding frames hold only their frames' messages, so their
        // time bounds are the frames'.
        let times = (
            frame_chunks.first().map(|c| c.message_start_time),
            frame_chunks.last().map(|c| c.message_end_time),
        );
        self.summary.channels = reg
            .channels
            .iter()
            .map(|(&id, (topic, schema, enc))| ChannelInfo {
                id,
                topic: topic.clone(),
                schema: reg.schemas.get(schema).cloned(),
                message_encoding: enc.clone(),
                message_count: counts.get(&id).copied().unwrap_or(0),
            })
            .collect();
        compression.sort();
        compression.dedup();
        self.summary.compression = compression;
        self.finish_summary(times)?;
        Ok(true)
    }

    /// The summary section, read with every record checked (see
    /// [`records`](super::records)); `Ok(None)` when the file has none.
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
        if crc != 0 && crc32(&bytes) != crc {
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

    /// The bytes of the chunk record at `offset` (whole record of `length`
    /// bytes), checked to be a chunk of that length.
    fn read_chunk(&mut self, offset: u64, length: u64) -> Result<Vec<u8>, IoError> {
        let bytes = self.read_exact_at(offset, length)?;
        let record_len = u64::from_le_bytes(bytes[1..9].try_into().unwrap_or_default());
        if bytes[0] != op::CHUNK || record_len != length - 9 {
            return Err(self.log_err(Location::Byte(offset), "index does not point at a chunk"));
        }
        Ok(bytes)
    }

    /// The record size limit inside chunks, once the vertex count is known.
    fn chunk_record_limit(&self) -> Option<u64> {
        (!self.topology.pinned.is_empty()).then(|| record_limit(self.topology.vertex_count()))
    }

    /// Reads and decodes the chunk record at `offset` into the messages
    /// `keep(channel, k)` selects (the `k`-th of `channel`), checking the CRC.
    fn chunk_messages(
        &mut self,
        offset: u64,
        length: u64,
        keep: impl FnMut(u16, u64) -> bool,
    ) -> Result<Vec<Msg>, IoError> {
        let bytes = self.read_chunk(offset, length)?;
        decode_chunk(
            &bytes[9..],
            &mut Registry::default(),
            keep,
            self.chunk_record_limit(),
        )
        .map_err(|e| self.err(Location::Byte(offset), e))
    }

    /// Walks the file record by record, keeping every complete chunk.
    fn recover(&mut self, why: String) -> Result<(), IoError> {
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_emit_chunks(true)
                .with_record_length_limit(self.len as usize),
        );
        let mut reg = Registry::default();
        let mut counts: BTreeMap<u16, u64> = BTreeMap::new();
        let mut offset = 0u64; // of the next record (after the magic)
        let mut pos = 0u64; // bytes fed to the reader
        let mut valid = MAGIC.len() as u64;
        let mut topology = None;
        let mut frames = 0u64;
        let mut times = (None, None);
        let mut compression = Vec::new();
        let mut pending: Vec<(u64, Vec<u8>)> = Vec::new();
        let stop: String;
        'walk: loop {
            let event = match reader.next_event() {
                None => {
                    stop = "end of file".into();
                    break;
                }
                Some(e) => e,
            };
            match event {
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let n = n.min((self.len - pos.min(self.len)) as usize).max(1);
                    let buf = reader.insert(n);
                    let got = match read_up_to(&mut self.src, pos, buf) {
                        Ok(g) => g,
                        Err(e) => {
                            stop = format!("read error: {e}");
                            break;
                        }
                    };
                    pos += got as u64;
                    reader.notify_read(got);
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    let at = if offset == 0 { MAGIC.len() as u64 } else { offset };
                    let end = at + 9 + data.len() as u64;
                    offset = end;
                    match opcode {
                        op::SCHEMA | op::CHANNEL | op::METADATA => match parse_checked(opcode, data) {
                            Ok(Record::Metadata(m)) => self.add_metadata(m.name, m.metadata),
                            Ok(r) => reg.add(&r),
                            Err(e) => {
                                stop = format!("record at byte {at}: {e}");
                                break;
                            }
                        },
                        op::CHUNK => pending.push((at, data.to_vec())),
                        op::DATA_END | op::FOOTER => {
                            stop = "end of the data section".into();
                            break;
                        }
                        _ => {}
                    }
                    // Decode chunks outside the borrow of `reader`.
                    for (at, body) in pending.drain(..) {
                        let limit = topology
                            .as_ref()
                            .map(|t: &Topology| record_limit(t.vertex_count()));
                        let msgs = match decode_chunk(&body, &mut reg, |_, _| true, limit) {
                            Ok(m) => m,
                            Err(e) => {
                                stop = format!("chunk at byte {at}: {e}");
                                break 'walk;
                            }
                        };
                        let mut chunk_frames = 0u64;
                        let state = reg.channel(STATE_TOPIC);
                        if topology.is_none()
                            && let Some(topo) = reg.channel(TOPOLOGY_TOPIC)
                            && let Some(m) = msgs.iter().find(|m| m.channel == topo)
                        {
                            topology = Some(
                                decode_topology(&m.data).map_err(|e| self.log_err(Location::Byte(at), e))?,
                            );
                        }
                        for m in &msgs {
                            *counts.entry(m.channel).or_default() += 1;
                            if Some(m.channel) == state {
                                let time = decode_time(&m.data);
                                times.0.get_or_insert(time);
                                times.1 = Some(time);
                                chunk_frames += 1;
                            }
                        }
                        compression.push(chunk_compression(&body));
                        if chunk_frames > 0 {
                            self.chunks.push(ChunkRef {
                                offset: at,
                                length: 9 + body.len() as u64,
                                first: frames,
                                count: chunk_frames,
                            });
                            frames += chunk_frames;
                        }
                        let ck = reg.channel(CHECKPOINT_TOPIC);
                        if msgs.iter().any(|m| Some(m.channel) == ck) {
                            self.checkpoint_chunks.push(CheckpointChunk::new(
                                at,
                                9 + body.len() as u64,
                                &self.chunks,
                            ));
                        }
                        valid = at + 9 + body.len() as u64;
                    }
                    if opcode != op::CHUNK {
                        valid = valid.max(end);
                    }
                }
                Err(e) => {
                    stop = match e {
                        mcap::McapError::UnexpectedEof => "the file ends in the middle of a record".into(),
                        e => format!("{e} after byte {valid}"),
                    };
                    break;
                }
            }
        }
        self.state_channel = reg.channel(STATE_TOPIC).ok_or_else(|| {
            self.log_err(
                Location::File,
                format!("{why}; no {STATE_TOPIC} channel recovered ({stop})"),
            )
        })?;
        self.stats_channel = reg.channel(STATS_TOPIC);
        self.checkpoint_channel = reg.channel(CHECKPOINT_TOPIC);
        self.timing_channel = reg.channel(TIMING_TOPIC);
        self.topology = topology
            .ok_or_else(|| self.log_err(Location::File, format!("{why}; no topology recovered ({stop})")))?;
        self.summary.channels = reg
            .channels
            .iter()
            .map(|(&id, (topic, schema, enc))| ChannelInfo {
                id,
                topic: topic.clone(),
                schema: reg.schemas.get(schema).cloned(),
                message_encoding: enc.clone(),
                message_count: counts.get(&id).copied().unwrap_or(0),
            })
            .collect();
        compression.sort();
        compression.dedup();
        self.summary.compression = compression;
        self.summary.recovered = Some(Recovery {
            frames_recovered: frames,
            valid_bytes: valid,
            reason: format!("{why}; stopped at {stop}"),
        });
        self.finish_summary((
            times.0.map(|t| (t * 1e9) as u64),
            times.1.map(|t| (t * 1e9) as u64),
        ))?;
        if let (Some(first), Some(last)) = times {
            self.summary.time_range_s = Some((first, last));
        }
        Ok(())
    }

    fn add_metadata(&mut self, name: String, map: BTreeMap<String, String>) {
        if !self.summary.metadata.contains_key(&name) {
            self.summary.metadata_order.push(name.clone());
        }
        self.summary.metadata.insert(name, map);
    }

    /// Fills the summary fields common to both paths and checks the first
    /// frame.
    fn finish_summary(&mut self, times_ns: (Option<u64>, Option<u64>)) -> Result<(), IoError> {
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

    /// What the log holds.
    pub fn summary(&self) -> &LogSummary {
        &self.summary
    }

    /// The groom's topology.
    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// Number of frames.
    pub fn frame_count(&self) -> u64 {
        self.summary.frames
    }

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

    /// The newest checkpoint at or before frame `at_or_before`: its frame
    /// number and bytes ([`CHECKPOINT_TOPIC`](super::CHECKPOINT_TOPIC)),
    /// `None` when the log holds none that early. Only checkpoint chunks are
    /// read, from that frame's backwards until one holds a checkpoint.
    pub fn latest_checkpoint(&mut self, at_or_before: u64) -> Result<Option<(u64, Vec<u8>)>, IoError> {
        let first = self.summary.first_frame.unwrap_or(0);
        let Some(ordinal) = at_or_before.checked_sub(first) else {
            return Ok(None);
        };
        let end = self
            .checkpoint_chunks
            .partition_point(|c| c.min_ordinal <= ordinal);
        for i in (0..end).rev() {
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
        let first = self.summary.first_frame.unwrap_or(0);
        let Some(ordinal) = frame.checked_sub(first) else {
            return Ok(None);
        };
        let end = self
            .checkpoint_chunks
            .partition_point(|c| c.min_ordinal <= ordinal);
        for i in (0..end).rev() {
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

    /// The checkpoints (frame, bytes) of checkpoint chunk `i`.
    fn checkpoints_in(&mut self, i: usize) -> Result<Vec<(u64, Vec<u8>)>, IoError> {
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

    /// The frames of chunk `ci` (only its `only`-th when given), with their
    /// stats (and, with `with_checkpoints`, checkpoints stored in the chunk
    /// by the older layout), checked against the frame numbers the index implies. States
    /// are decoded straight from the decompressed chunk, without a copy.
    fn decode_frames(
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
        let vertices = self.topology.vertex_count();
        let bytes = self.read_chunk(c.offset, c.length)?;
        let first = self.summary.first_frame.unwrap_or(0) + c.first + only.unwrap_or(0);
        let mut frames: Vec<Frame> = Vec::with_capacity(if only.is_some() { 1 } else { c.count as usize });
        walk_chunk(
            &bytes[9..],
            &mut Registry::default(),
            self.chunk_record_limit(),
            |ch, k, data| {
                if ch == state && only.is_none_or(|o| o == k) {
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

impl std::fmt::Debug for FrameLogReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameLogReader")
            .field("path", &self.path)
            .field("frames", &self.summary.frames)
            .field("chunks", &self.chunks.len())
            .field("recovered", &self.summary.recovered)
            .finish_non_exhaustive()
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

/// Reads from `offset` until `buf` is full or the source ends.
fn read_up_to(src: &mut Source, offset: u64, buf: &mut [u8]) -> io::Result<usize> {
    src.seek(SeekFrom::Start(offset))?;
    let mut got = 0;
    while got < buf.len() {
        match src.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

fn compression_name(c: &str) -> String {
    if c.is_empty() { "none".into() } else { c.into() }
}

fn chunk_compression(body: &[u8]) -> String {
    match parse_checked(op::CHUNK, body) {
        Ok(Record::Chunk { header, .. }) => compression_name(&header.compression),
        _ => "?".into(),
    }
}

fn decode_time(state: &[u8]) -> f64 {
    state
        .get(8..16)
        .and_then(|b| b.try_into().ok())
        .map_or(f64::NAN, |b| f64::from_bits(u64::from_le_bytes(b)))
}

/// Decompresses a chunk (its record body) and returns the messages `keep`
/// selects, after checking its CRC (see [`walk_chunk`]).
fn decode_chunk(
    body: &[u8],
    reg: &mut Registry,
    mut keep: impl FnMut(u16, u64) -> bool,
    record_limit: Option<u64>,
) -> Result<Vec<Msg>, ErrorKind> {
    let mut out = Vec::new();
    walk_chunk(body, reg, record_limit, |channel, k, data| {
        if keep(channel, k) {
            out.push(Msg {
                channel,
                data: data.to_vec(),
            });
        }
        Ok(())
    })?;
    Ok(out)
}

/// Decompresses a chunk (its record body), calling `on_message(channel, k,
/// data)` for the `k`-th message of each channel; schema and channel records
/// inside are added to `reg`. Records are limited to `record_limit` bytes
/// (or a bound from the compressed size when `None`). The chunk CRC is
/// checked at its end, so a caller must discard what it gathered when this
/// returns an error.
fn walk_chunk(
    body: &[u8],
    reg: &mut Registry,
    record_limit: Option<u64>,
    mut on_message: impl FnMut(u16, u64, &[u8]) -> Result<(), ErrorKind>,
) -> Result<(), ErrorKind> {
    let header = match parse_checked(op::CHUNK, body)? {
        Record::Chunk { header, .. } => header,
        _ => return Err(ErrorKind::Log("not a chunk".into())),
    };
    if header.compressed_size > body.len() as u64 {
        return Err(ErrorKind::Log(format!(
            "chunk claims {} compressed bytes in a record of {}",
            header.compressed_size,
            body.len()
        )));
    }
    let bound = record_limit
        .unwrap_or_else(|| MIN_CHUNK_BOUND.max((body.len() as u64).saturating_mul(MAX_CHUNK_RATIO)))
        .min(usize::MAX as u64);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_validate_chunk_crcs(true)
            .with_record_length_limit(bound as usize),
    );
    let mut prefix = vec![op::CHUNK];
    prefix.extend_from_slice(&(body.len() as u64).to_le_bytes());
    let mut input: [&[u8]; 2] = [&prefix, body];
    let mut seen: HashMap<u16, u64> = HashMap::new();
    while let Some(event) = reader.next_event() {
        match event? {
            LinearReadEvent::ReadRequest(n) => {
                let part = if input[0].is_empty() { 1 } else { 0 };
                let take = n.min(input[part].len());
                reader.insert(take).copy_from_slice(&input[part][..take]);
                input[part] = &input[part][take..];
                reader.notify_read(take);
            }
            // Only schemas, channels and messages belong in a chunk.
            LinearReadEvent::Record { opcode, .. }
                if ![op::SCHEMA, op::CHANNEL, op::MESSAGE].contains(&opcode) => {}
            LinearReadEvent::Record { data, opcode } => match parse_checked(opcode, data)? {
                Record::Message { header, data } => {
                    let k = seen.entry(header.channel_id).or_default();
                    on_message(header.channel_id, *k, &data)?;
                    *k += 1;
                }
                r => reg.add(&r),
            },
        }
    }
    Ok(())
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
