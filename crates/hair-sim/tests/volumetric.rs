//! The volumetric effects of issue 5: velocity smoothing (paper 5.1,
//! Figure 4) and density targets (paper 5.2, Figure 5), and the stepper
//! building their grids only when asked, once per step.
#![cfg(feature = "volumetric")]

use hair_core::{Groom, Vec3};
use hair_grid::{GridGeometry, SparseGrid, VelocityGrid};
use hair_sim::effects::WindParams;
use hair_sim::interpenetration::close_segment_pairs;
use hair_sim::scene::EffectSpec;
use hair_sim::volume::momentum_conserving_targets;
use hair_sim::{Scene, SimError, Simulation, Stage, V3};
use hair_testkit::scenes::*;
use hair_testkit::states::*;
use hair_testkit::strands::{LocksParams, TwoLocks, parallel_locks};
use hair_testkit::threads::with_threads;

fn locks(strands_per_lock: usize, vertices: usize, separation_m: f32) -> TwoLocks {
    parallel_locks(&LocksParams {
        strands_per_lock,
        vertices,
        length_m: 0.2,
        lock_radius_m: 0.01,
        separation_m,
    })
    .unwrap()
}

/// Lock A moving along +x and lock B along -x, faster toward the tips.
fn opposing_velocities(sim: &mut Simulation, l: &TwoLocks, speed: f64) {
    let mut st = sim.state();
    for s in 0..l.groom.strand_count() {
        let r = l.groom.strand_range(s);
        let sign = if l.lock_a.contains(&s) { 1.0 } else { -1.0 };
        let n = r.len();
        for (k, i) in r.enumerate() {
            if !sim.model().pinned[i] {
                st.velocities[i] = V3::x() * (sign * speed * k as f64 / (n - 1) as f64);
            }
        }
    }
    sim.restore(&st).unwrap();
}

fn momentum(v: &[V3], m: &[f64]) -> V3 {
    v.iter().zip(m).map(|(v, m)| v * *m).sum()
}

fn kinetic(v: &[V3], m: &[f64]) -> f64 {
    v.iter().zip(m).map(|(v, m)| 0.5 * m * v.norm_squared()).sum()
}

#[test]
fn a_scene_without_volumetric_effects_builds_no_grid() {
    let l = locks(8, 8, 0.04);
    let s = supplied(vec![gravity(), springs(5.0, 0.05, 0.02, 1e-4)]).substeps(4);
    let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
    assert!(!sim.needs().density_grid && !sim.needs().velocity_grid);
    for _ in 0..2 {
        let st = sim.step_frame().unwrap();
        assert!(!st.stages.contains(&Stage::DensityGrid) && !st.stages.contains(&Stage::VelocityGrid));
        assert_eq!(st.times.grids_s, 0.0);
        assert_eq!(st.density_target_energy, None);
    }
    assert_eq!(sim.grid_counters(), Default::default());
    assert!(!sim.has_density_target());
    assert!(matches!(
        sim.set_density_target(&[Vec3::zeros()]),
        Err(SimError::Parameter { .. })
    ));
}

#[test]
fn smoothing_and_target_at_one_cell_splat_density_once_per_step() {
    let l = locks(8, 8, 0.04);
    let substeps = 4;
    let s = supplied(vec![
        springs(5.0, 0.05, 0.02, 1e-4),
        smoothing(0.01, 5.0, 1),
        density_target(0.01, 0.01, false, 1),
    ])
    .substeps(substeps);
    let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
    // Stepping before the caller loaded the target is a typed error.
    assert!(matches!(sim.step_frame(), Err(SimError::Parameter { .. })));
    assert_eq!(sim.frame(), 0);
    sim.set_density_target(l.groom.positions()).unwrap();
    let frames = 3;
    for _ in 0..frames {
        let st = sim.step_frame().unwrap();
        assert_eq!(
            st.stages[..3],
            [Stage::DensityGrid, Stage::VelocityGrid, Stage::Forces],
            "{:?}",
            st.stages
        );
        assert!(st.density_target_energy.is_some());
        // The profile names the parts that ran and nothing else, and they
        // add up to no more than the stage.
        let p = st.times.grid_parts;
        assert!(
            p.splat_s > 0.0 && p.smoothing_s > 0.0 && p.sampling_s > 0.0,
            "{p:?}"
        );
        assert!(p.target_s > 0.0 && p.report_s > 0.0, "{p:?}");
        let sum: f64 = p.parts().iter().map(|(_, x)| x).sum();
        assert!(
            sum <= st.times.grids_s * (1.0 + 1e-9),
            "{sum} > {}",
            st.times.grids_s
        );
        let effects: Vec<&str> = st.times.forces_by_effect().map(|(k, _)| k).collect();
        assert_eq!(effects, ["springs", "smoothing", "density_target"]);
    }
    let c = sim.grid_counters();
    let steps = u64::from(substeps) * frames;
    assert_eq!(c.steps_with_grids, steps);
    assert_eq!(c.density_splats, steps, "{c:?}");
    assert_eq!(c.momentum_splats, steps);
    // The target is splatted once per level, the energy report once per frame.
    assert_eq!(c.target_splats, 1);
    assert_eq!(c.report_splats, frames);

    // Different cell sizes cannot share: two density splats per step.
    let s2 = supplied(vec![
        smoothing(0.01, 5.0, 1),
        density_target(0.01, 0.005, false, 1),
    ])
    .substeps(substeps);
    let mut sim2 = Simulation::new(&s2, &l.groom, &[]).unwrap();
    sim2.set_density_target(l.groom.positions()).unwrap();
    sim2.step_frame().unwrap();
    assert_eq!(sim2.grid_counters().density_splats, 2 * u64::from(substeps));
}

#[test]
fn smoothing_conserves_momentum_and_never_raises_kinetic_energy() {
    let l = locks(16, 12, 0.01);
    let x: Vec<Vec3> = l.groom.positions().to_vec();
    // A swirling, lock-dependent velocity field.
    let v: Vec<V3> = x
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let p = p.cast::<f64>();
            V3::new(
                (40.0 * p.y).sin() + if i % 7 == 0 { 0.5 } else { -0.2 },
                0.3 * (60.0 * p.x).cos(),
                0.1,
            )
        })
        .collect();
    let v32: Vec<Vec3> = v.iter().map(|v| v.cast()).collect();
    let mass: Vec<f64> = (0..x.len())
        .map(|i| 1e-7 * (1.0 + 0.3 * (i % 5) as f64))
        .collect();
    for passes in [0, 1, 3] {
        // On the grid: the filter keeps total momentum and density, and cannot raise kinetic energy.
        let mut grid = VelocityGrid::new(SparseGrid::new(GridGeometry::new(Vec3::zeros(), 0.004).unwrap()));
        grid.splat(&x, &v32).unwrap();
        let smooth = grid.smoothed(passes).unwrap();
        let (m0, m1) = (grid.total_momentum(), smooth.total_momentum());
        for k in 0..3 {
            assert!(
                (m0[k] - m1[k]).abs() <= 1e-5 * m0[k].abs().max(1.0),
                "{m0:?} {m1:?}"
            );
        }
        assert!(smooth.kinetic_energy() <= grid.kinetic_energy() * (1.0 + 1e-6));
        // On the particles: the implicit drag step toward the targets.
        let sampled: Vec<V3> = x
            .iter()
            .zip(&v)
            .map(|(p, vi)| smooth.sample_velocity(p).map_or(*vi, |u| u.cast()))
            .collect();
        let (u, guard) = momentum_conserving_targets(sampled, &v, &mass);
        assert!(guard > 0.0 && guard <= 1.0);
        for hr in [0.01, 1.0, 1e6] {
            let vp: Vec<V3> = v.iter().zip(&u).map(|(v, u)| (v + u * hr) / (1.0 + hr)).collect();
            let (p0, p1) = (momentum(&v, &mass), momentum(&vp, &mass));
            assert!((p0 - p1).norm() <= 1e-12 * p0.norm().max(1e-9), "{p0} {p1}");
            assert!(kinetic(&vp, &mass) <= kinetic(&v, &mass) * (1.0 + 1e-12));
            if passes > 0 && hr >= 1.0 {
                assert!(
                    kinetic(&vp, &mass) < 0.95 * kinetic(&v, &mass),
                    "smoothing did nothing"
                );
            }
        }
    }

    // In the stepper (smoothing the only effect, head at rest): kinetic energy never rises.
    // No springs hold the strands together here: lift the strain limit.
    let mut s = supplied(vec![smoothing(0.004, 30.0, 1)]).substeps(2);
    s.limits.max_strain = 1e9;
    let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
    let mut st = sim.state();
    for (i, vi) in v.iter().enumerate() {
        if !sim.model().pinned[i] {
            st.velocities[i] = *vi;
        }
    }
    sim.restore(&st).unwrap();
    let m = sim.model().mass.clone();
    let mut ke = kinetic(sim.velocities_f64(), &m);
    for _ in 0..6 {
        let f = sim.step_frame().unwrap();
        assert!(
            f.kinetic_energy_j <= ke * (1.0 + 1e-12),
            "{} > {ke}",
            f.kinetic_energy_j
        );
        ke = f.kinetic_energy_j;
    }
}

#[test]
fn drag_from_zero_to_huge_is_stable_at_a_frame_step() {
    let l = locks(12, 10, 0.0);
    for rate in [0.0, 1.0, 1e3, 1e6, 1e12] {
        let s = supplied(vec![springs(5.0, 0.05, 0.02, 1e-4), smoothing(0.01, rate, 2)]).substeps(1);
        let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
        opposing_velocities(&mut sim, &l, 1.0);
        let v0 = sim.velocities_f64().iter().map(|v| v.norm()).fold(0.0, f64::max);
        for _ in 0..12 {
            let f = sim.step_frame().unwrap_or_else(|e| panic!("rate {rate}: {e}"));
            assert!(f.max_speed_m_s <= 2.0 * v0, "rate {rate}: {}", f.max_speed_m_s);
        }
    }
}

#[test]
fn the_target_force_of_a_groom_toward_its_own_density_is_zero() {
    let l = locks(8, 10, 0.04);
    for cell in [0.003, 0.01] {
        let s = supplied(vec![density_target(10.0, cell, false, 1)]).substeps(2);
        let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
        sim.set_density_target(l.groom.positions()).unwrap();
        assert_eq!(sim.density_target_energy().unwrap(), Some(0.0));
        let x0 = sim.positions_f64().to_vec();
        let f = sim.step_frame().unwrap();
        assert_eq!(f.max_speed_m_s, 0.0);
        assert_eq!(f.density_target_energy, Some(0.0));
        assert_eq!(sim.positions_f64(), &x0[..]);
    }
}

/// Figure 4: two locks driven through each other; returns crossings per frame.
fn figure4(with_smoothing: bool) -> Vec<usize> {
    let l = locks(24, 12, 0.04);
    let mut effects = vec![springs(5.0, 0.05, 0.02, 1e-4), drag(0.5)];
    if with_smoothing {
        effects.push(smoothing(0.01, 60.0, 2));
    }
    let s = supplied(effects).substeps(4);
    let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
    opposing_velocities(&mut sim, &l, 1.5);
    (0..12)
        .map(|_| {
            sim.step_frame().unwrap();
            close_segment_pairs(sim.positions_f64(), &l.groom, &l.lock_a, &l.lock_b, 1e-3)
        })
        .collect()
}

#[test]
fn figure4_smoothing_halves_the_crossings_between_locks() {
    let without = figure4(false);
    let with = figure4(true);
    let (sw, sm): (usize, usize) = (without.iter().sum(), with.iter().sum());
    println!(
        "figure 4 crossings per frame without smoothing {without:?} (sum {sw}), with {with:?} (sum {sm})"
    );
    assert!(sw > 0, "the locks never met: {without:?}");
    assert!(2 * sm <= sw, "with smoothing {sm} vs without {sw}");
    assert!(2 * with.iter().max().unwrap() <= *without.iter().max().unwrap());
}

/// A wind-blown run of `groom`: positions after `frames` frames.
fn wind_blown(groom: &Groom, speed: f64, frames: usize) -> Vec<Vec3> {
    let wind = EffectSpec::new(WindParams {
        velocity_m_s: V3::new(speed, 0.0, 0.0),
        turbulence: 0.0,
        rate_per_s: 5.0,
        ..WindParams::default()
    });
    let s = supplied(vec![springs(5.0, 0.01, 0.005, 1e-4), wind]).substeps(4);
    let mut sim = Simulation::new(&s, groom, &[]).unwrap();
    for _ in 0..frames {
        sim.step_frame().unwrap();
    }
    sim.positions().to_vec()
}

/// Figure 5: springs, density target and drag only; `E` per frame (frame 0 first).
fn figure5(groom: &Groom, goal: &[Vec3], coarse_to_fine: bool, frames: usize) -> Vec<f64> {
    figure5_with(groom, goal, coarse_to_fine, frames, 20.0, 0.006, 20.0)
}

fn figure5_with(
    groom: &Groom,
    goal: &[Vec3],
    coarse_to_fine: bool,
    frames: usize,
    k: f64,
    cell: f64,
    rate: f64,
) -> Vec<f64> {
    let s = supplied(vec![
        springs(5.0, 0.01, 0.005, 1e-4),
        drag(rate),
        density_target(k, cell, coarse_to_fine, 4),
    ])
    .substeps(4);
    let mut sim = Simulation::new(&s, groom, &[]).unwrap();
    sim.set_density_target(goal).unwrap();
    let mut e = vec![sim.density_target_energy().unwrap().unwrap()];
    for _ in 0..frames {
        let f = sim.step_frame().unwrap();
        e.push(f.density_target_energy.unwrap());
    }
    e
}

#[test]
fn figure5_density_target_pulls_the_start_shape_to_the_density_target() {
    let l = locks(12, 12, 0.03);
    // Tips move about 5 cm from the start shape: several fine cells.
    let goal = wind_blown(&l.groom, 0.1, 24);
    let e = figure5(&l.groom, &goal, true, 48);
    println!("figure 5 E per frame (fine grid): {e:?}");
    let (e0, last) = (e[0], e[e.len() - 1]);
    assert!(e0 > 0.0);
    assert!(last <= 0.2 * e0, "E fell from {e0} to {last} only");
    // Settled: the last frames change E by little.
    let tail = &e[e.len() - 6..];
    let spread =
        tail.iter().cloned().fold(f64::MIN, f64::max) - tail.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread <= 0.05 * e0, "not settled: {tail:?}");
}

#[test]
fn figure5_coarse_to_fine_beats_a_single_fine_grid_on_a_large_change() {
    let l = locks(12, 12, 0.03);
    // Tips move about 10 cm: far beyond the fine cells' reach.
    let goal = wind_blown(&l.groom, 0.3, 24);
    let fine = figure5(&l.groom, &goal, false, 40);
    let c2f = figure5(&l.groom, &goal, true, 40);
    println!("figure 5, large change: fine {fine:?}\ncoarse-to-fine {c2f:?}");
    let best = |e: &[f64]| e.iter().cloned().fold(f64::MAX, f64::min);
    let (ef, ec) = (fine[fine.len() - 1], c2f[c2f.len() - 1]);
    // A lower final E, or the fine run's best E reached sooner.
    let sooner = c2f.iter().position(|&x| x <= best(&fine)).unwrap_or(usize::MAX)
        < fine.iter().position(|&x| x <= best(&fine)).unwrap_or(usize::MAX);
    assert!(ec < ef || sooner, "coarse-to-fine {ec} vs fine {ef}");
}

#[test]
fn volumetric_steps_are_bit_identical_on_one_and_two_threads_and_resume() {
    let l = locks(16, 10, 0.03);
    let goal = wind_blown(&l.groom, 2.0, 6);
    let s = supplied(vec![
        springs(5.0, 0.01, 0.005, 1e-4),
        smoothing(0.008, 10.0, 1),
        density_target(1.0, 0.004, true, 3),
    ])
    .substeps(2);
    let run = |threads| {
        with_threads(threads, || {
            let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
            sim.set_density_target(&goal).unwrap();
            opposing_velocities(&mut sim, &l, 0.5);
            let mut energies = Vec::new();
            for _ in 0..6 {
                energies.push(sim.step_frame().unwrap().density_target_energy.unwrap().to_bits());
            }
            (bits(sim.positions_f64()), energies, sim.state())
        })
    };
    let (a, ea, _) = run(1);
    let (b, eb, _) = run(2);
    assert_eq!(a, b);
    assert_eq!(ea, eb);

    // Resume from a snapshot (schedule included) continues bit-identically.
    let mut sim = Simulation::new(&s, &l.groom, &[]).unwrap();
    sim.set_density_target(&goal).unwrap();
    opposing_velocities(&mut sim, &l, 0.5);
    for _ in 0..3 {
        sim.step_frame().unwrap();
    }
    let snap = sim.state();
    assert!(snap.density_target_schedule.is_some());
    let mut again = Simulation::new(&s, &l.groom, &[]).unwrap();
    again.set_density_target(&goal).unwrap();
    again.restore(&snap).unwrap();
    for _ in 0..3 {
        sim.step_frame().unwrap();
        again.step_frame().unwrap();
    }
    assert_eq!(bits(sim.positions_f64()), bits(again.positions_f64()));
    assert_eq!(bits(sim.positions_f64()), a);
}

#[test]
fn scene_keys_parse_and_out_of_range_values_name_the_key() {
    let base = r#"
        frames = 2
        [groom]
        path = "g.tfx"
        [[effects]]
        kind = "springs"
        [[effects]]
        kind = "smoothing"
        cell_size_m = 0.01
        rate_per_s = 20.0
        passes = 2
        [[effects]]
        kind = "density_target"
        source = { log = "windy.mcap", frame = 40 }
        strength = 0.5
        cell_size_m = 0.005
        coarse_to_fine = true
        levels = 3
    "#;
    let s = Scene::from_toml_str(base, "t.toml").unwrap();
    assert_eq!(
        s.effects[1],
        smoothing(0.01, 20.0, 2),
        "smoothing parsed as {:?}",
        s.effects[1]
    );
    let srcs = s.density_target_sources();
    assert_eq!(srcs.len(), 1);
    assert_eq!(srcs[0].0, 2);
    assert_eq!(srcs[0].1.log.as_deref(), Some("windy.mcap"));
    assert_eq!(srcs[0].1.frame, Some(40));
    let groom = Scene::from_toml_str(
        &base.replace(
            r#"{ log = "windy.mcap", frame = 40 }"#,
            r#"{ groom = "styled.tfx" }"#,
        ),
        "t.toml",
    )
    .unwrap();
    assert_eq!(
        groom.density_target_sources()[0].1.groom.as_deref(),
        Some("styled.tfx")
    );
    let bad = [
        (
            "cell_size_m = 0.01",
            "cell_size_m = 0.0",
            "effects[1].cell_size_m",
        ),
        ("rate_per_s = 20.0", "rate_per_s = -1.0", "effects[1].rate_per_s"),
        ("passes = 2", "passes = 1000", "effects[1].passes"),
        ("levels = 3", "levels = 0", "effects[2].levels"),
        ("strength = 0.5", "strength = -0.5", "effects[2].strength"),
        ("frame = 40 }", "}", "effects[2].source.frame"),
        (
            r#"{ log = "windy.mcap", frame = 40 }"#,
            r#"{ groom = "a", log = "b" }"#,
            "effects[2].source",
        ),
        ("passes = 2", "passes = 2\nblur = 1", "blur"),
    ];
    for (from, to, key) in bad {
        let text = base.replace(from, to);
        let e = Scene::from_toml_str(&text, "t.toml").unwrap_err().to_string();
        assert!(e.contains(key), "{to}: {e}");
        assert!(e.starts_with("t.toml:"), "{e}");
    }
}
