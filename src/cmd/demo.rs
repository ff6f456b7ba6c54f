//! `hair demo [--out DIR] [--foxglove-every K]`: the built-in scene end to end. Simulate with a
//! progress bar, log every frame to `DIR/run.mcap`, render a few frames and
//! the paper's figure 3 comparison, and print what ran and what it cost.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, Result};
use hair::pipeline::{LoadedScene, simulate_to_log};
use hair::shade::picture::{PictureOptions, Pose, figure3, render_pose};
use hair_core::{Groom, Vec3};
use hair_io::log::{FrameLogReader, LogOptions};
use hair_shade::{RenderOptions, ShadingModel, ShadowMode, ShellParams};
use nalgebra::Rotation3;

use super::render::{collider_meshes, merged_posed, parse_size};
use super::simulate::{conclude, print_report, progress_bar};
use crate::interrupt::Interrupts;
use crate::output::out;

/// The built-in scene (also in `scenes/demo.toml`).
pub const DEMO_SCENE: &str = include_str!("../../scenes/demo.toml");

/// Arguments of `hair demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (created if needed).
    #[arg(long, default_value = "out/demo")]
    out: PathBuf,
    /// Frames to simulate (default: the scene's 48).
    #[arg(long)]
    frames: Option<u64>,
    /// Size of the rendered images, WxH.
    #[arg(long, default_value = "640x480")]
    size: String,
    /// Render hairs per keyhair.
    #[arg(long, default_value_t = 6)]
    render_hairs: usize,
    /// Also log every K-th frame's strands, the head pose and the collider
    /// for Foxglove's 3D panel, as `hair simulate --foxglove-every` (0 = none).
    #[arg(long, value_name = "K", default_value_t = 0)]
    foxglove_every: u32,
}

/// Runs `hair demo`.
pub fn run(args: Args) -> Result<ExitCode> {
    let wall = Instant::now();
    let (width, height) = parse_size(&args.size)?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("{}: cannot create", args.out.display()))?;
    // The scene is written out so it can be rerun (`hair simulate DIR/demo.toml`);
    // its density target, a fuller version of the rest groom, is written beside it.
    let scene_path = args.out.join("demo.toml");
    std::fs::write(&scene_path, DEMO_SCENE)
        .with_context(|| format!("{}: cannot write", scene_path.display()))?;
    let scene = hair_sim::Scene::from_toml_str(DEMO_SCENE, "<built-in scene>")?;
    let rest = scene
        .generate_groom()
        .context("the built-in scene has a generated groom")??;
    let center = scene
        .groom
        .generator
        .as_ref()
        .map_or([0.0; 3], |g| g.scalp.center_m);
    let target_path = args.out.join("target.hair");
    hair_io::save_groom(&fuller(&rest, &Vec3::from(center))?, &target_path)?;
    let loaded = LoadedScene::from_text(DEMO_SCENE.to_string(), Some(&scene_path))?;
    let frames = args.frames.unwrap_or(loaded.scene.frames);
    out!(
        "hair demo: {} keyhairs x {} vertices on a spherical head, {} frames at {} steps per frame",
        loaded.groom.strand_count(),
        loaded.groom.vertex_count() / loaded.groom.strand_count().max(1),
        frames,
        loaded.scene.solver.substeps
    );
    let log_path = args.out.join("run.mcap");
    let bar = progress_bar(frames);
    let interrupts = Interrupts::install()?;
    let options = LogOptions {
        foxglove_every: args.foxglove_every,
        ..LogOptions::default()
    };
    let report = simulate_to_log(&loaded, frames, &log_path, &options, |f| {
        bar.set_position(f);
        match interrupts.received() {
            Some(_) => ControlFlow::Break(()),
            None => ControlFlow::Continue(()),
        }
    })?;
    bar.finish_and_clear();
    if report.interrupted || report.stopped_by.is_some() {
        let hint = format!(
            "hair simulate {} --resume {}",
            scene_path.display(),
            log_path.display()
        );
        return conclude(&report, &log_path, false, &interrupts, &hint);
    }
    print_report(&report, &log_path)?;

    let render_start = Instant::now();
    let mut log = FrameLogReader::open(&log_path)?;
    let last = log.summary().frames.saturating_sub(1);
    let rest_positions = log.read_frame(0)?.positions;
    let rest = log.topology().to_groom(rest_positions)?;
    let colliders = collider_meshes(&loaded.scene, None, &log_path);
    let motion = loaded.scene.head_motion();
    let options = PictureOptions {
        render: RenderOptions {
            width,
            height,
            shading: ShadingModel::Blend(0.5),
            shadows: ShadowMode::Deep,
            ..RenderOptions::default()
        },
        render_hairs: args.render_hairs,
        shell: ShellParams::default(),
    };
    let mut written: Vec<PathBuf> = vec![scene_path.clone(), target_path.clone(), log_path.clone()];
    let picks: Vec<u64> = {
        let mut p = vec![0, last / 2, last];
        p.dedup();
        p
    };
    let mut figure_pose_frame = None;
    for &f in &picks {
        let frame = log.read_frame(f)?;
        let keyhairs = log.topology().to_groom(frame.positions)?;
        let t = motion.at(frame.time_s);
        let head = merged_posed(
            &colliders,
            &t.rotation,
            [t.translation.x, t.translation.y, t.translation.z],
        );
        let pose = Pose {
            keyhairs: &keyhairs,
            rest: Some(&rest),
            head_rotation: Rotation3::from(t.rotation.cast::<f32>()),
            head: Some(&head),
        };
        let out = args.out.join(format!("frame_{f:04}.png"));
        render_pose(&pose, &options)?.image.write_png(&out)?;
        written.push(out);
        if f == last {
            let out = args.out.join("figure3.png");
            figure3(&pose, &options)?.write_png(&out)?;
            written.push(out);
            figure_pose_frame = Some(f);
        }
    }
    let render_s = render_start.elapsed().as_secs_f64();
    out!(
        "rendered {} frames and the figure-3 comparison (frame {}) in {:.1} s",
        picks.len(),
        figure_pose_frame.unwrap_or(last),
        render_s
    );
    out!("files written:");
    for w in &written {
        out!("  {}", w.display());
    }
    let log_s = display(&log_path);
    out!("total {:.1} s. Next, try:", wall.elapsed().as_secs_f64());
    out!("  hair inspect {log_s}");
    out!("  hair render {log_s} --frame 24 --shading volumetric --out frame24.png");
    out!("  hair replay {log_s} --frame {last} --export frame.obj");
    out!(
        "  hair simulate {} --out my-run.mcap   # the same scene, from its file",
        display(&scene_path)
    );
    out!("  hair diff {log_s} my-run.mcap");
    Ok(ExitCode::SUCCESS)
}

/// The art-direction target of the demo: every vertex pushed away from the
/// head centre by up to 3 cm, growing along the strand (a fuller shape).
fn fuller(rest: &Groom, center: &Vec3) -> Result<Groom> {
    let mut positions = Vec::with_capacity(rest.vertex_count());
    for s in rest.strands() {
        let n = s.len().max(2) - 1;
        for (i, p) in s.positions.iter().enumerate() {
            let out = (p - center).try_normalize(1e-9).unwrap_or_else(Vec3::y);
            positions.push(p + out * (0.03 * i as f32 / n as f32));
        }
    }
    Ok(rest.with_positions(positions)?)
}

fn display(p: &Path) -> String {
    p.display().to_string()
}
