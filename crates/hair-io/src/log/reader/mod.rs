//! Reading frame logs: the reader, its byte source and the chunk index it
//! keeps; summary loading, recovery, frame decoding and iteration live in the
//! submodules.

mod checkpoints;
mod chunk;
mod frames;
mod indexed;
mod iter;
mod recover;
mod summary;

use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::op;

use self::checkpoints::CheckpointChunk;
use self::chunk::{Msg, Registry, decode_chunk, record_limit};
use super::payload::Topology;
use crate::{ErrorKind, IoError, Location};

pub use self::checkpoints::DamagedCheckpoint;
pub use self::iter::FrameIter;
pub use self::summary::{ChannelInfo, LogSummary, Recovery};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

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
    tf_channel: Option<u16>,
}

impl FrameLogReader {
    /// Opens a log file; only a regular file ([`crate::input::open_regular`]):
    /// a FIFO or device has no length to bound the reads by.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, IoError> {
        let path = path.as_ref();
        let (file, len) = crate::input::open_regular(path)?;
        Self::init(path, Source::File(file), len)
    }

    /// Reads a log held in memory; `name` names it in errors.
    pub fn from_bytes(bytes: Vec<u8>, name: &Path) -> Result<Self, IoError> {
        let len = bytes.len() as u64;
        Self::init(name, Source::Bytes(io::Cursor::new(bytes)), len)
    }

    /// Checks the magic, then opens the log from its summary or, when it
    /// has none or a damaged one, by recovery.
    fn init(path: &Path, mut src: Source, len: u64) -> Result<Self, IoError> {
        check_magic(path, &mut src)?;
        let mut reader = Self {
            path: path.to_path_buf(),
            src,
            len,
            summary: LogSummary::empty(len),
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
            tf_channel: None,
        };
        match reader.load_indexed() {
            Ok(true) => Ok(reader),
            Ok(false) => {
                reader.recover("no summary section (the run did not finish)".into())?;
                Ok(reader)
            }
            Err(e) => {
                reader.forget_indexed();
                reader.recover(format!("summary unreadable ({e})"))?;
                Ok(reader)
            }
        }
    }

    /// Forgets whatever the indexed path gathered before it failed, so that
    /// recovery starts afresh.
    fn forget_indexed(&mut self) {
        self.chunks.clear();
        self.checkpoint_chunks.clear();
        self.summary.metadata.clear();
        self.summary.metadata_order.clear();
        self.summary.channels.clear();
        self.stats_channel = None;
        self.checkpoint_channel = None;
        self.timing_channel = None;
        self.tf_channel = None;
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

/// Checks that `src` starts with the MCAP magic.
fn check_magic(path: &Path, src: &mut Source) -> Result<(), IoError> {
    let mut magic = [0u8; 8];
    let got = read_up_to(src, 0, &mut magic).map_err(|e| IoError::new(path, Location::File, e.into()))?;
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
    Ok(())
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
