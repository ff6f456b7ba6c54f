//! The banded Cholesky factorisations of a strand system: [`Band`], the
//! scalar lower band (the sparse solver copies it into its global matrix),
//! and [`BlockBand`], the 3x3-block lower band that the per-strand solver
//! factorises in place.

use super::{BLOCKS, HALF_BANDWIDTH, M3};
use crate::transform::V3;

const BAND_WIDTH: usize = HALF_BANDWIDTH + 1;

/// Scalar lower band of a strand system (row-major, `HALF_BANDWIDTH + 1` per row).
#[derive(Debug, Clone, Default)]
pub struct Band {
    dof: usize,
    data: Vec<f64>,
}

impl Band {
    /// Resizes for `dof` unknowns and zeroes.
    pub fn reset(&mut self, dof: usize) {
        self.dof = dof;
        self.data.clear();
        self.data.resize(dof * BAND_WIDTH, 0.0);
    }

    /// Unknowns.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Entry `(r, c)` with `c <= r <= c + HALF_BANDWIDTH`.
    #[inline]
    pub fn get(&self, r: usize, c: usize) -> f64 {
        self.data[r * BAND_WIDTH + (r - c)]
    }

    /// Sets entry `(r, c)` with `c <= r <= c + HALF_BANDWIDTH`.
    #[inline]
    pub fn set(&mut self, r: usize, c: usize, value: f64) {
        *self.at(r, c) = value;
    }

    #[inline]
    pub(super) fn at(&mut self, r: usize, c: usize) -> &mut f64 {
        &mut self.data[r * BAND_WIDTH + (r - c)]
    }

    /// `y = A x` for the symmetric matrix whose lower band this is.
    pub fn mul_symmetric(&self, x: &[f64], y: &mut [f64]) {
        y[..self.dof].fill(0.0);
        for r in 0..self.dof {
            for c in r.saturating_sub(HALF_BANDWIDTH)..=r {
                let a = self.get(r, c);
                y[r] += a * x[c];
                if c != r {
                    y[c] += a * x[r];
                }
            }
        }
    }

    /// In-place Cholesky `A = L Lᵀ`. Returns false on a non-positive pivot.
    ///
    /// Row `r` of the band holds `L[r][r - d]` at offset `d`, so the inner
    /// sums `Σ_k L[i][k] L[j][k]` are dot products of two contiguous slices
    /// (they vectorise and need no per-element bounds checks).
    pub fn factorize(&mut self) -> bool {
        let n = self.dof;
        let w = BAND_WIDTH;
        for j in 0..n {
            let lo = j.saturating_sub(HALF_BANDWIDTH);
            let (head, tail) = self.data.split_at_mut((j + 1) * w);
            let row_j = &mut head[j * w..];
            // Offsets 1..=j-lo of row j hold L[j][j-1], ..., L[j][lo].
            let m = j - lo;
            let d = row_j[0] - dot(&row_j[1..=m], &row_j[1..=m]);
            if !(d > 0.0 && d.is_finite()) {
                return false;
            }
            let d = d.sqrt();
            row_j[0] = d;
            let inv = 1.0 / d;
            let row_j = &head[j * w..];
            for i in j + 1..n.min(j + BAND_WIDTH) {
                let row_i = &mut tail[(i - j - 1) * w..(i - j) * w];
                // L[i][k] for k = j-1 down to max(lo, i - HB): offsets i-j+1 ..
                let o = i - j;
                let kmin = lo.max(i.saturating_sub(HALF_BANDWIDTH));
                let cnt = j - kmin;
                let s = row_i[o] - dot(&row_i[o + 1..o + 1 + cnt], &row_j[1..1 + cnt]);
                row_i[o] = s * inv;
            }
        }
        true
    }

    /// Solves `L Lᵀ x = b` in place after [`Band::factorize`].
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.dof;
        let w = BAND_WIDTH;
        for i in 0..n {
            let row = &self.data[i * w..(i + 1) * w];
            let lo = i.saturating_sub(HALF_BANDWIDTH);
            let mut s = b[i];
            for (d, l) in row.iter().enumerate().take(i - lo + 1).skip(1) {
                s -= l * b[i - d];
            }
            b[i] = s / row[0];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for (k, bk) in b.iter().enumerate().take(n.min(i + BAND_WIDTH)).skip(i + 1) {
                s -= self.data[k * w + (k - i)] * bk;
            }
            b[i] = s / self.data[i * w];
        }
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The block lower band of a strand system: `blocks[i][o]` is the 3x3 block
/// `(i + o, i)`. After [`BlockBand::factorize`] it holds the block Cholesky
/// factor `L` in the same layout.
#[derive(Debug, Clone, Default)]
pub struct BlockBand {
    n: usize,
    pub(super) blocks: Vec<[M3; BLOCKS]>,
    /// Inverses of the diagonal factor blocks (after factorisation).
    inv_diag: Vec<M3>,
}

/// Lower Cholesky factor of an SPD 3x3 block, or `None` if it is not positive definite.
#[inline]
fn chol3(a: &M3) -> Option<M3> {
    let l00 = a[(0, 0)];
    if l00.is_nan() || l00 <= 0.0 {
        return None;
    }
    let l00 = l00.sqrt();
    let l10 = a[(1, 0)] / l00;
    let l20 = a[(2, 0)] / l00;
    let d1 = a[(1, 1)] - l10 * l10;
    if d1.is_nan() || d1 <= 0.0 {
        return None;
    }
    let l11 = d1.sqrt();
    let l21 = (a[(2, 1)] - l20 * l10) / l11;
    let d2 = a[(2, 2)] - l20 * l20 - l21 * l21;
    if !(d2 > 0.0 && d2.is_finite()) {
        return None;
    }
    let l22 = d2.sqrt();
    Some(M3::new(l00, 0.0, 0.0, l10, l11, 0.0, l20, l21, l22))
}

/// Inverse of a lower-triangular 3x3 block with a positive diagonal.
#[inline]
fn inv_lower3(l: &M3) -> M3 {
    let (a, b, c) = (l[(0, 0)], l[(1, 1)], l[(2, 2)]);
    let (d, e, f) = (l[(1, 0)], l[(2, 0)], l[(2, 1)]);
    let i00 = 1.0 / a;
    let i11 = 1.0 / b;
    let i22 = 1.0 / c;
    let i10 = -d * i00 * i11;
    let i21 = -f * i11 * i22;
    let i20 = -(e * i00 + f * i10) * i22;
    M3::new(i00, 0.0, 0.0, i10, i11, 0.0, i20, i21, i22)
}

impl BlockBand {
    /// Vertices (block rows).
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there is no block.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Block `(i + o, i)`.
    pub fn block(&self, i: usize, o: usize) -> &M3 {
        &self.blocks[i][o]
    }

    /// Inverse of the diagonal factor block `i` (after [`BlockBand::factorize`]).
    pub fn inv_diag(&self, i: usize) -> &M3 {
        &self.inv_diag[i]
    }

    pub(super) fn reset(&mut self, n: usize) {
        self.n = n;
        if self.blocks.len() < n {
            self.blocks.resize(n, [M3::zeros(); BLOCKS]);
            self.inv_diag.resize(n, M3::zeros());
        }
    }

    /// In-place block Cholesky `A = L Lᵀ`; false if `A` is not positive definite.
    ///
    /// `L_jj = chol(A_jj - Σ_k L_jk L_jkᵀ)`, `L_ij = (A_ij - Σ_k L_ik L_jkᵀ) L_jj⁻ᵀ`
    /// over the at most three blocks `k < j` in the band: fixed-size 3x3
    /// products, unrolled by the compiler.
    pub fn factorize(&mut self) -> bool {
        let n = self.n;
        for j in 0..n {
            let mut s = self.blocks[j][0];
            for o in 1..BLOCKS.min(j + 1) {
                // Only the lower triangle of L Lᵀ: chol3 reads no more.
                let l = &self.blocks[j - o][o];
                for r in 0..3 {
                    for c in 0..=r {
                        s[(r, c)] -= l[(r, 0)] * l[(c, 0)] + l[(r, 1)] * l[(c, 1)] + l[(r, 2)] * l[(c, 2)];
                    }
                }
            }
            let Some(ljj) = chol3(&s) else {
                return false;
            };
            let inv = inv_lower3(&ljj);
            self.blocks[j][0] = ljj;
            self.inv_diag[j] = inv;
            let inv_t = inv.transpose();
            for o in 1..BLOCKS.min(n - j) {
                let i = j + o;
                let mut t = self.blocks[j][o];
                // k runs over the blocks left of j that both rows i and j reach.
                for p in 1..BLOCKS - o {
                    if p > j {
                        break;
                    }
                    let k = j - p;
                    t -= self.blocks[k][i - k] * self.blocks[k][j - k].transpose();
                }
                self.blocks[j][o] = t * inv_t;
            }
        }
        true
    }

    /// Solves `L Lᵀ x = b` in place after [`BlockBand::factorize`].
    pub fn solve_in_place(&self, b: &mut [V3]) {
        let n = self.n;
        for i in 0..n {
            let mut s = b[i];
            for o in 1..BLOCKS.min(i + 1) {
                s -= self.blocks[i - o][o] * b[i - o];
            }
            b[i] = self.inv_diag[i] * s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for o in 1..BLOCKS.min(n - i) {
                s -= self.blocks[i][o].transpose() * b[i + o];
            }
            b[i] = self.inv_diag[i].transpose() * s;
        }
    }

    /// Scatters the (unfactored) blocks into a scalar lower band.
    pub fn to_band(&self, band: &mut Band) {
        let n = self.n;
        band.reset(3 * n);
        for i in 0..n {
            for o in 0..BLOCKS.min(n - i) {
                let a = &self.blocks[i][o];
                let j = i + o;
                for ra in 0..3 {
                    for cb in 0..3 {
                        let (r, c) = (3 * j + ra, 3 * i + cb);
                        if r >= c {
                            band.set(r, c, a[(ra, cb)]);
                        }
                    }
                }
            }
        }
    }
}
