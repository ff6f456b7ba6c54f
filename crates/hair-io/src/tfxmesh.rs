//! TressFX `.tfxmesh` text meshes (collision and skinning meshes exported
//! from Maya by the TressFX exporter).
//!
//! Sections, in order, each a count line followed by that many lines (blank
//! lines and `#` comments anywhere): `numOfBones N` then `index name`;
//! `numOfVertices N` then `index x y z nx ny nz j0 j1 j2 j3 w0 w1 w2 w3`
//! (bone indices and weights are checked to be present when given but not
//! kept); `numOfTriangles N` then `index i0 i1 i2` (zero-based). The bone
//! section may be missing. Counts are not trusted for allocation: capacity is
//! capped by what the rest of the file could hold.

use std::path::Path;

use hair_core::TriangleMesh;

use crate::text::{line_err, lines, parse_token, parse_vec3, tokens};
use crate::{ErrorKind, IoError, Location};

/// Reads a `.tfxmesh` file's vertices, normals and triangles; `path` names
/// the file in errors.
pub fn parse_tfxmesh(data: &[u8], path: &Path) -> Result<TriangleMesh, IoError> {
    let mut content = lines(data).filter(|(_, l)| tokens(l).next().is_some()).peekable();
    let mut vertices = Vec::new();
    let mut normals = Vec::new();
    let mut triangles = Vec::new();
    let mut bones = 0usize;
    let mut state = 0; // 0 bones, 1 vertices, 2 triangles, 3 done
    // A line holds at least this many bytes per entry, so a count above
    // `remaining / MIN` cannot be honest; capacity never exceeds that.
    let remaining_cap =
        |line_start: usize, min_bytes: usize| data.len().saturating_sub(line_start) / min_bytes;
    while state < 3 {
        let Some((line, text)) = content.next() else {
            break;
        };
        let mut tok = tokens(text);
        let keyword = tok.next().unwrap_or_default();
        let count: usize = match keyword {
            b"numOfBones" if state == 0 => parse_token(path, line, tok.next(), "bone count")?,
            b"numOfVertices" if state <= 1 => parse_token(path, line, tok.next(), "vertex count")?,
            b"numOfTriangles" if state == 2 => parse_token(path, line, tok.next(), "triangle count")?,
            _ => {
                let expected = ["numOfBones or numOfVertices", "numOfVertices", "numOfTriangles"][state];
                return Err(line_err(
                    path,
                    line,
                    ErrorKind::Syntax(format!(
                        "expected {expected}, found {:?}",
                        String::from_utf8_lossy(keyword)
                    )),
                ));
            }
        };
        // Byte position of this line, to bound capacities by what remains.
        let offset = (text.as_ptr() as usize).saturating_sub(data.as_ptr() as usize);
        // The k-th entry line of this section; a section keyword or the end
        // of the file before `count` entries is reported at the count line.
        let mut entry = |k: usize, what: &'static str| match content.next() {
            Some((l, t)) if !tokens(t).next().unwrap_or_default().starts_with(b"numOf") => Ok((l, t)),
            _ => Err(IoError::new(
                path,
                Location::Line(line),
                ErrorKind::Syntax(format!(
                    "file ends after {k} of the {count} {what} announced here"
                )),
            )),
        };
        match keyword {
            b"numOfBones" => {
                for k in 0..count {
                    let (l, t) = entry(k, "bones")?;
                    let mut tok = tokens(t);
                    let _: u64 = parse_token(path, l, tok.next(), "bone index")?;
                    if tok.next().is_none() {
                        return Err(line_err(path, l, ErrorKind::Syntax("missing bone name".into())));
                    }
                }
                bones = count;
                state = 1;
            }
            b"numOfVertices" => {
                let cap = count.min(remaining_cap(offset, 14));
                vertices.reserve_exact(cap);
                normals.reserve_exact(cap);
                for k in 0..count {
                    let (l, t) = entry(k, "vertices")?;
                    let mut tok = tokens(t);
                    let _: u64 = parse_token(path, l, tok.next(), "vertex index")?;
                    vertices.push(parse_vec3(path, l, &mut tok, "vertex coordinate")?);
                    normals.push(parse_vec3(path, l, &mut tok, "vertex normal")?);
                    for k in 0..4 {
                        match tok.next() {
                            None if k == 0 => break,
                            t => {
                                let j: u64 = parse_token(path, l, t, "bone index")?;
                                if bones > 0 && j >= bones as u64 {
                                    return Err(line_err(
                                        path,
                                        l,
                                        ErrorKind::IndexOutOfRange {
                                            what: "bone",
                                            index: j as i64,
                                            count: bones,
                                        },
                                    ));
                                }
                            }
                        }
                    }
                }
                state = 2;
            }
            _ => {
                triangles.reserve_exact(count.min(remaining_cap(offset, 8)));
                for k in 0..count {
                    let (l, t) = entry(k, "triangles")?;
                    let mut tok = tokens(t);
                    let _: u64 = parse_token(path, l, tok.next(), "triangle index")?;
                    let mut tri = [0u32; 3];
                    for c in &mut tri {
                        let i: i64 = parse_token(path, l, tok.next(), "triangle corner")?;
                        if i < 0 || i as u64 >= vertices.len() as u64 {
                            return Err(line_err(
                                path,
                                l,
                                ErrorKind::IndexOutOfRange {
                                    what: "vertex",
                                    index: i,
                                    count: vertices.len(),
                                },
                            ));
                        }
                        *c = i as u32;
                    }
                    triangles.push(tri);
                }
                state = 3;
            }
        }
    }
    if state < 3 {
        return Err(line_err(
            path,
            // The last non-blank line: the file ends there without the section.
            lines(data)
                .filter(|(_, l)| tokens(l).next().is_some())
                .last()
                .map_or(1, |(l, _)| l),
            ErrorKind::Syntax(
                [
                    "no numOfVertices section",
                    "no numOfVertices section",
                    "no numOfTriangles section",
                ][state]
                    .into(),
            ),
        ));
    }
    Ok(TriangleMesh {
        vertices,
        normals: Some(normals),
        triangles,
    })
}
