//! Hard cases of issue 9, each with a measured bound: no error (so no NaN, no
//! speed or strain past the limits), no vertex farther from its root than the
//! strand's length allows, and for undriven cases energy bounded by its
//! initial value.

use hair_core::{Groom, Vec3};
use hair_sim::effects::{StrainLimit, WindParams};
use hair_sim::scene::EffectSpec;
use hair_sim::{Scene, Simulation, V3};
use hair_testkit::scenes::*;
use hair_testkit::states::*;
use hair_testkit::strands;

fn default_scene(dt_s: f64, substeps: u32) -> Scene {
    supplied(vec![
        gravity(),
        springs(5.0, 0.05, 0.02, 1e-4),
        drag(0.5),
        EffectSpec::new(StrainLimit { max_strain: 0.1 }),
    ])
    .dt(dt_s)
    .substeps(substeps)
}

/// Runs `frames` frames and checks the bounds; returns the simulation.
fn run_bounded(scene: &Scene, groom: &Groom, frames: usize, undriven: bool) -> Simulation {
    let mut sim = Simulation::new(scene, groom, &[]).unwrap();
    let mut e0 = None;
    for frame in 0..frames {
        let st = sim.step_frame().unwrap_or_else(|e| panic!("frame {frame}: {e}"));
        let e = st.total_energy_j();
        let e0 = *e0.get_or_insert(e);
        if undriven {
            assert!(
                e <= e0 + 1e-9 * e0.abs().max(1e-9),
                "frame {frame}: energy {e} above {e0}"
            );
        }
    }
    let m = sim.model();
    for s in 0..m.strand_count() {
        let r = m.range(s);
        let root = sim.positions_f64()[r.start];
        for p in &sim.positions_f64()[r.clone()] {
            assert!(p.iter().all(|c| c.is_finite()));
            assert!(
                (p - root).norm() <= m.strand_length[s] * 1.1 + 1e-9,
                "strand {s} overstretched"
            );
        }
    }
    sim
}

#[test]
fn extreme_segment_ratio_1_to_1000_stays_stable() {
    let mut pts = vec![V3::zeros()];
    for i in 1..20 {
        let seg = if i % 2 == 0 { 1e-4 } else { 0.1 };
        let last = pts[pts.len() - 1];
        pts.push(last + V3::new(seg, 0.0, 0.0));
    }
    let groom = Groom::from_strands([pts.iter().map(|p| p.cast::<f32>()).collect::<Vec<_>>()]).unwrap();
    run_bounded(&default_scene(1.0 / 24.0, 4), &groom, 48, true);
}

#[test]
fn two_vertex_and_256_vertex_strands_stay_stable() {
    let short = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.05, 0.0, 0.0)];
    let long: Vec<Vec3> = (0..256).map(|i| Vec3::new(0.002 * i as f32, 0.0, 0.3)).collect();
    let groom = Groom::from_strands([short, long]).unwrap();
    let mut s = default_scene(1.0 / 24.0, 4).kinematic_vertices(1);
    // Strands released horizontally swing fast, and one linearised step per
    // substep stores some stretch energy; with the energy guard it never rises.
    run_bounded(&s, &groom, 48, false);
    s.solver.energy_guard = true;
    run_bounded(&s, &groom, 48, true);
}

#[test]
fn step_sizes_from_1_24_to_1_2400_stay_stable() {
    let groom = strands::sintel_like(20, 16);
    for substeps in [1, 10, 100] {
        run_bounded(&default_scene(1.0 / 24.0, substeps), &groom, 6, true);
    }
}

#[test]
fn wind_of_100_m_s_stays_stable() {
    let groom = strands::sintel_like(30, 16);
    let mut s = default_scene(1.0 / 24.0, 8);
    s.effects.push(EffectSpec::new(WindParams {
        velocity_m_s: V3::new(100.0, 0.0, 0.0),
        turbulence: 0.5,
        rate_per_s: 20.0,
        ..WindParams::default()
    }));
    run_bounded(&s, &groom, 24, false);
}

#[test]
fn every_strand_sharing_one_root_stays_stable() {
    let strands: Vec<Vec<Vec3>> = (0..16)
        .map(|k| {
            let a = k as f32 * 0.4;
            (0..12)
                .map(|i| Vec3::new(a.cos(), 0.0, a.sin()) * (0.02 * i as f32))
                .collect()
        })
        .collect();
    let groom = Groom::from_strands(strands).unwrap();
    let mut s = default_scene(1.0 / 24.0, 4).kinematic_vertices(1);
    run_bounded(&s, &groom, 24, false);
    s.solver.energy_guard = true;
    run_bounded(&s, &groom, 24, true);
}

#[test]
fn groom_far_from_the_origin_moves_like_one_at_the_origin() {
    let near = strands::sintel_like(10, 12);
    let offset = Vec3::new(1e4, 0.0, 0.0);
    let far = near
        .with_positions(near.positions().iter().map(|p| p + offset).collect())
        .unwrap();
    let s = default_scene(1.0 / 24.0, 4);
    let a = run_bounded(&s, &near, 12, true);
    let b = run_bounded(&s, &far, 12, true);
    // f32 storage of the far groom quantises the rest pose at ~1 mm (6% of a
    // 16 mm segment), so the rest shape differs; the motion (displacement from
    // rest) still agrees to under 2 cm on 25 cm strands.
    let disp = |sim: &Simulation, g: &Groom| -> Vec<V3> {
        sim.positions_f64()
            .iter()
            .zip(g.positions())
            .map(|(p, r)| p - r.cast::<f64>())
            .collect()
    };
    let d = max_abs_diff(&disp(&a, &near), &disp(&b, &far));
    assert!(d < 2e-2, "far groom moves differently by {d}");
}

#[test]
fn fast_spinning_head_stays_stable() {
    let s = generated(40, 16)
        .head_keys(HEAD_CENTER, &HALF_TURNS)
        .head_sphere();
    let g = s.generate_groom().unwrap().unwrap();
    run_bounded(&s, &g, 24, false);
}

/// The 100 m/s wind of [`wind_of_100_m_s_stays_stable`], one step per frame,
/// with the energy guard: each step's energy gain is at most the work the
/// wind did on the dynamic vertices, `Σ γ m (w(x, t) - v) · v h` with the
/// air velocity `w` where the step's force took it (start of step) and the
/// end-of-step velocity `v` (the force is implicit in `v`). Gravity and the
/// springs are conservative, drag and damping only take energy out. The
/// default linearised step's excess over the work is printed (measured
/// 5.8e-3 J at 240 steps/s).
#[test]
fn wind_of_100_m_s_adds_no_more_energy_than_its_work() {
    let groom = strands::sintel_like(30, 16);
    let spec = WindParams {
        velocity_m_s: V3::new(100.0, 0.0, 0.0),
        turbulence: 0.5,
        rate_per_s: 20.0,
        ..WindParams::default()
    };
    let wind = spec.wind();
    for (steps_per_s, guard) in [(24.0, true), (240.0, true), (240.0, false)] {
        let h = 1.0 / steps_per_s;
        let mut s = default_scene(h, 1).energy_guard(guard);
        s.effects.push(EffectSpec::new(spec));
        let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
        let mut e = sim.step_frame().unwrap().total_energy_j();
        let (mut worst, mut total_work) = (f64::MIN, 0.0);
        for step in 0..48 {
            let (t, x0) = (sim.time_s(), sim.positions_f64().to_vec());
            let st = sim
                .step_frame()
                .unwrap_or_else(|err| panic!("step {step}: {err}"));
            let m = sim.model();
            let work: f64 = (0..x0.len())
                .filter(|&i| !m.pinned[i])
                .map(|i| {
                    let v = sim.velocities_f64()[i];
                    spec.rate_per_s * m.mass[i] * (wind.air_velocity(&x0[i], t) - v).dot(&v) * h
                })
                .sum();
            let gain = st.total_energy_j() - e;
            total_work += work;
            worst = worst.max(gain - work);
            let tolerance = 1e-9 * e.abs().max(work.abs()).max(1e-9);
            assert!(
                !guard || gain <= work + tolerance,
                "{steps_per_s} steps/s, step {step}: energy rose {gain:e} J, the wind did {work:e} J"
            );
            e = st.total_energy_j();
        }
        println!(
            "wind, {steps_per_s} steps/s, guard {guard}: wind work {total_work:e} J, worst step gain minus work {worst:e} J"
        );
    }
}
