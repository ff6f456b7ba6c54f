//! The Sintel groom's positions for the real-data
//! tests, read through hair-io (a dev-dependency: it depends only on hair-core).

use std::path::{Path, PathBuf};

use hair_core::Vec3;

/// The Sintel groom under the shared data directory, if present.
pub fn sintel_path() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/sintel/SintelHairOriginal-sintel_hair.16points.tfx");
    p.exists().then_some(p)
}

/// Vertex positions of a groom file (through hair-io), `None` if it cannot be read.
pub fn read_positions(path: &Path) -> Option<Vec<Vec3>> {
    Some(hair_io::load_groom(path).ok()?.positions().to_vec())
}
