//! Where a splat's time goes: per-phase wall times ([`Splatter::last_phases`])
//! of density and density+momentum splats on both backends, 1 and 2
//! threads, on the Sintel groom at 2 mm (or a synthetic groom of the same
//! size), with the serial fraction on 1 thread and the Amdahl bound it puts
//! on the 2-thread speed-up. Also prints a digest of every grid's bits, equal
//! on 1 and 2 threads, to compare results across code versions.
//!
//! `cargo run -p hair-bench --release --example splat_profile [REPS]`

use std::time::Instant;

use hair_bench::data::sintel_positions;
use hair_bench::splat::shell_cloud;
use hair_core::Vec3;
use hair_grid::*;

/// Phase kinds as printed: on the pool, on one thread, on one thread beside
/// a parallel phase (whose wall time includes it, so it is not summed).
const PARALLEL: &str = "yes";
const SERIAL: &str = "no";
const BESIDE: &str = "no, beside the previous phase";

fn kind(p: &SplatPhase) -> &'static str {
    match (p.overlapped, p.parallel) {
        (true, _) => BESIDE,
        (false, true) => PARALLEL,
        (false, false) => SERIAL,
    }
}

/// FNV-1a over the active blocks (coordinates and value bits) in canonical order.
fn digest<G: Grid>(grids: &[G], h: &mut u64) {
    let mut eat = |x: u32| {
        for b in x.to_le_bytes() {
            *h = (*h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3);
        }
    };
    for g in grids {
        for b in g.active_blocks() {
            b.iter().for_each(|&c| eat(c as u32));
            g.block(b).into_iter().flatten().for_each(|v| eat(v.to_bits()));
        }
    }
}

/// Per-phase minima over the repetitions (ms) in phase order, the fastest total, and the digest.
struct Profile {
    phases: Vec<(&'static str, &'static str, f64)>,
    total_ms: f64,
    digest: u64,
}

/// The fastest repetition: on a machine shared with other jobs, the run
/// least disturbed by preemption (under load, medians inflate several-fold
/// and minima much less).
fn fastest(v: Vec<f64>) -> f64 {
    v.into_iter().fold(f64::INFINITY, f64::min)
}

fn profile<G: Grid>(
    make: &dyn Fn() -> G,
    channels: usize,
    points: &[Vec3],
    velocities: &[Vec3],
    reps: usize,
) -> Result<Profile, GridError> {
    let mut splatter = Splatter::new();
    let mut density = make();
    let mut momentum = (channels == 4).then(|| [make(), make(), make()]);
    let mut per_phase: Vec<(&'static str, &'static str, Vec<f64>)> = Vec::new();
    let mut totals = Vec::new();
    for rep in 0..=reps {
        let t = Instant::now();
        density.clear();
        momentum.iter_mut().flatten().for_each(Grid::clear);
        let clear_ms = t.elapsed().as_secs_f64() * 1e3;
        match &mut momentum {
            None => splatter.density(&mut density, points)?,
            Some(m) => splatter.momentum(&mut density, m, points, velocities)?,
        }
        let total = t.elapsed().as_secs_f64() * 1e3;
        if rep == 0 {
            continue;
        }
        totals.push(total);
        let mut phases = vec![("clear", SERIAL, clear_ms)];
        phases.extend(
            splatter
                .last_phases()
                .iter()
                .map(|p| (p.name, kind(p), p.seconds * 1e3)),
        );
        // Repeated names (one activate/gather per channel) are summed.
        let mut merged: Vec<(&'static str, &'static str, f64)> = Vec::new();
        for (n, par, ms) in phases {
            match merged.iter_mut().find(|m| m.0 == n) {
                Some(m) => m.2 += ms,
                None => merged.push((n, par, ms)),
            }
        }
        for (n, par, ms) in merged {
            match per_phase.iter_mut().find(|m| m.0 == n) {
                Some(m) => m.2.push(ms),
                None => per_phase.push((n, par, vec![ms])),
            }
        }
    }
    let mut d = 0xCBF2_9CE4_8422_2325u64;
    digest(std::slice::from_ref(&density), &mut d);
    digest(momentum.as_ref().map_or(&[][..], |m| &m[..]), &mut d);
    Ok(Profile {
        phases: per_phase
            .into_iter()
            .map(|(n, p, v)| (n, p, fastest(v)))
            .collect(),
        total_ms: fastest(totals),
        digest: d,
    })
}

fn main() -> Result<(), GridError> {
    let reps = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(15);
    let (name, points) = match sintel_positions() {
        Some(p) => ("Sintel (real data)", p),
        None => ("synthetic Sintel-sized shell", shell_cloud(11_400, 16, 1)),
    };
    let velocities: Vec<Vec3> = points
        .iter()
        .map(|p| Vec3::new(p.y.sin(), p.z.cos(), 0.5 * p.x))
        .collect();
    let geometry = GridGeometry::new(Vec3::zeros(), 0.002)?;
    let proto = DenseGrid::covering(geometry, &points, 1)?;
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&t| rayon::ThreadPoolBuilder::new().num_threads(t).build())
        .collect::<Result<_, _>>()
        .map_err(|_| GridError::BadVertex([0; 3]))?;
    println!(
        "{name}, {} points, 2 mm cells, fastest of {reps} per phase\n",
        points.len()
    );
    let dense = || proto.empty_like();
    let sparse = || SparseGrid::new(geometry);
    for channels in [1, 4] {
        for backend in ["dense", "sparse"] {
            let run = |pool: &rayon::ThreadPool| {
                pool.install(|| match backend {
                    "dense" => profile(&dense, channels, &points, &velocities, reps),
                    _ => profile(&sparse, channels, &points, &velocities, reps),
                })
            };
            let one = run(&pools[0])?;
            let two = run(&pools[1])?;
            println!(
                "{backend}, {channels} channel(s)\n\n| phase | parallel | 1 T ms | 2 T ms |\n|---|---|---|---|"
            );
            for (i, (n, k, ms)) in one.phases.iter().enumerate() {
                let ms2 = two.phases.get(i).map_or(f64::NAN, |p| p.2);
                println!("| {n} | {k} | {ms:.3} | {ms2:.3} |");
            }
            let of = |kind: &str| {
                one.phases
                    .iter()
                    .filter(|p| p.1 == kind)
                    .map(|p| p.2)
                    .sum::<f64>()
            };
            let (serial, beside) = (of(SERIAL), of(BESIDE));
            let counted = |p: &&(&str, &str, f64)| p.1 != BESIDE;
            let sum1: f64 = one.phases.iter().filter(counted).map(|p| p.2).sum();
            let sum2: f64 = two.phases.iter().filter(counted).map(|p| p.2).sum();
            println!("| sum of phases | | {sum1:.3} | {sum2:.3} |");
            let s = serial / sum1;
            println!(
                "| fastest splat | | {:.3} | {:.3} |\n\nserial on 1 T: {serial:.3} ms = {:.1}% of the phase sum (Amdahl bound on 2 T: {:.2}x), plus {beside:.3} ms serial beside parallel work ({:.2}x if it were not hidden); 2 T / 1 T: {:.2}x (phase sums), {:.2}x (fastest splats); digest {:016x} {}\n",
                one.total_ms,
                two.total_ms,
                100.0 * s,
                1.0 / (s + (1.0 - s) / 2.0),
                {
                    let s = (serial + beside) / sum1;
                    1.0 / (s + (1.0 - s) / 2.0)
                },
                sum1 / sum2,
                one.total_ms / two.total_ms,
                one.digest,
                if one.digest == two.digest {
                    "(1 T = 2 T)"
                } else {
                    "(1 T != 2 T!)"
                }
            );
        }
    }
    Ok(())
}
