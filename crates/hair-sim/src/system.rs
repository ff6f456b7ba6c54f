//! The per-strand linear system of a backward-Euler step and its banded
//! Cholesky factorisation.
//!
//! Effects accumulate, per strand, the force `f` and the symmetric block bands
//! `K = -∂f/∂x` and `C = -∂f/∂v` (3x3 blocks, vertex `i` coupled to `i + o`
//! for `o <= 3`). One Baraff-Witkin step solves
//!
//! ```text
//! (M + h C + h² K) Δv = h (f - h K v),     v⁺ = v + Δv,   x⁺ = x + h v⁺
//! ```
//!
//! with the kinematic vertices' `Δv` prescribed and eliminated. With 3 dof
//! per vertex and springs up to `i + 3`, dof `3i + a` couples to `3(i + 3) + b`,
//! so the half-bandwidth is `3·3 + 2 = 11` (not 9: that would miss the torsion
//! springs' far corners; bending alone gives 8).

use nalgebra::Matrix3;

use crate::model::MAX_SPRING_REACH;
use crate::transform::V3;

/// A 3x3 `f64` block.
pub type M3 = Matrix3<f64>;

/// Block offsets stored per vertex: 0 (diagonal) to [`MAX_SPRING_REACH`].
pub const BLOCKS: usize = MAX_SPRING_REACH + 1;

/// Half-bandwidth of the scalar system (see the module docs).
pub const HALF_BANDWIDTH: usize = 3 * MAX_SPRING_REACH + 2;

const BAND_WIDTH: usize = HALF_BANDWIDTH + 1;

/// Forces and Jacobian bands of one strand, filled by the effects.
#[derive(Debug, Clone)]
pub struct StrandSystem {
    n: usize,
    /// Force on each vertex, N.
    pub force: Vec<V3>,
    /// `stiffness[i][o]`: block `(i + o, i)` of `K = -∂f/∂x`.
    pub stiffness: Vec<[M3; BLOCKS]>,
    /// `damping[i][o]`: block `(i + o, i)` of `C = -∂f/∂v`.
    pub damping: Vec<[M3; BLOCKS]>,
    /// Whether Jacobians are wanted (false for explicit integration).
    pub jacobians: bool,
}

impl StrandSystem {
    /// A system for strands of up to `capacity` vertices.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            n: 0,
            force: vec![V3::zeros(); capacity],
            stiffness: vec![[M3::zeros(); BLOCKS]; capacity],
            damping: vec![[M3::zeros(); BLOCKS]; capacity],
            jacobians: true,
        }
    }

    /// Clears the first `n` vertices for a new strand (growing if needed).
    pub fn reset(&mut self, n: usize, jacobians: bool) {
        if self.force.len() < n {
            *self = Self::with_capacity(n);
        }
        self.n = n;
        self.jacobians = jacobians;
        self.force[..n].fill(V3::zeros());
        if jacobians {
            self.stiffness[..n].fill([M3::zeros(); BLOCKS]);
            self.damping[..n].fill([M3::zeros(); BLOCKS]);
        }
    }

    /// Vertex count of the current strand.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the current strand is empty.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Adds a per-vertex term with stiffness `k` and damping `c` blocks.
    #[inline]
    pub fn add_diagonal(&mut self, i: usize, k: &M3, c: &M3) {
        if self.jacobians {
            self.stiffness[i][0] += k;
            self.damping[i][0] += c;
        }
    }

    /// Adds a two-vertex term (a spring) between `i` and `j > i`: force
    /// `f_i = -K (x_i - x_j) - C (v_i - v_j)` linearised, so the blocks are
    /// `[K, -K; -K, K]` (and the same for `C`).
    #[inline]
    pub fn add_pair(&mut self, i: usize, j: usize, k: &M3, c: &M3) {
        debug_assert!(j > i && j - i <= MAX_SPRING_REACH);
        if self.jacobians {
            let o = j - i;
            self.stiffness[i][0] += k;
            self.stiffness[j][0] += k;
            self.stiffness[i][o] -= k;
            self.damping[i][0] += c;
            self.damping[j][0] += c;
            self.damping[i][o] -= c;
        }
    }
}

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

    #[inline]
    fn at(&mut self, r: usize, c: usize) -> &mut f64 {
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
    pub fn factorize(&mut self) -> bool {
        let n = self.dof;
        let w = BAND_WIDTH;
        for j in 0..n {
            let lo = j.saturating_sub(HALF_BANDWIDTH);
            let row_j = j * w;
            let mut d = self.data[row_j];
            for k in lo..j {
                let l = self.data[row_j + (j - k)];
                d -= l * l;
            }
            if !(d > 0.0 && d.is_finite()) {
                return false;
            }
            let d = d.sqrt();
            self.data[row_j] = d;
            let inv = 1.0 / d;
            for i in j + 1..n.min(j + BAND_WIDTH) {
                let row_i = i * w;
                let mut s = self.data[row_i + (i - j)];
                for k in i.saturating_sub(HALF_BANDWIDTH)..j {
                    s -= self.data[row_i + (i - k)] * self.data[row_j + (j - k)];
                }
                self.data[row_i + (i - j)] = s * inv;
            }
        }
        true
    }

    /// Solves `L Lᵀ x = b` in place after [`Band::factorize`].
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.dof;
        let w = BAND_WIDTH;
        for i in 0..n {
            let row = i * w;
            let mut s = b[i];
            for k in i.saturating_sub(HALF_BANDWIDTH)..i {
                s -= self.data[row + (i - k)] * b[k];
            }
            b[i] = s / self.data[row];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..n.min(i + BAND_WIDTH) {
                s -= self.data[k * w + (k - i)] * b[k];
            }
            b[i] = s / self.data[i * w];
        }
    }
}

/// Builds `A = M + h C + h² K` and `b = h (f - h K v)` for one strand, with
/// the kinematic vertices' `Δv` (`dv_kinematic`, read only where `pinned`)
/// eliminated: their rows become identity rows whose solution is the
/// prescribed `Δv`.
#[allow(clippy::too_many_arguments)]
pub fn assemble_band(
    sys: &StrandSystem,
    mass: &[f64],
    pinned: &[bool],
    v: &[V3],
    dv_kinematic: &[V3],
    h: f64,
    band: &mut Band,
    rhs: &mut [f64],
) {
    let n = sys.len();
    band.reset(3 * n);
    let h2 = h * h;
    let block = |i: usize, o: usize| -> M3 {
        let mut a = sys.damping[i][o] * h + sys.stiffness[i][o] * h2;
        if o == 0 {
            a += M3::identity() * mass[i];
        }
        a
    };
    // rhs = h (f - h K v)
    for i in 0..n {
        let r = sys.force[i] * h;
        rhs[3 * i] = r.x;
        rhs[3 * i + 1] = r.y;
        rhs[3 * i + 2] = r.z;
    }
    for i in 0..n {
        for o in 0..BLOCKS.min(n - i) {
            let k = &sys.stiffness[i][o];
            let j = i + o;
            let kvi = k * v[i] * h2;
            rhs[3 * j] -= kvi.x;
            rhs[3 * j + 1] -= kvi.y;
            rhs[3 * j + 2] -= kvi.z;
            if o > 0 {
                let kvj = k.transpose() * v[j] * h2;
                rhs[3 * i] -= kvj.x;
                rhs[3 * i + 1] -= kvj.y;
                rhs[3 * i + 2] -= kvj.z;
            }
        }
    }
    // Move the known Δv of kinematic vertices to the right-hand side.
    for i in 0..n {
        for o in 1..BLOCKS.min(n - i) {
            let j = i + o;
            if pinned[i] == pinned[j] {
                continue;
            }
            let a = block(i, o);
            if pinned[i] {
                let t = a * dv_kinematic[i];
                rhs[3 * j] -= t.x;
                rhs[3 * j + 1] -= t.y;
                rhs[3 * j + 2] -= t.z;
            } else {
                let t = a.transpose() * dv_kinematic[j];
                rhs[3 * i] -= t.x;
                rhs[3 * i + 1] -= t.y;
                rhs[3 * i + 2] -= t.z;
            }
        }
    }
    for i in 0..n {
        if pinned[i] {
            *band.at(3 * i, 3 * i) = 1.0;
            *band.at(3 * i + 1, 3 * i + 1) = 1.0;
            *band.at(3 * i + 2, 3 * i + 2) = 1.0;
            let d = dv_kinematic[i];
            rhs[3 * i] = d.x;
            rhs[3 * i + 1] = d.y;
            rhs[3 * i + 2] = d.z;
            continue;
        }
        for o in 0..BLOCKS.min(n - i) {
            let j = i + o;
            if pinned[j] {
                continue;
            }
            let a = block(i, o);
            for ra in 0..3 {
                for cb in 0..3 {
                    let (r, c) = (3 * j + ra, 3 * i + cb);
                    if r >= c {
                        *band.at(r, c) = a[(ra, cb)];
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn banded_cholesky_solves_a_random_spd_band() {
        // A = B Bᵀ + I with B lower-banded of half-bandwidth 5, so A has band 10 <= 11.
        let n = 40;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut b = vec![vec![0.0; n]; n];
        for (r, row) in b.iter_mut().enumerate() {
            for (c, x) in row.iter_mut().enumerate() {
                if c <= r && r - c <= 5 {
                    *x = rnd();
                }
            }
        }
        let mut band = Band::default();
        band.reset(n);
        let mut dense = vec![vec![0.0; n]; n];
        for r in 0..n {
            for c in 0..n {
                let mut s: f64 = (0..n).map(|k| b[r][k] * b[c][k]).sum();
                if r == c {
                    s += 1.0;
                }
                dense[r][c] = s;
                if c <= r && r - c <= HALF_BANDWIDTH {
                    *band.at(r, c) = s;
                }
            }
        }
        let x_true: Vec<f64> = (0..n).map(|_| rnd()).collect();
        let mut rhs: Vec<f64> = (0..n)
            .map(|r| (0..n).map(|c| dense[r][c] * x_true[c]).sum())
            .collect();
        let mut y = vec![0.0; n];
        band.mul_symmetric(&x_true, &mut y);
        for r in 0..n {
            assert!((y[r] - rhs[r]).abs() < 1e-12);
        }
        assert!(band.factorize());
        band.solve_in_place(&mut rhs);
        for (a, b) in rhs.iter().zip(&x_true) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn indefinite_band_is_reported() {
        let mut band = Band::default();
        band.reset(3);
        *band.at(0, 0) = 1.0;
        *band.at(1, 1) = -1.0;
        *band.at(2, 2) = 1.0;
        assert!(!band.factorize());
    }
}
