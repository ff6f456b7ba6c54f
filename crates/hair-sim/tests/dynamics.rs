//! The "must hold" dynamics properties of issue 4: statics, a pendulum's
//! period, energy, stiffness, rest-shape drift, solver parity, determinism.

use hair_core::Groom;
use hair_sim::effects::StrainLimit;
use hair_sim::scene::{EffectSpec, Integrator, LinearSolver};
use hair_sim::{BlowUpQuantity, SimError, Simulation, V3};
use hair_testkit::scenes::*;
use hair_testkit::states::*;
use hair_testkit::strands;
use hair_testkit::threads::with_threads;

fn chain_scene(linear_solver: LinearSolver) -> hair_sim::Scene {
    supplied(vec![gravity(), springs(50.0, 0.0, 0.0, 0.01), drag(5.0)])
        .substeps(4)
        .linear_solver(linear_solver)
        .vertex_mass(1e-3)
        .kinematic_vertices(1)
}

#[test]
fn hanging_chain_tensions_equal_the_weight_below() {
    for solver in [LinearSolver::Banded, LinearSolver::Sparse] {
        let n = 10;
        let seg = 0.05;
        let groom = Groom::from_strands([strands::hanging_chain(V3::new(0.0, 1.0, 0.0), n, seg)]).unwrap();
        let mut sim = Simulation::new(&chain_scene(solver), &groom, &[]).unwrap();
        for _ in 0..60 {
            sim.step_frame().unwrap();
        }
        let x = sim.positions_f64();
        let g = 9.81;
        for i in 0..n - 1 {
            let rest = sim.model().rest_length[i][0];
            let tension = 50.0 / rest * ((x[i + 1] - x[i]).norm() - rest);
            let weight = 1e-3 * g * (n - 1 - i) as f64;
            assert!(
                ((tension - weight) / weight).abs() < 1e-3,
                "{solver:?} spring {i}: tension {tension} vs weight {weight}"
            );
        }
    }
}

#[test]
fn small_pendulum_has_the_analytic_period_at_240_steps_per_second() {
    let length = 1.0;
    let theta0: f64 = 0.05;
    let bob = V3::new(length * theta0.sin(), -length * theta0.cos(), 0.0);
    let groom = Groom::from_strands([vec![V3::zeros().cast::<f32>(), bob.cast::<f32>()]]).unwrap();
    let s = supplied(vec![gravity(), springs(1e6, 0.0, 0.0, 0.0)])
        .dt(1.0 / 240.0)
        .substeps(1)
        .vertex_mass(1.0)
        .kinematic_vertices(1);
    let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
    let h = 1.0 / 240.0;
    let mut crossings = Vec::new();
    let mut prev = sim.positions_f64()[1].x;
    for step in 1..=2400 {
        sim.step_frame().unwrap();
        let x = sim.positions_f64()[1].x;
        // Downward crossings of x = 0 (positive to negative), interpolated.
        if prev > 0.0 && x <= 0.0 {
            crossings.push((step as f64 - 1.0 + prev / (prev - x)) * h);
        }
        prev = x;
    }
    assert!(crossings.len() >= 4, "{crossings:?}");
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let analytic = std::f64::consts::TAU * (length / 9.81).sqrt() * (1.0 + theta0 * theta0 / 16.0);
    assert!(
        ((measured - analytic) / analytic).abs() < 0.01,
        "period {measured} vs {analytic}"
    );
}

#[test]
fn damped_energy_never_rises() {
    // A horizontal strand falls and swings under gravity with spring damping.
    let strand: Vec<_> = (0..12)
        .map(|i| V3::new(0.02 * i as f64, 0.0, 0.0).cast::<f32>())
        .collect();
    let groom = Groom::from_strands([strand]).unwrap();
    for solver in [LinearSolver::Banded, LinearSolver::Sparse] {
        let s = supplied(vec![gravity(), springs(2.0, 0.05, 0.02, 1e-3)])
            .dt(1.0 / 240.0)
            .substeps(1)
            .linear_solver(solver)
            .vertex_mass(1e-4);
        let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
        let mut prev = f64::INFINITY;
        for frame in 0..600 {
            let e = sim.step_frame().unwrap().total_energy_j();
            assert!(
                e <= prev + 1e-12 * prev.abs().max(1e-6),
                "{solver:?} frame {frame}: {e} > {prev}"
            );
            prev = e;
        }
    }
}

#[test]
fn very_stiff_springs_stay_bounded_implicitly_and_explicit_blow_up_is_caught() {
    let (m, dt) = (1e-3, 1.0 / 24.0);
    let seg = 0.02;
    // k dt² / m = 1e6 with k = S / L.
    let stretch = 1e6 * m / (dt * dt) * seg;
    let strand: Vec<_> = (0..10)
        .map(|i| V3::new(seg * i as f64, 0.0, 0.0).cast::<f32>())
        .collect();
    let groom = Groom::from_strands([strand]).unwrap();
    let limit = EffectSpec::new(StrainLimit { max_strain: 0.05 });
    let mut s = supplied(vec![gravity(), springs(stretch, stretch, stretch, 0.0), limit])
        .dt(dt)
        .substeps(1)
        .vertex_mass(m);
    let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
    let length = seg * 9.0;
    // One linearised step per frame stretches a fast-turning stiff strand
    // (the transverse stiffness of a spring at rest is zero); the strain
    // limit bounds it, and the energy shows no growth trend.
    let mut energies = Vec::new();
    let mut worst_strain: f64 = 0.0;
    for _ in 0..96 {
        let st = sim.step_frame().unwrap();
        energies.push(st.total_energy_j());
        worst_strain = worst_strain.max(st.max_strain);
    }
    assert!(worst_strain <= 0.05 + 1e-9, "strain {worst_strain}");
    let early = energies[..24].iter().cloned().fold(f64::MIN, f64::max);
    let late = energies[72..].iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        late <= early * 1.01,
        "energy grows: early max {early}, late max {late}"
    );
    let x = sim.positions_f64();
    assert!(
        x.iter()
            .all(|p| (p - x[0]).norm() <= length * (1.0 + worst_strain))
    );

    // Explicit, without the strain limit (which would mask the instability).
    s.solver.integrator = Integrator::Explicit;
    s.effects.pop();
    let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
    let before = sim.state();
    let err = (0..48)
        .find_map(|_| sim.step_frame().err())
        .expect("explicit above its limit must abort");
    match err {
        SimError::BlowUp {
            frame,
            strand,
            vertex,
            quantity,
            ..
        } => {
            assert!(frame < 5, "caught late, at frame {frame}");
            assert_eq!(strand, 0);
            assert!(vertex < 10);
            assert!(matches!(
                quantity,
                BlowUpQuantity::Strain | BlowUpQuantity::Speed | BlowUpQuantity::NonFinite
            ));
        }
        other => panic!("unexpected error {other}"),
    }
    // The state is the last good frame's, finite.
    assert!(
        sim.positions_f64()
            .iter()
            .all(|p| p.iter().all(|c| c.is_finite()))
    );
    assert!(sim.frame() >= before.frame);
}

#[test]
fn curly_rest_shape_without_gravity_drifts_less_than_1e4_of_its_length() {
    let strand = strands::curly_strand(V3::new(0.0, 1.5, 0.0), 32, 0.2, 0.01, 4.0);
    let groom = Groom::from_strands([strand]).unwrap();
    let length = groom.strand(0).length() as f64;
    let s = supplied(vec![springs(5.0, 0.05, 0.02, 1e-4), drag(0.5)]).substeps(10);
    let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
    let rest: Vec<V3> = sim.positions_f64().to_vec();
    for _ in 0..100 {
        sim.step_frame().unwrap();
    }
    let drift = max_abs_diff(sim.positions_f64(), &rest);
    assert!(drift < 1e-4 * length, "drift {drift} over length {length}");
}

#[test]
fn torsion_springs_hold_a_curl_under_gravity_better_than_edges_alone() {
    let strand = strands::curly_strand(V3::new(0.0, 1.5, 0.0), 24, 0.1, 0.01, 3.0);
    let groom = Groom::from_strands([strand]).unwrap();
    let sag = |bend: f64, twist: f64| {
        let s = supplied(vec![gravity(), springs(5.0, bend, twist, 1e-4), drag(5.0)]).substeps(8);
        let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
        let rest = sim.positions_f64().to_vec();
        for _ in 0..48 {
            sim.step_frame().unwrap();
        }
        max_abs_diff(sim.positions_f64(), &rest)
    };
    let with = sag(0.5, 0.5);
    let without = sag(0.0, 0.0);
    assert!(
        with < 0.5 * without,
        "with bending+torsion {with}, edges only {without}"
    );
}

fn busy_scene(linear_solver: LinearSolver) -> (hair_sim::Scene, Groom) {
    let text = r#"
        frames = 3
        [groom.generator]
        strand_count = 120
        vertices_per_strand = 12
        style = "curly"
        amplitude_m = 0.004
        frequency_per_m = 10.0
        [groom.generator.scalp]
        center_m = [0.0, 1.5, 0.0]
        radii_m = [0.09, 0.09, 0.09]
        [solver]
        substeps = 4
        [[colliders]]
        kind = "sphere"
        center = [0.0, 1.5, 0.0]
        radius_m = 0.092
        [[colliders]]
        kind = "capsule"
        a = [0.0, 1.3, 0.0]
        b = [0.0, 1.42, 0.02]
        radius_m = 0.05
        [head]
        pivot = [0.0, 1.5, 0.0]
        [[head.keyframes]]
        time_s = 0.0
        [[head.keyframes]]
        time_s = 0.2
        translation = [0.03, 0.0, 0.0]
        rotation = [0.9914449, 0.0, 0.1305262, 0.0]
        [[effects]]
        kind = "gravity"
        [[effects]]
        kind = "springs"
        [[effects]]
        kind = "wind"
        velocity_m_s = [1.5, 0.0, 0.5]
        turbulence = 0.5
        [[effects]]
        kind = "drag"
        [[effects]]
        kind = "collisions"
    "#;
    let mut s = hair_sim::Scene::from_toml_str(text, "busy.toml").unwrap();
    s.solver.linear_solver = linear_solver;
    let g = s.generate_groom().unwrap().unwrap();
    (s, g)
}

fn run(scene: &hair_sim::Scene, groom: &Groom, frames: usize) -> Simulation {
    let mut sim = Simulation::new(scene, groom, &[]).unwrap();
    for _ in 0..frames {
        sim.step_frame().unwrap();
    }
    sim
}

#[test]
fn one_and_two_threads_are_bit_identical() {
    for solver in [LinearSolver::Banded, LinearSolver::Sparse] {
        let (s, g) = busy_scene(solver);
        let a = with_threads(1, || run(&s, &g, 3));
        let b = with_threads(2, || run(&s, &g, 3));
        assert_eq!(bits(a.positions_f64()), bits(b.positions_f64()), "{solver:?}");
        assert_eq!(bits(a.velocities_f64()), bits(b.velocities_f64()), "{solver:?}");
    }
}

#[test]
fn banded_and_sparse_solvers_agree() {
    let (s_banded, g) = busy_scene(LinearSolver::Banded);
    let (s_sparse, _) = busy_scene(LinearSolver::Sparse);
    let a = run(&s_banded, &g, 1);
    let b = run(&s_sparse, &g, 1);
    let scale = a.velocities_f64().iter().map(|v| v.amax()).fold(0.0, f64::max);
    let dv = max_abs_diff(a.velocities_f64(), b.velocities_f64());
    assert!(scale > 1e-3, "the scene must move ({scale})");
    assert!(dv <= 1e-9 * scale, "velocity difference {dv} vs scale {scale}");
    let dx = max_abs_diff(a.positions_f64(), b.positions_f64());
    assert!(dx <= 1e-9 * 0.25, "position difference {dx}");
}

#[test]
fn restore_resumes_bit_identically() {
    let (s, g) = busy_scene(LinearSolver::Banded);
    let mut a = run(&s, &g, 2);
    let saved = a.state();
    a.step_frame().unwrap();
    let mut b = Simulation::new(&s, &g, &[]).unwrap();
    b.restore(&saved).unwrap();
    b.step_frame().unwrap();
    assert_eq!(bits(a.positions_f64()), bits(b.positions_f64()));
    assert_eq!(a.frame(), b.frame());
    let mut wrong = saved.clone();
    wrong.positions.pop();
    assert!(matches!(b.restore(&wrong), Err(SimError::StateMismatch { .. })));
}

#[test]
fn scene_without_collisions_builds_no_colliders_and_reports_stages() {
    let (mut s, g) = busy_scene(LinearSolver::Banded);
    let with = run(&s, &g, 1);
    assert!(with.has_colliders());
    s.effects
        .retain(|e| !e.is::<hair_sim::effects::CollisionsParams>());
    let mut sim = Simulation::new(&s, &g, &[]).unwrap();
    assert!(!sim.has_colliders());
    assert!(!sim.needs().collider_sdf && !sim.needs().density_grid && !sim.needs().velocity_grid);
    let st = sim.step_frame().unwrap();
    use hair_sim::Stage::*;
    assert_eq!(
        st.stages,
        vec![Forces, Assembly, Factorisation, Solve, Checks, Energies]
    );
    assert_eq!(st.contacts, 0);
    s.solver.integrator = Integrator::Explicit;
    s.solver.substeps = 50;
    s.strands.vertex_mass_kg = Some(1e-3);
    let mut sim = Simulation::new(&s, &g, &[]).unwrap();
    assert_eq!(
        sim.step_frame().unwrap().stages,
        vec![Forces, Solve, Checks, Energies]
    );
}

#[test]
fn frame_stats_report_the_solve_residual_reproducibly_and_keep_time_apart() {
    for solver in [LinearSolver::Banded, LinearSolver::Sparse] {
        let (s, g) = busy_scene(solver);
        let frames = |threads| {
            with_threads(threads, || {
                let mut sim = Simulation::new(&s, &g, &[]).unwrap();
                (0..3).map(|_| sim.step_frame().unwrap()).collect::<Vec<_>>()
            })
        };
        let (a, b) = (frames(1), frames(2));
        for (fa, fb) in a.iter().zip(&b) {
            let r = fa.solve_residual.expect("implicit solves report a residual");
            // A direct solve: round-off only, but not exactly zero on a moving groom.
            assert!(r < 1e-10, "{solver:?} frame {}: residual {r}", fa.frame);
            assert!(fa.step_time_s > 0.0 && fa.step_time_s <= fa.times.wall_s);
            // The reproducible values match bit for bit across thread counts.
            let bits = |f: &hair_sim::FrameStats| {
                f.reproducible_values()
                    .iter()
                    .map(|(n, v)| (*n, v.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(fa), bits(fb), "{solver:?}");
            let names: Vec<_> = fa.reproducible_values().iter().map(|(n, _)| *n).collect();
            assert!(names.contains(&"solve_residual"));
            let clock: Vec<String> = fa.wall_clock_values().into_iter().map(|(n, _)| n).collect();
            assert!(clock.iter().any(|n| n == "step_time_s"));
            assert!(clock.iter().any(|n| n == "forces.springs_s"), "{clock:?}");
            assert!(
                names.iter().all(|n| !clock.iter().any(|c| c == n)),
                "{names:?} / {clock:?}"
            );
        }
    }
    let s = chain_scene(LinearSolver::Banded)
        .integrator(Integrator::Explicit)
        .substeps(400);
    let groom = Groom::from_strands([strands::hanging_chain(V3::new(0.0, 1.0, 0.0), 4, 0.05)]).unwrap();
    let st = Simulation::new(&s, &groom, &[]).unwrap().step_frame().unwrap();
    assert_eq!(st.solve_residual, None, "explicit integration solves nothing");
    assert!(
        !st.reproducible_values()
            .iter()
            .any(|(n, _)| *n == "solve_residual")
    );
}
