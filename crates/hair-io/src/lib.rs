//! # hair-io: grooms, meshes and frame logs in and out
//!
//! Readers turn the files real grooms come in into [`hair_core::Groom`] and
//! [`hair_core::TriangleMesh`]; writers export grooms; the [`log`] module
//! records a simulation frame by frame in MCAP for replay, diffing and crash
//! recovery.
//!
//! | format | read | write |
//! |---|---|---|
//! | TressFX 4 / 3 `.tfx` (binary) | [`parse_tfx`] | |
//! | cyHair `.hair` (binary) | [`parse_cyhair`] | [`write_cyhair`] |
//! | OBJ polylines (`l` lines) | [`parse_obj_polylines`] | [`write_obj_polylines`] |
//! | OBJ meshes (`f` lines) | [`parse_obj_mesh`] | |
//! | TressFX `.tfxmesh` (text) | [`parse_tfxmesh`] | |
//! | USD `.usd` `.usda` `.usdc` `BasisCurves` | [`parse_usd_groom`] | [`write_usda`] (one groom), [`UsdCache`] (a run) |
//! | USD `Mesh` (static or time-sampled `points`) | [`parse_usd_mesh`], [`parse_usd_mesh_animation`] | [`UsdCache::set_head`] |
//! | MCAP frame log | [`log::FrameLogReader`] | [`log::FrameLogWriter`] |
//!
//! [`load_groom`] and [`load_mesh`] pick the reader by signature, then by
//! extension. Each module documents its byte layout.
//!
//! **Untrusted input.** Every reader returns an [`IoError`] naming the file,
//! the byte offset (binary) or line (text) and the reason; none panics. For a
//! binary array of `count` elements of `stride` bytes at `offset` the reader
//! checks `offset + count * stride <= file length` (in 64-bit arithmetic)
//! before it allocates, so an absurd header count costs nothing; text readers
//! cap capacities by the bytes left. Geometry is checked with
//! [`Groom::validate`] at tolerance [`READ_MIN_SEGMENT`] = 0 (non-finite
//! coordinates, strands of fewer than 2 vertices and bad thicknesses are
//! refused; coincident vertices are left to the simulator's own tolerance),
//! and a bad vertex is reported at its byte offset or line. Files are opened
//! through [`input`], which refuses anything but a regular file and never
//! reads more than a binary header announces or a text cap allows. USD
//! layers (at most [`usd::MAX_USD_BYTES`]) are parsed by `openusd` behind
//! an adapter that catches its panics and checks what would make it recurse
//! without end; see the `usd` module for what it cannot guard.
//!
//! ```
//! use hair_core::{Groom, Vec3};
//! let groom = Groom::from_strands([vec![Vec3::zeros(), Vec3::new(0.0, -0.01, 0.0)]]).unwrap();
//! let mut bytes = Vec::new();
//! hair_io::write_cyhair(&groom, &mut bytes).unwrap();
//! let back = hair_io::parse_cyhair(&bytes, "mem.hair".as_ref()).unwrap();
//! assert_eq!(back, groom);
//! // A header that claims more points than the file holds is refused, not allocated.
//! bytes[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
//! let err = hair_io::parse_cyhair(&bytes, "mem.hair".as_ref()).unwrap_err();
//! assert!(err.to_string().starts_with("mem.hair at byte"), "{err}");
//! ```

mod bin;
mod cyhair;
mod error;
pub mod input;
pub mod log;
mod obj;
mod text;
mod tfx;
mod tfxmesh;
pub mod usd;

use std::path::Path;

use hair_core::{Groom, GroomError, TriangleMesh};

pub use cyhair::{parse_cyhair, write_cyhair};
pub use error::{ErrorKind, IoError, Location};
pub use obj::{parse_obj_mesh, parse_obj_polylines, write_obj_polylines};
pub use tfx::{TfxVersion, detect_tfx, parse_tfx};
pub use tfxmesh::parse_tfxmesh;
#[cfg(feature = "usd")]
pub use usd::{
    UsdCache, UsdCacheOptions, UsdLayerFormat, UsdMeshAnimation, UsdReadOptions, parse_usd_groom,
    parse_usd_mesh, parse_usd_mesh_animation,
};
pub use usd::{UsdCurveBasis, UsdOptions, write_usda};

/// The segment tolerance readers validate with: 0, so only non-finite and
/// structurally impossible geometry is refused at read time.
pub const READ_MIN_SEGMENT: f32 = 0.0;

/// Groom file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GroomFormat {
    /// TressFX 3 or 4 `.tfx`.
    Tfx,
    /// cyHair `.hair`.
    CyHair,
    /// OBJ polylines.
    ObjPolylines,
    /// USD `BasisCurves` (`.usd`, `.usda`, `.usdc`).
    Usd,
}

/// Mesh file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ.
    Obj,
    /// TressFX `.tfxmesh` text.
    TfxMesh,
    /// USD `Mesh` prims (`.usd`, `.usda`, `.usdc`).
    Usd,
}

/// Whether a file is a USD layer: by the binary crate magic or the text
/// header, else by extension.
pub fn is_usd(head: &[u8], path: &Path) -> bool {
    head.starts_with(b"PXR-USDC")
        || head.starts_with(b"#usda")
        || matches!(extension(path).as_str(), "usd" | "usda" | "usdc")
}

fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

/// The groom format of a file: by signature (`HAIR`) first, then extension,
/// then whether a TressFX header fits.
pub fn groom_format(data: &[u8], path: &Path) -> Option<GroomFormat> {
    groom_format_of(data, data.len() as u64, path)
}

/// [`groom_format`] of a file of `file_len` bytes of which `head` holds the
/// first (at least its header).
fn groom_format_of(head: &[u8], file_len: u64, path: &Path) -> Option<GroomFormat> {
    if head.starts_with(b"HAIR") {
        return Some(GroomFormat::CyHair);
    }
    if is_usd(head, path) {
        return Some(GroomFormat::Usd);
    }
    match extension(path).as_str() {
        "tfx" => Some(GroomFormat::Tfx),
        "hair" => Some(GroomFormat::CyHair),
        "obj" => Some(GroomFormat::ObjPolylines),
        _ => tfx::detect_layout(head, file_len).map(|_| GroomFormat::Tfx),
    }
}

/// The mesh format of a file: by extension, else `.tfxmesh` if it mentions
/// `numOfVertices`, else OBJ.
pub fn mesh_format(data: &[u8], path: &Path) -> MeshFormat {
    if is_usd(data, path) {
        return MeshFormat::Usd;
    }
    match extension(path).as_str() {
        "tfxmesh" => MeshFormat::TfxMesh,
        "obj" => MeshFormat::Obj,
        _ if data.windows(13).any(|w| w == b"numOfVertices") => MeshFormat::TfxMesh,
        _ => MeshFormat::Obj,
    }
}

/// Reads a groom held in memory; `path` names it in errors and its
/// extension helps pick the format (see [`groom_format`]).
pub fn parse_groom(data: &[u8], path: &Path) -> Result<Groom, IoError> {
    match groom_format(data, path) {
        Some(GroomFormat::Tfx) => parse_tfx(data, path),
        Some(GroomFormat::CyHair) => parse_cyhair(data, path),
        Some(GroomFormat::ObjPolylines) => parse_obj_polylines(data, path),
        Some(GroomFormat::Usd) => parse_usd_groom_default(data, path),
        None => Err(unknown_groom(path)),
    }
}

fn unknown_groom(path: &Path) -> IoError {
    IoError::new(
        path,
        Location::File,
        ErrorKind::UnknownFormat(
            "not a cyHair, TressFX, OBJ or USD groom (use .tfx, .hair, .obj, .usd, .usda or .usdc)".into(),
        ),
    )
}

/// Reads a mesh held in memory (see [`mesh_format`]).
pub fn parse_mesh(data: &[u8], path: &Path) -> Result<TriangleMesh, IoError> {
    match mesh_format(data, path) {
        MeshFormat::TfxMesh => parse_tfxmesh(data, path),
        MeshFormat::Obj => parse_obj_mesh(data, path),
        MeshFormat::Usd => parse_usd_mesh_default(data, path),
    }
}

#[cfg(feature = "usd")]
fn parse_usd_groom_default(data: &[u8], path: &Path) -> Result<Groom, IoError> {
    parse_usd_groom(data, path, &UsdReadOptions::default())
}

#[cfg(feature = "usd")]
fn parse_usd_mesh_default(data: &[u8], path: &Path) -> Result<TriangleMesh, IoError> {
    parse_usd_mesh(data, path, &UsdReadOptions::default())
}

#[cfg(not(feature = "usd"))]
fn no_usd(path: &Path) -> IoError {
    IoError::new(
        path,
        Location::File,
        ErrorKind::UnknownFormat("a USD file, but hair-io was built without its `usd` feature".into()),
    )
}

#[cfg(not(feature = "usd"))]
fn parse_usd_groom_default(_: &[u8], path: &Path) -> Result<Groom, IoError> {
    Err(no_usd(path))
}

#[cfg(not(feature = "usd"))]
fn parse_usd_mesh_default(_: &[u8], path: &Path) -> Result<TriangleMesh, IoError> {
    Err(no_usd(path))
}

/// Reads the `BasisCurves` of a USD file (all of them, or those under
/// `options.prim`), up to [`usd::MAX_USD_BYTES`].
#[cfg(feature = "usd")]
pub fn load_usd_groom(path: impl AsRef<Path>, options: &UsdReadOptions) -> Result<Groom, IoError> {
    let path = path.as_ref();
    parse_usd_groom(&input::read_usd(path)?, path, options)
}

/// Reads one `Mesh` prim of a USD file with every time sample of its
/// points (see [`parse_usd_mesh_animation`]), up to [`usd::MAX_USD_BYTES`].
#[cfg(feature = "usd")]
pub fn load_usd_mesh_animation(
    path: impl AsRef<Path>,
    options: &UsdReadOptions,
) -> Result<UsdMeshAnimation, IoError> {
    let path = path.as_ref();
    parse_usd_mesh_animation(&input::read_usd(path)?, path, options)
}

/// Reads a groom file (`.tfx`, `.hair`, `.obj` polylines, `.usd`/`.usda`/`.usdc`), no more of it
/// than its header announces ([`input::read_groom`]).
pub fn load_groom(path: impl AsRef<Path>) -> Result<Groom, IoError> {
    let path = path.as_ref();
    parse_groom(&input::read_groom(path)?, path)
}

/// Reads a mesh file (`.obj`, `.tfxmesh`, `.usd`/`.usda`/`.usdc`), up to [`input::MAX_OBJ_BYTES`]
/// or [`input::MAX_TFXMESH_BYTES`] ([`input::read_mesh`]).
pub fn load_mesh(path: impl AsRef<Path>) -> Result<TriangleMesh, IoError> {
    let path = path.as_ref();
    parse_mesh(&input::read_mesh(path)?, path)
}

/// Writes a groom by extension: `.hair` (cyHair), `.obj` (polylines) or
/// `.usda` (linear `BasisCurves`, [`UsdOptions::default`]).
pub fn save_groom(groom: &Groom, path: impl AsRef<Path>) -> Result<(), IoError> {
    let path = path.as_ref();
    let fail = |kind: ErrorKind| IoError::new(path, Location::File, kind);
    let write = |f: fn(&Groom, std::io::BufWriter<std::fs::File>) -> std::io::Result<()>| {
        let file = std::fs::File::create(path).map_err(|e| fail(e.into()))?;
        f(groom, std::io::BufWriter::new(file)).map_err(|e| fail(e.into()))
    };
    match extension(path).as_str() {
        "hair" => write(write_cyhair),
        "obj" => write(write_obj_polylines),
        "usda" => write(|g, w| write_usda(g, &UsdOptions::default(), w)),
        other => Err(fail(ErrorKind::UnknownFormat(format!(
            "cannot write a groom as {other:?}: use .hair, .obj or .usda"
        )))),
    }
}

/// Validates a freshly read groom at [`READ_MIN_SEGMENT`]; on failure,
/// `locate(strand, vertex)` turns the strand and vertex at fault into a file
/// position.
pub(crate) fn groom_error<T>(
    groom: &Groom,
    locate: impl Fn(usize, usize) -> T,
) -> Result<(), (T, GroomError)> {
    groom.validate(READ_MIN_SEGMENT).map_err(|e| {
        let (strand, vertex) = match &e {
            GroomError::NonFinite { strand, vertex, .. }
            | GroomError::ShortSegment { strand, vertex, .. } => (*strand, *vertex),
            GroomError::TooFewVertices { strand, .. } | GroomError::BadThickness { strand, .. } => {
                (*strand, 0)
            }
            _ => (0, 0),
        };
        (locate(strand, vertex), e)
    })
}
