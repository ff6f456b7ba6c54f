//! Times each reader on the real data (a rough figure):
//! `cargo run -p hair-bench --release --example parse_speed`.
fn main() {
    let Some(d) = hair_bench::data::find_data_dir() else {
        println!("skipped: no real data");
        return;
    };
    for f in [
        "sintel/sintel.obj",
        "sintel/sintel-collider.obj",
        "tressfx4_ratboy/Ratboy_body.tfxmesh",
        "sintel/SintelHairOriginal-sintel_hair.16points.tfx",
        "derived/ratboy_mohawk_noseg.hair",
    ] {
        let bytes = std::fs::read(d.join(f)).unwrap();
        let t = std::time::Instant::now();
        let reps = 20;
        for _ in 0..reps {
            if f.ends_with(".tfx") || f.ends_with(".hair") {
                hair_io::parse_groom(&bytes, f.as_ref()).unwrap();
            } else {
                hair_io::parse_mesh(&bytes, f.as_ref()).unwrap();
            }
        }
        let s = t.elapsed().as_secs_f64() / reps as f64;
        println!("{f}: {:.2} ms, {:.0} MB/s", s * 1e3, bytes.len() as f64 / s / 1e6);
    }
}
