//! Chopp's closest-point refinement (Chopp 2001, "Some improvements of the
//! fast marching method"): the triangle closest point is moved onto the iso
//! surface of a tricubic Catmull-Rom interpolant of `f = density - iso` by
//! Newton steps that also keep `p - x` parallel to `grad f`,
//!
//! ```text
//! d1 = -f(x) grad f / |grad f|^2
//! d2 = (p - x) - ((p - x) . grad f) grad f / |grad f|^2
//! x <- x + d1 + d2
//! ```
//!
//! so the distance no longer carries the chord error of flat triangles on a
//! curved shell. Densities are gathered once per 8^3 block with a margin.

use hair_core::Vec3;

use hair_grid::Grid;

use crate::blocks::{BLOCK_DIM, join};

/// Low and high margins (nodes) around a block: a point within 1.5 cells of
/// a node needs cells down to -2 and nodes down to -3, up to +3 (+10 past
/// the block's first node).
const LO: i32 = 3;

/// `f` on one block plus margins, in x-fastest order.
pub(crate) struct Patch {
    origin: [i32; 3],
    f: Vec<f32>,
    /// Margin (nodes) around the block, [`LO`] unless made wider.
    lo: i32,
    side: i32,
}

impl Patch {
    pub(crate) fn new() -> Self {
        Self::with_margin(LO)
    }

    /// A patch whose margin reaches closest points `lo - 1` cells below the
    /// block and `lo - 2` above its last node (at most 8).
    pub(crate) fn with_margin(lo: i32) -> Self {
        let lo = lo.clamp(LO, BLOCK_DIM);
        let side = BLOCK_DIM + 2 * lo;
        Self {
            origin: [i32::MIN; 3],
            f: vec![0.0; (side * side * side) as usize],
            lo,
            side,
        }
    }

    /// Fills the patch with `f = density - iso` around block `key` unless it
    /// already holds it; copies from the 27 blocks around, one lookup each.
    pub(crate) fn load(&mut self, grid: &dyn Grid, key: [i32; 3], iso: f32) {
        let origin = [
            key[0] * BLOCK_DIM - self.lo,
            key[1] * BLOCK_DIM - self.lo,
            key[2] * BLOCK_DIM - self.lo,
        ];
        if origin == self.origin {
            return;
        }
        self.origin = origin;
        self.f.fill(grid.background() - iso);
        let (side, s) = (self.side, self.side as usize);
        for bz in -1..=1 {
            for by in -1..=1 {
                for bx in -1..=1 {
                    let nb = [key[0] + bx, key[1] + by, key[2] + bz];
                    let Some(block) = grid.block(nb) else { continue };
                    for (l, &d) in block.iter().enumerate() {
                        let v = join(nb, l);
                        let r = [v[0] - origin[0], v[1] - origin[1], v[2] - origin[2]];
                        if r.iter().all(|&c| (0..side).contains(&c)) {
                            self.f[(r[2] as usize * s + r[1] as usize) * s + r[0] as usize] = d - iso;
                        }
                    }
                }
            }
        }
    }

    /// `f` and `grad f` (per cell) at `x`, given in patch coordinates;
    /// `None` if the stencil leaves the patch.
    fn eval(&self, x: &Vec3) -> Option<(f32, Vec3)> {
        let mut base = [0usize; 3];
        let mut w = [[0.0f32; 4]; 3];
        let mut dw = [[0.0f32; 4]; 3];
        for a in 0..3 {
            let c = x[a].floor();
            if !(c >= 1.0 && c <= (self.side - 3) as f32) {
                return None;
            }
            base[a] = c as usize - 1;
            let t = x[a] - c;
            let (t2, t3) = (t * t, t * t * t);
            w[a] = [
                0.5 * (-t3 + 2.0 * t2 - t),
                0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                0.5 * (-3.0 * t3 + 4.0 * t2 + t),
                0.5 * (t3 - t2),
            ];
            dw[a] = [
                0.5 * (-3.0 * t2 + 4.0 * t - 1.0),
                0.5 * (9.0 * t2 - 10.0 * t),
                0.5 * (-9.0 * t2 + 8.0 * t + 1.0),
                0.5 * (3.0 * t2 - 2.0 * t),
            ];
        }
        let s = self.side as usize;
        let (mut v, mut gx, mut gy, mut gz) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
        for k in 0..4 {
            for j in 0..4 {
                let row = ((base[2] + k) * s + base[1] + j) * s + base[0];
                let (mut r, mut rd) = (0.0f32, 0.0f32);
                for i in 0..4 {
                    let f = self.f[row + i];
                    r += w[0][i] * f;
                    rd += dw[0][i] * f;
                }
                v += w[1][j] * w[2][k] * r;
                gx += w[1][j] * w[2][k] * rd;
                gy += dw[1][j] * w[2][k] * r;
                gz += w[1][j] * dw[2][k] * r;
            }
        }
        Some((v, Vec3::new(gx, gy, gz)))
    }

    /// Refines the distance from node `ijk` to the shell, starting from the
    /// closest point `start` (grid coordinates) found on the triangles.
    /// Returns `None` when Newton does not settle nearby, so the caller keeps
    /// the triangle distance (kinks of the density, noisy data).
    pub(crate) fn refine(&self, ijk: [i32; 3], start: &Vec3) -> Option<f32> {
        let o = Vec3::new(
            self.origin[0] as f32,
            self.origin[1] as f32,
            self.origin[2] as f32,
        );
        let p = Vec3::new(ijk[0] as f32, ijk[1] as f32, ijk[2] as f32) - o;
        let x0 = start - o;
        let mut x = x0;
        for _ in 0..8 {
            let (f, g) = self.eval(&x)?;
            let g2 = g.norm_squared();
            if g2.is_nan() || g2 <= 1e-12 {
                return None;
            }
            let d1 = g * (-f / g2);
            let px = p - x;
            let d2 = px - g * (px.dot(&g) / g2);
            x += d1 + d2;
            if (x - x0).norm_squared() > 0.25 {
                return None;
            }
            if (d1 + d2).norm_squared() < 1e-8 {
                let d = (p - x).norm();
                return d.is_finite().then_some(d);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hair_grid::{GridGeometry, SparseGrid};

    /// A patch around block `key` holding `f` (iso 0, so negative values are allowed).
    fn patch_from_fn(key: [i32; 3], f: impl Fn([i32; 3]) -> f32) -> Patch {
        let mut grid = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 1.0).unwrap());
        for z in -LO..BLOCK_DIM + LO {
            for y in -LO..BLOCK_DIM + LO {
                for x in -LO..BLOCK_DIM + LO {
                    let v = [
                        key[0] * BLOCK_DIM + x,
                        key[1] * BLOCK_DIM + y,
                        key[2] * BLOCK_DIM + z,
                    ];
                    grid.set(v, f(v)).unwrap();
                }
            }
        }
        let mut patch = Patch::new();
        patch.load(&grid, key, 0.0);
        patch
    }

    #[test]
    fn catmull_rom_reproduces_quadratics_and_their_gradient() {
        let q = |p: [i32; 3]| {
            let (x, y, z) = (p[0] as f32, p[1] as f32, p[2] as f32);
            0.3 * x * x - 0.2 * y * z + 0.5 * z - 1.0
        };
        let patch = patch_from_fn([0, 0, 0], q);
        // Patch coordinates are grid coordinates + LO.
        let x = Vec3::new(2.3, 4.7, 5.2);
        let (v, g) = patch.eval(&(x + Vec3::repeat(LO as f32))).unwrap();
        let exact = 0.3 * x.x * x.x - 0.2 * x.y * x.z + 0.5 * x.z - 1.0;
        assert!((v - exact).abs() < 1e-4, "{v} vs {exact}");
        let ge = Vec3::new(0.6 * x.x, -0.2 * x.z, -0.2 * x.y + 0.5);
        assert!((g - ge).norm() < 1e-4, "{g} vs {ge}");
    }

    #[test]
    fn refinement_finds_the_distance_to_a_tight_sphere_within_a_200th_of_a_cell() {
        let c = Vec3::new(11.2, 4.1, -5.3);
        let r = 4.7f32;
        let f = |p: [i32; 3]| r - (Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) - c).norm();
        let key = [1, 0, -1];
        let patch = patch_from_fn(key, f);
        let mut tested = 0;
        for l in 0..512 {
            let ijk = crate::blocks::join(key, l);
            let pt = Vec3::new(ijk[0] as f32, ijk[1] as f32, ijk[2] as f32);
            let exact = (pt - c).norm() - r;
            if exact.abs() > 1.2 {
                continue;
            }
            // Start a little off the true closest point, as a triangle would.
            let start = c + (pt - c).normalize() * (r - 0.01) + Vec3::new(0.1, -0.1, 0.05);
            let d = patch.refine(ijk, &start).unwrap();
            assert!((d - exact.abs()).abs() < 5e-3, "{ijk:?}: {d} vs {exact}");
            tested += 1;
        }
        assert!(tested > 50, "{tested}");
    }
}
