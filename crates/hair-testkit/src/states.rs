//! Comparisons of states: simulated positions and velocities (`f64`) and
//! logged ones (`f32`).

use hair_core::Vec3;
use hair_sim::V3;

/// The largest coordinate difference between two point sets.
pub fn max_abs_diff(a: &[V3], b: &[V3]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q).amax()).fold(0.0, f64::max)
}

/// The coordinates as bit patterns, so that equality is bitwise.
pub fn bits(a: &[V3]) -> Vec<u64> {
    a.iter().flat_map(|p| p.iter().map(|c| c.to_bits())).collect()
}

/// `f32` coordinates as bit patterns, so that equality is bitwise.
pub fn f32_bits(a: &[Vec3]) -> Vec<u32> {
    a.iter().flat_map(|p| p.iter().map(|c| c.to_bits())).collect()
}
