//! `hair replay --export run.usdc|run.usda`: the frames of a log as one USD
//! stage with time-sampled curves (keyhairs, or interpolated render hairs),
//! optionally with the head mesh moving by its logged scene's keyframes.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use hair::pipeline::SOURCE_METADATA;
use hair_core::{Groom, Vec3};
use hair_io::log::FrameLogReader;
use hair_io::{UsdCache, UsdCacheOptions, UsdCurveBasis};
use hair_shade::{InterpolationParams, interpolate_render_hairs};
use hair_sim::Scene;

use super::render::collider_meshes;

/// What to export.
pub struct UsdExport<'a> {
    /// The stage to write (`.usdc`, `.usd` or `.usda`).
    pub out: &'a Path,
    /// Frames, in order.
    pub frames: &'a [u64],
    /// Render hairs per keyhair (`<= 1`: the keyhairs).
    pub render_hairs: usize,
    /// Add the scene's head meshes, moved per frame.
    pub with_head: bool,
    /// Curve width where the log has no thickness.
    pub default_width_m: f32,
}

/// Frames per second of a scene whose frames last `dt_s`: `1 / dt_s`,
/// rounded to an integer when within 1e-9 of one (24, not 23.999999999).
fn frames_per_second(dt_s: f64) -> f64 {
    let fps = 1.0 / dt_s;
    if (fps - fps.round()).abs() < 1e-9 * fps {
        fps.round()
    } else {
        fps
    }
}

/// The local-to-world matrix of a rigid transform as USD writes it: row
/// vectors, so the rotation's transpose above the translation.
fn usd_matrix(t: &hair_sim::RigidTransform) -> [f64; 16] {
    let r = t.rotation.to_rotation_matrix();
    let m = r.matrix();
    let p = t.translation;
    [
        m[(0, 0)],
        m[(1, 0)],
        m[(2, 0)],
        0.0,
        m[(0, 1)],
        m[(1, 1)],
        m[(2, 1)],
        0.0,
        m[(0, 2)],
        m[(1, 2)],
        m[(2, 2)],
        0.0,
        p.x,
        p.y,
        p.z,
        1.0,
    ]
}

/// Writes the cache; returns the number of curves and vertices per sample.
pub fn export(
    log: &mut FrameLogReader,
    log_path: &Path,
    scene: Option<&Scene>,
    e: &UsdExport<'_>,
) -> Result<(usize, usize)> {
    let dt_s = scene.map_or(1.0 / 24.0, |s| s.solver.dt_s);
    let fps = frames_per_second(dt_s);
    let options = UsdCacheOptions {
        frames_per_second: fps,
        basis: UsdCurveBasis::Linear,
    };
    let topology = log.topology().clone();
    let strands = topology.strand_offsets.len().saturating_sub(1);
    let widths = topology
        .thickness
        .clone()
        .unwrap_or_else(|| vec![e.default_width_m; strands]);
    let mut cache = if e.render_hairs > 1 {
        render_hair_cache(log, &topology, &widths, e, options, fps)?
    } else {
        hair_io::usd::cache_from_log(log, e.frames, options, e.default_width_m)?
    };
    let (curves, vertices) = cache.shape();
    if e.with_head {
        let Some(scene) = scene else {
            bail!(
                "--with-head: {} holds no scene to take the head from",
                log_path.display()
            );
        };
        let dir = log
            .summary()
            .metadata
            .get(SOURCE_METADATA)
            .and_then(|m| m.get("scene_dir"))
            .map(PathBuf::from);
        let meshes = collider_meshes(scene, dir.as_deref(), log_path);
        if meshes.is_empty() {
            bail!("--with-head: the scene's colliders give no mesh to export");
        }
        let mesh = super::render::merged_posed(&meshes, &nalgebra::UnitQuaternion::identity(), [0.0; 3]);
        let motion = scene.head_motion();
        let mut transforms = Vec::with_capacity(e.frames.len());
        for &f in e.frames {
            let time_s = log.read_frame(f)?.time_s;
            transforms.push((f as f64, usd_matrix(&motion.at(time_s))));
        }
        cache.set_head(mesh, transforms);
    }
    cache.write(e.out)?;
    Ok((curves, vertices))
}

/// Render hairs interpolated from each frame's keyhairs (as `hair render`
/// does), with velocities by central differences of their positions (one
/// sided at the ends): the log holds keyhair velocities only.
fn render_hair_cache(
    log: &mut FrameLogReader,
    topology: &hair_io::log::Topology,
    widths: &[f32],
    e: &UsdExport<'_>,
    options: UsdCacheOptions,
    fps: f64,
) -> Result<UsdCache> {
    let params = InterpolationParams {
        per_keyhair: e.render_hairs,
        ..InterpolationParams::default()
    };
    let mut shape: Option<Groom> = None;
    let mut positions: Vec<Vec<Vec3>> = Vec::with_capacity(e.frames.len());
    for &f in e.frames {
        let keys = topology.to_groom(log.read_frame(f)?.positions)?;
        let hairs = interpolate_render_hairs(&keys, None, &params)?;
        if let Some(s) = &shape
            && s.strand_offsets() != hairs.groom.strand_offsets()
        {
            bail!("frame {f}: the render hairs changed topology");
        }
        positions.push(hairs.groom.positions().to_vec());
        if shape.is_none() {
            let mut w = Vec::with_capacity(hairs.groom.strand_count());
            w.extend(hairs.parent.iter().map(|&k| widths[k as usize]));
            shape = Some(Groom::new(
                hairs.groom.positions().to_vec(),
                hairs.groom.strand_offsets().to_vec(),
                hairs.groom.pinned().to_vec(),
                Some(w),
            )?);
        }
    }
    let Some(shape) = shape else {
        bail!("no frame to export");
    };
    let mut cache = UsdCache::new(shape.strand_offsets(), shape.thickness().unwrap_or(&[]), options);
    let n = positions.len();
    for (i, &f) in e.frames.iter().enumerate() {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let span = (e.frames[b] as f64 - e.frames[a] as f64) / fps;
        let v: Vec<Vec3> = if span > 0.0 {
            positions[b]
                .iter()
                .zip(&positions[a])
                .map(|(p, q)| (p - q) / span as f32)
                .collect()
        } else {
            vec![Vec3::zeros(); positions[i].len()]
        };
        cache
            .add_frame(f as f64, &positions[i], Some(&v))
            .map_err(anyhow::Error::msg)?;
    }
    Ok(cache)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_24_fps_scene_gives_24_time_codes_per_second() {
        assert_eq!(frames_per_second(0.041666666666666664), 24.0);
        assert_eq!(frames_per_second(1.0 / 30.0), 30.0);
        assert!((frames_per_second(0.03) - 33.333333333333336).abs() < 1e-9);
    }
}
