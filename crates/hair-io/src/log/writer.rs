//! Writing frame logs.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use foxglove::messages::{FrameTransform, SceneUpdate};
use hair_core::{Groom, TriangleMesh, Vec3};
use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};

use super::FrameLogReader;
use super::payload::{
    CHECKPOINT_LAYOUT_DOC, Frame, FrameRecord, STATE_LAYOUT_DOC, STATS_JSON_SCHEMA, StatsMessage,
    TIMING_JSON_SCHEMA, TOPOLOGY_LAYOUT_DOC, Topology, encode_checkpoint, encode_state, encode_topology,
};
use super::viz::{HeadPose, StrandLines, encode_colliders, encode_head_transform, schema_of};
use super::{
    BINARY_ENCODING, CHECKPOINT_SCHEMA, CHECKPOINT_TOPIC, CHUNKS_METADATA, COLLIDER_TOPIC, FRAMES_METADATA,
    SCENE_METADATA, SCENE_TOPIC, STAGES_METADATA, STATE_SCHEMA, STATE_TOPIC, STATS_SCHEMA, STATS_TOPIC,
    TF_TOPIC, TIMING_SCHEMA, TIMING_TOPIC, TOPOLOGY_SCHEMA, TOPOLOGY_TOPIC, VERSION_METADATA,
};
use crate::{ErrorKind, IoError, Location};

/// Chunk compression.
///
/// The default is none: simulated `f32` state hardly compresses, so LZ4
/// saves only a few percent of the file while it roughly doubles the
/// writer's time, and that time is taken from the steps when they use every
/// core (`cargo run --release --example logging_cost` in
/// the `hair` package compares the two on a real groom).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogCompression {
    /// Uncompressed chunks: the fastest to write and read.
    #[default]
    None,
    /// LZ4 frames: cheap, a small gain on f32 state (more on still frames).
    Lz4,
    /// Zstandard (single-threaded, so output does not depend on the machine).
    Zstd,
}

impl std::str::FromStr for LogCompression {
    type Err = String;

    /// `none`, `lz4` or `zstd`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Self::None),
            "lz4" => Ok(Self::Lz4),
            "zstd" => Ok(Self::Zstd),
            _ => Err(format!(
                "unknown log compression {s:?} (expected none, lz4 or zstd)"
            )),
        }
    }
}

/// How a log is written.
#[derive(Debug, Clone, PartialEq)]
pub struct LogOptions {
    /// Chunk compression.
    pub compression: LogCompression,
    /// Frames per chunk; the file is flushed after each chunk, so a killed run
    /// loses at most this many frames. At least 1. A frame with a checkpoint
    /// starts a new chunk (after the checkpoint's chunk of its own), so with
    /// `checkpoint_every` a multiple of this the chunks stay this long.
    pub frames_per_chunk: u32,
    /// Also write every `k`-th frame's strands as a `foxglove.SceneUpdate`
    /// of line segments on [`SCENE_TOPIC`](super::SCENE_TOPIC), with the
    /// head pose ([`FrameRecord::head`]) as a `foxglove.FrameTransform` on
    /// [`TF_TOPIC`](super::TF_TOPIC), so the log opens in Foxglove's 3D
    /// panel; 0 writes none (and no collider). The exact-state channel
    /// stays the source of truth.
    pub foxglove_every: u32,
    /// Collider meshes in head coordinates, written once (with
    /// [`foxglove_every`](Self::foxglove_every) on) as triangle lists on
    /// [`COLLIDER_TOPIC`](super::COLLIDER_TOPIC), in the topology's chunk.
    pub foxglove_colliders: Vec<TriangleMesh>,
    /// How often a caller that writes checkpoints should write one (see
    /// [`checkpoint_due`](Self::checkpoint_due)): every this many frames,
    /// plus the last; 0 writes none. The writer itself never decides: it
    /// stores whatever [`FrameRecord::checkpoint`] holds.
    pub checkpoint_every: u32,
    /// Record [`FrameRecord::timing`] on [`TIMING_TOPIC`](super::TIMING_TOPIC).
    /// Off by default: wall-clock values make the files of two identical
    /// runs differ (the frames, stats and checkpoints still match, and
    /// `hair diff` ignores the channel). When off, timings are dropped.
    pub timing: bool,
}

impl LogOptions {
    /// Default [`checkpoint_every`](Self::checkpoint_every): a resume
    /// re-simulates at most 9 frames. A checkpoint of the `hair` crate is
    /// 56 bytes per vertex (f64, hardly compressible) against the state's
    /// 24, so one every 10 frames makes a log about a quarter larger
    /// (`examples/log_speed.rs` measures it); raise it for long runs of big
    /// grooms.
    pub const DEFAULT_CHECKPOINT_EVERY: u32 = 10;

    /// Whether `frame` gets a checkpoint in a run whose last frame is
    /// `last_frame`: every [`checkpoint_every`](Self::checkpoint_every)-th
    /// frame (counting from 0) and the last, none when it is 0.
    pub fn checkpoint_due(&self, frame: u64, last_frame: u64) -> bool {
        self.checkpoint_every > 0
            && (frame.is_multiple_of(u64::from(self.checkpoint_every)) || frame == last_frame)
    }
}

impl Default for LogOptions {
    /// Uncompressed ([`LogCompression`] says why), one chunk per frame,
    /// checkpoints every [`DEFAULT_CHECKPOINT_EVERY`](Self::DEFAULT_CHECKPOINT_EVERY) frames.
    fn default() -> Self {
        Self {
            compression: LogCompression::None,
            frames_per_chunk: 1,
            foxglove_every: 0,
            foxglove_colliders: Vec::new(),
            checkpoint_every: Self::DEFAULT_CHECKPOINT_EVERY,
            timing: false,
        }
    }
}

/// Writes a frame log: scene and topology first, then one state message per
/// frame. See the [module docs](super) for the layout.
pub struct FrameLogWriter<W: Write + Seek = BufWriter<File>> {
    path: PathBuf,
    mcap: Writer<W>,
    state_channel: u16,
    stats_channel: Option<u16>,
    checkpoint_channel: Option<u16>,
    timing_channel: Option<u16>,
    foxglove: Option<Foxglove>,
    timing: bool,
    vertex_count: usize,
    frames_per_chunk: u64,
    /// Frames written, and the number the next one must have.
    written: u64,
    next_frame: Option<u64>,
    last_time_ns: u64,
    in_chunk: u64,
    /// Frames of each closed chunk that holds frames, as (frames, run length).
    chunk_runs: Vec<(u64, u64)>,
    buf: Vec<u8>,
}

impl FrameLogWriter<BufWriter<File>> {
    /// Creates (truncates) the log file at `path`, holding an exclusive lock
    /// on it while the writer lives: a second writer of the same file gets
    /// an error instead of interleaving its frames with the first's.
    pub fn create(
        path: impl AsRef<Path>,
        options: &LogOptions,
        scene_toml: &str,
        groom: &Groom,
    ) -> Result<Self, IoError> {
        let path = path.as_ref();
        let fail = |e: std::io::Error| IoError::new(path, Location::File, e.into());
        // Opened without truncating: the file is emptied only once the lock
        // is ours, so a refused writer leaves the other's log intact.
        let file = File::options()
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(fail)?;
        lock_exclusively(&file).map_err(fail)?;
        file.set_len(0).map_err(fail)?;
        Self::with_name(BufWriter::new(file), path, options, scene_toml, groom)
    }
}

/// Takes the advisory exclusive lock of a log file (held until the file is
/// closed), failing at once when another process holds it.
pub(super) fn lock_exclusively(file: &File) -> std::io::Result<()> {
    file.try_lock().map_err(|e| match e {
        std::fs::TryLockError::WouldBlock => std::io::Error::new(
            std::io::ErrorKind::WouldBlock,
            "another process is writing this log (it holds the file's lock); wait for it to end or write elsewhere",
        ),
        std::fs::TryLockError::Error(e) => e,
    })
}

impl FrameLogWriter<BufWriter<File>> {
    /// Continues the log at `path`, typically one left by a killed run:
    /// every frame that can be read back (all complete chunks) is copied,
    /// with its stats, timings, checkpoint and head pose, into a fresh log
    /// written with `options`, which then replaces the file; the writer is
    /// returned with the last frame copied (`None` if there was none), from
    /// which the simulation resumes. The Foxglove strands are encoded anew
    /// from the copied states, the transforms from the poses read back (a
    /// frame logged without one gets none).
    ///
    /// With the original `options` (colliders included), and extra metadata written before the
    /// first frame (it is copied in file order), the finished log is
    /// byte-for-byte the log an uninterrupted run writes.
    pub fn resume(path: impl AsRef<Path>, options: &LogOptions) -> Result<(Self, Option<Frame>), IoError> {
        Self::resume_through(path, options, None)
    }

    /// [`resume`](Self::resume), keeping only the frames up to and including
    /// `last_kept` (all readable frames when `None`): a caller that resumes
    /// from a checkpoint drops the frames after it and simulates them again.
    pub fn resume_through(
        path: impl AsRef<Path>,
        options: &LogOptions,
        last_kept: Option<u64>,
    ) -> Result<(Self, Option<Frame>), IoError> {
        let path = path.as_ref();
        // Held until the rewritten log replaces this one, so that no other
        // writer starts on the file while its frames are being copied.
        let original = File::open(path).map_err(|e| IoError::new(path, Location::File, e.into()))?;
        lock_exclusively(&original).map_err(|e| IoError::new(path, Location::File, e.into()))?;
        let mut reader = FrameLogReader::open(path)?;
        let summary = reader.summary().clone();
        let groom = reader
            .topology()
            .to_groom(vec![Vec3::zeros(); reader.topology().vertex_count()])
            .map_err(|e| IoError::new(path, Location::File, e.into()))?;
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".resume");
        let tmp = PathBuf::from(tmp);
        let mut writer = Self::create(&tmp, options, summary.scene_toml.as_deref().unwrap_or(""), &groom)?;
        for name in &summary.metadata_order {
            if let Some(map) = summary.metadata.get(name)
                && ![SCENE_METADATA, VERSION_METADATA, FRAMES_METADATA, CHUNKS_METADATA]
                    .contains(&name.as_str())
            {
                writer.write_metadata(name, map)?;
            }
        }
        let mut last = None;
        for frame in reader.frames_with_checkpoints() {
            let f = frame?;
            if last_kept.is_some_and(|l| f.frame > l) {
                break;
            }
            let stats: Vec<(&str, f64)> = f.stats.iter().map(|(k, v)| (k.as_str(), *v)).collect();
            let timing: Vec<(&str, f64)> = f.timing.iter().map(|(k, v)| (k.as_str(), *v)).collect();
            writer.write_record(&FrameRecord {
                stats: &stats,
                timing: &timing,
                checkpoint: f.checkpoint.as_deref(),
                head: f.head,
                ..FrameRecord::new(f.frame, f.time_s, &f.positions, &f.velocities)
            })?;
            last = Some(f);
        }
        drop(reader);
        std::fs::rename(&tmp, path).map_err(|e| IoError::new(path, Location::File, e.into()))?;
        drop(original);
        writer.path = path.to_path_buf();
        Ok((writer, last))
    }
}

impl<W: Write + Seek> FrameLogWriter<W> {
    /// Starts a log on `out`: header, the scene text and version as metadata,
    /// the topology of `groom` (its positions are not written: log them as a
    /// frame), flushed as the first chunk.
    pub fn new(out: W, options: &LogOptions, scene_toml: &str, groom: &Groom) -> Result<Self, IoError> {
        Self::with_name(out, Path::new("<log>"), options, scene_toml, groom)
    }

    /// [`new`](Self::new), naming the output `path` in errors.
    fn with_name(
        out: W,
        path: &Path,
        options: &LogOptions,
        scene_toml: &str,
        groom: &Groom,
    ) -> Result<Self, IoError> {
        let path = path.to_path_buf();
        let fail = |e: mcap::McapError| IoError::new(&path, Location::File, e.into());
        let compression = match options.compression {
            LogCompression::None => None,
            LogCompression::Lz4 => Some(Compression::Lz4),
            LogCompression::Zstd => Some(Compression::Zstd),
        };
        let mut mcap = WriteOptions::new()
            .compression(compression)
            .compression_threads(0)
            .chunk_size(None)
            .profile("")
            .library(concat!("hair-io/", env!("CARGO_PKG_VERSION")))
            .create(out)
            .map_err(fail)?;
        let map = |pairs: &[(&str, &str)]| -> BTreeMap<String, String> {
            pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        };
        mcap.write_metadata(&Metadata {
            name: SCENE_METADATA.into(),
            metadata: map(&[("format", "toml"), ("text", scene_toml)]),
        })
        .map_err(fail)?;
        mcap.write_metadata(&Metadata {
            name: VERSION_METADATA.into(),
            metadata: map(&[
                ("library", concat!("hair-io ", env!("CARGO_PKG_VERSION"))),
                ("layout", "1"),
            ]),
        })
        .map_err(fail)?;
        let topo_schema = mcap
            .add_schema(TOPOLOGY_SCHEMA, BINARY_ENCODING, TOPOLOGY_LAYOUT_DOC.as_bytes())
            .map_err(fail)?;
        let state_schema = mcap
            .add_schema(STATE_SCHEMA, BINARY_ENCODING, STATE_LAYOUT_DOC.as_bytes())
            .map_err(fail)?;
        let topo_channel = mcap
            .add_channel(topo_schema, TOPOLOGY_TOPIC, BINARY_ENCODING, &BTreeMap::new())
            .map_err(fail)?;
        let state_channel = mcap
            .add_channel(state_schema, STATE_TOPIC, BINARY_ENCODING, &BTreeMap::new())
            .map_err(fail)?;
        let header = MessageHeader {
            channel_id: topo_channel,
            sequence: 0,
            log_time: 0,
            publish_time: 0,
        };
        mcap.write_to_known_channel(&header, &encode_topology(&Topology::of(groom)))
            .map_err(fail)?;
        let foxglove = (options.foxglove_every > 0).then(|| Foxglove {
            every: u64::from(options.foxglove_every),
            lines: StrandLines::new(groom.strand_offsets()),
            scene_channel: None,
            tf_channel: None,
        });
        if foxglove.is_some() && !options.foxglove_colliders.is_empty() {
            // Sent once, beside the topology: the colliders never change
            // shape, the transforms move them.
            let (name, encoding, data) = schema_of::<SceneUpdate>();
            let schema = mcap.add_schema(&name, &encoding, &data).map_err(fail)?;
            let channel = mcap
                .add_channel(schema, COLLIDER_TOPIC, &encoding, &BTreeMap::new())
                .map_err(fail)?;
            mcap.write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    ..header
                },
                &encode_colliders(&options.foxglove_colliders),
            )
            .map_err(fail)?;
        }
        mcap.flush().map_err(fail)?;
        Ok(Self {
            path,
            mcap,
            state_channel,
            stats_channel: None,
            checkpoint_channel: None,
            timing_channel: None,
            foxglove,
            timing: options.timing,
            vertex_count: groom.vertex_count(),
            frames_per_chunk: u64::from(options.frames_per_chunk.max(1)),
            written: 0,
            next_frame: None,
            last_time_ns: 0,
            in_chunk: 0,
            chunk_runs: Vec::new(),
            buf: Vec::new(),
        })
    }

    fn err(&self, kind: ErrorKind) -> IoError {
        IoError::new(&self.path, Location::File, kind)
    }

    /// Adds the schema `name` (`schema_data` in `schema_encoding`) and a
    /// channel on `topic` of it, schema first: for the optional channels,
    /// which a log gets only when their first message comes.
    fn add_channel_of_own_schema(
        &mut self,
        name: &str,
        schema_encoding: &str,
        schema_data: &[u8],
        topic: &str,
        message_encoding: &str,
    ) -> Result<u16, IoError> {
        let schema = self
            .mcap
            .add_schema(name, schema_encoding, schema_data)
            .map_err(|e| self.err(e.into()))?;
        self.mcap
            .add_channel(schema, topic, message_encoding, &BTreeMap::new())
            .map_err(|e| self.err(e.into()))
    }

    /// Writes a metadata record (for example [`STAGES_METADATA`](super::STAGES_METADATA)).
    /// Metadata goes between chunks, so the current chunk is closed first.
    pub fn write_metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> Result<(), IoError> {
        self.close_chunk()?;
        self.mcap
            .write_metadata(&Metadata {
                name: name.into(),
                metadata: map.clone(),
            })
            .map_err(|e| self.err(e.into()))
    }

    /// Records which simulation stages ran (stage name to a description such
    /// as `"on"` or `"skipped: no smoothing"`).
    pub fn write_stages(&mut self, stages: &BTreeMap<String, String>) -> Result<(), IoError> {
        self.write_metadata(STAGES_METADATA, stages)
    }

    /// Appends one frame. Frames must be consecutive, times finite,
    /// non-negative and non-decreasing, and both slices as long as the groom.
    /// The chunk is closed and the file flushed once it holds
    /// `frames_per_chunk` frames.
    pub fn write_frame(
        &mut self,
        frame: u64,
        time_s: f64,
        positions: &[Vec3],
        velocities: &[Vec3],
    ) -> Result<(), IoError> {
        self.write_frame_with_stats(frame, time_s, positions, velocities, &[])
    }

    /// [`write_frame`](Self::write_frame) plus the frame's statistics (name,
    /// value) on [`STATS_TOPIC`](super::STATS_TOPIC) as JSON, in the same
    /// chunk; non-finite values are stored as `null` and read back as NaN. An
    /// empty `stats` writes no stats message.
    pub fn write_frame_with_stats(
        &mut self,
        frame: u64,
        time_s: f64,
        positions: &[Vec3],
        velocities: &[Vec3],
        stats: &[(&str, f64)],
    ) -> Result<(), IoError> {
        self.write_record(&FrameRecord {
            stats,
            ..FrameRecord::new(frame, time_s, positions, velocities)
        })
    }

    /// Appends one frame with everything logged for it: a checkpoint first,
    /// in a chunk of its own (closing the current chunk), so that reading
    /// the frame never decompresses it; then, in the frame's chunk, the
    /// state, the stats, the Foxglove strands and head transform (when due)
    /// and the timings. The rules of [`write_frame`](Self::write_frame) apply.
    pub fn write_record(&mut self, r: &FrameRecord<'_>) -> Result<(), IoError> {
        let FrameRecord {
            frame,
            time_s,
            positions,
            velocities,
            stats,
            timing,
            checkpoint,
            head,
        } = *r;
        if let Some(next) = self.next_frame
            && frame != next
        {
            return Err(self.err(ErrorKind::Log(format!(
                "frame {frame} written after frame {}",
                next - 1
            ))));
        }
        if positions.len() != self.vertex_count || velocities.len() != self.vertex_count {
            return Err(self.err(ErrorKind::Log(format!(
                "frame {frame}: {} positions and {} velocities for a groom of {} vertices",
                positions.len(),
                velocities.len(),
                self.vertex_count
            ))));
        }
        let time_ns = time_to_ns(time_s)
            .filter(|&t| self.written == 0 || t >= self.last_time_ns)
            .ok_or_else(|| {
                self.err(ErrorKind::Log(format!(
                    "frame {frame}: time {time_s} s goes backwards or is not finite and non-negative"
                )))
            })?;
        if self.next_frame.is_none() {
            let mut m = BTreeMap::new();
            m.insert("first_frame".to_string(), frame.to_string());
            self.write_metadata(FRAMES_METADATA, &m)?;
        }
        if let Some(bytes) = checkpoint {
            // The checkpoint gets a chunk of its own, just before the chunk
            // its frame starts (the current one is closed early if need be):
            // reading a frame never decompresses a checkpoint, which on a big
            // groom is 2-3x the frame's state. A run killed between the two
            // leaves a checkpoint without its frame, which readers ignore.
            self.close_chunk()?;
            self.write_checkpoint(frame, time_ns, bytes)?;
            self.mcap
                .flush()
                .map_err(|e| IoError::new(&self.path, Location::File, e.into()))?;
        }
        encode_state(&mut self.buf, frame, time_s, positions, velocities);
        let header = frame_header(self.state_channel, frame, time_ns);
        self.mcap
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| IoError::new(&self.path, Location::File, e.into()))?;
        if !stats.is_empty() {
            self.write_json_values(false, frame, time_s, time_ns, stats)?;
        }
        if self
            .foxglove
            .as_ref()
            .is_some_and(|f| self.written.is_multiple_of(f.every))
        {
            self.write_foxglove(frame, time_ns, positions, head.as_ref())?;
        }
        if self.timing && !timing.is_empty() {
            self.write_json_values(true, frame, time_s, time_ns, timing)?;
        }
        self.written += 1;
        self.next_frame = Some(frame + 1);
        self.last_time_ns = time_ns;
        self.in_chunk += 1;
        if self.in_chunk >= self.frames_per_chunk {
            self.close_chunk()?;
        }
        Ok(())
    }

    fn write_checkpoint(&mut self, frame: u64, time_ns: u64, bytes: &[u8]) -> Result<(), IoError> {
        let channel = match self.checkpoint_channel {
            Some(c) => c,
            None => {
                let c = self.add_channel_of_own_schema(
                    CHECKPOINT_SCHEMA,
                    BINARY_ENCODING,
                    CHECKPOINT_LAYOUT_DOC.as_bytes(),
                    CHECKPOINT_TOPIC,
                    BINARY_ENCODING,
                )?;
                self.checkpoint_channel = Some(c);
                c
            }
        };
        encode_checkpoint(&mut self.buf, frame, bytes);
        let header = frame_header(channel, frame, time_ns);
        self.mcap
            .write_to_known_channel(&header, &self.buf)
            .map_err(|e| IoError::new(&self.path, Location::File, e.into()))
    }

    /// The strands' scene update and, with a pose, the head transform.
    fn write_foxglove(
        &mut self,
        frame: u64,
        time_ns: u64,
        positions: &[Vec3],
        head: Option<&HeadPose>,
    ) -> Result<(), IoError> {
        let Some(mut fox) = self.foxglove.take() else {
            return Ok(());
        };
        let written = self.write_foxglove_with(&mut fox, frame, time_ns, positions, head);
        self.foxglove = Some(fox);
        written
    }

    fn write_foxglove_with(
        &mut self,
        fox: &mut Foxglove,
        frame: u64,
        time_ns: u64,
        positions: &[Vec3],
        head: Option<&HeadPose>,
    ) -> Result<(), IoError> {
        let scene = match fox.scene_channel {
            Some(c) => c,
            None => {
                let (name, encoding, data) = schema_of::<SceneUpdate>();
                let c = self.add_channel_of_own_schema(&name, &encoding, &data, SCENE_TOPIC, &encoding)?;
                fox.scene_channel = Some(c);
                c
            }
        };
        fox.lines.encode(&mut self.buf, time_ns, positions);
        self.mcap
            .write_to_known_channel(&frame_header(scene, frame, time_ns), &self.buf)
            .map_err(|e| self.err(e.into()))?;
        let Some(pose) = head else {
            return Ok(());
        };
        let tf = match fox.tf_channel {
            Some(c) => c,
            None => {
                let (name, encoding, data) = schema_of::<FrameTransform>();
                let c = self.add_channel_of_own_schema(&name, &encoding, &data, TF_TOPIC, &encoding)?;
                fox.tf_channel = Some(c);
                c
            }
        };
        encode_head_transform(&mut self.buf, time_ns, pose);
        self.mcap
            .write_to_known_channel(&frame_header(tf, frame, time_ns), &self.buf)
            .map_err(|e| self.err(e.into()))
    }

    /// A stats (or, with `timing`, timing) JSON message.
    fn write_json_values(
        &mut self,
        timing: bool,
        frame: u64,
        time_s: f64,
        time_ns: u64,
        values: &[(&str, f64)],
    ) -> Result<(), IoError> {
        let slot = if timing {
            self.timing_channel
        } else {
            self.stats_channel
        };
        let channel = match slot {
            Some(c) => c,
            None => {
                let (name, topic, schema_text) = if timing {
                    (TIMING_SCHEMA, TIMING_TOPIC, TIMING_JSON_SCHEMA)
                } else {
                    (STATS_SCHEMA, STATS_TOPIC, STATS_JSON_SCHEMA)
                };
                let c = self.add_channel_of_own_schema(
                    name,
                    "jsonschema",
                    schema_text.as_bytes(),
                    topic,
                    "json",
                )?;
                if timing {
                    self.timing_channel = Some(c);
                } else {
                    self.stats_channel = Some(c);
                }
                c
            }
        };
        let message = StatsMessage {
            frame,
            time_s,
            values: values
                .iter()
                .map(|&(k, v)| (k.to_string(), v.is_finite().then_some(v)))
                .collect(),
        };
        let json = serde_json::to_vec(&message).map_err(|e| self.err(ErrorKind::Log(e.to_string())))?;
        let header = frame_header(channel, frame, time_ns);
        self.mcap
            .write_to_known_channel(&header, &json)
            .map_err(|e| self.err(e.into()))
    }

    fn close_chunk(&mut self) -> Result<(), IoError> {
        if self.in_chunk > 0 {
            self.mcap
                .flush()
                .map_err(|e| IoError::new(&self.path, Location::File, e.into()))?;
            match self.chunk_runs.last_mut() {
                Some((frames, run)) if *frames == self.in_chunk => *run += 1,
                _ => self.chunk_runs.push((self.in_chunk, 1)),
            }
            self.in_chunk = 0;
        }
        Ok(())
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u64 {
        self.written
    }

    /// Writes the summary (statistics, indexes, CRCs) and footer; returns
    /// the underlying writer.
    pub fn finish(mut self) -> Result<W, IoError> {
        self.close_chunk()?;
        let runs: Vec<String> = self.chunk_runs.iter().map(|(f, n)| format!("{n}*{f}")).collect();
        let mut m = BTreeMap::new();
        m.insert("frames".to_string(), runs.join(","));
        self.mcap
            .write_metadata(&Metadata {
                name: CHUNKS_METADATA.into(),
                metadata: m,
            })
            .map_err(|e| self.err(e.into()))?;
        self.mcap.finish().map_err(|e| self.err(e.into()))?;
        let mut out = self.mcap.into_inner();
        out.flush()
            .map_err(|e| IoError::new(&self.path, Location::File, e.into()))?;
        Ok(out)
    }
}

/// What the writer keeps for the Foxglove channels.
struct Foxglove {
    every: u64,
    lines: StrandLines,
    scene_channel: Option<u16>,
    tf_channel: Option<u16>,
}

/// The header of frame `frame`'s message on `channel`: the frame number as
/// sequence and its simulated time as both times (see the module docs).
fn frame_header(channel: u16, frame: u64, time_ns: u64) -> MessageHeader {
    MessageHeader {
        channel_id: channel,
        sequence: frame as u32,
        log_time: time_ns,
        publish_time: time_ns,
    }
}

/// Simulated time in whole nanoseconds, or `None` if negative or not finite.
pub(crate) fn time_to_ns(time_s: f64) -> Option<u64> {
    let ns = (time_s * 1e9).round();
    (ns.is_finite() && ns >= 0.0 && ns < u64::MAX as f64).then_some(ns as u64)
}
