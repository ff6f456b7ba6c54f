//! Density and momentum grids together: the velocity grid of paper section
//! 5.1, `V = M / D` with `M = sum_i w(p_i, v) v_i`.

use hair_core::Vec3;
use rayon::prelude::*;

use crate::{Grid, GridError, Splatter, Vertex};

/// Density `D` and momentum `D * V` on four grids of one backend.
///
/// Velocity is kept as momentum so that the smoothing filter
/// ([`VelocityGrid::smoothed`]) conserves total momentum; it is divided out
/// only where read ([`VelocityGrid::velocity`], [`VelocityGrid::sample_velocity`]).
#[derive(Clone, Debug)]
pub struct VelocityGrid<G> {
    /// Density `D` (sum of tent weights).
    pub density: G,
    /// Momentum `D * V`, one grid per axis.
    pub momentum: [G; 3],
}

/// The velocity at a point from its cell's 8 corners: the trilinear
/// weights `w` renormalised over the corners with density (`d > 0`), each
/// corner's velocity its momentum `m` over its density. `None` when no corner
/// carries density. What [`VelocityGrid::sample_velocity`] computes, for
/// callers that read the corner values themselves.
#[inline]
pub fn corner_velocity(w: &[f32; 8], d: &[f32; 8], m: &[[f32; 8]; 3]) -> Option<Vec3> {
    let mut sum = Vec3::zeros();
    let mut wsum = 0.0f32;
    for k in 0..8 {
        if d[k] > 0.0 {
            sum += (Vec3::new(m[0][k], m[1][k], m[2][k]) / d[k]) * w[k];
            wsum += w[k];
        }
    }
    (wsum > 0.0).then(|| sum / wsum)
}

impl<G: Grid> VelocityGrid<G> {
    /// Empty grids of the same backend and geometry as `density` (which is
    /// cleared).
    pub fn new(mut density: G) -> Self {
        density.clear();
        let momentum = [density.empty_like(), density.empty_like(), density.empty_like()];
        VelocityGrid { density, momentum }
    }

    /// Clears the grids and splats points with velocities into them
    /// ([`crate::splat_momentum`]).
    pub fn splat(&mut self, points_world: &[Vec3], velocities: &[Vec3]) -> Result<(), GridError> {
        self.splat_with(&mut Splatter::new(), points_world, velocities)
    }

    /// [`VelocityGrid::splat`] reusing a splatter's scratch memory (once per
    /// step in a simulation).
    pub fn splat_with(
        &mut self,
        splatter: &mut Splatter,
        points_world: &[Vec3],
        velocities: &[Vec3],
    ) -> Result<(), GridError> {
        self.density.clear();
        self.momentum.iter_mut().for_each(Grid::clear);
        splatter.momentum(&mut self.density, &mut self.momentum, points_world, velocities)
    }

    /// Momentum at a vertex.
    #[inline]
    pub fn momentum_at(&self, v: Vertex) -> Vec3 {
        Vec3::new(
            self.momentum[0].get(v),
            self.momentum[1].get(v),
            self.momentum[2].get(v),
        )
    }

    /// Velocity `M / D` at a vertex, zero where `D <= 0`.
    #[inline]
    pub fn velocity(&self, v: Vertex) -> Vec3 {
        let d = self.density.get(v);
        if d > 0.0 {
            self.momentum_at(v) / d
        } else {
            Vec3::zeros()
        }
    }

    /// Grid velocity at a world point: the trilinear interpolation of the
    /// vertex velocities, renormalised over the corners that carry density
    /// (so the edge of the hair volume is not pulled toward zero velocity).
    /// `None` when no corner carries density or the point cannot be located.
    pub fn sample_velocity(&self, p_world: &Vec3) -> Option<Vec3> {
        let c = self.density.geometry().locate(p_world)?;
        let w = c.weights();
        let d = self.density.cell_values(c.lower);
        let m = [0, 1, 2].map(|k| self.momentum[k].cell_values(c.lower));
        corner_velocity(&w, &d, &m)
    }

    /// [`VelocityGrid::sample_velocity`] at many points in parallel. An error
    /// names the first point that cannot be located; points without density
    /// around them get `None`.
    pub fn sample_velocities(&self, points_world: &[Vec3]) -> Result<Vec<Option<Vec3>>, GridError> {
        let geometry = self.density.geometry();
        if let Some(i) = points_world.iter().position(|p| geometry.locate(p).is_none()) {
            return Err(geometry
                .try_locate(i, &points_world[i])
                .err()
                .unwrap_or(GridError::BadVertex([0; 3])));
        }
        Ok(points_world.par_iter().map(|p| self.sample_velocity(p)).collect())
    }

    /// Total momentum `sum_v M(v)` (f64, block order).
    pub fn total_momentum(&self) -> [f64; 3] {
        self.momentum.each_ref().map(|g| g.total())
    }

    /// Total density `sum_v D(v)` (the number of points splatted).
    pub fn total_density(&self) -> f64 {
        self.density.total()
    }

    /// Kinetic energy of the grid, `1/2 sum_v |M(v)|^2 / D(v)` over vertices
    /// with `D > 0` (density as mass), in f64.
    pub fn kinetic_energy(&self) -> f64 {
        let blocks = self.density.active_blocks();
        let per_block: Vec<f64> = blocks
            .par_iter()
            .map(|&b| {
                let Some(d) = self.density.block(b) else {
                    return 0.0;
                };
                let m = self.momentum.each_ref().map(|g| g.block(b));
                let mut e = 0.0f64;
                for i in 0..d.len() {
                    if d[i] > 0.0 {
                        let m2: f64 = m
                            .iter()
                            .map(|mk| mk.map_or(0.0, |mk| f64::from(mk[i]).powi(2)))
                            .sum();
                        e += 0.5 * m2 / f64::from(d[i]);
                    }
                }
                e
            })
            .collect();
        per_block.iter().sum()
    }
}
