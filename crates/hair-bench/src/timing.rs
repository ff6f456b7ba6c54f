//! Timed runs: on a pool of a chosen size, best of repetitions, and the
//! process's CPU time (steadier than wall time on a shared machine).

use std::time::Instant;

use anyhow::{Context, Result};

/// Runs `f` on a fresh rayon pool of `threads` threads (at least one), so
/// that a row's thread count does not depend on the global pool.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .with_context(|| format!("cannot start {threads} threads"))?;
    Ok(pool.install(f))
}

/// Best (smallest) wall time of `reps` runs of `f` (at least one), seconds,
/// and the last result.
pub fn best_of<T>(reps: usize, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let mut best = f64::INFINITY;
    let mut last = None;
    for _ in 0..reps.max(1) {
        let t = Instant::now();
        let r = f()?;
        best = best.min(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    let last = last.context("no repetition ran")?;
    Ok((best, last))
}

/// User plus system CPU seconds of this process so far, all threads, from
/// `/proc/self/stat` (Linux, 100 ticks per second); `None` elsewhere. On a
/// shared, loaded machine this is the time a run actually got.
pub fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The fields after the parenthesised command name; utime and stime are
    // fields 14 and 15 of the whole line.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pools_have_the_asked_size_and_cpu_time_grows() {
        assert_eq!(with_threads(2, rayon::current_num_threads).unwrap(), 2);
        assert_eq!(with_threads(0, rayon::current_num_threads).unwrap(), 1);
        let (t, n) = best_of(3, || Ok(7)).unwrap();
        assert!(t >= 0.0 && n == 7);
        if let Some(a) = process_cpu_s() {
            let mut x = 0u64;
            let start = Instant::now();
            while start.elapsed().as_secs_f64() < 0.05 {
                x = x.wrapping_add(std::hint::black_box(1));
            }
            assert!(process_cpu_s().unwrap() >= a && x > 0);
        }
    }
}
