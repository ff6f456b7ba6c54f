//! A minimal TressFX 4 position reader for the benchmarks only (the real
//! readers live in hair-io): the 160-byte header, then 4 x f32 per vertex.

use std::path::{Path, PathBuf};

use hair_core::Vec3;

/// The Sintel groom under the shared data directory, if present.
pub fn sintel_path() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/sintel/SintelHairOriginal-sintel_hair.16points.tfx");
    p.exists().then_some(p)
}

/// Vertex positions of a TressFX 4 file, `None` if it is not one.
pub fn read_positions(path: &Path) -> Option<Vec<Vec3>> {
    let bytes = std::fs::read(path).ok()?;
    let u32_at = |o: usize| Some(u32::from_le_bytes(bytes.get(o..o + 4)?.try_into().ok()?));
    let f32_at = |o: usize| Some(f32::from_le_bytes(bytes.get(o..o + 4)?.try_into().ok()?));
    let strands = u32_at(4)? as usize;
    let per = u32_at(8)? as usize;
    let offset = u32_at(12)? as usize;
    let n = strands.checked_mul(per)?;
    if offset.checked_add(n.checked_mul(16)?)? > bytes.len() {
        return None;
    }
    (0..n)
        .map(|i| {
            Some(Vec3::new(
                f32_at(offset + 16 * i)?,
                f32_at(offset + 16 * i + 4)?,
                f32_at(offset + 16 * i + 8)?,
            ))
        })
        .collect()
}
