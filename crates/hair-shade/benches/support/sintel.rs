//! Loads the Sintel groom and bust from ../shared/data for benchmarks and
//! examples (minimal readers of the documented TressFX 4 and OBJ layouts; the
//! full readers live in hair-io, which depends on this crate).

#![allow(dead_code)]

use std::path::PathBuf;

use hair_core::{Groom, TriangleMesh, Vec3};

/// `/work/shared/data` relative to this crate (`crates/hair-shade/../../../shared/data`).
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

fn f32_at(b: &[u8], at: usize) -> Option<f32> {
    Some(f32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// A TressFX 4 groom (positions only), or `None` if absent or malformed.
pub fn read_tfx(path: &std::path::Path) -> Option<Groom> {
    let b = std::fs::read(path).ok()?;
    let strands = u32_at(&b, 4)? as usize;
    let verts = u32_at(&b, 8)? as usize;
    let off = u32_at(&b, 12)? as usize;
    if off.checked_add(strands.checked_mul(verts)?.checked_mul(16)?)? > b.len() {
        return None;
    }
    let mut all = Vec::with_capacity(strands);
    for s in 0..strands {
        let mut strand = Vec::with_capacity(verts);
        for v in 0..verts {
            let at = off + (s * verts + v) * 16;
            strand.push(Vec3::new(
                f32_at(&b, at)?,
                f32_at(&b, at + 4)?,
                f32_at(&b, at + 8)?,
            ));
        }
        all.push(strand);
    }
    Groom::from_strands(all).ok()
}

/// Vertices and (fan-triangulated) faces of an OBJ file.
pub fn read_obj(path: &std::path::Path) -> Option<TriangleMesh> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f32> = it.take(3).filter_map(|t| t.parse().ok()).collect();
                if c.len() == 3 {
                    vertices.push(Vec3::new(c[0], c[1], c[2]));
                }
            }
            Some("f") => {
                let n = vertices.len() as i64;
                let idx: Vec<u32> = it
                    .filter_map(|t| t.split('/').next()?.parse::<i64>().ok())
                    .map(|i| if i < 0 { n + i } else { i - 1 })
                    .filter(|&i| i >= 0 && i < n)
                    .map(|i| i as u32)
                    .collect();
                for k in 1..idx.len().saturating_sub(1) {
                    triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Some(TriangleMesh {
        vertices,
        normals: None,
        triangles,
    })
}

/// The Sintel groom (11,400 keyhairs x 16) and bust, if the data is present.
pub fn sintel() -> Option<(Groom, TriangleMesh)> {
    let d = data_dir().join("sintel");
    Some((
        read_tfx(&d.join("SintelHairOriginal-sintel_hair.16points.tfx"))?,
        read_obj(&d.join("sintel.obj"))?,
    ))
}
