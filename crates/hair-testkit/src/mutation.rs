//! Deterministic damage for the robustness tests of every reader (groom and
//! mesh files, frame logs, scene TOML): a seedable generator and one
//! mutation at a time. Each result must parse to a typed error or a correct
//! value, never a panic.

/// SplitMix64: a tiny, seedable, portable generator (the same stream on
/// every platform, so a failing mutation is reproduced by its seed).
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (`0` when `n` is 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n.max(1) as u64) as usize
    }

    /// One of `items` (non-empty).
    fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.below(items.len())]
    }
}

/// How many mutations per input: the environment variable `var` (the long
/// mode, e.g. `HAIR_MUTATIONS=500000`) or `default`.
pub fn mutation_count(var: &str, default: usize) -> usize {
    std::env::var(var)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// Characters that break numbers, lines and TOML structure.
const TEXT_BYTES: &[u8] = b"\"'[]{}=.,#\n -+0e9_x/n\\\t\x00\xff";

/// Values that stress numeric fields of text formats.
const EXTREMES: &[&str] = &[
    "0",
    "-0",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "18446744073709551616",
    "-1",
    "4294967295",
    "0.0",
    "[]",
    "\"\"",
    "true",
    "{}",
];

/// Writes `v` as a little-endian `u32` at byte `at` (a header field of a
/// hand-made binary file).
pub fn put_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

/// One mutation of `base`: bit flips, a byte overwritten with a character
/// that breaks text, truncation, extension, splicing of a copied range,
/// deletion of a range, a duplicated line, or a number replaced by an
/// extreme. `binary_header` (`Some(len)` for binary formats) adds overwrites
/// of aligned 4- and 8-byte fields with absurd counts, aimed at the first
/// `len` bytes (the header and its length fields).
pub fn mutate(base: &[u8], rng: &mut Rng, binary_header: Option<usize>) -> Vec<u8> {
    let mut b = base.to_vec();
    let n = b.len().max(1);
    let ops = if binary_header.is_some() { 9 } else { 8 };
    match rng.below(ops) {
        0 => {
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(n);
                if let Some(x) = b.get_mut(i) {
                    *x ^= 1 << rng.below(8);
                }
            }
        }
        1 => {
            let i = rng.below(n);
            let c = rng.pick(TEXT_BYTES);
            if let Some(x) = b.get_mut(i) {
                *x = c;
            }
        }
        2 => b.truncate(rng.below(n)),
        3 => extend(&mut b, rng),
        4 => splice(&mut b, rng),
        5 => {
            let from = rng.below(n).min(b.len());
            let to = (from + 1 + rng.below(64)).min(b.len());
            b.drain(from..to);
        }
        6 => b = duplicate_line(base, rng),
        7 => extreme_number(&mut b, rng),
        _ => absurd_field(&mut b, rng, binary_header.unwrap_or(n)),
    }
    b
}

/// Extends with random bytes, or with a copy of the tail.
fn extend(b: &mut Vec<u8>, rng: &mut Rng) {
    if rng.below(2) == 0 {
        let extra = 1 + rng.below(64);
        b.extend((0..extra).map(|_| rng.next_u64() as u8));
    } else {
        let from = rng.below(b.len()).min(b.len());
        let tail = b[from..].to_vec();
        b.extend(tail);
    }
}

/// Copies a range over another place, or inserts it there.
fn splice(b: &mut Vec<u8>, rng: &mut Rng) {
    let n = b.len().max(1);
    let from = rng.below(n).min(b.len());
    let len = rng.below(256).min(b.len() - from);
    let chunk = b[from..from + len].to_vec();
    let to = rng.below(n).min(b.len());
    let end = if rng.below(2) == 0 {
        to
    } else {
        (to + len).min(b.len())
    };
    b.splice(to..end, chunk);
}

/// `base` with one of its lines repeated (repeated keys and tables), at its
/// place or elsewhere.
fn duplicate_line(base: &[u8], rng: &mut Rng) -> Vec<u8> {
    let lines: Vec<&[u8]> = base.split_inclusive(|&c| c == b'\n').collect();
    if lines.is_empty() {
        return base.to_vec();
    }
    let line = lines[rng.below(lines.len())];
    let at = rng.below(lines.len() + 1);
    let mut out: Vec<u8> = lines[..at].concat();
    out.extend_from_slice(line);
    out.extend(lines[at..].concat());
    out
}

/// Replaces a run of number characters by an extreme value.
fn extreme_number(b: &mut Vec<u8>, rng: &mut Rng) {
    let starts: Vec<usize> = (0..b.len())
        .filter(|&i| b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric()))
        .collect();
    if starts.is_empty() {
        return;
    }
    let s = rng.pick(&starts);
    let e = (s..b.len())
        .find(|&i| !(b[i].is_ascii_alphanumeric() || b"._-+".contains(&b[i])))
        .unwrap_or(b.len());
    let v = rng.pick(EXTREMES).as_bytes().to_vec();
    b.splice(s..e, v);
}

/// Writes an absurd u32 or u64 over an aligned field in the first `header_len` bytes.
fn absurd_field(b: &mut [u8], rng: &mut Rng, header_len: usize) {
    let i = rng.below(header_len.clamp(1, b.len().max(1))) & !3;
    let values = [
        0,
        1,
        2,
        0x7fff_ffff,
        u64::from(u32::MAX),
        1 << 31,
        0xfff0,
        1 << 40,
        u64::MAX,
        rng.next_u64(),
    ];
    let v = rng.pick(&values);
    let width = if rng.below(2) == 0 { 4 } else { 8 };
    for (k, byte) in v.to_le_bytes().iter().take(width).enumerate() {
        if let Some(x) = b.get_mut(i + k) {
            *x = *byte;
        }
    }
}
