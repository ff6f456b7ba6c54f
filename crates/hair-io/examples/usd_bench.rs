//! USD export and import costs, for the README's USD figures.
//!
//! `cargo run --release -p hair-io --example usd_bench -- RUN.mcap FIRST LAST OUT_DIR`
//!
//! Writes frames `FIRST..LAST` of a log (1) as one `.usda` file per frame
//! with the static writer, (2) as one time-sampled `.usdc` and (3) `.usda`
//! cache, then (4) writes a groom of 100,000 curves x 16 vertices as
//! `.usdc` and `.usda` and times their import. Prints seconds and bytes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use hair_core::{Groom, Vec3};
use hair_io::log::FrameLogReader;
use hair_io::usd::cache_from_log;
use hair_io::{UsdCache, UsdCacheOptions, UsdCurveBasis, UsdLayerFormat, UsdOptions, UsdReadOptions};

fn size(p: &Path) -> u64 {
    std::fs::metadata(p).map(|m| m.len()).unwrap_or(0)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let [log, first, last, dir] = a.as_slice() else {
        return Err("usage: usd_bench RUN.mcap FIRST LAST OUT_DIR".into());
    };
    let (first, last): (u64, u64) = (first.parse()?, last.parse()?);
    let dir = PathBuf::from(dir);
    std::fs::create_dir_all(&dir)?;
    let frames: Vec<u64> = (first..last).collect();
    let options = UsdCacheOptions {
        frames_per_second: 24.0,
        basis: UsdCurveBasis::Linear,
    };

    let mut r = FrameLogReader::open(log)?;
    let t = Instant::now();
    let mut bytes = 0;
    for &f in &frames {
        let groom = r.groom_at(f)?;
        let p = dir.join(format!("frame.{f:04}.usda"));
        let file = std::io::BufWriter::new(std::fs::File::create(&p)?);
        hair_io::write_usda(&groom, &UsdOptions::default(), file)?;
        bytes += size(&p);
    }
    println!(
        "per-frame .usda: {} files, {bytes} bytes, {:.2} s",
        frames.len(),
        t.elapsed().as_secs_f64()
    );

    for (ext, format) in [("usdc", UsdLayerFormat::Usdc), ("usda", UsdLayerFormat::Usda)] {
        let t = Instant::now();
        let mut r = FrameLogReader::open(log)?;
        let p = dir.join(format!("cache.{ext}"));
        cache_from_log(&mut r, &frames, options, 1e-4)?.write(&p)?;
        println!(
            "cache .{ext}: {} bytes, {:.2} s ({format:?})",
            size(&p),
            t.elapsed().as_secs_f64()
        );
    }

    let strands: Vec<Vec<Vec3>> = (0..100_000)
        .map(|s| {
            let (x, z) = ((s % 316) as f32 * 1e-3, (s / 316) as f32 * 1e-3);
            (0..16)
                .map(|i| Vec3::new(x, -(i as f32) * 0.01, z + i as f32 * 1e-4))
                .collect()
        })
        .collect();
    let groom = Groom::from_strands(&strands)?;
    for (ext, format) in [("usdc", UsdLayerFormat::Usdc), ("usda", UsdLayerFormat::Usda)] {
        let mut cache = UsdCache::new(groom.strand_offsets(), &vec![1e-4; 100_000], options);
        cache.add_frame(0.0, groom.positions(), None)?;
        let p = dir.join(format!("groom100k.{ext}"));
        cache.write(&p)?;
        let t = Instant::now();
        let data = hair_io::input::read_usd(&p)?;
        let back = hair_io::parse_usd_groom(&data, &p, &UsdReadOptions::default())?;
        let s = t.elapsed().as_secs_f64();
        assert_eq!(back.positions(), groom.positions());
        println!(
            "import 100k curves .{ext}: {} bytes, {s:.2} s ({format:?})",
            size(&p)
        );
    }
    Ok(())
}
