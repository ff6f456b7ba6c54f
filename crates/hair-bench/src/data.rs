//! The shared real grooms and meshes (`shared/data`: Sintel and Ratboy),
//! found beside an ancestor of the current directory or of the executable.
//! Every loader returns `None` when the data is absent, so that a report or
//! bench falls back to a generated stand-in and says so.

use std::path::{Path, PathBuf};

use hair_core::{Groom, TriangleMesh, Vec3};

/// The Sintel groom (11,400 keyhairs x 16 vertices), under the data directory.
pub const SINTEL_GROOM: &str = "sintel/SintelHairOriginal-sintel_hair.16points.tfx";
/// Sintel's bust, drawn as the head.
pub const SINTEL_BUST: &str = "sintel/sintel.obj";
/// Sintel's collider mesh.
pub const SINTEL_COLLIDER: &str = "sintel/sintel-collider.obj";
/// The Ratboy mohawk groom (2,228 keyhairs x 32 vertices).
pub const RATBOY_GROOM: &str = "tressfx4_ratboy/Ratboy_mohawk.tfx";
/// Ratboy's body mesh (its collider).
pub const RATBOY_BODY: &str = "tressfx4_ratboy/Ratboy_body.tfxmesh";

/// The shared data directory (`shared/data` with its README), searched
/// beside every ancestor of the current directory and of the executable;
/// `None` when absent.
pub fn find_data_dir() -> Option<PathBuf> {
    let mut starts = Vec::new();
    if let Ok(d) = std::env::current_dir() {
        starts.push(d);
    }
    if let Ok(e) = std::env::current_exe() {
        starts.push(e);
    }
    starts.iter().flat_map(|s| s.ancestors()).find_map(|a| {
        let d = a.join("shared").join("data");
        d.join("README.md").is_file().then_some(d)
    })
}

/// `file` (relative to the data directory) when the data directory holds it.
pub fn data_file(file: &str) -> Option<PathBuf> {
    find_data_dir().map(|d| d.join(file)).filter(|p| p.is_file())
}

/// The groom `file` of the shared data, `None` when absent or unreadable.
pub fn load_groom(file: &str) -> Option<Groom> {
    hair_io::load_groom(data_file(file)?).ok()
}

/// The mesh `file` of the shared data, `None` when absent, unreadable or empty.
pub fn load_mesh(file: &str) -> Option<TriangleMesh> {
    hair_io::load_mesh(data_file(file)?)
        .ok()
        .filter(|m| !m.triangles.is_empty())
}

/// The Sintel groom's vertex positions, `None` without the data.
pub fn sintel_positions() -> Option<Vec<Vec3>> {
    Some(load_groom(SINTEL_GROOM)?.positions().to_vec())
}

/// The Sintel groom and its bust, `None` without the data.
pub fn sintel_with_bust() -> Option<(Groom, TriangleMesh)> {
    Some((load_groom(SINTEL_GROOM)?, load_mesh(SINTEL_BUST)?))
}

/// The workspace root (holding `scenes/`), from this crate's location.
pub fn workspace_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}
