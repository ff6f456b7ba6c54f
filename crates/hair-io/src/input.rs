//! Opening and reading input files without trusting their size.
//!
//! Every file the workspace reads (grooms, meshes, scene TOML, frame logs)
//! goes through here, so that no input can make a reader block, read
//! forever or allocate without bound:
//!
//! - only **regular files** are opened ([`open_regular`]): a directory, a
//!   FIFO (whose `open` blocks until a writer comes), a device such as
//!   `/dev/zero` (which never ends) or a socket is refused by its type before
//!   it is opened;
//! - a **binary groom** (TressFX `.tfx`, cyHair `.hair`) is read header first
//!   ([`read_groom`]): its magic and counts are checked, the file length the
//!   header announces is computed, and the file is refused when it is shorter
//!   (truncated: expected and actual bytes named), longer (cyHair has no
//!   trailing data; TressFX is allowed [`TFX_TRAILING_SLACK`] bytes), or
//!   announces more than [`MAX_GROOM_VERTICES`] vertices, all before the body
//!   is read or anything is allocated for it. What is read is then at most
//!   what the header announces;
//! - a **text file** (OBJ, `.tfxmesh`, scene TOML) is read up to a cap
//!   ([`read_capped`], [`read_text`]) and refused beyond it, with the size and
//!   the limit in the message: [`MAX_OBJ_BYTES`], [`MAX_TFXMESH_BYTES`],
//!   [`MAX_SCENE_BYTES`], and USD layers [`crate::usd::MAX_USD_BYTES`]
//!   ([`read_usd`]).
//!
//! ```
//! let dir = std::env::temp_dir();
//! let err = hair_io::input::read_capped(&dir, 1024, "scene").unwrap_err();
//! assert!(matches!(err.kind, hair_io::ErrorKind::NotRegularFile("a directory")), "{err}");
//! ```

use std::fs::{File, Metadata};
use std::io::{self, Read};
use std::path::Path;

use crate::{ErrorKind, GroomFormat, IoError, Location, cyhair, tfx};

/// Largest scene TOML read: a scene is a few kilobytes of settings (keyframe
/// and event tables included); 16 MiB leaves three orders of magnitude.
pub const MAX_SCENE_BYTES: u64 = 16 << 20;

/// Largest OBJ read (meshes and polyline grooms): 1 GiB is some 20 million
/// vertices of text, far beyond a collider or a groom's guide strands, and
/// bounds the parse (which holds the text and the geometry) to a few GiB.
pub const MAX_OBJ_BYTES: u64 = 1 << 30;

/// Largest TressFX `.tfxmesh` read: 512 MiB of text (the format repeats bone
/// weights per vertex, so a few million vertices).
pub const MAX_TFXMESH_BYTES: u64 = 512 << 20;

/// Largest vertex (or cyHair point) count a binary groom header may announce:
/// 2^24, some 16.8 million vertices (268 MB of TressFX 4 positions), beyond
/// any guide-strand groom a simulator steps. Reading holds the file and the
/// groom at once, about twice the file, plus 1 byte of pin flag per vertex
/// and 4 bytes of offset per strand; this cap keeps that extra under 64 MB.
pub const MAX_GROOM_VERTICES: u64 = 1 << 24;

/// Bytes a TressFX file may hold after the last array its header places
/// (an exporter's padding to a page); more is refused as not the file its
/// header describes.
pub const TFX_TRAILING_SLACK: u64 = 4096;

/// The first bytes of a groom read to tell its format and read its header:
/// the largest header, TressFX 3's.
const HEAD_LEN: u64 = tfx::TFX3_HEADER_LEN;

/// What a file type that is not a regular file is, for the error.
fn file_type_name(meta: &Metadata) -> &'static str {
    let ty = meta.file_type();
    if ty.is_dir() {
        return "a directory";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ty.is_fifo() {
            return "a FIFO";
        }
        if ty.is_char_device() {
            return "a character device";
        }
        if ty.is_block_device() {
            return "a block device";
        }
        if ty.is_socket() {
            return "a socket";
        }
    }
    "not a file"
}

fn io_err(path: &Path, at: Location, e: io::Error) -> IoError {
    IoError::new(path, at, e.into())
}

/// Opens `path` for reading if it is a regular file (symbolic links are
/// followed), returning the file and its length. The type is checked before
/// opening, because opening a FIFO blocks until a writer appears, and again
/// on the open file, in case the path changed in between.
pub fn open_regular(path: &Path) -> Result<(File, u64), IoError> {
    let check = |meta: Metadata| {
        if meta.is_file() {
            Ok(meta.len())
        } else {
            Err(IoError::new(
                path,
                Location::File,
                ErrorKind::NotRegularFile(file_type_name(&meta)),
            ))
        }
    };
    check(std::fs::metadata(path).map_err(|e| io_err(path, Location::File, e))?)?;
    let file = File::open(path).map_err(|e| io_err(path, Location::File, e))?;
    let len = check(file.metadata().map_err(|e| io_err(path, Location::File, e))?)?;
    Ok((file, len))
}

/// Appends exactly `len` more bytes of `file` to `buf`, reserving them first
/// (so the buffer never grows by doubling); a file that ends earlier (it
/// shrank since its length was taken) is an error.
fn read_exact_into(file: &mut File, buf: &mut Vec<u8>, len: u64, path: &Path) -> Result<(), IoError> {
    let start = buf.len() as u64;
    let want = usize::try_from(len).map_err(|_| too_large(path, "file", start + len, usize::MAX as u64))?;
    buf.try_reserve_exact(want).map_err(|e| {
        io_err(
            path,
            Location::File,
            io::Error::new(io::ErrorKind::OutOfMemory, e),
        )
    })?;
    let got = file
        .take(len)
        .read_to_end(buf)
        .map_err(|e| io_err(path, Location::Byte(start), e))? as u64;
    if got < len {
        return Err(IoError::new(
            path,
            Location::Byte(start + got),
            ErrorKind::Truncated {
                what: "file (it shrank while being read)",
                needed: len,
                available: got,
            },
        ));
    }
    Ok(())
}

fn too_large(path: &Path, what: &'static str, size: u64, limit: u64) -> IoError {
    IoError::new(path, Location::File, ErrorKind::TooLarge { what, size, limit })
}

/// Reads a regular file of at most `limit` bytes whole; a larger one is
/// refused ([`ErrorKind::TooLarge`], `what` naming the kind of file) without
/// being read, and one that grows past `limit` while read is refused after
/// `limit + 1` bytes.
pub fn read_capped(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, IoError> {
    let (file, len) = open_regular(path)?;
    if len > limit {
        return Err(too_large(path, what, len, limit));
    }
    let mut buf = Vec::new();
    buf.try_reserve_exact(len as usize) // len <= limit, which the caller sized for memory
        .map_err(|e| {
            io_err(
                path,
                Location::File,
                io::Error::new(io::ErrorKind::OutOfMemory, e),
            )
        })?;
    file.take(limit.saturating_add(1))
        .read_to_end(&mut buf)
        .map_err(|e| io_err(path, Location::File, e))?;
    if buf.len() as u64 > limit {
        return Err(too_large(path, what, buf.len() as u64, limit));
    }
    Ok(buf)
}

/// [`read_capped`] as UTF-8 text; invalid UTF-8 is refused at the byte
/// where it starts.
pub fn read_text(path: &Path, limit: u64, what: &'static str) -> Result<String, IoError> {
    String::from_utf8(read_capped(path, limit, what)?).map_err(|e| {
        let at = e.utf8_error().valid_up_to() as u64;
        IoError::new(
            path,
            Location::Byte(at),
            ErrorKind::Syntax("not UTF-8 text".into()),
        )
    })
}

/// Reads a scene TOML file (at most [`MAX_SCENE_BYTES`]).
pub fn read_scene_text(path: &Path) -> Result<String, IoError> {
    read_text(path, MAX_SCENE_BYTES, "scene file")
}

/// Reads an OBJ file (at most [`MAX_OBJ_BYTES`]).
pub fn read_obj(path: &Path) -> Result<Vec<u8>, IoError> {
    read_capped(path, MAX_OBJ_BYTES, "OBJ file")
}

/// Reads a USD file (at most [`crate::usd::MAX_USD_BYTES`]).
pub fn read_usd(path: &Path) -> Result<Vec<u8>, IoError> {
    read_capped(path, crate::usd::MAX_USD_BYTES, "USD file")
}

/// Reads a mesh file (`.obj` or `.tfxmesh`, at most the larger of their
/// caps, as the format may be told only by the content; USD by extension,
/// at most [`crate::usd::MAX_USD_BYTES`]).
pub fn read_mesh(path: &Path) -> Result<Vec<u8>, IoError> {
    let limit = match crate::extension(path).as_str() {
        "usd" | "usda" | "usdc" => crate::usd::MAX_USD_BYTES,
        "tfxmesh" => MAX_TFXMESH_BYTES,
        _ => MAX_OBJ_BYTES.max(MAX_TFXMESH_BYTES),
    };
    read_capped(path, limit, "mesh file")
}

/// Reads the bytes of a groom file, bounded by what its header announces
/// (binary formats) or by [`MAX_OBJ_BYTES`] (OBJ polylines); see the module
/// documentation. The format is told as [`crate::groom_format`] tells it.
pub fn read_groom(path: &Path) -> Result<Vec<u8>, IoError> {
    let (mut file, len) = open_regular(path)?;
    let mut buf = Vec::new();
    read_exact_into(&mut file, &mut buf, len.min(HEAD_LEN), path)?;
    let format = crate::groom_format_of(&buf, len, path).ok_or_else(|| crate::unknown_groom(path))?;
    let (announced, vertices, slack) = match format {
        GroomFormat::Usd => {
            let limit = crate::usd::MAX_USD_BYTES;
            if len > limit {
                return Err(too_large(path, "USD file", len, limit));
            }
            (len, 0, 0)
        }
        GroomFormat::ObjPolylines => {
            if len > MAX_OBJ_BYTES {
                return Err(too_large(path, "OBJ file", len, MAX_OBJ_BYTES));
            }
            (len, 0, 0)
        }
        GroomFormat::CyHair => {
            let (announced, points) = cyhair::announced(&buf, path)?;
            (announced, points, 0)
        }
        GroomFormat::Tfx => {
            let version = tfx::detect_layout(&buf, len).ok_or_else(|| tfx::not_tfx(path, &buf, len))?;
            let header_len = match version {
                tfx::TfxVersion::V4 => tfx::TFX4_HEADER_LEN,
                tfx::TfxVersion::V3 => tfx::TFX3_HEADER_LEN,
            };
            if len < header_len {
                return Err(truncated(path, "TressFX header", header_len, len));
            }
            let (announced, vertices) = tfx::announced(&buf, version).unwrap_or((header_len, 0));
            (announced, vertices, TFX_TRAILING_SLACK)
        }
    };
    if vertices > MAX_GROOM_VERTICES {
        return Err(IoError::new(
            path,
            Location::Byte(4),
            ErrorKind::Header(format!(
                "the header announces {vertices} vertices, more than the {MAX_GROOM_VERTICES} a groom may have"
            )),
        ));
    }
    if len < announced {
        return Err(truncated(path, "the groom its header announces", announced, len));
    }
    if len > announced.saturating_add(slack) {
        return Err(IoError::new(
            path,
            Location::Byte(announced),
            ErrorKind::Header(format!(
                "the file is {len} bytes but its header announces {announced} (trailing bytes allowed: {slack})"
            )),
        ));
    }
    let rest = len - buf.len() as u64;
    read_exact_into(&mut file, &mut buf, rest, path)?;
    Ok(buf)
}

fn truncated(path: &Path, what: &'static str, needed: u64, available: u64) -> IoError {
    IoError::new(
        path,
        Location::Byte(0),
        ErrorKind::Truncated {
            what,
            needed,
            available,
        },
    )
}
