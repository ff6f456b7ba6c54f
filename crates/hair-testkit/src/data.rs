//! The real data (the Sintel and Ratboy grooms and meshes) for the tests
//! that use it. It lives outside the repository, in `../shared/data` beside
//! the workspace; `HAIR_DATA_DIR` points elsewhere (e.g. `/nonexistent`, to
//! check that those tests skip cleanly). When it is absent, each lookup
//! prints `skipped: no real data (...)` and returns `None`, and the test
//! returns early and passes.

use std::path::{Path, PathBuf};

use hair_core::{Groom, TriangleMesh};

/// The Sintel groom, relative to the data directory.
pub const SINTEL_GROOM: &str = "sintel/SintelHairOriginal-sintel_hair.16points.tfx";
/// The Sintel bust (rendering), relative to the data directory.
pub const SINTEL_BUST: &str = "sintel/sintel.obj";
/// The Sintel head collider, relative to the data directory.
pub const SINTEL_COLLIDER: &str = "sintel/sintel-collider.obj";
/// Ratboy's mohawk, relative to the data directory.
pub const RATBOY_GROOM: &str = "tressfx4_ratboy/Ratboy_mohawk.tfx";
/// Ratboy's body mesh, relative to the data directory.
pub const RATBOY_BODY: &str = "tressfx4_ratboy/Ratboy_body.tfxmesh";

/// The workspace root (the `hair` package's directory).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Where the data is looked for: `HAIR_DATA_DIR` if set, else
/// `../shared/data` relative to the workspace root.
pub fn data_location() -> PathBuf {
    match std::env::var_os("HAIR_DATA_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => workspace_root().join("../shared/data"),
    }
}

/// `path` if `present` says so, else `None` after the skip line.
fn present(path: PathBuf, present: impl Fn(&Path) -> bool) -> Option<PathBuf> {
    if present(&path) {
        return Some(path);
    }
    println!("skipped: no real data ({} not found)", path.display());
    None
}

/// The data directory, or `None` after printing `skipped: no real data`.
pub fn data_dir() -> Option<PathBuf> {
    present(data_location(), Path::is_dir)
}

/// The path of a file under the data directory, or `None` after printing
/// `skipped: no real data` when it is absent.
pub fn file(relative: &str) -> Option<PathBuf> {
    present(data_location().join(relative), Path::is_file)
}

/// A groom under the data directory, read with hair-io (`None`, after the
/// skip line, when absent; a file that is present must read).
pub fn groom(relative: &str) -> Option<Groom> {
    let path = file(relative)?;
    Some(hair_io::load_groom(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

/// A mesh under the data directory, read with hair-io (`None`, after the
/// skip line, when absent; a file that is present must read).
pub fn mesh(relative: &str) -> Option<TriangleMesh> {
    let path = file(relative)?;
    Some(hair_io::load_mesh(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

/// The Sintel groom (11,400 keyhairs x 16) and its bust.
pub fn sintel() -> Option<(Groom, TriangleMesh)> {
    Some((groom(SINTEL_GROOM)?, mesh(SINTEL_BUST)?))
}
