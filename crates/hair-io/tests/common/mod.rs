//! Shared helpers for the integration tests: where the real data lives, and
//! a small deterministic generator for mutations.

#![allow(
    dead_code,
    reason = "each test binary uses its own part of the shared helpers"
)]

use std::path::PathBuf;

/// `../shared/data` relative to the workspace root, or `None` (after printing
/// "skipped: no real data") when it is absent.
pub fn data_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipped: no real data");
        None
    }
}

/// SplitMix64: a tiny, seedable, portable generator (no dependency needed).
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
}

/// One deterministic mutation of `base`: bit flips, byte overwrites with
/// boundary values, truncation, extension, splicing of a copied range, or an
/// absurd u32 written over a header field. `header_len` biases field
/// overwrites towards the header.
pub fn mutate(base: &[u8], rng: &mut Rng, header_len: usize) -> Vec<u8> {
    let mut b = base.to_vec();
    let n = b.len().max(1);
    match rng.below(7) {
        0 => {
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(n);
                if let Some(x) = b.get_mut(i) {
                    *x ^= 1 << rng.below(8);
                }
            }
        }
        1 => {
            let i = rng.below(header_len.clamp(1, n));
            let v = [
                0u32,
                1,
                2,
                0x7fff_ffff,
                0xffff_ffff,
                0x8000_0000,
                0xfff0,
                rng.next_u64() as u32,
            ][rng.below(8)];
            let i = i & !3;
            for (k, byte) in v.to_le_bytes().iter().enumerate() {
                if let Some(x) = b.get_mut(i + k) {
                    *x = *byte;
                }
            }
        }
        2 => b.truncate(rng.below(n)),
        3 => {
            let extra = 1 + rng.below(64);
            for _ in 0..extra {
                b.push(rng.next_u64() as u8);
            }
        }
        4 => {
            // Splice: copy a range over another place (or insert it).
            let from = rng.below(n);
            let len = rng.below(256).min(b.len().saturating_sub(from));
            let chunk: Vec<u8> = b[from.min(b.len())..from.min(b.len()) + len].to_vec();
            let to = rng.below(n).min(b.len());
            if rng.below(2) == 0 {
                b.splice(to..to, chunk);
            } else {
                let end = (to + len).min(b.len());
                b.splice(to..end, chunk);
            }
        }
        5 => {
            // Text-friendly: overwrite a byte with a character that breaks numbers or lines.
            let i = rng.below(n);
            let c = [b'-', b'\n', b' ', b'0', b'9', b'e', b'/', b'#', 0xff, b'n'][rng.below(10)];
            if let Some(x) = b.get_mut(i) {
                *x = c;
            }
        }
        _ => {
            // Delete a range.
            let from = rng.below(n).min(b.len());
            let to = (from + 1 + rng.below(64)).min(b.len());
            b.drain(from..to);
        }
    }
    b
}

/// How many mutations per input: `HAIR_IO_MUTATIONS` overrides the default
/// (the "long mode": e.g. `HAIR_IO_MUTATIONS=200000`).
pub fn mutation_count(default: usize) -> usize {
    std::env::var("HAIR_IO_MUTATIONS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}
