//! Property tests (proptest) of issue 9 not covered inside the crates:
//!
//! - the implicit step's energy bound: with damping and no forcing, the
//!   total energy after a step never exceeds the energy before it, over
//!   random small grooms, stiffnesses, masses, velocities and steps;
//! - signed distance fields of random spheres and boxes: the sign is right
//!   at every node, the field is clamped to the band, and it is within 10 %
//!   of 1-Lipschitz between neighbouring band nodes (the eikonal bound);
//! - determinism: a full small scene (every effect, collisions, head motion)
//!   is bit-identical on 1 and 2 threads.
//!
//! Case counts keep the file well under a minute in release; set
//! `PROPTEST_CASES` to run more.

use hair::core::{Groom, Vec3};
use hair::grid::Grid;
use hair::levelset::{SdfOptions, density_to_sdf, diagnose};
use hair::sim::{Scene, Simulation, V3};
use hair_testkit::mutation::Rng;
use hair_testkit::scenes::{SceneExt, springs, supplied};
use hair_testkit::shapes::{Shape, sparse_density};
use hair_testkit::threads::with_threads;
use proptest::prelude::*;

fn cases(default: u32) -> ProptestConfig {
    let n = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default);
    ProptestConfig {
        cases: n,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

// --- implicit step energy bound ----------------------------------------------

/// A strand: a random walk of `n` segments with bounded turning angle.
fn strand() -> impl Strategy<Value = Vec<Vec3>> {
    (
        3usize..=12,
        0.005f32..0.03,
        prop::collection::vec((-1.0f32..1.0, -1.0f32..1.0), 12),
    )
        .prop_map(|(n, seg, turns)| {
            let mut dir = Vec3::new(1.0, 0.0, 0.0);
            let mut p = Vec3::new(0.0, 1.5, 0.0);
            let mut out = vec![p];
            for (a, b) in turns.iter().take(n - 1) {
                let side = Vec3::new(-dir.y, dir.x, 0.0) * *a + Vec3::new(0.0, 0.0, 1.0) * *b;
                dir = (dir + side * 1.2).normalize();
                p += dir * seg;
                out.push(p);
            }
            out
        })
}

#[derive(Debug, Clone)]
struct EnergyCase {
    strands: Vec<Vec<Vec3>>,
    stretch: f64,
    bend: f64,
    twist: f64,
    damping: f64,
    mass: f64,
    steps_per_24th: u32,
    speed: f64,
    seed: u64,
}

fn energy_case() -> impl Strategy<Value = EnergyCase> {
    (
        prop::collection::vec(strand(), 1..=3),
        -1.0f64..2.0,
        -3.0f64..0.0,
        -3.0f64..-1.0,
        -6.0f64..-2.0,
        -6.0f64..-3.0,
        prop::sample::select(vec![24u32, 100, 240]),
        0.01f64..0.5,
        any::<u64>(),
    )
        .prop_map(|(strands, s, b, t, c, m, steps, speed, seed)| EnergyCase {
            strands,
            stretch: 10f64.powf(s),
            bend: 10f64.powf(b),
            twist: 10f64.powf(t),
            damping: 10f64.powf(c),
            mass: 10f64.powf(m),
            steps_per_24th: steps,
            speed,
            seed,
        })
}

/// Uniform in [-1, 1).
fn unit(rng: &mut Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

proptest! {
    #![proptest_config(cases(48))]

    /// From the rest pose with random velocities (energy all kinetic), no
    /// gravity, wind or strain limit: each implicit step of damped springs
    /// ends with no more energy than it started with. This is what
    /// `[solver] energy_guard` guarantees; the plain linearised step (the
    /// default) can gain a few percent here, e.g. a straight 3-vertex strand
    /// at h = 1/576 s (see crates/hair-sim/tests/energy_stability.rs).
    #[test]
    fn implicit_step_never_adds_energy_without_forcing(c in energy_case()) {
        let scene = supplied([springs(c.stretch, c.bend, c.twist, c.damping)])
            .vertex_mass(c.mass)
            .kinematic_vertices(1)
            .dt(1.0 / 24.0 / f64::from(c.steps_per_24th))
            .substeps(1)
            .energy_guard(true);
        let groom = Groom::from_strands(&c.strands).unwrap();
        let mut sim = Simulation::new(&scene, &groom, &[]).unwrap();
        let mut st = sim.state();
        let mut rng = Rng(c.seed);
        for (i, v) in st.velocities.iter_mut().enumerate() {
            if !sim.model().pinned[i] {
                *v = V3::new(unit(&mut rng), unit(&mut rng), unit(&mut rng)) * c.speed;
            }
        }
        sim.restore(&st).unwrap();
        // At rest length every spring is relaxed: the energy is all kinetic.
        let mass = &sim.model().mass;
        let mut before: f64 = st.velocities.iter().zip(mass).map(|(v, m)| 0.5 * m * v.norm_squared()).sum();
        for step in 0..4 {
            let after = sim.step_frame().unwrap().total_energy_j();
            prop_assert!(
                after <= before * (1.0 + 1e-9) + 1e-18,
                "step {}: {:e} J after, {:e} J before ({:?})", step, after, before, c
            );
            before = after;
        }
    }
}

// --- SDF sign and eikonal bound -------------------------------------------------

const N: i32 = 32;
const ISO: f32 = 4.0;

fn shape() -> impl Strategy<Value = (Shape, f32)> {
    let cell = prop::sample::select(vec![1.0f32, 0.01, 1.0 / 32.0]);
    let center = (12.0f32..20.0, 12.0f32..20.0, 12.0f32..20.0);
    prop_oneof![
        (cell.clone(), center.clone(), 5.0f32..10.0).prop_map(|(h, (x, y, z), r)| (
            Shape::Sphere {
                center: Vec3::new(x, y, z) * h,
                radius: r * h
            },
            h
        )),
        (cell, center, (4.0f32..9.0, 4.0f32..9.0, 4.0f32..9.0)).prop_map(|(h, (x, y, z), (a, b, c))| (
            Shape::Box {
                center: Vec3::new(x, y, z) * h,
                half_extent: Vec3::new(a, b, c) * h
            },
            h
        )),
    ]
}

proptest! {
    #![proptest_config(cases(32))]

    /// For a random sphere or box sampled as a density whose iso set is the
    /// shape: at every node of the grid and a margin around it, `S < 0`
    /// exactly where `D > iso`, the sign agrees with the exact distance off
    /// the surface, `|S|` never exceeds the band, and neighbouring band nodes
    /// differ by at most 1.1 cells (a distance is 1-Lipschitz; the 10 %
    /// covers the sub-cell error next to spheres of 5 cells' radius).
    #[test]
    fn sdf_sign_and_eikonal_bound_on_random_spheres_and_boxes((shape, h) in shape()) {
        let density = sparse_density(&shape, N, h, ISO).unwrap();
        let sdf = density_to_sdf(&density, ISO, &SdfOptions::default()).unwrap();
        let bg = sdf.background();
        let d = diagnose(&sdf);
        prop_assert_eq!(d.non_finite, 0);
        for z in -2..N + 2 {
            for y in -2..N + 2 {
                for x in -2..N + 2 {
                    let s = sdf.value([x, y, z]);
                    prop_assert!(s.is_finite() && s.abs() <= bg);
                    prop_assert_eq!(s < 0.0, density.get([x, y, z]) > ISO, "node {:?}", [x, y, z]);
                    let exact = shape.exact_sdf(&sdf.geometry().vertex_to_world([x, y, z]));
                    if exact.abs() > 1e-4 * h {
                        prop_assert_eq!(s < 0.0, exact < 0.0, "node {:?}: S {} exact {}", [x, y, z], s, exact);
                    }
                    if sdf.in_band([x, y, z]) {
                        for a in 0..3 {
                            let mut q = [x, y, z];
                            q[a] += 1;
                            if sdf.in_band(q) {
                                let step = (sdf.value(q) - s).abs();
                                prop_assert!(step <= 1.1 * h, "nodes {:?} -> {:?}: {} cells", [x, y, z], q, step / h);
                            }
                        }
                    }
                }
            }
        }
    }
}

// --- determinism of a full small scene on 1 and 2 threads --------------------------

fn full_scene(seed: u64, turbulence: f64) -> String {
    format!(
        r#"
        [groom.generator]
        seed = {seed}
        strand_count = 40
        vertices_per_strand = 12
        length_m = 0.15
        style = "wavy"
        [groom.generator.scalp]
        center_m = [0.0, 1.6, 0.0]
        radii_m = [0.095, 0.095, 0.095]
        [solver]
        substeps = 3
        [[colliders]]
        kind = "sphere"
        center = [0.0, 1.6, 0.0]
        radius_m = 0.095
        [head]
        pivot = [0.0, 1.5, 0.0]
        [[head.keyframes]]
        time_s = 0.0
        [[head.keyframes]]
        time_s = 0.25
        rotation = [0.9238795, 0.0, 0.3826834, 0.0]
        [[effects]]
        kind = "gravity"
        [[effects]]
        kind = "springs"
        [[effects]]
        kind = "drag"
        [[effects]]
        kind = "wind"
        velocity_m_s = [1.5, 0.0, 0.5]
        turbulence = {turbulence}
        [[effects]]
        kind = "strain_limit"
        [[effects]]
        kind = "collisions"
        [[effects]]
        kind = "smoothing"
        cell_size_m = 0.01
        rate_per_s = 10.0
        passes = 2
        [[effects]]
        kind = "density_target"
        source = {{ groom = "supplied-by-test" }}
        strength = 0.5
        cell_size_m = 0.01
        coarse_to_fine = true
        levels = 2
        "#
    )
}

/// Positions and velocities (bits) and statistics of every frame of a run.
fn run_bits(scene: &Scene, groom: &Groom, target: &[Vec3], frames: usize) -> Vec<(Vec<u64>, String)> {
    let mut sim = Simulation::new(scene, groom, &[]).unwrap();
    sim.set_density_target(target).unwrap();
    (0..frames)
        .map(|_| {
            let st = sim.step_frame().unwrap();
            // Every statistic except the wall-clock timings.
            let stats = format!(
                "{} {} {} {} {} {} {} {:?} {:?}",
                st.kinetic_energy_j.to_bits(),
                st.potential_energy_j.to_bits(),
                st.max_speed_m_s.to_bits(),
                st.max_strain.to_bits(),
                st.contacts,
                st.depenetrating,
                st.max_penetration_m.to_bits(),
                st.density_target_energy.map(f64::to_bits),
                st.stages,
            );
            let bits = sim
                .positions_f64()
                .iter()
                .chain(sim.velocities_f64())
                .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
                .collect();
            (bits, stats)
        })
        .collect()
}

proptest! {
    #![proptest_config(cases(4))]

    /// Every effect, collisions and head motion: the same bits, frame by
    /// frame, on one thread and on two.
    #[test]
    fn full_scene_is_bit_identical_on_one_and_two_threads(seed in 0u64..1000, turbulence in 0.0f64..1.0) {
        let scene = Scene::from_toml_str(&full_scene(seed, turbulence), "full.toml").unwrap();
        let groom = scene.generate_groom().unwrap().unwrap();
        let mut target_params = scene.groom.generator.clone().unwrap();
        target_params.seed = seed + 1;
        let target = hair::core::generate_groom(&target_params).unwrap();
        let one = with_threads(1, || run_bits(&scene, &groom, target.positions(), 3));
        let two = with_threads(2, || run_bits(&scene, &groom, target.positions(), 3));
        for (f, (a, b)) in one.iter().zip(&two).enumerate() {
            prop_assert!(a.0 == b.0, "frame {}: state differs between 1 and 2 threads", f);
            prop_assert_eq!(&a.1, &b.1, "frame {}: statistics differ:\n{}\n{}", f, &a.1, &b.1);
        }
    }
}
