//! TressFX `.tfx` grooms, versions 4 and 3 (AMD TressFX; little-endian).
//!
//! **Version 4**: a 160-byte header `f32 version; u32 numHairStrands,
//! numVerticesPerStrand, offsetVertexPosition, offsetStrandUV, offsetVertexUV,
//! offsetStrandThickness, offsetVertexColor; u32 reserved[32]`, then arrays at
//! those byte offsets (0 = absent). Positions are `4 x f32` per vertex, `w = 0`
//! marking an immovable (pinned) vertex. Strand UVs are `2 x f32` per strand,
//! vertex UVs `2 x f32` and colours `4 x f32` per vertex; they are bounds-checked
//! but not kept. The thickness array is one `f32` per strand (as AMD's
//! `TressFXFileFormat.h` documents it).
//!
//! **Version 3**: a 296-byte header `f32 version; u32 numGuideHairStrands,
//! numVerticesPerStrand, numFollowHairsPerGuideHair, bothEndsImmovable; u32
//! reserved1[31]; u32 verticesOffset, perStrandThicknessOffset,
//! perStrandTexCoordOffset, perVertexColorOffset, guideHairStrandOffset,
//! perVertexTexCoordOffset; u32 reserved2[32]`; positions are `3 x f32`. The
//! root of every strand is pinned, and the tip too when `bothEndsImmovable` is
//! non-zero. Only guide strands are stored (follow hairs are generated at run
//! time), so only those are read.
//!
//! The version is told by the header's `version` field (4.x or 3.x); for any
//! other value the layout whose position array fits the file is taken.

use std::path::Path;

use hair_core::{Groom, Vec3};

use crate::bin::{Bin, f32s};
use crate::{ErrorKind, IoError, groom_error};

/// Size of the TressFX 4 header.
pub const TFX4_HEADER_LEN: u64 = 160;
/// Size of the TressFX 3 header.
pub const TFX3_HEADER_LEN: u64 = 296;

/// The two TressFX layouts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TfxVersion {
    /// TressFX 3: 296-byte header, `3 x f32` positions.
    V3,
    /// TressFX 4: 160-byte header, `4 x f32` positions with `w = 0` pinned.
    V4,
}

/// Which layout `data` is in, or `None` if it is neither.
pub fn detect_tfx(data: &[u8]) -> Option<TfxVersion> {
    detect_layout(data, data.len() as u64)
}

/// Which layout a file of `file_len` bytes starting with `head` is in; `head`
/// needs only the header (the fallback for an unknown version field checks
/// the position array against `file_len`, not against bytes in memory).
pub(crate) fn detect_layout(head: &[u8], file_len: u64) -> Option<TfxVersion> {
    let bin = Bin::new(Path::new(""), head);
    let version = bin.f32_at(0, "version").ok()?;
    if (4.0..5.0).contains(&version) {
        return Some(TfxVersion::V4);
    }
    if (3.0..4.0).contains(&version) {
        return Some(TfxVersion::V3);
    }
    let fits = |header_len: u64, offset_at: u64, stride: u64| -> Option<()> {
        let n = u64::from(bin.u32_at(4, "").ok()?);
        let v = u64::from(bin.u32_at(8, "").ok()?);
        let off = u64::from(bin.u32_at(offset_at, "").ok()?);
        let end = (n * v).checked_mul(stride)?.checked_add(off)?;
        (file_len >= header_len && off >= header_len && n * v > 0 && end <= file_len).then_some(())
    };
    if fits(TFX4_HEADER_LEN, 12, 16).is_some() {
        Some(TfxVersion::V4)
    } else if fits(TFX3_HEADER_LEN, 144, 12).is_some() {
        Some(TfxVersion::V3)
    } else {
        None
    }
}

/// The error for a file in neither layout; `head` is its first bytes and
/// `file_len` its size.
pub(crate) fn not_tfx(path: &Path, head: &[u8], file_len: u64) -> IoError {
    let bin = Bin::new(path, head);
    let found = match bin.f32_at(0, "version") {
        Ok(v) => format!("version {v}, and neither layout's positions fit the file"),
        Err(_) => format!("{file_len} bytes"),
    };
    bin.err(
        0,
        ErrorKind::BadMagic {
            expected: "a TressFX 3 or 4 header",
            found,
        },
    )
}

/// What the header in `head` (at least the header of `version`) announces:
/// the file length its arrays reach and the vertex count.
pub(crate) fn announced(head: &[u8], version: TfxVersion) -> Option<(u64, u64)> {
    let bin = Bin::new(Path::new(""), head);
    let field = |at: u64| bin.u32_at(at, "").ok().map(u64::from);
    let (header_len, strands, per_strand) = match version {
        TfxVersion::V4 => (TFX4_HEADER_LEN, field(4)?, field(8)?),
        TfxVersion::V3 => (TFX3_HEADER_LEN, field(4)?, field(8)?),
    };
    let vertices = strands * per_strand;
    // (offset field, elements, stride); positions first, always present.
    let v4 = [
        (12, vertices, 16),
        (16, strands, 8),
        (20, vertices, 8),
        (24, strands, 4),
        (28, vertices, 16),
    ];
    let v3 = [
        (144, vertices, 12),
        (148, strands, 4),
        (152, strands, 8),
        (156, vertices, 16),
        (160, strands, 4),
        (164, vertices, 8),
    ];
    let arrays: &[(u64, u64, u64)] = match version {
        TfxVersion::V4 => &v4,
        TfxVersion::V3 => &v3,
    };
    let mut end = header_len;
    for (i, &(at, count, stride)) in arrays.iter().enumerate() {
        let off = field(at)?;
        if off != 0 || i == 0 {
            // Saturating: only an absurd count reaches u64::MAX, and the
            // caller refuses it by its vertex count.
            end = end.max(off.saturating_add(count.saturating_mul(stride)));
        }
    }
    Some((end, vertices))
}

/// Reads a TressFX 3 or 4 groom from the bytes of a `.tfx` file; `path`
/// names the file in errors.
pub fn parse_tfx(data: &[u8], path: &Path) -> Result<Groom, IoError> {
    let bin = Bin::new(path, data);
    match detect_tfx(data) {
        Some(TfxVersion::V4) => parse_v4(&bin),
        Some(TfxVersion::V3) => parse_v3(&bin),
        None => Err(not_tfx(path, data, bin.len())),
    }
}

/// Refuses a header of no strands: it would read as a valid empty groom and
/// then simulate nothing, with success.
/// Refuses an empty groom, and strands of fewer than two vertices before
/// anything is allocated: with 0 vertices per strand no array bounds the
/// strand count, whose offsets alone could take gigabytes.
fn require_strands(bin: &Bin<'_>, strands: u64, per_strand: u64) -> Result<(), IoError> {
    if strands == 0 {
        return Err(bin.err(4, ErrorKind::Header("0 strands: the groom is empty".into())));
    }
    if per_strand < 2 {
        return Err(bin.err(
            8,
            ErrorKind::Header(format!(
                "{per_strand} vertices per strand: a strand needs at least 2"
            )),
        ));
    }
    Ok(())
}

fn parse_v4(bin: &Bin<'_>) -> Result<Groom, IoError> {
    bin.need(0, TFX4_HEADER_LEN, "TressFX 4 header")?;
    let field = |i: u64| bin.u32_at(4 + 4 * i, "TressFX 4 header").map(u64::from);
    let (strands, per_strand) = (field(0)?, field(1)?);
    require_strands(bin, strands, per_strand)?;
    let (off_pos, off_strand_uv, off_vertex_uv, off_thickness, off_color) =
        (field(2)?, field(3)?, field(4)?, field(5)?, field(6)?);
    let vertices = strands * per_strand; // two u32: cannot overflow u64
    if off_pos < TFX4_HEADER_LEN {
        return Err(bin.err(
            12,
            ErrorKind::Header(format!("vertex positions at offset {off_pos}, inside the header")),
        ));
    }
    let pos = bin.array("vertex positions", off_pos, vertices, 16)?;
    check_unused_arrays(
        bin,
        [
            ("strand UVs", off_strand_uv, strands, 8),
            ("vertex UVs", off_vertex_uv, vertices, 8),
            ("vertex colours", off_color, vertices, 16),
        ],
    )?;
    let thickness = read_thickness(bin, off_thickness, strands)?;
    let mut positions = Vec::with_capacity(vertices as usize);
    let mut pinned = Vec::with_capacity(vertices as usize);
    let mut values = f32s(pos);
    while let (Some(x), Some(y), Some(z), Some(w)) =
        (values.next(), values.next(), values.next(), values.next())
    {
        // `w` is the inverse mass, 0 pinning the vertex; a NaN would compare
        // unequal to 0 and silently read as a free vertex of undefined mass.
        if !w.is_finite() {
            let i = positions.len() as u64;
            let (strand, vertex) = (i / per_strand, i % per_strand);
            return Err(bin.err(
                off_pos + 16 * i + 12,
                ErrorKind::Value(format!(
                    "strand {strand}, vertex {vertex}: inverse mass w = {w} is not finite"
                )),
            ));
        }
        positions.push(Vec3::new(x, y, z));
        pinned.push(w == 0.0);
    }
    build(
        bin, positions, strands, per_strand, pinned, thickness, off_pos, 16,
    )
}

fn parse_v3(bin: &Bin<'_>) -> Result<Groom, IoError> {
    bin.need(0, TFX3_HEADER_LEN, "TressFX 3 header")?;
    let field = |at: u64| bin.u32_at(at, "TressFX 3 header").map(u64::from);
    let (strands, per_strand, both_ends) = (field(4)?, field(8)?, field(16)? != 0);
    require_strands(bin, strands, per_strand)?;
    let (off_pos, off_thickness, off_strand_uv, off_color, off_guide, off_vertex_uv) = (
        field(144)?,
        field(148)?,
        field(152)?,
        field(156)?,
        field(160)?,
        field(164)?,
    );
    let vertices = strands * per_strand;
    if off_pos < TFX3_HEADER_LEN {
        return Err(bin.err(
            144,
            ErrorKind::Header(format!("vertex positions at offset {off_pos}, inside the header")),
        ));
    }
    let pos = bin.array("vertex positions", off_pos, vertices, 12)?;
    check_unused_arrays(
        bin,
        [
            ("strand UVs", off_strand_uv, strands, 8),
            ("vertex colours", off_color, vertices, 16),
            ("guide strand indices", off_guide, strands, 4),
            ("vertex UVs", off_vertex_uv, vertices, 8),
        ],
    )?;
    let thickness = read_thickness(bin, off_thickness, strands)?;
    let mut positions = Vec::with_capacity(vertices as usize);
    let mut values = f32s(pos);
    while let (Some(x), Some(y), Some(z)) = (values.next(), values.next(), values.next()) {
        positions.push(Vec3::new(x, y, z));
    }
    let pinned = (0..vertices)
        .map(|i| {
            let k = i % per_strand;
            k == 0 || (both_ends && k + 1 == per_strand)
        })
        .collect();
    build(
        bin, positions, strands, per_strand, pinned, thickness, off_pos, 12,
    )
}

/// Bounds-checks the arrays that are read past but not kept, each given as
/// (name, offset, count, stride); offset 0 means absent.
fn check_unused_arrays<const N: usize>(
    bin: &Bin<'_>,
    arrays: [(&'static str, u64, u64, u64); N],
) -> Result<(), IoError> {
    for (what, off, count, stride) in arrays {
        if off != 0 {
            bin.array(what, off, count, stride)?;
        }
    }
    Ok(())
}

/// The per-strand thickness array at `off` (0: absent).
fn read_thickness(bin: &Bin<'_>, off: u64, strands: u64) -> Result<Option<Vec<f32>>, IoError> {
    match off {
        0 => Ok(None),
        off => Ok(Some(
            f32s(bin.array("strand thickness", off, strands, 4)?).collect(),
        )),
    }
}

/// Assembles and validates a groom of `strands` strands of `per_strand`
/// vertices; a bad vertex is reported at its byte offset.
#[allow(
    clippy::too_many_arguments,
    reason = "the arrays of the file as read, each validated here"
)]
fn build(
    bin: &Bin<'_>,
    positions: Vec<Vec3>,
    strands: u64,
    per_strand: u64,
    pinned: Vec<bool>,
    thickness: Option<Vec<f32>>,
    off_pos: u64,
    stride: u64,
) -> Result<Groom, IoError> {
    let offsets = (0..=strands)
        .map(|s| u32::try_from(s * per_strand))
        .collect::<Result<Vec<u32>, _>>()
        .map_err(|_| bin.err(4, ErrorKind::Header("more than u32::MAX vertices".into())))?;
    let groom = Groom::new(positions, offsets, pinned, thickness).map_err(|e| bin.err(4, e.into()))?;
    groom_error(&groom, |strand, vertex| {
        off_pos + (strand as u64 * per_strand + vertex as u64) * stride
    })
    .map_err(|(at, e)| bin.err(at, e.into()))?;
    Ok(groom)
}
