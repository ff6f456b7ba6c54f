//! Thread pools of a chosen size, for the determinism tests (the same bits
//! on one thread and on two).

/// Runs `f` on a new rayon pool of `threads` threads and returns its result.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
        .install(f)
}
