//! Animated meshes a scene names, loaded: an OBJ sequence (one file per
//! frame) read file by file and checked to keep one topology, or a single
//! mesh that holds still. Every refusal names the file and the frame.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use hair_core::AnimatedMesh;
use hair_sim::scene::{MeshAnimationSpec, frame_path};

/// An animated mesh and the files it was read from, in frame order.
pub struct LoadedSequence {
    /// The mesh.
    pub mesh: AnimatedMesh,
    /// The files read, one per frame.
    pub files: Vec<PathBuf>,
}

/// Loads the animated mesh `pattern` (resolved by `resolve`) moving as
/// `animation` (`None`: one file, still).
pub fn load_animated(
    pattern: &str,
    animation: Option<&MeshAnimationSpec>,
    resolve: impl Fn(&str) -> PathBuf,
) -> Result<LoadedSequence> {
    let frames = match animation {
        Some(a) => a.frames(),
        None => vec![(0, 0.0)],
    };
    let mut files: Vec<PathBuf> = Vec::with_capacity(frames.len());
    let mut positions = Vec::with_capacity(frames.len());
    let mut triangles: Option<Vec<[u32; 3]>> = None;
    for &(frame, _) in &frames {
        let file = match animation {
            Some(_) => resolve(&frame_path(pattern, frame)),
            None => resolve(pattern),
        };
        if !file.is_file() {
            bail!(
                "{}: frame {frame} of the mesh sequence {pattern:?} is missing",
                file.display()
            );
        }
        let mesh = hair_io::load_mesh(&file)
            .map_err(|e| anyhow::anyhow!("frame {frame} of the mesh sequence {pattern:?}: {e}"))?;
        if let Some(first) = &triangles {
            let first_file = files[0].display();
            if mesh.vertices.len() != positions.first().map_or(0, Vec::len) {
                bail!(
                    "{} (frame {frame}): {} vertices, but {first_file} (frame {}) has {}: the topology of a mesh sequence must not change",
                    file.display(),
                    mesh.vertices.len(),
                    frames[0].0,
                    positions.first().map_or(0, Vec::len)
                );
            }
            if let Some(t) =
                (0..first.len().max(mesh.triangles.len())).find(|&t| first.get(t) != mesh.triangles.get(t))
            {
                let show = |t: Option<&[u32; 3]>| t.map_or("absent".to_string(), |t| format!("{t:?}"));
                bail!(
                    "{} (frame {frame}): triangle {t} is {}, but in {first_file} (frame {}) it is {}: the topology of a mesh sequence must not change",
                    file.display(),
                    show(mesh.triangles.get(t)),
                    frames[0].0,
                    show(first.get(t))
                );
            }
        } else {
            triangles = Some(mesh.triangles.clone());
        }
        positions.push(mesh.vertices);
        files.push(file);
    }
    let times = frames.iter().map(|&(_, t)| t).collect();
    let mesh = AnimatedMesh::new(triangles.unwrap_or_default(), times, positions).map_err(|e| {
        let file = files
            .get(e.frame)
            .map_or_else(String::new, |f| f.display().to_string());
        let frame = frames.get(e.frame).map_or(0, |f| f.0);
        anyhow::anyhow!("{file} (frame {frame}): {}", e.reason)
    })?;
    Ok(LoadedSequence { mesh, files })
}

/// Content hash (64-bit FNV-1a) of the files of a mesh, in frame order,
/// as 16 hexadecimal digits: the log records it so that a changed
/// character shows in `hair diff`.
pub fn content_hash(files: &[PathBuf]) -> Result<String> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in files {
        let bytes = std::fs::read(f).map_err(|e| anyhow::anyhow!("{}: {e}", f.display()))?;
        for b in bytes.iter().chain(&[0xff]) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    Ok(format!("{h:016x}"))
}

/// The directory-relative resolver of a scene file's paths.
pub(crate) fn resolver(base: Option<&Path>) -> impl Fn(&str) -> PathBuf + '_ {
    move |p| crate::load::resolve(base, p)
}

/// Writes frame `k` of `mesh` to `frame_path(pattern, first_frame + k)`
/// under `dir` as OBJ (`v` and `f` lines, nine significant digits), every
/// frame: the fixtures' writer.
pub fn save_obj_sequence(
    mesh: &AnimatedMesh,
    dir: &Path,
    pattern: &str,
    first_frame: u64,
) -> Result<Vec<PathBuf>> {
    use std::io::Write;
    let mut out = Vec::with_capacity(mesh.frame_count());
    for k in 0..mesh.frame_count() {
        let path = dir.join(frame_path(pattern, first_frame + k as u64));
        let file = std::fs::File::create(&path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let mut w = std::io::BufWriter::new(file);
        let write = |w: &mut std::io::BufWriter<std::fs::File>| -> std::io::Result<()> {
            for v in mesh.frame(k) {
                writeln!(w, "v {:.9e} {:.9e} {:.9e}", v.x, v.y, v.z)?;
            }
            for t in mesh.triangles() {
                writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
            }
            w.flush()
        };
        write(&mut w).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        out.push(path);
    }
    Ok(out)
}
