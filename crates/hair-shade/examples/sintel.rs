//! Renders the Sintel groom on its bust (if ../shared/data is present):
//! `cargo run --release -p hair-shade --example sintel -- OUT.png [per_keyhair] [kajiya|volumetric|blend] [deep|grid|none]`.

use hair_shade::{
    InterpolationParams, RenderInput, RenderOptions, ShadingModel, ShadowMode, ShellParams,
    interpolate_render_hairs, render, shell_normals,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).map_or("/tmp/hair-shade-sintel.png", String::as_str);
    let per_keyhair = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let shading = match args.get(3).map(String::as_str) {
        Some("volumetric") => ShadingModel::Volumetric,
        Some("blend") => ShadingModel::Blend(0.5),
        _ => ShadingModel::KajiyaKay,
    };
    let shadows = match args.get(4).map(String::as_str) {
        Some("grid") => ShadowMode::Grid,
        Some("none") => ShadowMode::None,
        _ => ShadowMode::Deep,
    };
    let Some((groom, head)) = hair_testkit::data::sintel() else {
        println!("skipped: no real data");
        return Ok(());
    };
    // Volumetric normals from the hair shell of the keyhairs (paper eq. 2).
    let normals = shell_normals(&groom, &ShellParams::default())?.normals;
    let options = RenderOptions {
        width: 1280,
        height: 720,
        shading,
        shadows,
        ..Default::default()
    };
    let params = InterpolationParams {
        per_keyhair,
        ..Default::default()
    };
    let hairs = interpolate_render_hairs(&groom, Some(&normals), &params)?;
    let input = RenderInput {
        hair: &hairs.groom,
        normals: hairs.normals.as_deref(),
        head: Some(&head),
        grid_shadow: None,
    };
    let r = render(&input, &options)?;
    r.image.write_png(out)?;
    let s = &r.stats;
    println!(
        "{out}: {} curves, render {:.2} s = shadow map {:.2} s + rasterisation {:.2} s + shading {:.2} s",
        s.curves, s.total_s, s.shadow_s, s.raster_s, s.shading_s
    );
    Ok(())
}
