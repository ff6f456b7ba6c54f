//! Wind: drag toward a uniform air velocity with seeded, smooth turbulence,
//! `f_i = γ m_i (w(x_i, t) - v_i)`, implicit in `v`.
//!
//! `w(x, t) = w0 + a |w0| Σ_k d_k sin(κ_k · x - ω_k t + φ_k) / √K` over `K`
//! modes whose directions, wave vectors, frequencies and phases are drawn from
//! the seed (splitmix64), so a run is reproducible bit for bit.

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

/// Uniform wind with turbulence.
#[derive(Debug, Clone, PartialEq)]
pub struct Wind {
    /// Mean air velocity, m/s.
    pub velocity_m_s: V3,
    /// Turbulence amplitude relative to the mean speed (0 = steady).
    pub turbulence: f64,
    /// Coupling rate γ, 1/s.
    pub rate_per_s: f64,
    modes: [Mode; MODES],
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
        }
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

    fn add_forces(&self, ctx: &StepContext<'_>, s: &StrandView<'_>, sys: &mut StrandSystem) {
        let at = self.at_time(ctx.time_s);
        for i in 0..s.x.len() {
            let c = self.rate_per_s * s.mass[i];
            sys.force[i] += (at.air_velocity(&s.x[i]) - s.v[i]) * c;
            sys.add_diagonal_damping(i, c);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
