//! Prints the splat throughput and memory table (markdown) for the Sintel
//! groom if `../shared/data` is present, else for a synthetic groom of the
//! same size: `cargo run -p hair-bench --release --example splat_report [REPS]`.

use hair_bench::data::sintel_positions;
use hair_bench::splat::{run_splat_bench, shell_cloud};

fn main() {
    let reps = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(15);
    let (name, points) = match sintel_positions() {
        Some(p) => ("Sintel (real data)", p),
        None => ("synthetic Sintel-sized shell", shell_cloud(11_400, 16, 1)),
    };
    println!("{name}\n");
    match run_splat_bench(&points, 0.002, reps) {
        Ok(report) => println!("{}", report.to_markdown()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
