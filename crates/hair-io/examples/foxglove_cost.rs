//! Measures what the Foxglove channels cost on the Sintel groom (11,400
//! strands, 182,400 vertices) with its collider mesh: write time per frame
//! with `foxglove_every` 1 against none (same frames, uncompressed, one
//! frame per chunk, no checkpoints), bytes per `foxglove.SceneUpdate` and
//! per frame, and primitives per frame. Logs go to the temp directory and
//! are deleted afterwards.
//! `cargo run -p hair-io --release --example foxglove_cost [FRAMES [REPEATS]]`
//! (defaults 24 and 3; the fastest repeat counts).

use std::path::Path;
use std::time::Instant;

use foxglove::messages::SceneUpdate;
use hair_core::{Groom, Vec3};
use hair_io::log::{
    COLLIDER_TOPIC, FrameLogWriter, FrameRecord, HeadPose, LogOptions, SCENE_TOPIC, STATE_TOPIC,
};
use prost::Message;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// A small sway with hash noise in the low bits, as simulated state has.
fn step(p: &mut [Vec3], f: u64) {
    for (i, p) in p.iter_mut().enumerate() {
        let h = (i as u64 ^ f << 32).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
        *p += Vec3::new(h as f32 * 1e-12, -1e-4, (h % 977) as f32 * 1e-9);
    }
}

/// Seconds spent in the writer for `frames` frames.
fn write(path: &Path, groom: &Groom, options: &LogOptions, frames: u64) -> Res<f64> {
    let mut p = groom.positions().to_vec();
    let v = vec![Vec3::new(0.0, -0.1, 0.0); p.len()];
    let mut busy = 0.0;
    let t = Instant::now();
    let mut w = FrameLogWriter::create(path, options, "", groom)?;
    busy += t.elapsed().as_secs_f64();
    for f in 0..frames {
        step(&mut p, f);
        let half = 0.01 * f as f64;
        let head = HeadPose {
            translation: [0.0, 0.0, 0.0],
            rotation_xyzw: [0.0, half.sin(), 0.0, half.cos()],
        };
        let t = Instant::now();
        w.write_record(&FrameRecord {
            head: Some(head),
            ..FrameRecord::new(f, f as f64 / 24.0, &p, &v)
        })?;
        busy += t.elapsed().as_secs_f64();
    }
    let t = Instant::now();
    w.finish()?;
    Ok(busy + t.elapsed().as_secs_f64())
}

fn main() -> Res<()> {
    let mut args = std::env::args().skip(1);
    let frames: u64 = args.next().map_or(Ok(24), |a| a.parse())?;
    let repeats: usize = args.next().map_or(Ok(3), |a| a.parse())?;
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sintel");
    let groom = hair_io::load_groom(data.join("SintelHairOriginal-sintel_hair.16points.tfx"))?;
    let collider = hair_io::load_mesh(data.join("sintel-collider.obj"))?;
    println!(
        "groom: {} strands, {} vertices; collider: {} vertices, {} triangles; {frames} frames",
        groom.strand_count(),
        groom.vertex_count(),
        collider.vertices.len(),
        collider.triangles.len()
    );
    let path = std::env::temp_dir().join(format!("hair-foxglove-cost-{}.mcap", std::process::id()));
    let plain = LogOptions {
        checkpoint_every: 0,
        ..LogOptions::default()
    };
    let fox = LogOptions {
        foxglove_every: 1,
        foxglove_colliders: vec![collider],
        ..plain.clone()
    };
    let mut best = [f64::INFINITY; 2];
    let mut sizes = [0u64; 2];
    for _ in 0..repeats {
        for (i, options) in [&plain, &fox].into_iter().enumerate() {
            best[i] = best[i].min(write(&path, &groom, options, frames)?);
            sizes[i] = std::fs::metadata(&path)?.len();
        }
    }
    // The last log written is the Foxglove one: read its messages back.
    let bytes = std::fs::read(&path)?;
    std::fs::remove_file(&path).ok();
    let (mut scene_bytes, mut scenes, mut state_bytes, mut collider_bytes) = (0u64, 0u64, 0u64, 0u64);
    let mut primitives = 0;
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        let topic = m.channel.topic.as_str();
        if topic == SCENE_TOPIC {
            scene_bytes += m.data.len() as u64;
            scenes += 1;
            let u = SceneUpdate::decode(&m.data[..])?;
            primitives = u.entities.iter().map(|e| e.lines.len() + e.triangles.len()).sum();
        } else if topic == STATE_TOPIC {
            state_bytes += m.data.len() as u64;
        } else if topic == COLLIDER_TOPIC {
            collider_bytes += m.data.len() as u64;
        }
    }
    let per = |s: f64| 1e3 * s / frames as f64;
    println!(
        "write: {:.1} ms/frame without, {:.1} ms/frame with foxglove_every 1 ({:.2}x)",
        per(best[0]),
        per(best[1]),
        best[1] / best[0]
    );
    println!(
        "file: {:.2} MB without, {:.2} MB with ({:.2}x); per frame: state {:.2} MB, SceneUpdate {:.2} MB, {primitives} primitive(s) in 1 entity",
        sizes[0] as f64 / 1e6,
        sizes[1] as f64 / 1e6,
        sizes[1] as f64 / sizes[0] as f64,
        state_bytes as f64 / frames as f64 / 1e6,
        scene_bytes as f64 / scenes as f64 / 1e6,
    );
    println!("colliders, once: {:.2} MB", collider_bytes as f64 / 1e6);
    Ok(())
}
