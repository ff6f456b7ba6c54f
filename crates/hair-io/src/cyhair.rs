//! Cem Yuksel's cyHair `.hair` format (little-endian).
//!
//! A 128-byte header: `"HAIR"; u32 hair_count, point_count, arrays; u32
//! d_segments; f32 d_thickness, d_transparency, d_color[3]; char info[88]`,
//! where `arrays` is a bit field (1 segments, 2 points, 4 thickness, 8
//! transparency, 16 colour). The arrays present follow in that order: segments
//! `u16` per strand (points - 1), points `3 x f32`, thickness `f32`,
//! transparency `f32` and colour `3 x f32` per point.
//!
//! Reading: without a segments array every strand has `d_segments + 1`
//! points. The root of each strand is pinned (the format has no pin flags).
//! With a thickness array, a strand's thickness is that of its **root**
//! vertex (the scalp end; cyHair tapers towards the tip); without one the
//! groom has no thickness (`d_thickness` is a display default, often 1.0 in
//! any unit, and would mislead a mass computation). Transparency and colour
//! are bounds-checked and dropped. The file must end where the arrays end.
//!
//! Writing ([`write_cyhair`]): segments and points always, and a per-vertex
//! thickness array (each strand's value repeated) when the groom has one.

use std::io::{self, Write};
use std::path::Path;

use hair_core::{Groom, Vec3};

use crate::bin::{Bin, f32s};
use crate::{ErrorKind, IoError, groom_error};

/// Size of the cyHair header.
pub const HEADER_LEN: u64 = 128;
const MAGIC: &[u8; 4] = b"HAIR";
const HAS_SEGMENTS: u32 = 1;
const HAS_POINTS: u32 = 2;
const HAS_THICKNESS: u32 = 4;
const HAS_TRANSPARENCY: u32 = 8;
const HAS_COLOR: u32 = 16;

/// The counts of a cyHair header.
struct Header {
    strands: u64,
    points: u64,
    /// Which arrays follow (the `HAS_*` bits).
    arrays: u32,
    /// Segments of every strand when there is no segments array.
    d_segments: u64,
}

/// Reads the header: the signature, the counts, and array bits that are
/// all known.
fn header(bin: &Bin<'_>) -> Result<Header, IoError> {
    let magic = bin.need(0, 4, "cyHair signature")?;
    if magic != MAGIC {
        return Err(bin.err(
            0,
            ErrorKind::BadMagic {
                expected: "\"HAIR\"",
                found: format!("{:?}", String::from_utf8_lossy(magic)),
            },
        ));
    }
    bin.need(0, HEADER_LEN, "cyHair header")?;
    let header = Header {
        strands: u64::from(bin.u32_at(4, "header")?),
        points: u64::from(bin.u32_at(8, "header")?),
        arrays: bin.u32_at(12, "header")?,
        d_segments: u64::from(bin.u32_at(16, "header")?),
    };
    if header.arrays & !31 != 0 {
        return Err(bin.err(
            12,
            ErrorKind::Header(format!("unknown array bits {:#x}", header.arrays)),
        ));
    }
    Ok(header)
}

/// Reads a cyHair groom from the bytes of a `.hair` file; `path` names the
/// file in errors.
pub fn parse_cyhair(data: &[u8], path: &Path) -> Result<Groom, IoError> {
    let bin = Bin::new(path, data);
    let Header {
        strands,
        points,
        arrays,
        d_segments,
    } = header(&bin)?;
    if arrays & HAS_POINTS == 0 {
        return Err(bin.err(12, ErrorKind::Header("no points array".into())));
    }
    if strands == 0 {
        // An empty groom would read as valid and then simulate nothing.
        return Err(bin.err(4, ErrorKind::Header("0 strands: the groom is empty".into())));
    }
    // Lay the arrays out in order, each checked against the file size before
    // anything is allocated.
    let mut at = HEADER_LEN;
    let mut take =
        |bit: u32, what: &'static str, count: u64, stride: u64| -> Result<Option<(u64, &[u8])>, IoError> {
            if arrays & bit == 0 {
                return Ok(None);
            }
            let bytes = bin.array(what, at, count, stride)?;
            let start = at;
            at += bytes.len() as u64;
            Ok(Some((start, bytes)))
        };
    let segments = take(HAS_SEGMENTS, "segments", strands, 2)?;
    let (off_points, point_bytes) = take(HAS_POINTS, "points", points, 12)?.unwrap_or((HEADER_LEN, &[]));
    let thickness = take(HAS_THICKNESS, "thickness", points, 4)?;
    take(HAS_TRANSPARENCY, "transparency", points, 4)?;
    take(HAS_COLOR, "colours", points, 12)?;
    if at != bin.len() {
        return Err(bin.err(
            at,
            ErrorKind::Header(format!("{} bytes after the last array", bin.len() - at)),
        ));
    }

    let mut offsets = Vec::with_capacity(strands as usize + 1);
    offsets.push(0u32);
    let mut total = 0u64;
    for s in 0..strands {
        let segs = match &segments {
            Some((_, b)) => u64::from(u16::from_le_bytes([b[2 * s as usize], b[2 * s as usize + 1]])),
            None => d_segments,
        };
        total += segs + 1;
        if total > points {
            let off = segments.as_ref().map_or(16, |(o, _)| o + 2 * s);
            return Err(bin.err(
                off,
                ErrorKind::Header(format!(
                    "strands 0..={s} need {total} points but the header has {points}"
                )),
            ));
        }
        offsets.push(total as u32); // total <= points <= u32::MAX
    }
    if total != points {
        return Err(bin.err(
            8,
            ErrorKind::Header(format!(
                "the strands use {total} points but the header has {points}"
            )),
        ));
    }
    let mut positions = Vec::with_capacity(points as usize);
    let mut values = f32s(point_bytes);
    while let (Some(x), Some(y), Some(z)) = (values.next(), values.next(), values.next()) {
        positions.push(Vec3::new(x, y, z));
    }
    let mut pinned = vec![false; points as usize];
    for w in offsets.windows(2).filter(|w| w[1] > w[0]) {
        pinned[w[0] as usize] = true;
    }
    let thickness = thickness.map(|(_, b)| {
        let all: Vec<f32> = f32s(b).collect();
        offsets
            .windows(2)
            .map(|w| all.get(w[0] as usize).copied().unwrap_or(0.0))
            .collect()
    });
    let groom = Groom::new(positions, offsets, pinned, thickness).map_err(|e| bin.err(4, e.into()))?;
    groom_error(&groom, |strand, vertex| {
        let first = u64::from(groom.strand_offsets()[strand]);
        off_points + (first + vertex as u64) * 12
    })
    .map_err(|(at, e)| bin.err(at, e.into()))?;
    Ok(groom)
}

/// What the header in `head` (its first [`HEADER_LEN`] bytes or more)
/// announces: the exact file length (the format has no trailing data) and
/// the point count. Refuses a wrong signature, a short header and unknown
/// array bits, as [`parse_cyhair`] does.
pub(crate) fn announced(head: &[u8], path: &Path) -> Result<(u64, u64), IoError> {
    let bin = Bin::new(path, head);
    let Header {
        strands,
        points,
        arrays,
        ..
    } = header(&bin)?;
    let per_point: u64 = [
        (HAS_POINTS, 12),
        (HAS_THICKNESS, 4),
        (HAS_TRANSPARENCY, 4),
        (HAS_COLOR, 12),
    ]
    .iter()
    .filter(|(bit, _)| arrays & bit != 0)
    .map(|(_, stride)| stride)
    .sum();
    let segments = if arrays & HAS_SEGMENTS != 0 {
        2 * strands
    } else {
        0
    };
    // Two u32 counts times at most 32 bytes: no overflow in u64.
    Ok((HEADER_LEN + segments + per_point * points, points.max(strands)))
}

/// Writes `groom` as a cyHair file: header, segments, points, and the
/// thickness array when the groom has thicknesses. Fails with
/// [`io::ErrorKind::InvalidInput`] when a strand has no vertex or more than
/// 65536 (segment counts are `u16`) or the groom exceeds `u32` counts.
pub fn write_cyhair<W: Write>(groom: &Groom, mut out: W) -> io::Result<()> {
    let invalid = |msg: String| io::Error::new(io::ErrorKind::InvalidInput, msg);
    let strands = u32::try_from(groom.strand_count()).map_err(|_| invalid("too many strands".into()))?;
    let points = u32::try_from(groom.vertex_count()).map_err(|_| invalid("too many vertices".into()))?;
    let mut arrays = HAS_SEGMENTS | HAS_POINTS;
    if groom.thickness().is_some() {
        arrays |= HAS_THICKNESS;
    }
    let mut header = Vec::with_capacity(HEADER_LEN as usize);
    header.extend_from_slice(MAGIC);
    for v in [strands, points, arrays, 0] {
        header.extend_from_slice(&v.to_le_bytes());
    }
    for v in [1.0f32, 0.0, 0.0, 0.0, 0.0] {
        header.extend_from_slice(&v.to_le_bytes());
    }
    let info = b"written by hair-io";
    header.extend_from_slice(info);
    header.resize(HEADER_LEN as usize, 0);
    out.write_all(&header)?;

    let mut buf = Vec::with_capacity(groom.strand_count() * 2);
    for s in groom.strands() {
        let segs = s
            .len()
            .checked_sub(1)
            .and_then(|n| u16::try_from(n).ok())
            .ok_or_else(|| {
                invalid(format!(
                    "strand {} has {} vertices; cyHair stores 1..=65536",
                    s.index,
                    s.len()
                ))
            })?;
        buf.extend_from_slice(&segs.to_le_bytes());
    }
    out.write_all(&buf)?;
    buf.clear();
    for p in groom.positions() {
        for c in p.iter() {
            buf.extend_from_slice(&c.to_le_bytes());
        }
    }
    out.write_all(&buf)?;
    if let Some(t) = groom.thickness() {
        buf.clear();
        for s in groom.strands() {
            for _ in 0..s.len() {
                buf.extend_from_slice(&t[s.index].to_le_bytes());
            }
        }
        out.write_all(&buf)?;
    }
    out.flush()
}
