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

mod band;

pub use band::{Band, BlockBand};

use crate::model::MAX_SPRING_REACH;
use crate::transform::V3;

/// A 3x3 `f64` block.
pub type M3 = Matrix3<f64>;

/// Block offsets stored per vertex: 0 (diagonal) to [`MAX_SPRING_REACH`].
pub const BLOCKS: usize = MAX_SPRING_REACH + 1;

/// Half-bandwidth of the scalar system (see the module docs).
pub const HALF_BANDWIDTH: usize = 3 * MAX_SPRING_REACH + 2;

/// Forces and Jacobians of one strand, filled by the effects.
///
/// Rather than `K` and `C` themselves, the system keeps what the step needs:
/// the blocks of `h C + h² K` (`jacobian[i][o]` is block `(i + o, i)`) and
/// the vector `K v` (for the right-hand side `h f - h² K v`), so each
/// two-vertex term costs three block additions.
#[derive(Debug, Clone)]
pub struct StrandSystem {
    n: usize,
    h: f64,
    /// Force on each vertex, N.
    pub force: Vec<V3>,
    /// `jacobian[i][o]`: block `(i + o, i)` of `h C + h² K`.
    pub jacobian: Vec<[M3; BLOCKS]>,
    /// `K v` per vertex.
    pub kv: Vec<V3>,
    /// Whether Jacobians are wanted (false for explicit integration).
    pub jacobians: bool,
}

impl StrandSystem {
    /// A system for strands of up to `capacity` vertices.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            n: 0,
            h: 0.0,
            force: vec![V3::zeros(); capacity],
            jacobian: vec![[M3::zeros(); BLOCKS]; capacity],
            kv: vec![V3::zeros(); capacity],
            jacobians: true,
        }
    }

    /// Clears the first `n` vertices for a new strand of a step of length
    /// `h` seconds (growing if needed).
    pub fn reset(&mut self, n: usize, h: f64, jacobians: bool) {
        if self.force.len() < n {
            *self = Self::with_capacity(n);
        }
        self.n = n;
        self.h = h;
        self.jacobians = jacobians;
        self.force[..n].fill(V3::zeros());
        if jacobians {
            // Zeroed entry by entry (a memset), not by copying a 288-byte
            // zero array into each vertex (a memcpy per vertex).
            for blocks in &mut self.jacobian[..n] {
                for b in blocks.iter_mut() {
                    b.fill(0.0);
                }
            }
            self.kv[..n].fill(V3::zeros());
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

    /// Step length, seconds.
    pub fn step_s(&self) -> f64 {
        self.h
    }

    /// Adds a per-vertex term with stiffness `k = -∂f_i/∂x_i` and damping
    /// `c = -∂f_i/∂v_i`, at velocity `v_i`.
    #[inline]
    pub fn add_diagonal(&mut self, i: usize, k: &M3, c: &M3, v_i: &V3) {
        if self.jacobians {
            let h = self.h;
            self.jacobian[i][0] += c * h + k * (h * h);
            self.kv[i] += k * v_i;
        }
    }

    /// Adds a per-vertex damping `c I` (drag): the cheap common case.
    #[inline]
    pub fn add_diagonal_damping(&mut self, i: usize, c: f64) {
        if self.jacobians {
            let d = c * self.h;
            let b = &mut self.jacobian[i][0];
            b[(0, 0)] += d;
            b[(1, 1)] += d;
            b[(2, 2)] += d;
        }
    }

    /// Adds a spring between `i` and `j > i` along the unit vector `u` with
    /// stiffness `k`, damping `c` and clamped transverse factor `t`:
    /// `K = k [u uᵀ + t (I - u uᵀ)]`, `C = c u uᵀ` (see [`crate::effects::Springs`]),
    /// written out so it costs no 3x3 products; `dv = v_i - v_j`.
    #[inline]
    #[allow(
        clippy::too_many_arguments,
        reason = "hot path: scalars, not a struct built per spring"
    )]
    pub fn add_spring(&mut self, i: usize, j: usize, u: &V3, k: f64, c: f64, t: f64, dv: &V3) {
        debug_assert!(j > i && j - i <= MAX_SPRING_REACH);
        if !self.jacobians {
            return;
        }
        let (a, kdv) = spring_block(self.h, u, k, c, t, dv);
        let o = j - i;
        self.jacobian[i][0] += a;
        self.jacobian[j][0] += a;
        self.jacobian[i][o] -= a;
        self.kv[i] += kdv;
        self.kv[j] -= kdv;
    }

    /// The force, Jacobian blocks and `K v` of the first `n` vertices, for
    /// an effect that writes them in a tight loop (bounds checked once).
    #[inline]
    pub fn parts_mut(&mut self, n: usize) -> (&mut [V3], &mut [[M3; BLOCKS]], &mut [V3]) {
        (&mut self.force[..n], &mut self.jacobian[..n], &mut self.kv[..n])
    }

    /// Adds a two-vertex term (a spring) between `i` and `j > i` with blocks
    /// `[K, -K; -K, K]` and `[C, -C; -C, C]`; `dv = v_i - v_j`.
    #[inline]
    pub fn add_pair(&mut self, i: usize, j: usize, k: &M3, c: &M3, dv: &V3) {
        debug_assert!(j > i && j - i <= MAX_SPRING_REACH);
        if self.jacobians {
            let h = self.h;
            let a = c * h + k * (h * h);
            let o = j - i;
            self.jacobian[i][0] += a;
            self.jacobian[j][0] += a;
            self.jacobian[i][o] -= a;
            let kdv = k * dv;
            self.kv[i] += kdv;
            self.kv[j] -= kdv;
        }
    }
}

/// The block `h C + h² K` of a spring along `u` (stiffness `k`, damping
/// `c`, clamped transverse factor `t`) and its `K dv`, `dv = v_i - v_j`
/// (see [`StrandSystem::add_spring`]).
#[inline(always)]
pub fn spring_block(h: f64, u: &V3, k: f64, c: f64, t: f64, dv: &V3) -> (M3, V3) {
    let h2 = h * h;
    let along = c * h + k * h2 * (1.0 - t);
    let iso = k * h2 * t;
    let a = M3::new(
        along * u.x * u.x + iso,
        along * u.x * u.y,
        along * u.x * u.z,
        along * u.y * u.x,
        along * u.y * u.y + iso,
        along * u.y * u.z,
        along * u.z * u.x,
        along * u.z * u.y,
        along * u.z * u.z + iso,
    );
    let kdv = (u * ((1.0 - t) * u.dot(dv)) + dv * t) * k;
    (a, kdv)
}

/// Builds `A = M + h C + h² K` (blocks) and `b = h f - h² K v` for one
/// strand (`sys` must have been filled for the same `h`; `v` is unused now
/// that the effects accumulate `K v`, and kept for the signature), with the kinematic vertices' `Δv` (`dv_kinematic`, read only where
/// `pinned`) eliminated: their rows become identity rows whose solution is
/// the prescribed `Δv`.
#[allow(
    clippy::too_many_arguments,
    clippy::needless_range_loop,
    reason = "blocks, masses and flags by vertex"
)]
pub fn assemble_blocks(
    sys: &StrandSystem,
    mass: &[f64],
    pinned: &[bool],
    v: &[V3],
    dv_kinematic: &[V3],
    h: f64,
    a: &mut BlockBand,
    rhs: &mut [V3],
) {
    let n = sys.len();
    a.reset(n);
    for i in 0..n {
        a.blocks[i] = sys.jacobian[i];
        let d = &mut a.blocks[i][0];
        d[(0, 0)] += mass[i];
        d[(1, 1)] += mass[i];
        d[(2, 2)] += mass[i];
        for o in BLOCKS.min(n - i)..BLOCKS {
            a.blocks[i][o] = M3::zeros();
        }
    }
    let _ = v;
    assemble_rhs(sys, pinned, dv_kinematic, h, rhs);
    for i in 0..n {
        if pinned[i] {
            a.blocks[i] = [M3::zeros(); BLOCKS];
            a.blocks[i][0] = M3::identity();
            if i > 0 {
                for o in 1..BLOCKS.min(i + 1) {
                    a.blocks[i - o][o] = M3::zeros();
                }
            }
        }
    }
}

/// The right-hand side `b = h f - h² K v` of [`assemble_blocks`] alone, with
/// the kinematic vertices' known `Δv` moved over from the left (their rows
/// hold the prescribed `Δv`): what the lane-packed path
/// ([`PackedBand`](crate::packed::PackedBand)) pairs with its own packing of
/// the blocks.
#[allow(clippy::needless_range_loop, reason = "forces, kv, flags and rhs by vertex")]
pub fn assemble_rhs(sys: &StrandSystem, pinned: &[bool], dv_kinematic: &[V3], h: f64, rhs: &mut [V3]) {
    let n = sys.len();
    let h2 = h * h;
    for i in 0..n {
        rhs[i] = sys.force[i] * h - sys.kv[i] * h2;
    }
    // Move the known Δv of kinematic vertices to the right-hand side.
    for i in 0..n {
        for o in 1..BLOCKS.min(n - i) {
            let j = i + o;
            if pinned[i] == pinned[j] {
                continue;
            }
            let b = &sys.jacobian[i][o];
            if pinned[i] {
                rhs[j] -= b * dv_kinematic[i];
            } else {
                rhs[i] -= b.transpose() * dv_kinematic[j];
            }
        }
    }
    for i in 0..n {
        if pinned[i] {
            rhs[i] = dv_kinematic[i];
        }
    }
}

/// Squared norms of the residual `A Δv - b` and of `b` of the reduced
/// (kinematic rows eliminated) backward-Euler system, over the free rows,
/// summed over strands: the relative residual of the step is
/// `sqrt(residual_sq / rhs_sq)`. Kinematic rows are identity rows solved
/// exactly and are in different units (m/s, not momentum), so they are left
/// out of both sums.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ResidualSums {
    /// `Σ |A Δv - b|²` over free rows.
    pub residual_sq: f64,
    /// `Σ |b|²` over free rows.
    pub rhs_sq: f64,
}

impl ResidualSums {
    /// Adds two sums.
    pub fn plus(self, o: Self) -> Self {
        Self {
            residual_sq: self.residual_sq + o.residual_sq,
            rhs_sq: self.rhs_sq + o.rhs_sq,
        }
    }

    /// `‖A Δv - b‖ / ‖b‖` (0 when both vanish, `‖A Δv - b‖` when only `b` does).
    pub fn relative(&self) -> f64 {
        if self.rhs_sq > 0.0 {
            (self.residual_sq / self.rhs_sq).sqrt()
        } else {
            self.residual_sq.sqrt()
        }
    }
}

/// The residual of one strand's solve, from its unfactored Jacobian bands
/// (`sys`, as filled by the effects), the vertex masses, the kinematic flags,
/// the solution `dv` (kinematic entries equal to their prescribed values) and
/// the right-hand side `b` the solver was given (from [`assemble_blocks`]).
///
/// For a free row `i` the reduced residual is `Σ_{j free} A_ij Δv_j - (b_i -
/// Σ_{j kinematic} A_ij Δv_j) = Σ_j A_ij Δv_j - b_i`, with `b_i = h f_i - h²
/// (K v)_i` the unreduced right-hand side: the full band applied to the whole
/// solution gives it
/// directly. Costs one block band product (seven 3x3 block-vector products per
/// vertex), a fraction of the factorisation.
pub fn strand_residual(
    sys: &StrandSystem,
    mass: &[f64],
    pinned: &[bool],
    dv: &[V3],
    b: &[V3],
) -> ResidualSums {
    let n = sys.len();
    let h2 = sys.h * sys.h;
    let mut out = ResidualSums::default();
    for i in 0..n {
        if pinned[i] {
            continue;
        }
        let mut y = sys.jacobian[i][0] * dv[i] + dv[i] * mass[i];
        for o in 1..BLOCKS.min(i + 1) {
            y += sys.jacobian[i - o][o] * dv[i - o];
        }
        for o in 1..BLOCKS.min(n - i) {
            y += sys.jacobian[i][o].tr_mul(&dv[i + o]);
        }
        // b_orig = h f - h² K v; the reduced b differs only by the moved terms.
        let b_orig = sys.force[i] * sys.h - sys.kv[i] * h2;
        out.residual_sq += (y - b_orig).norm_squared();
        out.rhs_sq += b[i].norm_squared();
    }
    out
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
    fn block_and_scalar_cholesky_agree_on_a_strand_system() {
        let n = 9;
        let mut sys = StrandSystem::with_capacity(n);
        sys.reset(n, 0.01, true);
        let mut seed = 99u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let v: Vec<V3> = (0..n).map(|_| V3::new(rnd(), rnd(), rnd())).collect();
        for i in 0..n {
            sys.force[i] = V3::new(rnd(), rnd(), rnd());
            for j in i + 1..(i + 4).min(n) {
                let u = V3::new(rnd(), rnd(), rnd()).normalize();
                let k = u * u.transpose() * (1.0 + rnd()) * 50.0;
                sys.add_pair(i, j, &k, &(k * 0.01), &(v[i] - v[j]));
            }
        }
        let pinned: Vec<bool> = (0..n).map(|i| i < 2).collect();
        let dvk: Vec<V3> = (0..n)
            .map(|i| {
                if i < 2 {
                    V3::new(0.1, 0.2, 0.3)
                } else {
                    V3::zeros()
                }
            })
            .collect();
        let mass = vec![1e-3; n];
        let mut blocks = BlockBand::default();
        let mut rhs = vec![V3::zeros(); n];
        assemble_blocks(&sys, &mass, &pinned, &v, &dvk, 0.01, &mut blocks, &mut rhs);
        let mut band = Band::default();
        blocks.to_band(&mut band);
        let mut flat: Vec<f64> = rhs.iter().flat_map(|r| [r.x, r.y, r.z]).collect();
        let orig = flat.clone();
        assert!(band.factorize() && blocks.factorize());
        band.solve_in_place(&mut flat);
        blocks.solve_in_place(&mut rhs);
        for i in 0..n {
            for c in 0..3 {
                let (a, b) = (rhs[i][c], flat[3 * i + c]);
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{i},{c}: {a} vs {b}");
            }
        }
        assert_eq!(rhs[0], dvk[0]);
        assert!(orig.iter().any(|x| *x != 0.0));
    }

    #[test]
    fn strand_residual_is_the_reduced_system_residual() {
        let n = 10;
        let h = 0.01;
        let mut sys = StrandSystem::with_capacity(n);
        sys.reset(n, h, true);
        let v: Vec<V3> = (0..n).map(|i| V3::new(0.1 * i as f64, -0.2, 0.05)).collect();
        for i in 0..n {
            sys.force[i] = V3::new(1e-3 * i as f64, -2e-3, 5e-4);
            for j in i + 1..(i + 4).min(n) {
                let u = V3::new(1.0, 0.3 * j as f64, -0.2 * i as f64).normalize();
                sys.add_spring(i, j, &u, 40.0 / (j - i) as f64, 0.1, 0.2, &(v[i] - v[j]));
            }
        }
        let pinned: Vec<bool> = (0..n).map(|i| i < 2 || i == 6).collect();
        let dvk: Vec<V3> = (0..n)
            .map(|i| {
                if pinned[i] {
                    V3::new(0.3, -0.1, 0.2)
                } else {
                    V3::zeros()
                }
            })
            .collect();
        let mass = vec![1e-4; n];
        let mut blocks = BlockBand::default();
        let mut b = vec![V3::zeros(); n];
        assemble_blocks(&sys, &mass, &pinned, &v, &dvk, h, &mut blocks, &mut b);
        let mut band = Band::default();
        blocks.to_band(&mut band);
        assert!(blocks.factorize());
        let mut x = b.clone();
        blocks.solve_in_place(&mut x);
        let exact = strand_residual(&sys, &mass, &pinned, &x, &b);
        assert!(exact.rhs_sq > 0.0);
        assert!(exact.relative() < 1e-12, "{}", exact.relative());
        // A wrong solution: the residual is that of the reduced band, free rows only.
        x[4] += V3::new(1e-3, 0.0, -2e-3);
        x[8] += V3::new(0.0, 5e-4, 0.0);
        let got = strand_residual(&sys, &mass, &pinned, &x, &b);
        let flat: Vec<f64> = x.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let mut y = vec![0.0; 3 * n];
        band.mul_symmetric(&flat, &mut y);
        let (mut r2, mut b2) = (0.0, 0.0);
        for d in 0..3 * n {
            if !pinned[d / 3] {
                let bd = b[d / 3][d % 3];
                r2 += (y[d] - bd) * (y[d] - bd);
                b2 += bd * bd;
            }
        }
        assert!(r2 > 0.0);
        assert!(
            (got.residual_sq - r2).abs() <= 1e-10 * r2,
            "{} vs {r2}",
            got.residual_sq
        );
        assert!((got.rhs_sq - b2).abs() <= 1e-12 * b2);
    }

    #[test]
    fn add_spring_matches_the_matrix_form() {
        let u = V3::new(0.3, -0.5, 0.8).normalize();
        let (k, c, t, h) = (40.0, 0.3, 0.25, 0.01);
        let dv = V3::new(0.2, 0.1, -0.4);
        let mut a = StrandSystem::with_capacity(4);
        let mut b = StrandSystem::with_capacity(4);
        a.reset(4, h, true);
        b.reset(4, h, true);
        a.add_spring(0, 3, &u, k, c, t, &dv);
        let uu = u * u.transpose();
        let kb = uu * k + (M3::identity() - uu) * (k * t);
        b.add_pair(0, 3, &kb, &(uu * c), &dv);
        for i in 0..4 {
            assert!((a.kv[i] - b.kv[i]).norm() < 1e-12);
            for o in 0..BLOCKS {
                assert!((a.jacobian[i][o] - b.jacobian[i][o]).norm() < 1e-12);
            }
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
