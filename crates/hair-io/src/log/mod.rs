//! MCAP frame logs: every simulated frame, exactly, for replay, diffing and
//! crash recovery.
//!
//! A log is an [MCAP](https://mcap.dev) file (the `mcap` crate) that any MCAP
//! tool can open. It holds:
//!
//! | record | content |
//! |---|---|
//! | Metadata `hair.scene` | `{"format": "toml", "text": <scene file>}` |
//! | Metadata `hair.version` | `{"library": "hair-io <version>", "layout": "1"}` |
//! | Metadata `hair.stages` (optional, any time) | which simulation stages ran, a string map |
//! | Metadata `hair.frames`, before the first frame | `{"first_frame": N}` |
//! | Metadata `hair.chunks`, at the end | frames per chunk, run-length encoded: `{"frames": "count*frames,..."}` |
//! | channel [`TOPOLOGY_TOPIC`], one message at `log_time` 0 | strand offsets, pinned flags, thickness |
//! | channel [`STATE_TOPIC`], one message per frame | the exact state (below) |
//! | channel [`STATS_TOPIC`] (optional), one per frame | JSON `{"frame", "time_s", "values": {name: number}}` |
//! | channel [`COLLIDER_TOPIC`] (optional), one message at `log_time` 0 | `foxglove.SceneUpdate`: the colliders as triangle lists in the `head` frame |
//! | channel [`SCENE_TOPIC`] (optional), every k-th frame | `foxglove.SceneUpdate`: the strands as one line list in the `world` frame |
//! | channel [`TF_TOPIC`] (optional), with each scene update | `foxglove.FrameTransform` `world` → `head`: the head pose |
//! | channel [`CHECKPOINT_TOPIC`] (optional), some frames | `u64 frame` + opaque bytes: the caller's exact resume state (the `hair` crate stores the f64 simulation state) |
//! | channel [`TIMING_TOPIC`] (optional), one per frame | JSON like the stats: wall-clock measurements, never part of digests or diffs |
//!
//! **Exact-state layout** (schema `hair.State`, encodings [`BINARY_ENCODING`];
//! little-endian; the schema record carries this description as text):
//!
//! ```text
//! u64 frame; f64 time_s; u32 vertex_count; u32 reserved = 0;
//! f32 positions[vertex_count][3]; f32 velocities[vertex_count][3]
//! ```
//!
//! **Topology layout** (schema `hair.Topology`):
//!
//! ```text
//! u32 layout = 1; u32 strand_count; u32 vertex_count; u32 flags (bit 0: thickness);
//! u32 strand_offsets[strand_count + 1]; u8 pinned[vertex_count];
//! f32 thickness[strand_count] (if flags & 1)
//! ```
//!
//! Messages carry `log_time = publish_time = round(time_s * 1e9)` ns of
//! simulated time and `sequence = frame` (mod 2^32); nothing in the file
//! depends on the wall clock or the thread count, so the same run gives the
//! same bytes. Frames must be consecutive (`first, first + 1, ...`), which
//! makes frame N the `(N - first)`-th state message and lets
//! [`FrameLogReader::read_frame`] find its chunk from the message indexes
//! alone.
//!
//! The Foxglove channels ([`LogOptions::foxglove_every`]) are protobuf,
//! with the `foxglove` crate's schemas, so Foxglove's 3D panel draws the
//! strands on the moving head (the `viz` module says why the strands are a
//! line list); they are a function of the frame state and head pose alone.
//!
//! The messages of a frame (state, stats, Foxglove, timing) share its chunk;
//! a checkpoint is written just before, in a chunk of its own (the frame
//! then starts a chunk), so that
//! reading or streaming frames never decompresses one (a `hair` checkpoint
//! is 56 bytes per vertex, 2.3x the state): [`FrameLogReader::read_frame`]
//! and [`FrameLogReader::frames`] leave [`Frame::checkpoint`] empty, and
//! [`FrameLogReader::latest_checkpoint`], [`FrameLogReader::checkpoint`] and
//! [`FrameLogReader::frames_with_checkpoints`] read the checkpoint chunks.
//! `hair.chunks` counts the frame chunks only. Everything but [`TIMING_TOPIC`] is a function of the run, so
//! determinism checks (the golden test, `hair diff`) ignore that channel:
//! see [`DETERMINISTIC_TOPICS`].
//!
//! **Chunks and crash safety.** The writer closes a chunk (and flushes the
//! file) every [`LogOptions::frames_per_chunk`] frames, so a run killed with
//! SIGKILL loses at most that many frames: the file then has no summary or
//! footer, and [`FrameLogReader::open`] falls back to a linear walk that
//! keeps every complete chunk whose CRC checks out, reporting the count in
//! [`LogSummary::recovered`]. A finished log has a summary section with
//! statistics, chunk, message and metadata indexes and CRCs.
//!
//! ```
//! use hair_core::{Groom, Vec3};
//! use hair_io::log::{FrameLogReader, FrameLogWriter, LogOptions};
//! let groom = Groom::from_strands([vec![Vec3::zeros(), Vec3::new(0.0, -0.1, 0.0)]]).unwrap();
//! let mut w = FrameLogWriter::new(std::io::Cursor::new(Vec::new()), &LogOptions::default(),
//!     "dt = 0.04\n", &groom).unwrap();
//! let v = vec![Vec3::zeros(); 2];
//! for frame in 0..3 {
//!     w.write_frame(frame, frame as f64 / 24.0, groom.positions(), &v).unwrap();
//! }
//! let bytes = w.finish().unwrap().into_inner();
//! let mut r = FrameLogReader::from_bytes(bytes, "run.mcap".as_ref()).unwrap();
//! assert_eq!(r.summary().frames, 3);
//! assert_eq!(r.read_frame(2).unwrap().positions, groom.positions());
//! ```

mod diff;
mod payload;
mod reader;
mod records;
mod viz;
mod writer;

pub use diff::{
    CheckpointComparison, FrameDeviation, LogDiff, ParamDiff, Tolerance, diff_logs, diff_readers, diff_scenes,
};
pub use payload::{Frame, FrameRecord, Topology};
pub use reader::{ChannelInfo, DamagedCheckpoint, FrameIter, FrameLogReader, LogSummary, Recovery};
pub use viz::{HEAD_FRAME, HeadPose, WORLD_FRAME};
pub use writer::{FrameLogWriter, LogCompression, LogOptions};

/// Topic of the exact per-frame state.
pub const STATE_TOPIC: &str = "/hair/state";
/// Topic of the one topology message.
pub const TOPOLOGY_TOPIC: &str = "/hair/topology";
/// Topic of the optional per-frame statistics (JSON).
pub const STATS_TOPIC: &str = "/hair/stats";
/// Topic of the optional Foxglove strands ([`LogOptions::foxglove_every`]).
pub const SCENE_TOPIC: &str = "/hair/scene";
/// Topic of the optional Foxglove colliders ([`LogOptions::foxglove_colliders`]).
pub const COLLIDER_TOPIC: &str = "/hair/colliders";
/// Topic of the optional head transforms ([`FrameRecord::head`]); `/tf` is
/// where Foxglove and ROS tools look for them.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the optional resume checkpoints ([`FrameLogWriter::write_record`]).
pub const CHECKPOINT_TOPIC: &str = "/hair/checkpoint";
/// Schema name of [`CHECKPOINT_TOPIC`] messages.
pub const CHECKPOINT_SCHEMA: &str = "hair.Checkpoint";
/// Topic of the optional wall-clock timings (JSON, like [`STATS_TOPIC`]).
/// Timings differ from run to run, so they are excluded from every digest
/// and comparison.
pub const TIMING_TOPIC: &str = "/hair/timing";
/// Schema name of [`TIMING_TOPIC`] messages.
pub const TIMING_SCHEMA: &str = "hair.FrameTiming";
/// The topics whose content is a function of the run alone (same scene,
/// same bytes): what determinism and golden tests digest.
pub const DETERMINISTIC_TOPICS: [&str; 7] = [
    TOPOLOGY_TOPIC,
    STATE_TOPIC,
    STATS_TOPIC,
    SCENE_TOPIC,
    COLLIDER_TOPIC,
    TF_TOPIC,
    CHECKPOINT_TOPIC,
];
/// Schema name of [`STATE_TOPIC`] messages.
pub const STATE_SCHEMA: &str = "hair.State";
/// Schema name of [`TOPOLOGY_TOPIC`] messages.
pub const TOPOLOGY_SCHEMA: &str = "hair.Topology";
/// Schema name of [`STATS_TOPIC`] messages.
pub const STATS_SCHEMA: &str = "hair.FrameStats";
/// Schema and message encoding of the binary channels: the layouts above.
pub const BINARY_ENCODING: &str = "x-hair-le";
/// Metadata record holding the scene text.
pub const SCENE_METADATA: &str = "hair.scene";
/// Metadata record holding which stages ran.
pub const STAGES_METADATA: &str = "hair.stages";
/// Metadata record holding the first frame's number (`first_frame`),
/// written just before that frame.
pub const FRAMES_METADATA: &str = "hair.frames";
/// Metadata record holding the frame count of each chunk as run lengths
/// (`frames`: `"count*frames,..."`), written by `finish` so that opening a
/// log reads no per-chunk index.
pub const CHUNKS_METADATA: &str = "hair.chunks";
/// Metadata record holding the library version.
pub const VERSION_METADATA: &str = "hair.version";
