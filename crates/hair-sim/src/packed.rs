//! Lane-packed block banded Cholesky: `N` strands of the same length
//! assembled, factorised and solved together, one strand per SIMD lane.
//!
//! The factorisation of one strand is a chain of dependent square roots and
//! divisions (each 3x3 diagonal block's Cholesky factor and inverse feed the
//! next block row), so one strand at a time leaves the floating-point units
//! waiting on latency. Packing `N` strands lane by lane runs `N` independent
//! chains in the same instructions (`sqrtpd`, `divpd`, ...).
//!
//! Every lane performs exactly the operations of [`BlockBand::factorize`] and
//! [`BlockBand::solve_in_place`] on its own strand, in the same order (no
//! fused multiply-add, no reassociation): the results are bit-identical to
//! the one-strand path, which the tests check.
//!
//! [`BlockBand::factorize`]: crate::system::BlockBand::factorize
//! [`BlockBand::solve_in_place`]: crate::system::BlockBand::solve_in_place

#![allow(
    clippy::needless_range_loop,
    reason = "3x3 block kernels index rows and columns of several blocks together"
)]

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::system::{BLOCKS, StrandSystem};
use crate::transform::V3;

/// `N` lanes of `f64`, one per strand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lanes<const N: usize>(pub [f64; N]);

impl<const N: usize> Lanes<N> {
    /// Every lane `x`.
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        Self([x; N])
    }

    /// `f` on every lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l])))
    }

    /// `f` lane by lane on two lane vectors.
    #[inline(always)]
    pub fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    /// Square root of every lane.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }

    /// `1 / x` on every lane.
    #[inline(always)]
    pub fn recip(self) -> Self {
        self.map(|x| 1.0 / x)
    }
}

impl<const N: usize> Div for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.zip(o, |a, b| a / b)
    }
}

impl<const N: usize> Add for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
}

impl<const N: usize> Sub for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
}

impl<const N: usize> Mul for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }
}

impl<const N: usize> Neg for Lanes<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

/// A 3x3 block of lanes, row-major: `b[r][c]`.
pub type Block<const N: usize> = [[Lanes<N>; 3]; 3];

/// A 3-vector of lanes.
pub type Vec3Lanes<const N: usize> = [Lanes<N>; 3];

/// `x y` for 3-vectors `x`, `y` of lanes as nalgebra sums it: `(x0 y0 + x1 y1) + x2 y2`.
#[inline(always)]
fn dot3<const N: usize>(a: [Lanes<N>; 3], b: [Lanes<N>; 3]) -> Lanes<N> {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn row<const N: usize>(b: &Block<N>, r: usize) -> [Lanes<N>; 3] {
    b[r]
}

#[inline(always)]
fn col<const N: usize>(b: &Block<N>, c: usize) -> [Lanes<N>; 3] {
    [b[0][c], b[1][c], b[2][c]]
}

/// The block band of `N` strands of `n` vertices each, lane `l` holding strand
/// `l`: `blocks[i][o]` is block `(i + o, i)` (as in
/// [`BlockBand`](crate::system::BlockBand)); after [`PackedBand::factorize`]
/// the block Cholesky factor in the same layout.
#[derive(Debug, Clone)]
pub struct PackedBand<const N: usize> {
    n: usize,
    blocks: Vec<[Block<N>; BLOCKS]>,
    inv_diag: Vec<Block<N>>,
    rhs: Vec<Vec3Lanes<N>>,
}

impl<const N: usize> Default for PackedBand<N> {
    fn default() -> Self {
        Self {
            n: 0,
            blocks: Vec::new(),
            inv_diag: Vec::new(),
            rhs: Vec::new(),
        }
    }
}

const ZERO_BLOCK: [[f64; 3]; 3] = [[0.0; 3]; 3];
const IDENTITY_BLOCK: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

impl<const N: usize> PackedBand<N> {
    /// Vertices per strand (block rows).
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no block row.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    fn reset(&mut self, n: usize) {
        self.n = n;
        if self.blocks.len() < n {
            let z = [[Lanes::splat(0.0); 3]; 3];
            self.blocks.resize(n, [z; BLOCKS]);
            self.inv_diag.resize(n, z);
            self.rhs.resize(n, [Lanes::splat(0.0); 3]);
        }
    }

    /// Packs the matrices `A = M + h C + h² K` of `N` strands of the same
    /// length, with the kinematic rows and columns eliminated, exactly as
    /// [`assemble_blocks`](crate::system::assemble_blocks) builds them
    /// (its right-hand side comes from
    /// [`assemble_rhs`](crate::system::assemble_rhs)). `strands[l]` is lane
    /// `l`'s system, vertex masses and kinematic flags.
    pub fn assemble(&mut self, strands: [(&StrandSystem, &[f64], &[bool]); N]) {
        let n = strands[0].0.len();
        debug_assert!(strands.iter().all(|s| s.0.len() == n));
        self.reset(n);
        for (l, (sys, mass, pinned)) in strands.into_iter().enumerate() {
            for i in 0..n {
                for o in 0..BLOCKS {
                    let j = i + o;
                    let src: [[f64; 3]; 3] = if j >= n || (o > 0 && (pinned[i] || pinned[j])) {
                        ZERO_BLOCK
                    } else if pinned[i] {
                        IDENTITY_BLOCK
                    } else {
                        let a = &sys.jacobian[i][o];
                        let mut b = [
                            [a[(0, 0)], a[(0, 1)], a[(0, 2)]],
                            [a[(1, 0)], a[(1, 1)], a[(1, 2)]],
                            [a[(2, 0)], a[(2, 1)], a[(2, 2)]],
                        ];
                        if o == 0 {
                            for (d, r) in b.iter_mut().enumerate() {
                                r[d] += mass[i];
                            }
                        }
                        b
                    };
                    let dst = &mut self.blocks[i][o];
                    for r in 0..3 {
                        for c in 0..3 {
                            dst[r][c].0[l] = src[r][c];
                        }
                    }
                }
            }
        }
    }

    /// In-place block Cholesky of every lane; `ok[l]` is false if lane `l`'s
    /// matrix is not positive definite (its factor is then garbage, the
    /// other lanes are unaffected).
    pub fn factorize(&mut self) -> [bool; N] {
        let n = self.n;
        let mut ok = [true; N];
        for j in 0..n {
            let mut s = self.blocks[j][0];
            for o in 1..BLOCKS.min(j + 1) {
                let l = self.blocks[j - o][o];
                for r in 0..3 {
                    for c in 0..=r {
                        s[r][c] = s[r][c] - dot3(row(&l, r), row(&l, c));
                    }
                }
            }
            // chol3, lane by lane the same checks.
            let l00 = s[0][0];
            let l00 = {
                for (k, x) in ok.iter_mut().zip(l00.0) {
                    *k &= x > 0.0;
                }
                l00.sqrt()
            };
            let l10 = s[1][0] / l00;
            let l20 = s[2][0] / l00;
            let d1 = s[1][1] - l10 * l10;
            for (k, x) in ok.iter_mut().zip(d1.0) {
                *k &= x > 0.0;
            }
            let l11 = d1.sqrt();
            let l21 = (s[2][1] - l20 * l10) / l11;
            let d2 = s[2][2] - l20 * l20 - l21 * l21;
            for (k, x) in ok.iter_mut().zip(d2.0) {
                *k &= x > 0.0 && x.is_finite();
            }
            let l22 = d2.sqrt();
            let z = Lanes::splat(0.0);
            // inv_lower3.
            let i00 = l00.recip();
            let i11 = l11.recip();
            let i22 = l22.recip();
            let i10 = -l10 * i00 * i11;
            let i21 = -l21 * i11 * i22;
            let i20 = -(l20 * i00 + l21 * i10) * i22;
            self.blocks[j][0] = [[l00, z, z], [l10, l11, z], [l20, l21, l22]];
            let inv = [[i00, z, z], [i10, i11, z], [i20, i21, i22]];
            self.inv_diag[j] = inv;
            for o in 1..BLOCKS.min(n - j) {
                let i = j + o;
                let mut t = self.blocks[j][o];
                for p in 1..BLOCKS - o {
                    if p > j {
                        break;
                    }
                    let k = j - p;
                    let x = self.blocks[k][i - k];
                    let y = self.blocks[k][j - k];
                    for r in 0..3 {
                        for c in 0..3 {
                            t[r][c] = t[r][c] - dot3(row(&x, r), row(&y, c));
                        }
                    }
                }
                // t · inv⁻ᵀ: column c of invᵀ is row c of inv.
                let mut out = t;
                for r in 0..3 {
                    for c in 0..3 {
                        out[r][c] = dot3(row(&t, r), row(&inv, c));
                    }
                }
                self.blocks[j][o] = out;
            }
        }
        ok
    }

    /// The packed right-hand side, lane `l` holding strand `l`'s.
    pub fn set_rhs(&mut self, l: usize, b: &[V3]) {
        for (dst, src) in self.rhs[..self.n].iter_mut().zip(b) {
            for a in 0..3 {
                dst[a].0[l] = src[a];
            }
        }
    }

    /// Lane `l` of the packed right-hand side (the solution after
    /// [`PackedBand::solve_in_place`]).
    pub fn get_rhs(&self, l: usize, out: &mut [V3]) {
        for (dst, src) in out.iter_mut().zip(&self.rhs[..self.n]) {
            *dst = V3::new(src[0].0[l], src[1].0[l], src[2].0[l]);
        }
    }

    /// Solves `L Lᵀ x = b` in place on the packed right-hand side, after
    /// [`PackedBand::factorize`].
    pub fn solve_in_place(&mut self) {
        let n = self.n;
        let b = &mut self.rhs;
        for i in 0..n {
            let mut s = b[i];
            for o in 1..BLOCKS.min(i + 1) {
                let l = &self.blocks[i - o][o];
                let x = b[i - o];
                for r in 0..3 {
                    s[r] = s[r] - dot3(row(l, r), x);
                }
            }
            let inv = &self.inv_diag[i];
            b[i] = [dot3(row(inv, 0), s), dot3(row(inv, 1), s), dot3(row(inv, 2), s)];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for o in 1..BLOCKS.min(n - i) {
                let l = &self.blocks[i][o];
                let x = b[i + o];
                for r in 0..3 {
                    s[r] = s[r] - dot3(col(l, r), x);
                }
            }
            let inv = &self.inv_diag[i];
            b[i] = [dot3(col(inv, 0), s), dot3(col(inv, 1), s), dot3(col(inv, 2), s)];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::{BlockBand, assemble_blocks, assemble_rhs};

    fn random_system(n: usize, seed: u64, pinned: &[bool]) -> (StrandSystem, Vec<f64>, Vec<V3>) {
        let mut seed = seed;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let h = 0.01;
        let mut sys = StrandSystem::with_capacity(n);
        sys.reset(n, h, true);
        let v: Vec<V3> = (0..n).map(|_| V3::new(rnd(), rnd(), rnd())).collect();
        for i in 0..n {
            sys.force[i] = V3::new(rnd(), rnd(), rnd());
            for j in i + 1..(i + 4).min(n) {
                let u = V3::new(rnd(), rnd(), rnd()).normalize();
                sys.add_spring(
                    i,
                    j,
                    &u,
                    40.0 * (1.0 + rnd()),
                    0.1,
                    0.3 + rnd() * 0.5,
                    &(v[i] - v[j]),
                );
            }
            sys.add_diagonal_damping(i, 1e-3);
        }
        let dvk = (0..n)
            .map(|i| {
                if pinned[i] {
                    V3::new(rnd(), rnd(), rnd())
                } else {
                    V3::zeros()
                }
            })
            .collect();
        (sys, vec![1e-4 * (1.5 + rnd()); n], dvk)
    }

    fn check_lanes<const N: usize>() {
        let n = 13;
        let pins: Vec<Vec<bool>> = (0..N)
            .map(|l| (0..n).map(|i| i < 2 || i == 10 || (l == 1 && i == 7)).collect())
            .collect();
        let systems: Vec<_> = (0..N)
            .map(|l| random_system(n, 17 + l as u64, &pins[l]))
            .collect();
        let mut packed = PackedBand::<N>::default();
        packed.assemble(std::array::from_fn(|l| {
            (&systems[l].0, systems[l].1.as_slice(), pins[l].as_slice())
        }));
        let mut rhs_each = Vec::new();
        for (l, (sys, mass, dvk)) in systems.iter().enumerate() {
            let mut band = BlockBand::default();
            let mut rhs = vec![V3::zeros(); n];
            assemble_blocks(sys, mass, &pins[l], &[], dvk, 0.01, &mut band, &mut rhs);
            let mut rhs2 = vec![V3::zeros(); n];
            assemble_rhs(sys, &pins[l], dvk, 0.01, &mut rhs2);
            assert_eq!(rhs, rhs2);
            packed.set_rhs(l, &rhs);
            assert!(band.factorize());
            band.solve_in_place(&mut rhs);
            rhs_each.push((band, rhs));
        }
        assert_eq!(packed.factorize(), [true; N]);
        packed.solve_in_place();
        for (l, (band, x)) in rhs_each.iter().enumerate() {
            let mut got = vec![V3::zeros(); n];
            packed.get_rhs(l, &mut got);
            // Bit for bit, not approximately.
            for i in 0..n {
                for a in 0..3 {
                    assert_eq!(got[i][a].to_bits(), x[i][a].to_bits(), "lane {l}, vertex {i}");
                }
                for o in 0..BLOCKS.min(n - i) {
                    for r in 0..3 {
                        for c in 0..3 {
                            assert_eq!(
                                packed.blocks[i][o][r][c].0[l].to_bits(),
                                band.block(i, o)[(r, c)].to_bits()
                            );
                        }
                    }
                }
                for r in 0..3 {
                    for c in 0..3 {
                        assert_eq!(
                            packed.inv_diag[i][r][c].0[l].to_bits(),
                            band.inv_diag(i)[(r, c)].to_bits(),
                            "inverse {i} ({r}, {c}), lane {l}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn packed_lanes_match_the_one_strand_factorisation_bit_for_bit() {
        check_lanes::<1>();
        check_lanes::<2>();
        check_lanes::<4>();
    }

    #[test]
    fn a_lane_that_is_not_positive_definite_is_flagged_alone() {
        let n = 6;
        let pins = vec![false; n];
        let (a, ma, _) = random_system(n, 3, &pins);
        let (b, _, _) = random_system(n, 4, &pins);
        let negative = vec![-1.0; n];
        let mut packed = PackedBand::<2>::default();
        packed.assemble([
            (&a, ma.as_slice(), pins.as_slice()),
            (&b, negative.as_slice(), pins.as_slice()),
        ]);
        assert_eq!(packed.factorize(), [true, false]);
    }
}
