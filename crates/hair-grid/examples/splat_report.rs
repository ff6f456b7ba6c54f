//! Prints the splat throughput and memory table (markdown) for the Sintel
//! groom if `../shared/data` is present, else for a synthetic groom of the
//! same size: `cargo run -p hair-grid --release --example splat_report [REPS]`.

#[path = "../benches/support/tfx4.rs"]
mod tfx4;

fn main() {
    let reps = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(15);
    let (name, points) = match tfx4::sintel_path().and_then(|p| tfx4::read_positions(&p)) {
        Some(p) => ("Sintel (real data)", p),
        None => (
            "synthetic Sintel-sized shell",
            hair_grid::bench::shell_cloud(11_400, 16, 1),
        ),
    };
    println!("{name}\n");
    match hair_grid::bench::run_splat_bench(&points, 0.002, reps) {
        Ok(report) => println!("{}", report.to_markdown()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
