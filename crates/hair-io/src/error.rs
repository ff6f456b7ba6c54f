//! The one error type of this crate: which file, where in it, and why.

use std::fmt;
use std::path::{Path, PathBuf};

use hair_core::GroomError;
use thiserror::Error;

/// Where in a file an error was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    /// The whole file (for example it could not be opened).
    File,
    /// A byte offset from the start of a binary file.
    Byte(u64),
    /// A one-based line number of a text file.
    Line(usize),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::File => Ok(()),
            Location::Byte(b) => write!(f, " at byte {b}"),
            Location::Line(l) => write!(f, ":{l}"),
        }
    }
}

/// A file could not be read (or written): the file, the position and the reason.
///
/// Displays as `path at byte N: reason` for binary files and `path:LINE: reason`
/// for text files.
#[derive(Debug, Error)]
#[error("{}{at}: {kind}", path.display())]
pub struct IoError {
    /// The file at fault (as given by the caller; for in-memory parses the
    /// name passed in).
    pub path: PathBuf,
    /// Where in the file.
    pub at: Location,
    /// What is wrong.
    #[source]
    pub kind: ErrorKind,
}

impl IoError {
    /// Builds an error for `path` at `at`.
    pub fn new(path: &Path, at: Location, kind: ErrorKind) -> Self {
        Self {
            path: path.to_path_buf(),
            at,
            kind,
        }
    }
}

/// Why a file was refused.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The operating system failed to read or write the file.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// The path names something other than a regular file (a directory, a
    /// FIFO, a device such as `/dev/zero`), which could block or never end.
    #[error("not a regular file ({0}); only regular files are read")]
    NotRegularFile(&'static str),
    /// The file is larger than the reader accepts for its format.
    #[error("{what} of {size} bytes is over the limit of {limit} bytes")]
    TooLarge {
        /// What kind of file.
        what: &'static str,
        /// Its size.
        size: u64,
        /// The largest size accepted.
        limit: u64,
    },
    /// The file ends before a structure the header promises.
    #[error("truncated: {what} needs {needed} bytes but only {available} remain")]
    Truncated {
        /// The structure being read.
        what: &'static str,
        /// Bytes it needs from its offset.
        needed: u64,
        /// Bytes left in the file from that offset.
        available: u64,
    },
    /// The file does not start with the expected signature.
    #[error("wrong magic: expected {expected}, found {found}")]
    BadMagic {
        /// What a valid file starts with.
        expected: &'static str,
        /// What this one starts with.
        found: String,
    },
    /// A header offset or count points past the end of the file. Checked before
    /// anything is allocated, so an absurd count costs nothing.
    #[error(
        "{what}: {count} x {stride} bytes at offset {offset} run past the end of the file ({file_len} bytes)"
    )]
    PastEnd {
        /// The array the header describes.
        what: &'static str,
        /// Element count from the header.
        count: u64,
        /// Bytes per element.
        stride: u64,
        /// Start offset from the header.
        offset: u64,
        /// Length of the whole file.
        file_len: u64,
    },
    /// Header fields contradict each other or the file size.
    #[error("inconsistent header: {0}")]
    Header(String),
    /// A stored value is impossible for its field (for example a NaN
    /// TressFX inverse mass); the message names the strand and vertex.
    #[error("bad value: {0}")]
    Value(String),
    /// A text line could not be parsed.
    #[error("syntax error: {0}")]
    Syntax(String),
    /// An index (face corner, polyline vertex, triangle corner) names no element.
    #[error("{what} index {index} is out of range (count {count})")]
    IndexOutOfRange {
        /// What the index refers to.
        what: &'static str,
        /// The index as written in the file.
        index: i64,
        /// Elements defined.
        count: usize,
    },
    /// The geometry read is not a valid groom (for example a NaN coordinate);
    /// the inner error names strand and vertex.
    #[error("invalid groom: {0}")]
    Groom(#[from] GroomError),
    /// The file's format could not be recognised.
    #[error("unknown format: {0}")]
    UnknownFormat(String),
    /// A USD stage was refused: the prim at fault (`/` for the whole
    /// layer) and why.
    #[error("USD prim {prim}: {reason}")]
    Usd {
        /// Path of the prim at fault.
        prim: String,
        /// What is wrong.
        reason: String,
    },
    /// The MCAP layer refused the file.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// The MCAP file is well formed but is not a valid hair frame log.
    #[error("frame log: {0}")]
    Log(String),
}
