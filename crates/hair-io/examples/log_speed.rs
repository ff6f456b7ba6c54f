//! Measures frame-log cost on the Sintel groom (182,400 vertices): write time
//! and size per frame for each compression and chunking, stream read, open
//! and random access. Run with
//! `cargo run -p hair-io --release --example log_speed [FRAMES [none|lz4|zstd FRAMES_PER_CHUNK]]`.

use std::time::Instant;

use hair_core::Vec3;
use hair_io::log::{FrameLogReader, FrameLogWriter, LogCompression, LogOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(40);
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let groom = hair_io::load_groom(data.join("sintel/SintelHairOriginal-sintel_hair.16points.tfx"))?;
    let n = groom.vertex_count();
    let dir = std::env::temp_dir();
    println!(
        "{n} vertices, {frames} frames, {:.2} MB of state per frame",
        (24 * n) as f64 / 1e6
    );
    println!(
        "| compression | frames/chunk | write ms/frame | MB/frame | stream ms/frame | open ms | open + read_frame(90 %) ms |"
    );
    println!("|---|---|---|---|---|---|---|");
    let only_compression = std::env::args().nth(2);
    let only_chunking: Option<u32> = std::env::args().nth(3).and_then(|s| s.parse().ok());
    for compression in [LogCompression::None, LogCompression::Lz4, LogCompression::Zstd] {
        if only_compression
            .as_ref()
            .is_some_and(|c| !format!("{compression:?}").eq_ignore_ascii_case(c))
        {
            continue;
        }
        for frames_per_chunk in [1, 8] {
            if only_chunking.is_some_and(|c| c != frames_per_chunk) {
                continue;
            }
            let path = dir.join(format!("hair-io-speed-{compression:?}-{frames_per_chunk}.mcap"));
            let options = LogOptions {
                compression,
                frames_per_chunk,
                ..Default::default()
            };
            let mut p = groom.positions().to_vec();
            let mut v = vec![Vec3::zeros(); n];
            let t = Instant::now();
            let mut w = FrameLogWriter::create(&path, &options, "dt = 0.04\n", &groom)?;
            for f in 0..frames {
                // A plausible motion: a small sway, velocities from it.
                for (i, (p, v)) in p.iter_mut().zip(&mut v).enumerate() {
                    // Hash noise: simulated state has noisy low mantissa bits.
                    let h = (i as u64 ^ f << 32).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
                    let dv = Vec3::new(h as f32 * 1e-12, -1e-4, (h % 977) as f32 * 1e-9);
                    *v += dv;
                    *p += *v * 0.04;
                }
                w.write_frame(f, f as f64 * 0.04, &p, &v)?;
            }
            w.finish()?;
            let write = t.elapsed().as_secs_f64() / frames as f64;
            let size = std::fs::metadata(&path)?.len() as f64 / frames as f64;
            let t = Instant::now();
            let mut r = FrameLogReader::open(&path)?;
            let open = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let mut count = 0;
            for f in r.frames() {
                f?;
                count += 1;
            }
            let stream = t.elapsed().as_secs_f64() / count as f64;
            // Open + seek to 90 % of the log: the best of 5 (page cache warm).
            let target = frames * 9 / 10;
            let mut seek = f64::INFINITY;
            let mut frame = None;
            for _ in 0..5 {
                let t = Instant::now();
                let mut r = FrameLogReader::open(&path)?;
                frame = Some(r.read_frame(target)?);
                seek = seek.min(t.elapsed().as_secs_f64());
            }
            let frame = frame.ok_or("no frame")?;
            assert_eq!(frame.frame, target);
            println!(
                "| {compression:?} | {frames_per_chunk} | {:.1} | {:.2} | {:.1} | {:.2} | {:.1} |",
                write * 1e3,
                size / 1e6,
                stream * 1e3,
                open * 1e3,
                seek * 1e3
            );
            std::fs::remove_file(&path)?;
        }
    }
    Ok(())
}
