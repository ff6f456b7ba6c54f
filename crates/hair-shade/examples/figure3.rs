//! Paper figure 3 on the Sintel groom and bust (if ../shared/data is present):
//! (a) the hair shell rendered as a surface, (b) the hair shaded with the
//! shell's volumetric normals, (c) the hair shaded with Kajiya-Kay, all with
//! deep shadows, side by side.
//!
//! `cargo run --release -p hair-shade --example figure3 -- OUT.png [per_keyhair]`

use hair_shade::{
    Image, InterpolationParams, RenderInput, RenderOptions, ShadingModel, ShadowMode, ShellParams,
    interpolate_render_hairs, render, render_shell, shell_normals,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let out = args.get(1).map_or("/tmp/hair-shade-figure3.png", String::as_str);
    let per_keyhair = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let Some((keys, head)) = hair_testkit::data::sintel() else {
        println!("skipped: no real data");
        return Ok(());
    };
    let t = std::time::Instant::now();
    let shell = shell_normals(&keys, &ShellParams::default())?;
    println!(
        "shell: cell {:.4} m, iso {:.3}, {} band voxels, {} of {} vertices borrowed a normal ({:.2} s)",
        shell.sdf.cell_size(),
        shell.iso,
        shell.sdf.band_voxel_count(),
        shell.fallbacks,
        keys.vertex_count(),
        t.elapsed().as_secs_f64()
    );
    let params = InterpolationParams {
        per_keyhair,
        ..Default::default()
    };
    let hairs = interpolate_render_hairs(&keys, Some(&shell.normals), &params)?;
    let input = RenderInput {
        normals: hairs.normals.as_deref(),
        head: Some(&head),
        ..RenderInput::hair(&hairs.groom)
    };
    let base = RenderOptions {
        width: 600,
        height: 720,
        shadows: ShadowMode::Deep,
        view_from: hair_core::Vec3::new(0.45, 0.05, 1.0),
        ..Default::default()
    };
    let a = render_shell(&shell.sdf, &input, &base)?;
    let b = render(
        &input,
        &RenderOptions {
            shading: ShadingModel::Volumetric,
            ..base.clone()
        },
    )?;
    let c = render(
        &input,
        &RenderOptions {
            shading: ShadingModel::KajiyaKay,
            ..base.clone()
        },
    )?;
    for (name, r) in [("shell", &a), ("volumetric", &b), ("kajiya-kay", &c)] {
        println!("{name}: {:.2} s {:?}", r.stats.total_s, r.stats);
    }
    Image::side_by_side(&[a.image, b.image, c.image], base.background.into()).write_png(out)?;
    println!("{out}");
    Ok(())
}
