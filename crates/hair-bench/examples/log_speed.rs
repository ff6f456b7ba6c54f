//! Measures frame-log cost on the Sintel groom (182,400 vertices), in one
//! run:
//!
//! 1. write time, size per frame and stream read for none / lz4 / zstd and
//!    1 or 8 frames per chunk (`SHORT` frames each);
//! 2. the cost of checkpoints (56 bytes of f64 state per vertex) every 10
//!    frames and every frame;
//! 3. two `LONG`-frame logs (lz4, one frame per chunk) that differ
//!    by small deterministic perturbations: open + seek to frame 90 %,
//!    stream read of each, and `diff_logs` of the two.
//!
//! Logs go to the temp directory and are deleted afterwards. Run with
//! `cargo run -p hair-bench --release --example log_speed [LONG [SHORT]]`
//! (defaults 1000 and 40; a third argument `seek` skips the second log and the diff).

use std::path::Path;
use std::time::Instant;

use hair_bench::data::{SINTEL_GROOM, data_file};
use hair_core::{Groom, Vec3};
use hair_io::log::{FrameLogReader, FrameLogWriter, FrameRecord, LogCompression, LogOptions, diff_logs};

/// A plausible motion: a small sway, velocities from it, with hash noise in
/// the low mantissa bits (simulated state has them). `perturb` adds a tiny
/// deterministic offset to one vertex in 37 (the second log of a diff).
fn step(p: &mut [Vec3], v: &mut [Vec3], f: u64, perturb: bool) {
    for (i, (p, v)) in p.iter_mut().zip(v.iter_mut()).enumerate() {
        let h = (i as u64 ^ f << 32).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
        let dv = Vec3::new(h as f32 * 1e-12, -1e-4, (h % 977) as f32 * 1e-9);
        *v += dv;
        *p += *v * 0.04;
        if perturb && i % 37 == (f as usize % 37) {
            p.x += 1e-6;
        }
    }
}

/// Bytes like an f64 checkpoint of the state: 56 bytes per vertex.
fn checkpoint_bytes(p: &[Vec3], v: &[Vec3], out: &mut Vec<u8>) {
    out.clear();
    for x in p.iter().chain(v).flat_map(|p| p.iter()) {
        out.extend_from_slice(&(f64::from(*x) * (1.0 + 1e-9)).to_le_bytes());
    }
    for x in p {
        out.extend_from_slice(&(f64::from(x.y) * 1e-3).to_le_bytes());
    }
}

/// Writes `frames` frames; a checkpoint every `every` frames (0: none).
/// Returns seconds per frame.
fn write_log(
    path: &Path,
    groom: &Groom,
    options: &LogOptions,
    frames: u64,
    every: u64,
    perturb: bool,
) -> Res<f64> {
    let n = groom.vertex_count();
    let mut p = groom.positions().to_vec();
    let mut v = vec![Vec3::zeros(); n];
    let mut ckpt = Vec::new();
    let mut spent = 0.0;
    let t = Instant::now();
    let mut w = FrameLogWriter::create(path, options, "dt = 0.04\n", groom)?;
    spent += t.elapsed().as_secs_f64();
    for f in 0..frames {
        step(&mut p, &mut v, f, perturb);
        let due = every > 0 && (f % every == 0 || f + 1 == frames);
        if due {
            checkpoint_bytes(&p, &v, &mut ckpt); // not timed: the simulation's cost
        }
        let t = Instant::now();
        w.write_record(&FrameRecord {
            checkpoint: due.then_some(&ckpt[..]),
            ..FrameRecord::new(f, f as f64 * 0.04, &p, &v)
        })?;
        spent += t.elapsed().as_secs_f64();
    }
    let t = Instant::now();
    w.finish()?;
    spent += t.elapsed().as_secs_f64();
    Ok(spent / frames as f64)
}

/// Seconds to open `path` and stream every frame.
fn stream(path: &Path) -> Res<(f64, u64)> {
    let t = Instant::now();
    let mut r = FrameLogReader::open(path)?;
    let mut count = 0;
    for f in r.frames() {
        f?;
        count += 1;
    }
    Ok((t.elapsed().as_secs_f64(), count))
}

/// Open + read_frame(target): the first time and the best of 5.
fn seek(path: &Path, target: u64) -> Res<(f64, f64)> {
    let mut first = None;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let mut r = FrameLogReader::open(path)?;
        let frame = r.read_frame(target)?;
        let s = t.elapsed().as_secs_f64();
        assert_eq!(frame.frame, target);
        first.get_or_insert(s);
        best = best.min(s);
    }
    Ok((first.unwrap_or(best), best))
}

/// What the examples' measurements return.
type Res<T> = Result<T, Box<dyn std::error::Error>>;

fn main() -> Res<()> {
    let arg = |k: usize| std::env::args().nth(k);
    let long: u64 = arg(1).and_then(|s| s.parse().ok()).unwrap_or(1000);
    let short: u64 = arg(2).and_then(|s| s.parse().ok()).unwrap_or(40);
    let seek_only = arg(3).is_some_and(|a| a == "seek");
    let path = data_file(SINTEL_GROOM).ok_or("the shared Sintel groom was not found")?;
    let groom = hair_io::load_groom(path)?;
    let n = groom.vertex_count();
    println!(
        "{n} vertices, {:.2} MB of f32 state per frame; load average {}",
        (24 * n) as f64 / 1e6,
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    compression(&groom, short)?;
    checkpoints(&groom, short)?;
    long_logs(&groom, long, seek_only)
}

/// Part 1: write time, size per frame and stream read per compression and chunking.
fn compression(groom: &Groom, short: u64) -> Res<()> {
    println!("\n1. compression ({short} frames, no checkpoints)\n");
    println!("| compression | frames/chunk | write ms/frame | MB/frame | stream ms/frame |");
    println!("|---|---|---|---|---|");
    for compression in [LogCompression::None, LogCompression::Lz4, LogCompression::Zstd] {
        for frames_per_chunk in [1, 8] {
            let path =
                std::env::temp_dir().join(format!("hair-io-speed-{compression:?}-{frames_per_chunk}.mcap"));
            let options = LogOptions {
                compression,
                frames_per_chunk,
                ..Default::default()
            };
            let write = write_log(&path, groom, &options, short, 0, false)?;
            let size = std::fs::metadata(&path)?.len() as f64 / short as f64;
            let (read, count) = stream(&path)?;
            println!(
                "| {compression:?} | {frames_per_chunk} | {:.1} | {:.2} | {:.1} |",
                write * 1e3,
                size / 1e6,
                read * 1e3 / count as f64
            );
            std::fs::remove_file(&path)?;
        }
    }
    Ok(())
}

fn lz4() -> LogOptions {
    LogOptions {
        compression: LogCompression::Lz4,
        ..LogOptions::default()
    }
}

/// Part 2: the cost of checkpoints every 10 frames and every frame.
fn checkpoints(groom: &Groom, short: u64) -> Res<()> {
    println!("\n2. checkpoints (lz4, 1 frame per chunk, {short} frames)\n");
    println!("| checkpoint every | write ms/frame | MB/frame |");
    println!("|---|---|---|");
    for every in [0, 10, 1] {
        let path = std::env::temp_dir().join(format!("hair-io-speed-ckpt-{every}.mcap"));
        let write = write_log(&path, groom, &lz4(), short, every, false)?;
        let size = std::fs::metadata(&path)?.len() as f64 / short as f64;
        let every = if every == 0 {
            "never".to_string()
        } else {
            every.to_string()
        };
        println!("| {every} | {:.1} | {:.2} |", write * 1e3, size / 1e6);
        std::fs::remove_file(&path)?;
    }
    Ok(())
}

/// Part 3: two long logs: seek, open, stream read and `diff_logs` (the second
/// log and the diff are left out when `seek_only`).
fn long_logs(groom: &Groom, long: u64, seek_only: bool) -> Res<()> {
    println!("\n3. two {long}-frame logs (lz4, 1 frame per chunk, checkpoints every 10)\n");
    let dir = std::env::temp_dir();
    let (a, b) = (dir.join("hair-io-speed-a.mcap"), dir.join("hair-io-speed-b.mcap"));
    let write_a = write_log(&a, groom, &lz4(), long, 10, false)?;
    let write_b = if seek_only {
        0.0
    } else {
        write_log(&b, groom, &lz4(), long, 10, true)?
    };
    let bytes = std::fs::metadata(&a)?.len() + std::fs::metadata(&b).map_or(0, |m| m.len());
    println!(
        "wrote {:.2} GB in all, {:.1} / {:.1} ms per frame",
        bytes as f64 / 1e9,
        write_a * 1e3,
        write_b * 1e3
    );
    seeks(&a, long)?;
    if seek_only {
        std::fs::remove_file(&a)?;
        return Ok(());
    }
    let (read_a, _) = stream(&a)?;
    let (read_b, _) = stream(&b)?;
    let t = Instant::now();
    let d = diff_logs(&a, &b, hair_io::log::Tolerance::both(0.0))?;
    let diff = t.elapsed().as_secs_f64();
    assert_eq!(d.per_frame.len() as u64, long);
    assert!(!d.identical && d.max > 0.0);
    println!(
        "stream read A {:.2} s + B {:.2} s = {:.2} s; diff A B {:.2} s ({:.2}x the reads; max deviation {:.2e})",
        read_a,
        read_b,
        read_a + read_b,
        diff,
        diff / (read_a + read_b),
        d.max
    );
    std::fs::remove_file(&a)?;
    std::fs::remove_file(&b)?;
    Ok(())
}

/// Open + seek to the checkpoint frame at 90 % and to the frame after it,
/// and open alone, on the `long`-frame log at `a`.
fn seeks(a: &Path, long: u64) -> Res<()> {
    let target = long * 9 / 10;
    let (first, best) = seek(a, target)?;
    println!(
        "open + read_frame({target}) (a checkpoint frame): {:.2} ms the first time, best of 5 {:.2} ms",
        first * 1e3,
        best * 1e3
    );
    let (_, best_next) = seek(a, target + 1)?;
    let mut open = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let r = FrameLogReader::open(a)?;
        open = open.min(t.elapsed().as_secs_f64());
        assert_eq!(r.frame_count(), long);
    }
    println!(
        "open alone: best of 5 {:.2} ms; open + read_frame({}) (no checkpoint): best of 5 {:.2} ms",
        open * 1e3,
        target + 1,
        best_next * 1e3
    );
    Ok(())
}
