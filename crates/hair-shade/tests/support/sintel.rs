//! Loads the Sintel groom and bust from ../shared/data for examples and
//! tests, through hair-io's readers (a dev-dependency: hair-io
//! depends only on hair-core).

#![allow(
    dead_code,
    reason = "each test binary uses its own part of the shared helpers"
)]

use std::path::PathBuf;

use hair_core::{Groom, TriangleMesh};

/// `/work/shared/data` relative to this crate (`crates/hair-shade/../../../shared/data`).
pub fn data_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

/// The Sintel groom (11,400 keyhairs x 16) and bust, if the data is present.
pub fn sintel() -> Option<(Groom, TriangleMesh)> {
    let d = data_dir().join("sintel");
    Some((
        hair_io::load_groom(d.join("SintelHairOriginal-sintel_hair.16points.tfx")).ok()?,
        hair_io::load_mesh(d.join("sintel.obj")).ok()?,
    ))
}
