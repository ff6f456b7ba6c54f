//! Writes the skinned Sintel bust as an OBJ sequence: `cargo run --release
//! -p hair-bench --example skin_sintel -- MESH OUT_DIR [FRAMES]` writes
//! `OUT_DIR/bust.0001.obj` .. (49 frames at 24 per second by default) from
//! the collider mesh `MESH` (`sintel-collider.obj`), skinned by
//! [`hair_testkit::skinning::BustRig::SINTEL`]. `scenes/sintel_skinned.toml`
//! simulates Sintel's hair on it.

use anyhow::{Context, Result};
use hair_testkit::skinning::{BustRig, skinned_bust};

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mesh, out) = match args.as_slice() {
        [m, o] | [m, o, _] => (m, o),
        _ => anyhow::bail!("usage: skin_sintel MESH OUT_DIR [FRAMES]"),
    };
    let frames: usize = args.get(2).map_or(Ok(49), |f| f.parse()).context("FRAMES")?;
    let mesh = hair_io::load_mesh(mesh)?;
    let anim = skinned_bust(&mesh, &BustRig::SINTEL, frames, 24.0);
    std::fs::create_dir_all(out)?;
    let files =
        hair_pipeline::sequence::save_obj_sequence(&anim, std::path::Path::new(out), "bust.%04d.obj", 1)?;
    let b = anim.bounds_per_frame();
    println!(
        "wrote {} frames of {} vertices, {} triangles: {} .. {}",
        files.len(),
        anim.vertex_count(),
        anim.triangles().len(),
        files[0].display(),
        files[files.len() - 1].display()
    );
    println!(
        "bounds first {:?} .. {:?}, last {:?} .. {:?}",
        b[0].min,
        b[0].max,
        b[b.len() - 1].min,
        b[b.len() - 1].max
    );
    Ok(())
}
