//! `hair inspect FILE [--json]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use hair_core::{Aabb, Groom, TriangleMesh};
use hair_io::log::FrameLogReader;
use hair_sim::Scene;
use serde_json::{Value, json};

use crate::output::out;

/// Arguments of `hair inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// A groom (.tfx, .hair, .obj polylines, .usd/.usda/.usdc curves), mesh (.obj, .tfxmesh,
    /// USD meshes), scene (.toml) or log (.mcap).
    file: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

fn bounds_json(b: &Aabb) -> Value {
    json!({ "min": [b.min.x, b.min.y, b.min.z], "max": [b.max.x, b.max.y, b.max.z] })
}

/// Counts and statistics of a groom, as JSON (also used by `hair grid`).
pub fn groom_summary(groom: &Groom) -> Value {
    let seg = groom.segment_stats();
    let verts: Vec<usize> = groom.strands().map(|s| s.len()).collect();
    json!({
        "kind": "groom",
        "strands": groom.strand_count(),
        "vertices": groom.vertex_count(),
        "vertices_per_strand": { "min": verts.iter().min(), "max": verts.iter().max() },
        "pinned": groom.pinned_count(),
        "has_thickness": groom.thickness().is_some(),
        "bounds": bounds_json(&groom.bounds()),
        "segment_length": seg.map(|s| json!({ "min": s.min, "median": s.median, "max": s.max })),
    })
}

fn mesh_summary(mesh: &TriangleMesh) -> Value {
    let d = mesh.diagnose();
    json!({
        "kind": "mesh",
        "vertices": mesh.vertices.len(),
        "triangles": mesh.triangles.len(),
        "bounds": bounds_json(&mesh.bounds()),
        "as_collider": {
            "closed_and_consistent": d.is_clean(),
            "zero_area_triangles": d.degenerate_triangles,
            "open_edges": d.open_edges,
            "non_manifold_edges": d.non_manifold_edges,
            "inconsistent_edges": d.inconsistent_edges,
            "enclosed_volume": d.signed_volume,
            "refused_because": d.unusable(),
        },
    })
}

/// The frames, vertices, triangles and bounds over time of the OBJ
/// sequence `pattern` (`bust.%04d.obj`): the first existing frame number up
/// to 10000, and every consecutive frame after it.
fn sequence_summary(pattern: &Path) -> Result<Value> {
    let text = pattern.display().to_string();
    let exists = |f: u64| Path::new(&hair_sim::scene::frame_path(&text, f)).is_file();
    let Some(first) = (0..=10_000).find(|&f| exists(f)) else {
        anyhow::bail!("{text}: no frame of the sequence found (frame numbers 0..=10000)");
    };
    let mut last = first;
    while last - first + 1 < hair_sim::scene::MAX_MESH_FRAMES && exists(last + 1) {
        last += 1;
    }
    let spec = hair_sim::scene::MeshAnimationSpec::ObjSequence {
        first_frame: first,
        last_frame: last,
        frame_rate: 24.0,
        start_time_s: 0.0,
    };
    let seq = hair_pipeline::sequence::load_animated(&text, Some(&spec), |p: &str| PathBuf::from(p))?;
    let m = &seq.mesh;
    let bounds = m.bounds_per_frame();
    let mut all = bounds[0];
    for b in &bounds {
        all = Aabb {
            min: all.min.inf(&b.min),
            max: all.max.sup(&b.max),
        };
    }
    let moved = (0..m.vertex_count())
        .map(|i| {
            (0..m.frame_count())
                .map(|k| (m.frame(k)[i] - m.frame(0)[i]).norm())
                .fold(0.0f32, f32::max)
        })
        .fold(0.0f32, f32::max);
    Ok(json!({
        "kind": "mesh_sequence",
        "first_frame": first,
        "last_frame": last,
        "frames": m.frame_count(),
        "vertices": m.vertex_count(),
        "triangles": m.triangles().len(),
        "bounds_over_time": bounds_json(&all),
        "bounds_first_frame": bounds_json(&bounds[0]),
        "bounds_last_frame": bounds_json(&bounds[bounds.len() - 1]),
        "largest_vertex_displacement_m": moved,
        "content_hash": hair_pipeline::sequence::content_hash(&seq.files)?,
        "as_collider_first_frame": mesh_summary(&m.frame_mesh(0))["as_collider"],
    }))
}

/// Prints a summary value as indented `key: value` lines.
pub fn print_text(v: &Value, indent: usize) -> Result<()> {
    if let Value::Object(map) = v {
        for (k, v) in map {
            match v {
                Value::Object(_) if !v.as_object().is_some_and(|m| m.is_empty()) => {
                    out!("{:indent$}{k}:", "");
                    print_text(v, indent + 2)?;
                }
                Value::Array(a) if a.iter().all(|x| x.is_object()) && !a.is_empty() => {
                    out!("{:indent$}{k}:", "");
                    for x in a {
                        out!("{:indent$}  -", "");
                        print_text(x, indent + 4)?;
                    }
                }
                Value::Array(a) if a.iter().all(|x| x.is_number()) => {
                    let parts: Vec<String> = a.iter().map(|x| x.to_string()).collect();
                    out!("{:indent$}{k}: [{}]", "", parts.join(", "));
                }
                _ => out!("{:indent$}{k}: {v}", ""),
            }
        }
    }
    Ok(())
}

/// Channels, frames, time range, compression, stages and recovery of a log.
pub fn log_summary(path: &Path) -> Result<Value> {
    let log = FrameLogReader::open(path)?;
    let s = log.summary();
    let channels: Vec<Value> = s
        .channels
        .iter()
        .map(|c| {
            json!({ "topic": c.topic, "schema": c.schema, "encoding": c.message_encoding,
                    "messages": c.message_count })
        })
        .collect();
    let scene = s
        .scene_toml
        .as_deref()
        .map(|t| match Scene::from_toml_str(t, "scene in log") {
            Ok(sc) => json!({ "frames": sc.frames, "dt_s": sc.solver.dt_s, "substeps": sc.solver.substeps,
                           "effects": sc.effect_kinds() }),
            Err(e) => json!({ "unparsed": e.to_string() }),
        });
    Ok(json!({
        "kind": "log",
        "frames": s.frames,
        "first_frame": s.first_frame,
        "time_range_s": s.time_range_s.map(|(a, b)| [a, b]),
        "strands": s.strand_count,
        "vertices": s.vertex_count,
        "chunks": s.chunks,
        "compression": s.compression,
        "file_bytes": s.file_len,
        "channels": channels,
        "stages": s.stages,
        "scene": scene,
        "meshes": s.metadata.get(hair_pipeline::MESHES_METADATA),
        "recovered": s.recovered.as_ref().map(|r| json!({
            "frames_recovered": r.frames_recovered, "valid_bytes": r.valid_bytes, "reason": r.reason })),
    }))
}

/// The sentence `hair inspect` and `hair replay` print for a log read back
/// by recovery (a run killed mid-way), from [`log_summary`]'s JSON.
pub fn recovery_line(summary: &Value) -> Option<String> {
    let r = summary.get("recovered").filter(|r| !r.is_null())?;
    Some(format!(
        "recovered {} complete frames from a damaged log ({} valid bytes of {}): {}",
        r["frames_recovered"],
        r["valid_bytes"],
        summary["file_bytes"],
        r["reason"].as_str().unwrap_or("")
    ))
}

/// What a scene file asks for (it is parsed and validated, files are not loaded).
pub fn scene_summary(path: &Path) -> Result<Value> {
    let text = hair_io::input::read_scene_text(path)?;
    let scene = Scene::from_toml_str(&text, &path.display().to_string())?;
    Ok(json!({
        "kind": "scene",
        "frames": scene.frames,
        "dt_s": scene.solver.dt_s,
        "substeps": scene.solver.substeps,
        "integrator": format!("{:?}", scene.solver.integrator),
        "linear_solver": format!("{:?}", scene.solver.linear_solver),
        "groom": scene.groom.path.clone().unwrap_or_else(|| "procedural".into()),
        "colliders": scene.colliders.len(),
        "effects": scene.effect_kinds(),
        "head_keyframes": scene.head.keyframes.len(),
        "deforming_colliders": scene.deforming_colliders(),
        "animated_meshes": scene.animated_mesh_sources().iter().map(|(p, _)| *p).collect::<Vec<_>>(),
        "events": scene.events.len(),
    }))
}

fn is_mesh(path: &Path) -> Result<bool> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    Ok(match ext.as_str() {
        "tfxmesh" => true,
        // An OBJ is a mesh when it has faces, a groom when it has only polylines.
        "obj" => {
            let text = hair_io::input::read_obj(path)?;
            text.split(|&b| b == b'\n').any(|l| l.starts_with(b"f "))
        }
        _ => false,
    })
}

/// A USD stage: its curves as a groom, or, when it has none, its meshes.
fn usd_summary(path: &Path) -> Result<Value> {
    match hair_io::load_groom(path) {
        Ok(g) => Ok(groom_summary(&g)),
        Err(e) if matches!(&e.kind, hair_io::ErrorKind::Usd { reason, .. } if reason.starts_with("no BasisCurves prim")) => {
            Ok(mesh_summary(&hair_io::load_mesh(path).map_err(|_| e)?))
        }
        Err(e) => Err(e.into()),
    }
}

/// Runs `hair inspect`.
pub fn run(args: Args) -> Result<ExitCode> {
    let path = &args.file;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let is_sequence = path.to_str().is_some_and(|p| p.contains('%'));
    let mut summary = match ext.as_str() {
        _ if is_sequence && !path.is_file() => sequence_summary(path)?,
        "mcap" => log_summary(path)?,
        "toml" => scene_summary(path)?,
        "usd" | "usda" | "usdc" => usd_summary(path)?,
        _ if is_mesh(path)? => mesh_summary(&hair_io::load_mesh(path)?),
        _ => groom_summary(&hair_io::load_groom(path)?),
    };
    summary["file"] = json!(path.display().to_string());
    if args.json {
        out!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_text(&summary, 0)?;
        if let Some(line) = recovery_line(&summary) {
            out!("{line}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
