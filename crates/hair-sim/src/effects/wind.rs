//! Wind: drag toward a uniform air velocity with seeded, smooth turbulence,
//! `f_i = γ m_i (w(x_i, t) - v_i)`, implicit in `v`.
//!
//! `w(x, t) = w0 + a |w0| Σ_k d_k sin(κ_k · x - ω_k t + φ_k) / √K` over `K`
//! modes whose directions, wave vectors, frequencies and phases are drawn from
//! the seed (splitmix64), so a run is reproducible bit for bit.
//!
//! The six sines per vertex are most of the wind's cost, and the field
//! varies over `scale_m`, not over the hair's few millimetres: at the start
//! of each step the turbulence is evaluated on a lattice of nodes
//! `scale_m / 16` apart (world multiples of the spacing, so a node's value
//! depends only on where it is and when) over the box of the hair, and each
//! vertex reads it trilinearly. The lattice is used only when it has fewer
//! nodes than half the vertices; a vertex outside it gets the exact
//! formula. The interpolated field keeps the exact one's mean, spread and
//! correlations (tested); both are pure functions of the state, so runs
//! stay bit-identical on any thread count.

use rayon::prelude::*;
use serde::Deserialize;

use super::{Effect, EffectParams, EffectSetup, StepContext, StrandView};
use crate::SimError;
use crate::scene::{Invalid, KeyPath};
use crate::system::StrandSystem;
use crate::transform::V3;

/// Wind as a scene lists it (`kind = "wind"`); [`WindParams::wind`] draws
/// its turbulence modes.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindParams {
    /// Mean air velocity, m/s (`[1, 0, 0]`).
    #[serde(deserialize_with = "crate::scene::vector3::deserialize")]
    pub velocity_m_s: V3,
    /// Turbulence amplitude relative to the mean speed (0.3).
    pub turbulence: f64,
    /// Coupling rate γ, 1/s (2).
    pub rate_per_s: f64,
    /// Turbulence length scale, metres (0.2).
    pub scale_m: f64,
    /// Turbulence time scale, seconds (0.5).
    pub period_s: f64,
    /// Turbulence seed (1).
    pub seed: u64,
}

impl Default for WindParams {
    fn default() -> Self {
        Self {
            velocity_m_s: V3::new(1.0, 0.0, 0.0),
            turbulence: 0.3,
            rate_per_s: 2.0,
            scale_m: 0.2,
            period_s: 0.5,
            seed: 1,
        }
    }
}

impl WindParams {
    /// The wind these parameters describe.
    pub fn wind(&self) -> Wind {
        Wind::new(
            self.velocity_m_s,
            self.turbulence,
            self.rate_per_s,
            self.scale_m,
            self.period_s,
            self.seed,
        )
    }
}

impl EffectParams for WindParams {
    const KIND: &'static str = "wind";

    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        at.finite("velocity_m_s", self.velocity_m_s.as_slice())?;
        at.non_negative("turbulence", self.turbulence)?;
        at.non_negative("rate_per_s", self.rate_per_s)?;
        at.positive("scale_m", self.scale_m)?;
        at.positive("period_s", self.period_s)
    }

    fn build(&self, _: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        Ok(Box::new(self.wind()))
    }
}

const MODES: usize = 6;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Mode {
    direction: V3,
    wave: V3,
    omega: f64,
    phase: f64,
}

/// Lattice spacing as a fraction of the turbulence length scale.
const LATTICE_PER_SCALE: f64 = 16.0;

/// Uniform wind with turbulence.
#[derive(Debug, Clone)]
pub struct Wind {
    /// Mean air velocity, m/s.
    pub velocity_m_s: V3,
    /// Turbulence amplitude relative to the mean speed (0 = steady).
    pub turbulence: f64,
    /// Coupling rate γ, 1/s.
    pub rate_per_s: f64,
    modes: [Mode; MODES],
    scale_m: f64,
    /// The turbulence of this step on a lattice (a cache rebuilt every step).
    lattice: Option<GustLattice>,
}

impl PartialEq for Wind {
    /// The wind's parameters and modes; the lattice is a cache.
    fn eq(&self, o: &Self) -> bool {
        self.velocity_m_s == o.velocity_m_s
            && self.turbulence == o.turbulence
            && self.rate_per_s == o.rate_per_s
            && self.modes == o.modes
            && self.scale_m == o.scale_m
    }
}

/// The air velocity at the nodes of a box lattice, at one time.
#[derive(Debug, Clone)]
struct GustLattice {
    time_s: f64,
    spacing_m: f64,
    /// Node index (world position / spacing) of the lattice's first node.
    first: [i64; 3],
    nodes: [usize; 3],
    /// Air velocity per node, x fastest.
    air: Vec<V3>,
}

impl GustLattice {
    /// The lattice over the box of `x`, grown by one node, or `None` when it
    /// would have `max_nodes` nodes or more (or `x` is empty or not finite).
    fn build(at: &WindAt<'_>, time_s: f64, spacing_m: f64, x: &[V3], max_nodes: usize) -> Option<Self> {
        let (lo, hi) = x
            .par_chunks(4096)
            .map(|c| {
                c.iter().fold(
                    (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)),
                    |(a, b), p| (a.inf(p), b.sup(p)),
                )
            })
            .reduce(
                || (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)),
                |(a, b), (c, d)| (a.inf(&c), b.sup(&d)),
            );
        if !(lo.iter().chain(hi.iter()).all(|c| c.is_finite())) {
            return None;
        }
        let mut first = [0i64; 3];
        let mut nodes = [0usize; 3];
        let mut total = 1usize;
        for k in 0..3 {
            let a = (lo[k] / spacing_m).floor() - 1.0;
            let b = (hi[k] / spacing_m).ceil() + 1.0;
            if b - a >= max_nodes as f64 {
                return None;
            }
            first[k] = a as i64;
            nodes[k] = (b - a) as usize + 1;
            total = total.checked_mul(nodes[k])?;
        }
        if total >= max_nodes {
            return None;
        }
        let mut air = vec![V3::zeros(); total];
        air.par_chunks_mut(nodes[0]).enumerate().for_each(|(row, out)| {
            let (j, k) = (row % nodes[1], row / nodes[1]);
            for (i, o) in out.iter_mut().enumerate() {
                let node = [first[0] + i as i64, first[1] + j as i64, first[2] + k as i64];
                *o = at.air_velocity(&V3::from(node.map(|n| n as f64 * spacing_m)));
            }
        });
        Some(Self {
            time_s,
            spacing_m,
            first,
            nodes,
            air,
        })
    }

    /// The trilinear air velocity at `p`, `None` outside the lattice.
    #[inline]
    fn sample(&self, p: &V3) -> Option<V3> {
        let mut cell = [0usize; 3];
        let mut f = [0.0; 3];
        for k in 0..3 {
            let g = p[k] / self.spacing_m - self.first[k] as f64;
            if !(g >= 0.0 && g < (self.nodes[k] - 1) as f64) {
                return None;
            }
            // 0 <= g < 2^53 here, so truncation is the floor.
            cell[k] = g as usize;
            f[k] = g - cell[k] as f64;
        }
        let (nx, nxy) = (self.nodes[0], self.nodes[0] * self.nodes[1]);
        let base = cell[0] + cell[1] * nx + cell[2] * nxy;
        let mut out = V3::zeros();
        for c in 0..8 {
            let d = [c & 1, (c >> 1) & 1, c >> 2];
            let w: f64 = (0..3)
                .map(|k| if d[k] == 1 { f[k] } else { 1.0 - f[k] })
                .product();
            out += self.air[base + d[0] + d[1] * nx + d[2] * nxy] * w;
        }
        Some(out)
    }
}

fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

impl Wind {
    /// Wind with turbulence modes of length scale `scale_m` and time scale
    /// `period_s`, drawn from `seed`.
    pub fn new(
        velocity_m_s: V3,
        turbulence: f64,
        rate_per_s: f64,
        scale_m: f64,
        period_s: f64,
        seed: u64,
    ) -> Self {
        let mut st = seed;
        let unit = |st: &mut u64| {
            let z = 2.0 * splitmix(st) - 1.0;
            let a = std::f64::consts::TAU * splitmix(st);
            let r = (1.0 - z * z).max(0.0).sqrt();
            V3::new(r * a.cos(), r * a.sin(), z)
        };
        let modes = std::array::from_fn(|_| Mode {
            direction: unit(&mut st),
            wave: unit(&mut st) * (std::f64::consts::TAU / scale_m.max(1e-9) * (0.5 + splitmix(&mut st))),
            omega: std::f64::consts::TAU / period_s.max(1e-9) * (0.5 + splitmix(&mut st)),
            phase: std::f64::consts::TAU * splitmix(&mut st),
        });
        Self {
            velocity_m_s,
            turbulence,
            rate_per_s,
            modes,
            scale_m,
            lattice: None,
        }
    }

    /// Builds the lattice of the step starting at `time_s` over positions
    /// `x` (or drops it when the exact formula is cheaper).
    fn prepare_lattice(&mut self, time_s: f64, x: &[V3]) {
        self.lattice = None;
        if self.turbulence == 0.0 {
            return;
        }
        let at = self.at_time(time_s);
        let spacing = self.scale_m / LATTICE_PER_SCALE;
        self.lattice = GustLattice::build(&at, time_s, spacing, x, x.len() / 2);
    }

    /// Air velocity at `x` and time `t`.
    pub fn air_velocity(&self, x: &V3, t: f64) -> V3 {
        self.at_time(t).air_velocity(x)
    }

    /// What [`Self::air_velocity`] computes once per time `t` rather than
    /// once per vertex: the gust amplitude and each mode's `ω t`.
    fn at_time(&self, t: f64) -> WindAt<'_> {
        WindAt {
            wind: self,
            amp: self.turbulence * self.velocity_m_s.norm() / (MODES as f64).sqrt(),
            omega_t: self.modes.map(|m| m.omega * t),
        }
    }
}

/// A [`Wind`] at one time.
struct WindAt<'a> {
    wind: &'a Wind,
    /// `a |w0| / √K`.
    amp: f64,
    /// `ω_k t` per mode.
    omega_t: [f64; MODES],
}

impl WindAt<'_> {
    /// Air velocity at `x`: the same operations in the same order as the
    /// formula of [`Wind`] (the modes summed from zero, in order), so the
    /// same bits at any time.
    #[inline]
    fn air_velocity(&self, x: &V3) -> V3 {
        let w = self.wind;
        if w.turbulence == 0.0 {
            return w.velocity_m_s;
        }
        let mut gust = V3::zeros();
        for (m, omega_t) in w.modes.iter().zip(&self.omega_t) {
            gust += m.direction * (m.wave.dot(x) - omega_t + m.phase).sin();
        }
        w.velocity_m_s + gust * self.amp
    }
}

impl Effect for Wind {
    fn name(&self) -> &'static str {
        WindParams::KIND
    }

    fn begin_step(&mut self, time_s: f64, x: &[V3]) {
        self.prepare_lattice(time_s, x);
    }

    fn add_forces(&self, ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        let at = self.at_time(ctx.time_s);
        let lattice = self.lattice.as_ref().filter(|l| l.time_s == ctx.time_s);
        for i in 0..s.x.len() {
            let c = self.rate_per_s * s.mass[i];
            let air = lattice
                .and_then(|l| l.sample(&s.x[i]))
                .unwrap_or_else(|| at.air_velocity(&s.x[i]));
            sys.force[i] += (air - s.v[i]) * c;
            sys.add_diagonal_damping(i, c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pearson correlation of paired samples.
    fn correlation(pairs: &[(f64, f64)]) -> f64 {
        let n = pairs.len() as f64;
        let (ma, mb) = pairs
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
        let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
        for (a, b) in pairs {
            ab += (a - ma) * (b - mb);
            aa += (a - ma) * (a - ma);
            bb += (b - mb) * (b - mb);
        }
        ab / (aa * bb).sqrt()
    }

    /// Mean and RMS (about the mean) of each component, and the correlation
    /// of the x component at a spatial lag `dx` and a time lag `dt`, over a
    /// box of points and many steps; `air(t, points)` gives the field.
    fn statistics(air: &mut dyn FnMut(f64, &[V3]) -> Vec<V3>, dx: f64, dt: f64) -> [f64; 8] {
        let points: Vec<V3> = (0..1500)
            .map(|i| {
                let a = i as f64;
                V3::new(
                    (a * 0.618).fract() * 0.4,
                    1.4 + (a * 0.382).fract() * 0.5,
                    (a * 0.137).fract() * 0.4,
                )
            })
            .collect();
        let shifted: Vec<V3> = points.iter().map(|p| p + V3::new(dx, 0.0, 0.0)).collect();
        let steps = 72;
        let lag = (dt * 144.0).round() as usize;
        let (mut all, mut space, mut time) = (Vec::new(), Vec::new(), Vec::new());
        let mut history: Vec<Vec<V3>> = Vec::new();
        for s in 0..steps + lag {
            let t = s as f64 / 144.0;
            let u = air(t, &points);
            if s < steps {
                let ux = air(t, &shifted);
                all.extend(u.iter().copied());
                space.extend(u.iter().zip(&ux).map(|(a, b)| (a.x, b.x)));
            }
            if s >= lag {
                time.extend(history[s - lag].iter().zip(&u).map(|(a, b)| (a.x, b.x)));
            }
            history.push(u);
        }
        let n = all.len() as f64;
        let mean: V3 = all.iter().sum::<V3>() / n;
        let var: V3 = all
            .iter()
            .map(|a| (a - mean).component_mul(&(a - mean)))
            .sum::<V3>()
            / n;
        [
            mean.x,
            mean.y,
            mean.z,
            var.x.sqrt(),
            var.y.sqrt(),
            var.z.sqrt(),
            correlation(&space),
            correlation(&time),
        ]
    }

    #[test]
    fn the_lattice_keeps_the_statistics_of_the_exact_turbulence() {
        let w = WindParams {
            velocity_m_s: V3::new(1.5, 0.0, 0.5),
            turbulence: 0.5,
            ..WindParams::default()
        }
        .wind();
        let exact = w.clone();
        let mut used = 0;
        let mut far = [1.0; 2];
        for (dx, dt) in [(0.02, 0.05), (0.1, 0.25)] {
            let mut lattice = |t: f64, p: &[V3]| -> Vec<V3> {
                // The lattice over the points' box, however few they are.
                let at = w.at_time(t);
                let spacing = w.scale_m / LATTICE_PER_SCALE;
                let l = GustLattice::build(&at, t, spacing, p, usize::MAX).expect("a lattice");
                p.iter()
                    .map(|q| {
                        used += 1;
                        l.sample(q).unwrap_or_else(|| at.air_velocity(q))
                    })
                    .collect()
            };
            let fast = statistics(&mut lattice, dx, dt);
            let mut direct = |t: f64, p: &[V3]| p.iter().map(|q| exact.air_velocity(q, t)).collect();
            let reference = statistics(&mut direct, dx, dt);
            println!("lattice {fast:.4?}\nexact   {reference:.4?}");
            // The means within 5% of the mean speed, the spreads and
            // correlations within 5% of their own values.
            let speed = exact.velocity_m_s.norm();
            for k in 0..3 {
                assert!(
                    (fast[k] - reference[k]).abs() < 0.05 * speed,
                    "{fast:?}\n{reference:?}"
                );
            }
            for k in 3..8 {
                assert!(
                    (fast[k] - reference[k]).abs() <= 0.05 * reference[k].abs(),
                    "{k}: {fast:?}\n{reference:?}"
                );
            }
            // Real turbulence: a spread, and correlations that fall with the lag.
            assert!(
                reference[3] > 0.1 && reference[6] < 0.999 && reference[7] < 0.999,
                "{reference:?}"
            );
            far = [reference[6], reference[7]];
        }
        assert!(
            far[0] < 0.9 && far[1] < 0.9,
            "the longer lags decorrelate: {far:?}"
        );
        assert!(used > 0);
    }

    #[test]
    fn the_lattice_is_skipped_where_it_would_cost_more() {
        let mut w = WindParams::default().wind();
        // A few vertices spread over metres: more nodes than vertices.
        let x: Vec<V3> = (0..100).map(|i| V3::new(i as f64 * 0.05, 0.0, 0.0)).collect();
        w.prepare_lattice(0.0, &x);
        assert!(w.lattice.is_none());
        let x = vec![V3::new(f64::NAN, 0.0, 0.0); 1000];
        w.prepare_lattice(0.0, &x);
        assert!(w.lattice.is_none(), "no lattice over non-finite positions");
    }

    #[test]
    fn turbulence_is_seeded_and_averages_to_the_mean() {
        let a = Wind::new(V3::new(2.0, 0.0, 0.0), 0.5, 1.0, 0.1, 0.5, 7);
        let b = Wind::new(V3::new(2.0, 0.0, 0.0), 0.5, 1.0, 0.1, 0.5, 7);
        let c = Wind::new(V3::new(2.0, 0.0, 0.0), 0.5, 1.0, 0.1, 0.5, 8);
        let p = V3::new(0.03, 0.2, -0.1);
        assert_eq!(a.air_velocity(&p, 0.3), b.air_velocity(&p, 0.3));
        assert_ne!(a.air_velocity(&p, 0.3), c.air_velocity(&p, 0.3));
        let n = 20000;
        let mean: V3 = (0..n).map(|k| a.air_velocity(&p, k as f64 * 0.0137)).sum::<V3>() / n as f64;
        assert!((mean - a.velocity_m_s).norm() < 0.05, "{mean}");
    }
}
