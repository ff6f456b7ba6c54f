//! Renders the procedural sphere-head scene to a PNG:
//! `cargo run --release -p hair-shade --example preview -- OUT.png [kajiya|volumetric|blend] [deep|grid|none]`.

use hair_core::{TriangleMesh, Vec3};
use hair_shade::{RenderInput, RenderOptions, ShadingModel, ShadowMode, render};
use hair_testkit::strands;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).map_or("/tmp/hair-shade-preview.png", String::as_str);
    let shading = match args.get(2).map(String::as_str) {
        Some("volumetric") => ShadingModel::Volumetric,
        Some("blend") => ShadingModel::Blend(0.5),
        _ => ShadingModel::KajiyaKay,
    };
    let shadows = match args.get(3).map(String::as_str) {
        Some("grid") => ShadowMode::Grid,
        Some("none") => ShadowMode::None,
        _ => ShadowMode::Deep,
    };
    let head = TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 48, 64);
    let hair = strands::falling_groom(Vec3::zeros(), 0.1, 20_000, 16, 7)?;
    // Stand-in volumetric normals: radial from the head centre.
    let normals: Vec<Vec3> = hair.positions().iter().map(|p| p.normalize()).collect();
    let input = RenderInput {
        head: Some(&head),
        normals: Some(&normals),
        ..RenderInput::hair(&hair)
    };
    let options = RenderOptions {
        width: 800,
        height: 600,
        shading,
        shadows,
        ..Default::default()
    };
    let r = render(&input, &options)?;
    r.image.write_png(out)?;
    println!("{out}: {:?}", r.stats);
    Ok(())
}
