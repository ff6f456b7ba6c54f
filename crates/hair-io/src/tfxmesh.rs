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

/// The sections of a `.tfxmesh`, in file order.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Section {
    /// Expecting `numOfBones` (or, with the bone section missing,
    /// `numOfVertices`).
    Bones,
    Vertices,
    Triangles,
    Done,
}

impl Section {
    /// The count keywords accepted here, for the error when another comes.
    fn expected(self) -> &'static str {
        match self {
            Section::Bones => "numOfBones or numOfVertices",
            Section::Vertices => "numOfVertices",
            _ => "numOfTriangles",
        }
    }

    /// What the file lacks when it ends here.
    fn missing(self) -> &'static str {
        match self {
            Section::Bones | Section::Vertices => "no numOfVertices section",
            _ => "no numOfTriangles section",
        }
    }
}

/// What has been read so far.
#[derive(Default)]
struct MeshParts {
    vertices: Vec<hair_core::Vec3>,
    normals: Vec<hair_core::Vec3>,
    triangles: Vec<[u32; 3]>,
    /// Bones announced (0 when the file has no bone section).
    bones: usize,
}

/// A section's count line: which section it opens and how many entries
/// follow.
struct SectionHeader {
    section: Section,
    count: usize,
    /// Line number of the count line, where a short section is reported.
    line: usize,
    /// Bytes of the file before the count line, which bound what the
    /// entries can need.
    offset: usize,
}

/// Reads a `.tfxmesh` file's vertices, normals and triangles; `path` names
/// the file in errors.
pub fn parse_tfxmesh(data: &[u8], path: &Path) -> Result<TriangleMesh, IoError> {
    let mut content = lines(data).filter(|(_, l)| tokens(l).next().is_some());
    let mut mesh = MeshParts::default();
    let mut section = Section::Bones;
    while section != Section::Done {
        let Some((line, text)) = content.next() else {
            break;
        };
        let header = section_header(data, path, section, line, text)?;
        let mut entries = Entries {
            content: &mut content,
            path,
            header: &header,
        };
        section = match header.section {
            Section::Bones => {
                read_bones(&mut entries)?;
                mesh.bones = header.count;
                Section::Vertices
            }
            Section::Vertices => {
                read_vertices(&mut entries, data, &mut mesh)?;
                Section::Triangles
            }
            _ => {
                read_triangles(&mut entries, data, &mut mesh)?;
                Section::Done
            }
        };
    }
    if section != Section::Done {
        return Err(line_err(
            path,
            // The last non-blank line: the file ends there without the section.
            lines(data)
                .filter(|(_, l)| tokens(l).next().is_some())
                .last()
                .map_or(1, |(l, _)| l),
            ErrorKind::Syntax(section.missing().into()),
        ));
    }
    Ok(TriangleMesh {
        vertices: mesh.vertices,
        normals: Some(mesh.normals),
        triangles: mesh.triangles,
    })
}

/// Parses the count line `text` (line `line`) where `section` is expected.
fn section_header(
    data: &[u8],
    path: &Path,
    section: Section,
    line: usize,
    text: &[u8],
) -> Result<SectionHeader, IoError> {
    let mut tok = tokens(text);
    let keyword = tok.next().unwrap_or_default();
    let (section, what) = match keyword {
        b"numOfBones" if section == Section::Bones => (Section::Bones, "bone count"),
        b"numOfVertices" if matches!(section, Section::Bones | Section::Vertices) => {
            (Section::Vertices, "vertex count")
        }
        b"numOfTriangles" if section == Section::Triangles => (Section::Triangles, "triangle count"),
        _ => {
            return Err(line_err(
                path,
                line,
                ErrorKind::Syntax(format!(
                    "expected {}, found {:?}",
                    section.expected(),
                    String::from_utf8_lossy(keyword)
                )),
            ));
        }
    };
    Ok(SectionHeader {
        section,
        count: parse_token(path, line, tok.next(), what)?,
        line,
        offset: (text.as_ptr() as usize).saturating_sub(data.as_ptr() as usize),
    })
}

/// A line holds at least `min_bytes` bytes per entry, so a count above what
/// the rest of the file (from `offset`) could hold cannot be honest;
/// capacity never exceeds that.
fn remaining_cap(data: &[u8], offset: usize, min_bytes: usize) -> usize {
    data.len().saturating_sub(offset) / min_bytes
}

/// The entry lines of the section `header` opens.
struct Entries<'c, I> {
    content: &'c mut I,
    path: &'c Path,
    header: &'c SectionHeader,
}

impl<'a, I: Iterator<Item = (usize, &'a [u8])>> Entries<'_, I> {
    /// The `k`-th entry line (number and text); a section keyword or the
    /// end of the file before `count` entries is reported at the count line.
    fn next(&mut self, k: usize, what: &'static str) -> Result<(usize, &'a [u8]), IoError> {
        match self.content.next() {
            Some((l, t)) if !tokens(t).next().unwrap_or_default().starts_with(b"numOf") => Ok((l, t)),
            _ => Err(IoError::new(
                self.path,
                Location::Line(self.header.line),
                ErrorKind::Syntax(format!(
                    "file ends after {k} of the {} {what} announced here",
                    self.header.count
                )),
            )),
        }
    }
}

/// `index name` lines; only their presence is checked.
fn read_bones<'a>(entries: &mut Entries<'_, impl Iterator<Item = (usize, &'a [u8])>>) -> Result<(), IoError> {
    let path = entries.path;
    for k in 0..entries.header.count {
        let (l, t) = entries.next(k, "bones")?;
        let mut tok = tokens(t);
        let _: u64 = parse_token(path, l, tok.next(), "bone index")?;
        if tok.next().is_none() {
            return Err(line_err(path, l, ErrorKind::Syntax("missing bone name".into())));
        }
    }
    Ok(())
}

/// `index x y z nx ny nz [j0 j1 j2 j3 w0 w1 w2 w3]` lines: position and
/// normal kept, bone indices checked against the bone count.
fn read_vertices<'a>(
    entries: &mut Entries<'_, impl Iterator<Item = (usize, &'a [u8])>>,
    data: &[u8],
    mesh: &mut MeshParts,
) -> Result<(), IoError> {
    let (path, count) = (entries.path, entries.header.count);
    let cap = count.min(remaining_cap(data, entries.header.offset, 14));
    mesh.vertices.reserve_exact(cap);
    mesh.normals.reserve_exact(cap);
    for k in 0..count {
        let (l, t) = entries.next(k, "vertices")?;
        let mut tok = tokens(t);
        let _: u64 = parse_token(path, l, tok.next(), "vertex index")?;
        mesh.vertices
            .push(parse_vec3(path, l, &mut tok, "vertex coordinate")?);
        mesh.normals.push(parse_vec3(path, l, &mut tok, "vertex normal")?);
        for k in 0..4 {
            match tok.next() {
                None if k == 0 => break,
                t => {
                    let j: u64 = parse_token(path, l, t, "bone index")?;
                    if mesh.bones > 0 && j >= mesh.bones as u64 {
                        return Err(line_err(
                            path,
                            l,
                            ErrorKind::IndexOutOfRange {
                                what: "bone",
                                index: j as i64,
                                count: mesh.bones,
                            },
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// `index i0 i1 i2` lines, corners checked against the vertex count.
fn read_triangles<'a>(
    entries: &mut Entries<'_, impl Iterator<Item = (usize, &'a [u8])>>,
    data: &[u8],
    mesh: &mut MeshParts,
) -> Result<(), IoError> {
    let (path, count) = (entries.path, entries.header.count);
    mesh.triangles
        .reserve_exact(count.min(remaining_cap(data, entries.header.offset, 8)));
    for k in 0..count {
        let (l, t) = entries.next(k, "triangles")?;
        let mut tok = tokens(t);
        let _: u64 = parse_token(path, l, tok.next(), "triangle index")?;
        let mut tri = [0u32; 3];
        for c in &mut tri {
            let i: i64 = parse_token(path, l, tok.next(), "triangle corner")?;
            if i < 0 || i as u64 >= mesh.vertices.len() as u64 {
                return Err(line_err(
                    path,
                    l,
                    ErrorKind::IndexOutOfRange {
                        what: "vertex",
                        index: i,
                        count: mesh.vertices.len(),
                    },
                ));
            }
            *c = i as u32;
        }
        mesh.triangles.push(tri);
    }
    Ok(())
}
