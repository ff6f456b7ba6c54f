//! A scene with what it names loaded: its groom, collider meshes and
//! density target, paths resolved against the scene file's directory.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use hair_core::{AnimatedMesh, Groom, TriangleMesh, Vec3};
use hair_io::log::FrameLogReader;
use hair_sim::Scene;
use hair_sim::effects::TargetSource;

/// Log metadata record naming the directory the scene file was read from.
pub const SOURCE_METADATA: &str = "hair.source";

/// A scene with the groom and meshes it names, loaded.
pub struct LoadedScene {
    /// The parsed scene.
    pub scene: Scene,
    /// The scene file's text, stored in the log.
    pub text: String,
    /// Where it came from (for messages), `None` for a built-in scene.
    pub path: Option<PathBuf>,
    /// The rest groom.
    pub groom: Groom,
    /// Rigid collider meshes, in [`Scene::mesh_paths`] order.
    pub meshes: Vec<TriangleMesh>,
    /// Animated meshes (deforming colliders, then a separate scalp), in
    /// [`Scene::animated_mesh_sources`] order.
    pub animated: Vec<AnimatedMesh>,
    /// Every mesh the run uses: its scene path and the content hash of its
    /// files ([`crate::sequence::content_hash`]), rigid meshes first.
    pub mesh_hashes: Vec<(String, String)>,
    /// Points of the density target (another groom's vertices, or a frame of
    /// an earlier run), when the scene has a `density_target` effect.
    pub target_points: Option<Vec<Vec3>>,
    /// Every file the scene was read from (the scene file, its groom,
    /// meshes and density-target source, resolved), which no output of the
    /// run may overwrite ([`crate::refuse_overwriting`]).
    pub inputs: Vec<PathBuf>,
    /// What is wrong but usable in what was loaded (a collider mesh with
    /// holes or flipped triangles), for the caller to show.
    pub warnings: Vec<String>,
}

/// Resolves a path from a scene file relative to the scene's directory.
pub(crate) fn resolve(base: Option<&Path>, p: &str) -> PathBuf {
    let p = Path::new(p);
    match base.and_then(Path::parent) {
        Some(dir) if p.is_relative() => dir.join(p),
        _ => p.to_path_buf(),
    }
}

impl LoadedScene {
    /// Reads and parses a scene file, then loads its groom and meshes.
    pub fn load(path: &Path) -> Result<Self> {
        let text = hair_io::input::read_scene_text(path)?;
        Self::from_text(text, Some(path))
    }

    /// Parses scene text; relative paths are resolved against `path`'s directory.
    pub fn from_text(text: String, path: Option<&Path>) -> Result<Self> {
        let origin = path.map_or("<built-in scene>".to_string(), |p| p.display().to_string());
        let scene = Scene::from_toml_str(&text, &origin)?;
        let mut inputs: Vec<PathBuf> = path.map(Path::to_path_buf).into_iter().collect();
        let groom = match (scene.generate_groom(), &scene.groom.path) {
            (Some(generated), _) => generated?,
            (None, Some(p)) => {
                inputs.push(resolve(path, p));
                hair_io::load_groom(resolve(path, p))?
            }
            (None, None) => bail!("{origin}: [groom] needs a `path`, `procedural` or `generator` table"),
        };
        let mesh_paths: Vec<PathBuf> = scene.mesh_paths().into_iter().map(|p| resolve(path, p)).collect();
        let meshes = mesh_paths
            .iter()
            .map(|p| hair_io::load_mesh(p).map_err(anyhow::Error::from))
            .collect::<Result<Vec<_>>>()?;
        let mut warnings = Vec::new();
        for (mesh, p) in meshes.iter().zip(&mesh_paths) {
            // A collider's push-out and friction come from its signed
            // distance, which needs a closed, consistently wound surface.
            let d = mesh.diagnose();
            if let Some(why) = d.unusable() {
                bail!("{}: cannot be a collider: {why}", p.display());
            }
            if let Some(defects) = d.defects() {
                warnings.push(format!(
                    "{}: collider mesh of {} triangles has {defects}; its signed distance is unreliable near them (contacts may be missed or pushed the wrong way)",
                    p.display(),
                    d.triangles
                ));
            }
        }
        let mut mesh_hashes = Vec::new();
        for (p, resolved) in scene.mesh_paths().into_iter().zip(&mesh_paths) {
            mesh_hashes.push((
                p.to_string(),
                crate::sequence::content_hash(std::slice::from_ref(resolved))?,
            ));
        }
        inputs.extend(mesh_paths);
        let mut animated = Vec::new();
        for (pattern, animation) in scene.animated_mesh_sources() {
            let seq = crate::sequence::load_animated(pattern, animation, crate::sequence::resolver(path))?;
            let first = seq.mesh.frame_mesh(0);
            if let Some(defects) = first.diagnose().defects() {
                warnings.push(format!(
                    "{}: mesh of {} triangles has {defects}; its signed distance is unreliable near them",
                    seq.files[0].display(),
                    first.triangles.len()
                ));
            }
            mesh_hashes.push((pattern.to_string(), crate::sequence::content_hash(&seq.files)?));
            inputs.extend(seq.files);
            animated.push(seq.mesh);
        }
        let target_points = match scene.density_target_sources().first() {
            None => None,
            Some((i, source)) => {
                inputs.extend(
                    [&source.groom, &source.log]
                        .into_iter()
                        .flatten()
                        .map(|p| resolve(path, p)),
                );
                Some(load_target(path, &origin, *i, source)?)
            }
        };
        Ok(Self {
            scene,
            text,
            path: path.map(Path::to_path_buf),
            groom,
            meshes,
            animated,
            mesh_hashes,
            target_points,
            inputs,
            warnings,
        })
    }
}

/// The points of a density target source: a groom's vertices, or the
/// positions of one frame of an earlier log.
fn load_target(base: Option<&Path>, origin: &str, effect: usize, source: &TargetSource) -> Result<Vec<Vec3>> {
    match (&source.groom, &source.log, source.frame) {
        (Some(g), None, None) => Ok(hair_io::load_groom(resolve(base, g))?.positions().to_vec()),
        (None, Some(l), Some(frame)) => {
            let mut log = FrameLogReader::open(resolve(base, l))?;
            Ok(log.read_frame(frame)?.positions)
        }
        _ => bail!(
            "{origin}: effects[{effect}].source needs either `groom = PATH` or `log = PATH` with `frame = N`"
        ),
    }
}
