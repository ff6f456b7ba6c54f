//! Writes a small frame log (the emit001 groom, 24 frames of a sway, with
//! stats, stages and the Foxglove strands) for inspection with other MCAP tools:
//! `cargo run -p hair-io --release --example write_sample_log OUT.mcap [none|lz4|zstd]`.

use std::collections::BTreeMap;

use hair_core::Vec3;
use hair_io::log::{FrameLogWriter, LogCompression, LogOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "sample.mcap".into());
    let compression = match std::env::args().nth(2).as_deref() {
        Some("none") => LogCompression::None,
        Some("zstd") => LogCompression::Zstd,
        _ => LogCompression::Lz4,
    };
    let data = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let groom = hair_io::load_groom(data.join("sintel/sintel_lite_emit001_hair.tfx"))?;
    let options = LogOptions {
        compression,
        frames_per_chunk: 2,
        foxglove_every: 1,
        ..Default::default()
    };
    let mut w = FrameLogWriter::create(&out, &options, "[solver]\ndt = 0.0416667\n", &groom)?;
    let stages: BTreeMap<String, String> = [("springs", "on"), ("smoothing", "off")]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    w.write_stages(&stages)?;
    let mut p = groom.positions().to_vec();
    let mut v = vec![Vec3::zeros(); p.len()];
    for f in 0..24u64 {
        for (p, v) in p.iter_mut().zip(&mut v) {
            *v = Vec3::new((f as f32 * 0.3).sin() * 0.1, 0.0, 0.0);
            *p += *v / 24.0;
        }
        w.write_frame_with_stats(f, f as f64 / 24.0, &p, &v, &[("kinetic_energy", f as f64)])?;
    }
    w.finish()?;
    println!("wrote {out}");
    Ok(())
}
