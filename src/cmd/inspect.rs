//! `hair inspect FILE [--json]`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use hair_core::{Aabb, Groom, TriangleMesh};
use serde_json::{Value, json};

/// Arguments of `hair inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// A groom (.tfx, .hair, .obj polylines), mesh (.obj, .tfxmesh), scene (.toml) or log (.mcap).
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
    json!({
        "kind": "mesh",
        "vertices": mesh.vertices.len(),
        "triangles": mesh.triangles.len(),
        "bounds": bounds_json(&mesh.bounds()),
    })
}

/// Prints a summary value as indented `key: value` lines.
pub fn print_text(v: &Value, indent: usize) {
    if let Value::Object(map) = v {
        for (k, v) in map {
            match v {
                Value::Object(_) => {
                    println!("{:indent$}{k}:", "");
                    print_text(v, indent + 2);
                }
                Value::Array(a) if a.iter().all(|x| x.is_number()) => {
                    let parts: Vec<String> = a.iter().map(|x| x.to_string()).collect();
                    println!("{:indent$}{k}: [{}]", "", parts.join(", "));
                }
                _ => println!("{:indent$}{k}: {v}", ""),
            }
        }
    }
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
            let text = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
            text.split(|&b| b == b'\n').any(|l| l.starts_with(b"f "))
        }
        _ => false,
    })
}

/// Runs `hair inspect`.
pub fn run(args: Args) -> Result<ExitCode> {
    let path = &args.file;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let summary = if is_mesh(path)? {
        mesh_summary(&hair_io::load_mesh(path)?)
    } else {
        match ext.as_str() {
            _ => groom_summary(&hair_io::load_groom(path)?),
        }
    };
    let mut summary = summary;
    summary["file"] = json!(path.display().to_string());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_text(&summary, 0);
    }
    Ok(ExitCode::SUCCESS)
}
