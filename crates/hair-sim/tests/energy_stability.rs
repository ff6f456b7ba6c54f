//! Energy stability of the backward-Euler step at coarse and fine steps
//! (issue 9): with damping and no forcing (no wind, no head motion) the
//! total energy of undriven strands never rises from one step to the next,
//! at 1, 2, 8 and 100 steps per 1/24 s frame, on both linear solvers.
//!
//! One linearised backward-Euler step alone gains energy on these strands
//! at coarse steps (25-170x the rest-pose energy at one step per frame, see
//! docs/hard_cases.md); the line search on the incremental potential
//! (`solver::LineSearch`, `[solver] energy_guard = true`) is what keeps
//! them monotone; the last test checks that without it they do gain.

use hair_core::Groom;
use hair_sim::effects::Springs;
use hair_sim::scene::{EffectSpec, LinearSolver};
use hair_sim::{Simulation, V3};
use hair_testkit::scenes::*;

const FRAME_S: f64 = 1.0 / 24.0;

/// Horizontal strands with their root at the origin: straight, a zigzag
/// folding back at every vertex, and a hairpin whose two halves are 1 µm apart.
fn strands() -> Vec<(&'static str, Vec<V3>)> {
    let seg = 0.02;
    let straight: Vec<V3> = (0..12).map(|i| V3::new(seg * i as f64, 0.0, 0.0)).collect();
    let zigzag: Vec<V3> = (0..12).map(|i| V3::new(seg * (i % 2) as f64, 0.0, 0.0)).collect();
    let near_hairpin: Vec<V3> = (0..17)
        .map(|i: i32| {
            let z = if i > 8 { 1e-6 } else { 0.0 };
            V3::new(seg * f64::from(8 - (8 - i).abs()), 0.0, z)
        })
        .collect();
    vec![
        ("straight", straight),
        ("zigzag", zigzag),
        ("near-hairpin", near_hairpin),
    ]
}

/// Gravity, the default damped springs and drag, at `steps` steps per frame
/// (one step per reported frame, so every step's energy is seen).
fn undriven(steps: u32, solver: LinearSolver, energy_guard: bool) -> hair_sim::Scene {
    supplied(vec![gravity(), EffectSpec::new(Springs::default()), drag(0.5)])
        .dt(FRAME_S / f64::from(steps))
        .substeps(1)
        .linear_solver(solver)
        .energy_guard(energy_guard)
        .kinematic_vertices(1)
}

/// Steps `seconds` of simulated time and returns the largest rise of the
/// total energy from one step to the next, relative to the tolerance
/// `1e-12 |E| + 1e-15 J` (so a value <= 1 passes), and the first and final
/// energies; with `energy_guard` every step is asserted within the tolerance.
fn worst_rise(
    name: &str,
    strand: &[V3],
    steps: u32,
    solver: LinearSolver,
    seconds: f64,
    energy_guard: bool,
) -> (f64, f64, f64) {
    let groom = Groom::from_strands([strand.iter().map(|p| p.cast::<f32>()).collect::<Vec<_>>()]).unwrap();
    let mut sim = Simulation::new(&undriven(steps, solver, energy_guard), &groom, &[]).unwrap();
    let mut prev = sim.step_frame().unwrap().total_energy_j();
    let first = prev;
    let n = (seconds / FRAME_S * f64::from(steps)).round() as u32;
    let mut worst = 0.0f64;
    for step in 1..n {
        let st = sim.step_frame().unwrap();
        let e = st.total_energy_j();
        assert!(
            e.is_finite(),
            "{name}, {steps} steps/frame, step {step}: energy {e}"
        );
        let tol = 1e-12 * prev.abs() + 1e-15;
        worst = worst.max((e - prev) / tol);
        assert!(
            !energy_guard || e <= prev + tol,
            "{name}, {steps} steps/frame, {solver:?}, step {step}: energy rose from {prev:e} to {e:e} J"
        );
        prev = e;
    }
    (worst, first, prev)
}

#[test]
fn undriven_strands_never_gain_energy_at_any_step_length() {
    for solver in [LinearSolver::Banded, LinearSolver::Sparse] {
        for (name, strand) in strands() {
            for steps in [1, 2, 8, 100] {
                let seconds = if steps == 100 { 0.5 } else { 2.0 };
                let (worst, first, last) = worst_rise(name, &strand, steps, solver, seconds, true);
                // Something happened: gravity pulled the strand down.
                assert!(last < first, "{name}, {steps} steps/frame: nothing moved");
                println!(
                    "{solver:?} {name} {steps} steps/frame: worst rise {worst:.3} tol, E {first:e} -> {last:e} J"
                );
            }
        }
    }
}

/// The guard is what bounds the energy: the plain linearised step (the
/// default, `energy_guard = false`) gains energy on the horizontal strand
/// at one step per frame.
#[test]
fn without_the_guard_the_linearised_step_gains_energy_at_one_step_per_frame() {
    let (name, strand) = &strands()[0];
    let (worst, first, last) = worst_rise(name, strand, 1, LinearSolver::Banded, 2.0, false);
    println!("unguarded {name} 1 step/frame: worst rise {worst:.3e} tol, E {first:e} -> {last:e} J");
    assert!(worst > 1.0, "the unguarded step never gained energy: {worst}");
}
