//! Wavefront OBJ: triangle meshes from `f` lines and grooms from `l`
//! polylines, with a small parser of our own so that every error names its
//! line.
//!
//! Read: `v x y z [w ...]` (extra values such as vertex colours are
//! ignored), `f` with at least three corners, each `i`,
//! `i/t`, `i//n` or `i/t/n`, polygons fan-triangulated `(0, k, k + 1)`, and `l`
//! polylines of `i` or `i/t` references. Indices are one-based; negative ones
//! count back from the last vertex defined so far. Other statements (`vt`,
//! `vn`, `o`, `g`, `s`, `usemtl`, `mtllib`, ...) are skipped. OBJ normals are
//! per face corner, not per vertex, so meshes come back with `normals: None`
//! (use [`hair_core::TriangleMesh::vertex_normals`]). Line continuations (`\`)
//! are not supported.
//!
//! As a groom, each `l` line is one strand, root first, with its root pinned.
//! [`write_obj_polylines`] writes exactly that, with coordinates printed in
//! Rust's shortest round-trip form, so positions survive a round trip bit for
//! bit.

use std::io::{self, Write};
use std::path::Path;

use hair_core::{Groom, TriangleMesh, Vec3};

use crate::text::{line_err, lines, parse_token, parse_vec3, tokens};
use crate::{ErrorKind, IoError, Location, groom_error};

/// Vertices and the face / polyline statements of an OBJ file, indices
/// resolved to zero-based.
struct Obj {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    /// Flat vertex indices of all polylines, with `polyline_offsets`.
    polyline_vertices: Vec<u32>,
    polyline_offsets: Vec<u32>,
    /// First line of each polyline, for errors.
    polyline_lines: Vec<usize>,
}

fn parse(data: &[u8], path: &Path) -> Result<Obj, IoError> {
    let mut obj = Obj {
        vertices: Vec::new(),
        triangles: Vec::new(),
        polyline_vertices: Vec::new(),
        polyline_offsets: vec![0],
        polyline_lines: Vec::new(),
    };
    // The largest positive index seen, checked once all vertices are known
    // (a positive index may name a vertex defined further down).
    let mut max_ref: Option<(i64, usize)> = None;
    let mut corners: Vec<u32> = Vec::new();
    for (line, text) in lines(data) {
        let mut tok = tokens(text);
        let Some(keyword) = tok.next() else { continue };
        match keyword {
            b"v" => obj
                .vertices
                .push(parse_vec3(path, line, &mut tok, "vertex coordinate")?),
            b"f" | b"l" => {
                corners.clear();
                for t in tok {
                    let index_text = t.split(|&b| b == b'/').next().unwrap_or(t);
                    let i: i64 = parse_token(path, line, Some(index_text), "vertex index")?;
                    let count = obj.vertices.len();
                    let resolved = match i {
                        1.. => {
                            if max_ref.is_none_or(|(m, _)| i > m) {
                                max_ref = Some((i, line));
                            }
                            i - 1
                        }
                        0 => -1,
                        _ => count as i64 + i,
                    };
                    if resolved < 0 || resolved > i64::from(u32::MAX) {
                        return Err(line_err(
                            path,
                            line,
                            ErrorKind::IndexOutOfRange {
                                what: "vertex",
                                index: i,
                                count,
                            },
                        ));
                    }
                    corners.push(resolved as u32);
                }
                if keyword == b"f" {
                    if corners.len() < 3 {
                        return Err(line_err(
                            path,
                            line,
                            ErrorKind::Syntax(format!("a face needs 3 corners, found {}", corners.len())),
                        ));
                    }
                    for k in 1..corners.len() - 1 {
                        obj.triangles.push([corners[0], corners[k], corners[k + 1]]);
                    }
                } else {
                    obj.polyline_vertices.extend_from_slice(&corners);
                    let end = u32::try_from(obj.polyline_vertices.len()).map_err(|_| {
                        line_err(
                            path,
                            line,
                            ErrorKind::Syntax("more than u32::MAX polyline vertices".into()),
                        )
                    })?;
                    obj.polyline_offsets.push(end);
                    obj.polyline_lines.push(line);
                }
            }
            _ => {}
        }
    }
    if let Some((i, line)) = max_ref
        && i as u64 > obj.vertices.len() as u64
    {
        return Err(line_err(
            path,
            line,
            ErrorKind::IndexOutOfRange {
                what: "vertex",
                index: i,
                count: obj.vertices.len(),
            },
        ));
    }
    Ok(obj)
}

/// Reads the triangles of an OBJ file (polygons fan-triangulated); `path`
/// names the file in errors. A file without faces is refused.
pub fn parse_obj_mesh(data: &[u8], path: &Path) -> Result<TriangleMesh, IoError> {
    let obj = parse(data, path)?;
    if obj.triangles.is_empty() {
        return Err(IoError::new(
            path,
            Location::File,
            ErrorKind::Syntax("no faces (f lines): not a mesh".into()),
        ));
    }
    Ok(TriangleMesh {
        vertices: obj.vertices,
        normals: None,
        triangles: obj.triangles,
    })
}

/// Reads the `l` polylines of an OBJ file as a groom, one strand per line,
/// root pinned; `path` names the file in errors.
pub fn parse_obj_polylines(data: &[u8], path: &Path) -> Result<Groom, IoError> {
    let obj = parse(data, path)?;
    if obj.polyline_lines.is_empty() {
        return Err(IoError::new(
            path,
            Location::File,
            ErrorKind::Syntax("no polylines (l lines): not a groom".into()),
        ));
    }
    let positions: Vec<Vec3> = obj
        .polyline_vertices
        .iter()
        .map(|&i| obj.vertices[i as usize])
        .collect();
    let mut pinned = vec![false; positions.len()];
    for w in obj.polyline_offsets.windows(2).filter(|w| w[1] > w[0]) {
        pinned[w[0] as usize] = true;
    }
    let groom = Groom::new(positions, obj.polyline_offsets, pinned, None)
        .map_err(|e| IoError::new(path, Location::File, e.into()))?;
    groom_error(&groom, |strand, _| obj.polyline_lines[strand])
        .map_err(|(line, e)| line_err(path, line, e.into()))?;
    Ok(groom)
}

/// Writes `groom` as OBJ polylines: all vertices as `v` lines, then one `l`
/// line per strand. Pinned flags other than the roots and thicknesses are
/// not representable and are dropped.
pub fn write_obj_polylines<W: Write>(groom: &Groom, out: W) -> io::Result<()> {
    let mut out = io::BufWriter::new(out);
    writeln!(
        out,
        "# hair-io: {} strands, {} vertices, one polyline per strand, root first",
        groom.strand_count(),
        groom.vertex_count()
    )?;
    for p in groom.positions() {
        writeln!(out, "v {} {} {}", p.x, p.y, p.z)?;
    }
    for s in groom.strands() {
        let r = groom.strand_range(s.index);
        out.write_all(b"l")?;
        for i in r {
            write!(out, " {}", i + 1)?;
        }
        out.write_all(b"\n")?;
    }
    out.flush()
}
