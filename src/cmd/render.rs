//! `hair render (GROOM|RUN.mcap) [--frame N | --frames A..B] --out IMG.png
//! [--shading kajiya|volumetric|blend] [--shadows deep|grid|none] [--size WxH]
//! [--render-hairs K] [--head MESH]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::output::out;
use anyhow::{Context, Result, bail};
use clap::ValueEnum;
use hair::pipeline::SOURCE_METADATA;
use hair::pipeline::refuse_overwriting;
use hair::shade::picture::{PictureOptions, Pose, render_pose};
use hair_core::{Groom, TriangleMesh, Vec3};
use hair_io::log::FrameLogReader;
use hair_shade::{RenderOptions, ShadingModel, ShadowMode, ShellParams};
use hair_sim::Scene;
use hair_sim::scene::ColliderSpec;
use nalgebra::{Rotation3, UnitQuaternion};
use serde_json::{Value, json};

/// Shading model names on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum Shading {
    /// Kajiya-Kay from the hair tangent.
    Kajiya,
    /// Phong-like about the volumetric (level-set) normal.
    Volumetric,
    /// Half and half (see --blend).
    Blend,
}

/// Shadow names on the command line.
#[derive(Clone, Copy, ValueEnum)]
pub enum Shadows {
    /// Deep shadow maps from hair and head.
    Deep,
    /// Transmittance through the density grid.
    Grid,
    /// No shadows.
    None,
}

/// Arguments of `hair render`.
#[derive(clap::Args)]
pub struct Args {
    /// A groom file, or an MCAP log written by `hair simulate`.
    input: PathBuf,
    /// Frame of the log to draw (default: the last).
    #[arg(long, conflicts_with = "frames")]
    frame: Option<u64>,
    /// A frame range `A..B` (B excluded) of the log: writes OUT with the
    /// frame number before the extension (img.0007.png).
    #[arg(long)]
    frames: Option<String>,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Illumination model.
    #[arg(long, value_enum, default_value = "blend")]
    shading: Shading,
    /// Weight of the volumetric model for --shading blend, in [0, 1].
    #[arg(long, default_value_t = 0.5)]
    blend: f32,
    /// Shadowing.
    #[arg(long, value_enum, default_value = "deep")]
    shadows: Shadows,
    /// Image size, WxH.
    #[arg(long, default_value = "640x480")]
    size: String,
    /// Render hairs interpolated per keyhair (1 draws the keyhairs).
    #[arg(long, default_value_t = 4)]
    render_hairs: usize,
    /// A head or body mesh to draw (OBJ or tfxmesh). For a log, the scene's
    /// colliders are drawn by default when their files are found.
    #[arg(long)]
    head: Option<PathBuf>,
    /// Print JSON instead of text: per image its file, curves, fragments
    /// and times.
    #[arg(long)]
    json: bool,
}

/// Parses `WxH`.
pub fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s}: expected WxH, e.g. 1280x720"))?;
    let w: u32 = w
        .trim()
        .parse()
        .with_context(|| format!("--size {s}: bad width"))?;
    let h: u32 = h
        .trim()
        .parse()
        .with_context(|| format!("--size {s}: bad height"))?;
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        bail!("--size {s}: each side must be in 1..=16384");
    }
    Ok((w, h))
}

pub fn parse_range(s: &str) -> Result<(u64, u64)> {
    let (a, b) = s
        .split_once("..")
        .with_context(|| format!("--frames {s}: expected A..B"))?;
    let a: u64 = a
        .trim()
        .parse()
        .with_context(|| format!("--frames {s}: bad start"))?;
    let b: u64 = b
        .trim()
        .parse()
        .with_context(|| format!("--frames {s}: bad end"))?;
    if b <= a {
        bail!("--frames {s}: the range is empty");
    }
    Ok((a, b))
}

/// `img.png` -> `img.0007.png`.
pub fn numbered(path: &Path, frame: u64) -> PathBuf {
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("frame");
    let ext = path.extension().and_then(|s| s.to_str()).unwrap_or("png");
    path.with_file_name(format!("{stem}.{frame:04}.{ext}"))
}

/// The renderer settings of the command-line options.
pub fn picture_options(args: &Args) -> Result<PictureOptions> {
    let (width, height) = parse_size(&args.size)?;
    if !(0.0..=1.0).contains(&args.blend) {
        bail!("--blend {}: must be in [0, 1]", args.blend);
    }
    if args.render_hairs == 0 {
        bail!("--render-hairs 0: at least 1 is needed");
    }
    let shading = match args.shading {
        Shading::Kajiya => ShadingModel::KajiyaKay,
        Shading::Volumetric => ShadingModel::Volumetric,
        Shading::Blend => ShadingModel::Blend(args.blend),
    };
    let shadows = match args.shadows {
        Shadows::Deep => ShadowMode::Deep,
        Shadows::Grid => ShadowMode::Grid,
        Shadows::None => ShadowMode::None,
    };
    Ok(PictureOptions {
        render: RenderOptions {
            width,
            height,
            shading,
            shadows,
            ..RenderOptions::default()
        },
        render_hairs: args.render_hairs,
        shell: ShellParams::default(),
    })
}

/// Head meshes of a scene's colliders, in head-local coordinates: spheres
/// and capsules tessellated, meshes loaded when their file is found relative
/// to `scene_dir` (where the scene file was), next to the log, or relative to
/// the working directory.
pub fn collider_meshes(scene: &Scene, scene_dir: Option<&Path>, log_path: &Path) -> Vec<TriangleMesh> {
    let mut out = Vec::new();
    for c in &scene.colliders {
        match c {
            ColliderSpec::Sphere { center, radius_m } => {
                let c = Vec3::new(center[0] as f32, center[1] as f32, center[2] as f32);
                out.push(TriangleMesh::uv_sphere(c, *radius_m as f32 * 0.97, 48, 64));
            }
            // A deforming mesh is drawn frame by frame ([`deforming_meshes_at`]).
            ColliderSpec::Mesh {
                animation: Some(_), ..
            } => {}
            ColliderSpec::Mesh { path, .. } => {
                let candidates = [scene_dir, log_path.parent()]
                    .into_iter()
                    .flatten()
                    .map(|d| d.join(path));
                let found = candidates.chain([PathBuf::from(path)]).find(|p| p.is_file());
                match found.map(hair_io::load_mesh) {
                    Some(Ok(m)) => out.push(m),
                    Some(Err(e)) => eprintln!("note: collider mesh not drawn: {e}"),
                    None => eprintln!("note: collider mesh {path} not found; not drawn"),
                }
            }
            ColliderSpec::Capsule { .. } => {}
        }
    }
    out
}

/// The deforming mesh colliders of a scene as they are at `time_s`: each
/// sequence's frame nearest that time, found like [`collider_meshes`]'s
/// files (a missing frame is noted and not drawn).
pub fn deforming_meshes_at(
    scene: &Scene,
    scene_dir: Option<&Path>,
    log_path: &Path,
    time_s: f64,
) -> Vec<TriangleMesh> {
    let mut out = Vec::new();
    for (pattern, animation) in scene.animated_mesh_sources() {
        let Some(a) = animation else { continue };
        let frames = a.frames();
        let Some(&(frame, _)) = frames
            .iter()
            .min_by(|x, y| (x.1 - time_s).abs().total_cmp(&(y.1 - time_s).abs()))
        else {
            continue;
        };
        let path = hair_sim::scene::frame_path(pattern, frame);
        let candidates = [scene_dir, log_path.parent()]
            .into_iter()
            .flatten()
            .map(|d| d.join(&path));
        match candidates
            .chain([PathBuf::from(&path)])
            .find(|p| p.is_file())
            .map(hair_io::load_mesh)
        {
            Some(Ok(m)) => out.push(m),
            Some(Err(e)) => eprintln!("note: deforming mesh not drawn: {e}"),
            None => eprintln!("note: deforming mesh {path} not found; not drawn"),
        }
    }
    out
}

/// All meshes merged into one, moved by a rigid transform.
pub fn merged_posed(
    meshes: &[TriangleMesh],
    rotation: &UnitQuaternion<f64>,
    translation: [f64; 3],
) -> TriangleMesh {
    let mut out = TriangleMesh::default();
    for m in meshes {
        let base = out.vertices.len() as u32;
        out.vertices.extend(m.vertices.iter().map(|v| {
            let p = rotation * nalgebra::Vector3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z));
            Vec3::new(
                (p.x + translation[0]) as f32,
                (p.y + translation[1]) as f32,
                (p.z + translation[2]) as f32,
            )
        }));
        out.triangles
            .extend(m.triangles.iter().map(|t| t.map(|i| i + base)));
    }
    out
}

/// Renders `pose` to `out`; prints what it drew unless `json`, and returns it.
fn render_one(pose: &Pose<'_>, options: &PictureOptions, out: &Path, json: bool) -> Result<Value> {
    let r = render_pose(pose, options)?;
    r.image.write_png(out)?;
    let s = r.stats;
    let report = json!({
        "file": out.display().to_string(),
        "curves": s.curves,
        "fragments": s.fragments,
        "total_s": s.total_s,
        "shadow_s": s.shadow_s,
        "raster_s": s.raster_s,
        "shading_s": s.shading_s,
    });
    if json {
        return Ok(report);
    }
    out!(
        "{}: {} curves, {} fragments; {:.2} s (shadows {:.2}, raster {:.2}, shading {:.2})",
        out.display(),
        s.curves,
        s.fragments,
        s.total_s,
        s.shadow_s,
        s.raster_s,
        s.shading_s
    );
    Ok(report)
}

fn is_log(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
}

/// Runs `hair render`.
pub fn run(args: Args) -> Result<ExitCode> {
    let inputs: Vec<PathBuf> = [Some(&args.input), args.head.as_ref()]
        .into_iter()
        .flatten()
        .cloned()
        .collect();
    refuse_overwriting(&args.out, &inputs)?;
    let options = picture_options(&args)?;
    let extra_head = args.head.as_ref().map(hair_io::load_mesh).transpose()?;
    if !is_log(&args.input) {
        if args.frame.is_some() || args.frames.is_some() {
            bail!(
                "--frame/--frames need an MCAP log; {} is a groom",
                args.input.display()
            );
        }
        let groom = hair_io::load_groom(&args.input)?;
        let pose = Pose {
            keyhairs: &groom,
            rest: None,
            head_rotation: Rotation3::identity(),
            head: extra_head.as_ref(),
        };
        let report = render_one(&pose, &options, &args.out, args.json)?;
        if args.json {
            out!("{}", serde_json::to_string_pretty(&json!([report]))?);
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut log = FrameLogReader::open(&args.input)?;
    let summary = log.summary().clone();
    if summary.frames == 0 {
        bail!("{}: the log holds no frame", args.input.display());
    }
    let first = summary.first_frame.unwrap_or(0);
    let last = first + summary.frames - 1;
    let frames: Vec<u64> = match (&args.frames, args.frame) {
        (Some(r), _) => {
            let (a, b) = parse_range(r)?;
            if a < first || b - 1 > last {
                bail!("--frames {r}: the log holds frames {first}..={last}");
            }
            (a..b).collect()
        }
        (None, Some(f)) => vec![f],
        (None, None) => vec![last],
    };
    let scene = summary
        .scene_toml
        .as_deref()
        .map(|t| Scene::from_toml_str(t, "scene in log"))
        .transpose()?;
    let scene_dir = summary
        .metadata
        .get(SOURCE_METADATA)
        .and_then(|m| m.get("scene_dir"))
        .map(PathBuf::from);
    let colliders = match (&extra_head, &scene) {
        (Some(h), _) => vec![h.clone()],
        (None, Some(s)) => collider_meshes(s, scene_dir.as_deref(), &args.input),
        (None, None) => Vec::new(),
    };
    if args.frames.is_some() {
        for &f in &frames {
            refuse_overwriting(&numbered(&args.out, f), &inputs)?;
        }
    }
    let mut reports = Vec::new();
    let rest_frame = log.read_frame(first)?;
    let rest = log.topology().to_groom(rest_frame.positions)?;
    for f in frames {
        let frame = log.read_frame(f)?;
        let keyhairs: Groom = log.topology().to_groom(frame.positions)?;
        let head_tf = scene.as_ref().map(|s| s.head_motion().at(frame.time_s));
        let (rotation, translation) = match &head_tf {
            Some(t) => (t.rotation, [t.translation.x, t.translation.y, t.translation.z]),
            None => (UnitQuaternion::identity(), [0.0; 3]),
        };
        let mut drawn = colliders.clone();
        if let (None, Some(s)) = (&extra_head, &scene) {
            drawn.extend(deforming_meshes_at(
                s,
                scene_dir.as_deref(),
                &args.input,
                frame.time_s,
            ));
        }
        let head = (!drawn.is_empty()).then(|| merged_posed(&drawn, &rotation, translation));
        let pose = Pose {
            keyhairs: &keyhairs,
            rest: Some(&rest),
            head_rotation: Rotation3::from(rotation.cast::<f32>()),
            head: head.as_ref(),
        };
        let out = if args.frames.is_some() {
            numbered(&args.out, f)
        } else {
            args.out.clone()
        };
        reports.push(render_one(&pose, &options, &out, args.json)?);
    }
    if args.json {
        out!("{}", serde_json::to_string_pretty(&reports)?);
    }
    Ok(ExitCode::SUCCESS)
}
