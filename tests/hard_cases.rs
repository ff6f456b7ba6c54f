//! Hard cases of issue 9 not covered inside the crates, each driven through
//! the public API (scenes as TOML text, so scene parsing is covered too) and
//! each with a measured bound:
//!
//! - no error and nothing non-finite,
//! - no vertex farther from its root than the strand's rest length times
//!   `1 + max_strain` of the scene's strain limit,
//! - for undriven scenes, total energy never above its initial value (the
//!   rest pose's gravitational energy: no work is done on the hair), asserted
//!   with `[solver] energy_guard = true` at one step per frame (see
//!   [`STEPPINGS`]); the default linearised step's gain is printed (it can
//!   store stretch energy, see `docs/hard_cases.md`),
//! - collisions resolved: no dynamic vertex inside the head at a frame's end.
//!
//! `docs/hard_cases.md` lists every case of the catalogue with its bound and
//! the test that checks it.

use hair::core::{Groom, Vec3, resample_groom};
use hair::grid::{DenseGrid, Grid, GridGeometry, SparseGrid, splat_density};
use hair::levelset::{LevelSetError, SdfOptions, density_to_sdf, diagnose};
use hair::sim::effects::Drag;
use hair::sim::scene::EffectSpec;
use hair::sim::{FrameStats, Scene, SimError, Simulation, V3};
use hair_testkit::scenes::*;

/// The rest pose's energy: gravity only (springs at rest, at rest), as the
/// simulator counts it (`-m g . x` summed over every vertex).
fn rest_energy(sim: &Simulation, g: V3) -> f64 {
    let m = sim.model();
    m.rest.iter().zip(&m.mass).map(|(x, m)| -m * g.dot(x)).sum()
}

/// What a bounded run measured.
#[derive(Debug, Default)]
struct Measured {
    frames: Vec<FrameStats>,
    /// Largest `|x - root| / strand length` seen.
    worst_reach: f64,
    /// Largest total energy minus the initial energy, J (undriven runs).
    worst_energy_gain_j: f64,
}

impl Measured {
    /// Largest total energy over the frames minus `e0`, J.
    fn energy_gain_j(&self, e0: f64) -> f64 {
        self.frames
            .iter()
            .map(|f| f.total_energy_j() - e0)
            .fold(f64::MIN, f64::max)
    }
}

/// Steps `frames` frames and checks the bounds after each: finite state,
/// reach within `1 + max_strain` of each strand's length, and (when
/// `initial_energy` is given) energy never above it plus a rounding
/// tolerance.
fn run(sim: &mut Simulation, frames: usize, max_strain: f64, initial_energy: Option<f64>) -> Measured {
    let mut out = Measured::default();
    for frame in 0..frames {
        let st = sim.step_frame().unwrap_or_else(|e| panic!("frame {frame}: {e}"));
        assert!(st.total_energy_j().is_finite(), "frame {frame}: energy {st:?}");
        let m = sim.model();
        let x = sim.positions_f64();
        for s in 0..m.strand_count() {
            let r = m.range(s);
            let root = x[r.start];
            for (k, p) in x[r.clone()].iter().enumerate() {
                assert!(
                    p.iter().all(|c| c.is_finite()),
                    "frame {frame}: strand {s} vertex {k} is {p:?}"
                );
                let reach = (p - root).norm() / m.strand_length[s].max(1e-300);
                if m.strand_length[s] > 0.0 {
                    out.worst_reach = out.worst_reach.max(reach);
                }
                assert!(
                    (p - root).norm() <= m.strand_length[s] * (1.0 + max_strain) + 1e-12,
                    "frame {frame}: strand {s} vertex {k} is {reach} strand lengths from its root"
                );
            }
        }
        if let Some(e0) = initial_energy {
            let gain = st.total_energy_j() - e0;
            out.worst_energy_gain_j = out.worst_energy_gain_j.max(gain);
            assert!(
                gain <= 1e-9 * e0.abs().max(1e-9),
                "frame {frame}: energy {} above the initial {e0}",
                st.total_energy_j()
            );
        }
        out.frames.push(st);
    }
    out
}

const GRAVITY: V3 = V3::new(0.0, -9.81, 0.0);

/// How an undriven case is stepped: steps per 1/24 s frame, and whether the
/// energy-bounded step (`[solver] energy_guard`) is on.
#[derive(Clone, Copy, Debug)]
struct Stepping {
    substeps: u32,
    energy_guard: bool,
}

/// Every way the undriven cases are stepped. The energy bound is asserted
/// with the energy guard on; the plain linearised step's gain is printed (the
/// known limit in `docs/hard_cases.md`).
const STEPPINGS: [Stepping; 3] = [
    Stepping {
        substeps: 1,
        energy_guard: false,
    },
    Stepping {
        substeps: 1,
        energy_guard: true,
    },
    Stepping {
        substeps: 24,
        energy_guard: false,
    },
];

/// An undriven scene (no head motion, no wind): gravity, damped springs,
/// drag and a strain limit, stepped at `substeps` per 1/24 s frame.
fn undriven(springs: EffectSpec, substeps: u32) -> Scene {
    undriven_with(
        springs,
        Stepping {
            substeps,
            energy_guard: false,
        },
    )
}

/// [`undriven`] with the energy guard chosen too.
fn undriven_with(springs: EffectSpec, stepping: Stepping) -> Scene {
    supplied([gravity(), springs, drag(0.5), strain_limit(0.1)])
        .kinematic_vertices(1)
        .substeps(stepping.substeps)
        .energy_guard(stepping.energy_guard)
}

fn straight(root: Vec3, dir: Vec3, n: usize, seg: f32) -> Vec<Vec3> {
    (0..n).map(|i| root + dir * (seg * i as f32)).collect()
}

fn segment_lengths(g: &Groom) -> Vec<f32> {
    g.strands()
        .flat_map(|s| s.segment_lengths().collect::<Vec<_>>())
        .collect()
}

// --- near-zero-length segments after resampling -----------------------------

/// A hull with repeated points (zero-length segments, which the simulator
/// refuses, naming the strand and vertex) resamples to even segments, and the
/// resampled strand simulates within the bounds.
#[test]
fn resampling_a_hull_with_repeated_points_gives_even_segments_that_simulate() {
    let mut hull = straight(Vec3::new(0.0, 1.5, 0.0), Vec3::x(), 6, 0.04);
    hull.insert(3, hull[3]);
    hull.insert(3, hull[3]);
    let raw = Groom::from_strands([hull]).unwrap();
    let s = undriven(default_springs(), 24);
    match Simulation::new(&s, &raw, &[]) {
        Err(e @ SimError::Groom(_)) => {
            let msg = e.to_string();
            assert!(msg.contains("strand 0") && msg.contains("segment 3"), "{msg}");
        }
        other => panic!("a zero-length segment must be refused, got {other:?}"),
    }
    let fine = resample_groom(&raw, 24).unwrap();
    let lengths = segment_lengths(&fine);
    let mean = lengths.iter().sum::<f32>() / lengths.len() as f32;
    let spread = lengths.iter().map(|l| (l / mean - 1.0).abs()).fold(0.0, f32::max);
    assert!(spread < 0.02, "resampled segments vary by {spread}");
    let mut sim = Simulation::new(&s, &fine, &[]).unwrap();
    let e0 = rest_energy(&sim, GRAVITY);
    run(&mut sim, 48, 0.1, Some(e0));
}

/// A 10 µm stub resampled to 32 points has segments of 0.3 µm, a hundred
/// thousand times shorter than its 5 cm neighbour's. By default it is
/// kinematic (shorter than `min_dynamic_length_m`) and stays exactly at rest;
/// made dynamic, it still stays finite and within its length of its root.
#[test]
fn resampled_stub_with_near_zero_segments_stays_finite() {
    let root = Vec3::new(0.0, 1.5, 0.0);
    let stub = straight(root, Vec3::x(), 4, 1e-5 / 3.0);
    let hair = straight(root + Vec3::new(0.0, 0.0, 0.01), Vec3::x(), 4, 0.05 / 3.0);
    let groom = resample_groom(&Groom::from_strands([stub, hair]).unwrap(), 32).unwrap();
    let shortest = segment_lengths(&groom).into_iter().fold(f32::MAX, f32::min);
    assert!(
        (Groom::DEFAULT_MIN_SEGMENT..4e-7).contains(&shortest),
        "{shortest}"
    );
    // Short strands are kinematic as a whole unless `min_dynamic_length_m = 0`.
    for (made_dynamic, stepping) in [(false, STEPPINGS[2])]
        .into_iter()
        .chain(STEPPINGS.map(|s| (true, s)))
    {
        let s = supplied([
            gravity(),
            default_springs(),
            Drag::default().into(),
            strain_limit(0.1),
        ])
        .kinematic_vertices(1)
        .substeps(stepping.substeps)
        .energy_guard(stepping.energy_guard);
        let s = if made_dynamic {
            s.min_dynamic_length(0.0)
        } else {
            s
        };
        let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
        let e0 = rest_energy(&sim, GRAVITY);
        let m = run(&mut sim, 24, 0.1, stepping.energy_guard.then_some(e0));
        println!(
            "stub, dynamic {made_dynamic}, {stepping:?}: energy gain {:e} J, reach {:.4}",
            m.energy_gain_j(e0),
            m.worst_reach
        );
        if !made_dynamic {
            let r = sim.model().range(0);
            assert_eq!(&sim.positions_f64()[r.clone()], &sim.model().rest[r]);
        }
    }
}

/// Resampling a stub so finely that its segments fall under the groom
/// tolerance (1e-7 m) gives a groom the simulator refuses with a typed error
/// naming the strand, instead of dividing by a zero rest length.
#[test]
fn resampling_below_the_segment_tolerance_is_refused_by_name() {
    let root = Vec3::new(0.0, 1.5, 0.0);
    let hair = straight(root, Vec3::x(), 4, 0.05 / 3.0);
    let stub = straight(root, Vec3::y(), 3, 1e-6);
    let groom = resample_groom(&Groom::from_strands([hair, stub]).unwrap(), 64).unwrap();
    let err = Simulation::new(&undriven(default_springs(), 8), &groom, &[]).unwrap_err();
    assert!(matches!(err, SimError::Groom(_)), "{err}");
    assert!(err.to_string().contains("strand 1"), "{err}");
}

// --- antiparallel consecutive tangents ---------------------------------------

/// A strand that folds back on itself: consecutive tangents exactly
/// antiparallel, so vertices on either side of the fold coincide (a bending
/// spring of zero rest length) — once (a hairpin), or at every vertex (a
/// zigzag), or almost (folded with a 1 µm offset).
#[test]
fn strands_folding_back_on_themselves_stay_stable() {
    let seg = 0.02f32;
    let root = Vec3::new(0.0, 1.5, 0.0);
    let hairpin: Vec<Vec3> = (0..17)
        .map(|i| root + Vec3::x() * (seg * (8 - (8i32 - i).abs()) as f32))
        .collect();
    let zigzag: Vec<Vec3> = (0..12)
        .map(|i| root + Vec3::x() * (seg * (i % 2) as f32))
        .collect();
    let near: Vec<Vec3> = hairpin
        .iter()
        .enumerate()
        .map(|(i, p)| p + Vec3::new(0.0, 0.0, if i > 8 { 1e-6 } else { 0.0 }))
        .collect();
    // Vertices 7 and 9 of the hairpin coincide: their bending spring has no rest length.
    assert_eq!(hairpin[7], hairpin[9]);
    for (name, strand) in [("hairpin", hairpin), ("zigzag", zigzag), ("near-hairpin", near)] {
        let groom = Groom::from_strands([strand]).unwrap();
        for stepping in STEPPINGS {
            let s = undriven_with(default_springs(), stepping);
            let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
            let e0 = rest_energy(&sim, GRAVITY);
            let m = run(&mut sim, 48, 0.1, stepping.energy_guard.then_some(e0));
            let gain = m.energy_gain_j(e0);
            // Something happened: gravity pulled the fold down.
            let last = m.frames.last().unwrap();
            assert!(last.total_energy_j() < e0, "{name}: nothing moved");
            println!(
                "{name}, {stepping:?}: energy gain {gain:e} J, reach {:.3}",
                m.worst_reach
            );
        }
    }
}

// --- very soft springs --------------------------------------------------------

/// Springs of no or almost no stiffness: the strand falls from its root, held
/// only by the strain limit. Energy never rises at any stepping (the limit's
/// mass-weighted passes keep the centre of mass of each pair they correct),
/// nothing stretches past the limit, and the strand falls at about free-fall
/// speed (the follow-the-leader limit alone whipped its tip to 62 m/s).
#[test]
fn very_soft_springs_stay_bounded() {
    let length: f64 = 0.225;
    let groom = Groom::from_strands([straight(Vec3::new(0.0, 1.5, 0.0), Vec3::x(), 16, 0.015)]).unwrap();
    // The speed of a mass falling the strand's whole length, doubled for the
    // tip's whip as the strand swings through.
    let fall_speed = 2.0 * (2.0 * 9.81 * length).sqrt();
    for k in [0.0, 1e-9, 1e-6] {
        for stepping in STEPPINGS {
            let s = undriven_with(springs(k, k, k, 0.0), stepping);
            let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
            let e0 = rest_energy(&sim, GRAVITY);
            let m = run(&mut sim, 48, 0.1, Some(e0));
            let top_speed = m.frames.iter().map(|f| f.max_speed_m_s).fold(0.0, f64::max);
            println!(
                "soft springs {k}, {stepping:?}: energy gain {:e} J, reach {:.4}, top speed {top_speed:.2} m/s",
                m.energy_gain_j(e0),
                m.worst_reach
            );
            assert!(top_speed < fall_speed, "{k}, {stepping:?}: {top_speed} m/s");
        }
    }
}

// --- density targets from an empty groom and to an empty grid ----------------

fn target_scene(cell: f64, coarse_to_fine: bool) -> Scene {
    supplied([
        default_springs(),
        strain_limit(0.1),
        density_target(1.0, cell, coarse_to_fine, 3),
    ])
    .kinematic_vertices(1)
    .substeps(4)
}

fn locks_groom() -> Groom {
    let strands: Vec<Vec<Vec3>> = (0..12)
        .map(|k| {
            let root = Vec3::new(0.003 * k as f32, 1.5, 0.0);
            straight(root, Vec3::new(0.0, -1.0, 0.1).normalize(), 12, 0.01)
        })
        .collect();
    Groom::from_strands(strands).unwrap()
}

/// `E = 1/2 sum Dt^2` of a target splatted on the target grid (origin 0).
fn half_sum_of_squares(points: &[Vec3], cell: f32) -> f64 {
    let mut g = SparseGrid::new(GridGeometry::new(Vec3::zeros(), cell).unwrap());
    splat_density(&mut g, points).unwrap();
    g.active_blocks()
        .iter()
        .flat_map(|b| g.block(*b).unwrap().iter())
        .map(|&d| 0.5 * f64::from(d) * f64::from(d))
        .sum()
}

/// An empty simulated groom toward a real target: well defined, zero force
/// (there is nothing to push) and the energy is the target's own
/// `1/2 sum Dt^2`, constant from frame to frame.
#[test]
fn density_target_from_an_empty_groom_is_a_zero_force_and_the_target_energy() {
    let empty = Groom::from_strands(Vec::<Vec<Vec3>>::new()).unwrap();
    let target = locks_groom();
    for (cell, coarse_to_fine) in [(0.005, false), (0.005, true)] {
        let s = target_scene(cell, coarse_to_fine);
        let mut sim = Simulation::new(&s, &empty, &[]).unwrap();
        sim.set_density_target(target.positions()).unwrap();
        let expected = half_sum_of_squares(target.positions(), cell as f32);
        assert!(expected > 0.0);
        for _ in 0..6 {
            let st = sim.step_frame().unwrap();
            assert_eq!(st.vertices, 0);
            assert_eq!(st.kinetic_energy_j, 0.0);
            let e = st.density_target_energy.unwrap();
            if st.density_target_cell_m == Some(cell) {
                assert!((e - expected).abs() <= 1e-6 * expected, "{e} vs {expected}");
            }
        }
        // An empty target too: nothing anywhere, E = 0.
        sim.set_density_target(&[]).unwrap();
        assert_eq!(sim.density_target_energy().unwrap(), Some(0.0));
        assert_eq!(sim.step_frame().unwrap().density_target_energy, Some(0.0));
    }
}

/// A groom toward an empty target grid: well defined, `E = 1/2 sum Ds^2`,
/// whose force spreads the hair out. The run stays finite and bounded, and
/// `E` ends below where it started.
#[test]
fn density_target_to_an_empty_grid_spreads_the_hair_boundedly() {
    let groom = locks_groom();
    for (cell, coarse_to_fine) in [(0.005, false), (0.005, true)] {
        let s = target_scene(cell, coarse_to_fine);
        let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
        sim.set_density_target(&[]).unwrap();
        let e_start = sim.density_target_energy().unwrap().unwrap();
        assert!(
            (e_start - half_sum_of_squares(groom.positions(), cell as f32)).abs() <= 1e-6 * e_start,
            "{e_start}"
        );
        let m = run(&mut sim, 24, 0.1, None);
        let e_end = sim.density_target_energy().unwrap().unwrap();
        assert!(
            e_end < e_start,
            "coarse to fine {coarse_to_fine}: E {e_start} -> {e_end}"
        );
        let fastest = m.frames.iter().map(|f| f.max_speed_m_s).fold(0.0, f64::max);
        assert!(fastest < 10.0, "coarse to fine {coarse_to_fine}: {fastest} m/s");
        println!(
            "empty target, coarse to fine {coarse_to_fine}: E {e_start:.3e} -> {e_end:.3e}, fastest {fastest:.3} m/s"
        );
    }
}

// --- grids with a single voxel ------------------------------------------------

/// Every point inside one voxel of the grid: the splat touches exactly that
/// voxel's 8 nodes, keeps the count and the first moment, and the signed
/// distance of that density is finite everywhere, negative only inside.
#[test]
fn single_voxel_grids_splat_exactly_and_give_a_finite_shell() {
    let cell = 0.1f32;
    let geometry = GridGeometry::new(Vec3::new(-1.0, 1.0, 0.5), cell).unwrap();
    let lower = Vec3::new(-1.0 + 3.0 * cell, 1.0 + 2.0 * cell, 0.5 + 5.0 * cell);
    let points: Vec<Vec3> = (0..200)
        .map(|i| {
            let f = |k: u32| ((i as u32).wrapping_mul(2654435761).rotate_left(k) % 997) as f32 / 997.0;
            lower + Vec3::new(0.05 + 0.9 * f(0), 0.05 + 0.9 * f(11), 0.05 + 0.9 * f(22)) * cell
        })
        .collect();
    let mut sparse = SparseGrid::new(geometry);
    splat_density(&mut sparse, &points).unwrap();
    let mut dense = DenseGrid::new(geometry, [3, 2, 5], [4, 3, 6]).unwrap();
    splat_density(&mut dense, &points).unwrap();
    let read_sparse = |v: [i32; 3]| sparse.get(v);
    let read_dense = |v: [i32; 3]| dense.get(v);
    for g in [&read_sparse as &dyn Fn([i32; 3]) -> f32, &read_dense] {
        let mut total = 0.0f64;
        let mut nonzero = 0;
        for z in 3..9 {
            for y in 0..6 {
                for x in 1..7 {
                    let d = g([x, y, z]);
                    if d != 0.0 {
                        nonzero += 1;
                        assert!((3..=4).contains(&x) && (2..=3).contains(&y) && (5..=6).contains(&z));
                    }
                    total += f64::from(d);
                }
            }
        }
        assert_eq!(nonzero, 8);
        assert!((total - 200.0).abs() < 1e-3, "{total}");
    }
    assert!((sparse.total() - 200.0).abs() < 1e-3);
    let sdf = density_to_sdf(&sparse, 1.0, &SdfOptions::default()).unwrap();
    assert_eq!(diagnose(&sdf).non_finite, 0);
    let inside = (0..8)
        .filter(|k| sdf.value([3 + (k & 1), 2 + ((k >> 1) & 1), 5 + (k >> 2)]) < 0.0)
        .count();
    assert!(inside > 0);
    assert!(sdf.value([0, 0, 0]) > 0.0 && sdf.value([9, 9, 9]) > 0.0);
}

/// Velocity smoothing and a density target on grids of the largest cell a
/// scene allows (1 m), where the whole groom sits in one voxel: smoothing
/// (without gravity) never raises the kinetic energy, the target run stays
/// bounded.
#[test]
fn one_voxel_smoothing_and_target_grids_stay_bounded() {
    // Roots near (0.5, 0.5, 0.5), strands 0.2 m long: all inside the cell [0, 1)^3.
    let groom = Groom::from_strands((0..10).map(|k| {
        let root = Vec3::new(0.4 + 0.02 * k as f32, 0.7, 0.5);
        straight(root, Vec3::new(0.3, -1.0, 0.0).normalize(), 10, 0.02)
    }))
    .unwrap();
    // Each pass spreads the grid by a cell in every direction, so the
    // passes, not the groom, set the cost: 16 passes over 6 substeps already
    // reach 16 cells beyond the one holding the hair.
    let s = supplied([default_springs(), smoothing(1.0, 1000.0, 16)])
        .kinematic_vertices(1)
        .substeps(6);
    let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
    // Give the strands opposite velocities, so smoothing has something to do.
    let mut st = sim.state();
    for (i, v) in st.velocities.iter_mut().enumerate() {
        if !sim.model().pinned[i] {
            *v = V3::new(if i % 20 < 10 { 1.0 } else { -1.0 }, 0.0, 0.5);
        }
    }
    sim.restore(&st).unwrap();
    let m = sim.model();
    // Springs relaxed, no gravity: the energy is all kinetic, and the drag
    // toward the smoothed velocity only takes it out.
    let mut e: f64 = st
        .velocities
        .iter()
        .zip(&m.mass)
        .map(|(v, m)| 0.5 * m * v.norm_squared())
        .sum();
    for _ in 0..4 {
        let f = sim.step_frame().unwrap();
        assert!(
            f.total_energy_j() <= e * (1.0 + 1e-9),
            "{} > {e}",
            f.total_energy_j()
        );
        e = f.total_energy_j();
    }
    assert!(sim.grid_counters().momentum_splats > 0);

    let s = supplied([
        gravity(),
        default_springs(),
        strain_limit(0.1),
        density_target(1000.0, 1.0, false, 3),
    ])
    .kinematic_vertices(1);
    let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
    let target: Vec<Vec3> = groom
        .positions()
        .iter()
        .map(|p| p + Vec3::new(0.05, 0.0, 0.0))
        .collect();
    sim.set_density_target(&target).unwrap();
    let m = run(&mut sim, 6, 0.1, None);
    assert!(m.frames.iter().all(|f| f.density_target_cell_m == Some(1.0)));
}

// --- iso value at the exact maximum density ----------------------------------

/// The shell at an iso value equal to the largest density of a splatted
/// groom: no node is inside (inside is `D > iso`), which is the typed
/// `NoShell` error naming both values; one ulp lower, exactly the nodes
/// holding the maximum are inside and the field is finite.
#[test]
fn iso_at_the_exact_maximum_density() {
    let groom = hair_testkit::strands::sintel_like(40, 16);
    let mut density = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 0.004).unwrap());
    splat_density(&mut density, groom.positions()).unwrap();
    let values: Vec<f32> = density
        .active_blocks()
        .iter()
        .flat_map(|b| density.block(*b).unwrap().to_vec())
        .collect();
    let max = values.iter().cloned().fold(0.0, f32::max);
    let at_max = values.iter().filter(|&&d| d == max).count();
    match density_to_sdf(&density, max, &SdfOptions::default()) {
        Err(LevelSetError::NoShell { iso, max_density }) => assert_eq!((iso, max_density), (max, max)),
        other => panic!("iso = max density must be NoShell, got {other:?}"),
    }
    let below = max.next_down();
    let sdf = density_to_sdf(&density, below, &SdfOptions::default()).unwrap();
    let d = diagnose(&sdf);
    assert_eq!(d.non_finite, 0, "{d}");
    let mut inside = 0;
    sdf.for_each_band_node(|_, s| {
        assert!(s.is_finite());
        if s < 0.0 {
            inside += 1;
        }
    });
    println!("iso one ulp below the maximum: {inside} nodes inside, {at_max} at the maximum");
    assert_eq!(
        inside, at_max,
        "every node holding the maximum density is inside the shell"
    );
    let n = sdf.geometry().cell_size();
    sdf.for_each_band_node(|ijk, s| {
        if s < 0.0 {
            assert_eq!(density.get(ijk), max);
            assert!(s > -n, "{s}");
        }
    });
}

// --- every effect at its maximum strength at once -----------------------------

/// The head motion and effects of [`every_effect_at_maximum_strength_at_once`].
const MAX_EFFECTS: &str = r#"
        [head]
        pivot = [0.0, 1.5, 0.0]
        [[head.keyframes]]
        time_s = 0.0
        [[head.keyframes]]
        time_s = 0.25
        rotation = [0.0, 0.0, 1.0, 0.0]
        [[head.keyframes]]
        time_s = 0.5
        rotation = [-1.0, 0.0, 0.0, 0.0]
        [[effects]]
        kind = "gravity"
        [[effects]]
        kind = "springs"
        stretch = 1e4
        bend = 1e4
        twist = 1e4
        stretch_damping = 1.0
        bend_damping = 1.0
        twist_damping = 1.0
        [[effects]]
        kind = "drag"
        rate_per_s = 1000.0
        [[effects]]
        kind = "wind"
        velocity_m_s = [100.0, 0.0, 0.0]
        turbulence = 1.0
        rate_per_s = 1000.0
        [[effects]]
        kind = "strain_limit"
        max_strain = 0.1
        [[effects]]
        kind = "collisions"
        friction_static = 1.0
        friction_kinetic = 1.0
        [[effects]]
        kind = "smoothing"
        cell_size_m = 0.01
        rate_per_s = 1e6
        passes = 64
        [[effects]]
        kind = "density_target"
        source = { groom = "target.hair" }
        strength = 1000.0
        cell_size_m = 0.005
        coarse_to_fine = true
        levels = 8
"#;

/// Over logged `frames` of `sim`'s scene: the farthest any vertex got from
/// its root (in strand lengths), and the deepest a free vertex went into the
/// head sphere beyond where it started (metres; every vertex finite).
fn reach_and_new_depth(sim: &Simulation, frames: &[hair::io::log::Frame]) -> (f64, f64) {
    let m = sim.model();
    let centre = V3::new(0.0, 1.5, 0.0);
    let depth_at = |f: &hair::io::log::Frame, i: usize| {
        let local = sim
            .head_at(f.time_s)
            .inverse()
            .apply(&f.positions[i].cast::<f64>());
        0.09 - (local - centre).norm()
    };
    let start_depth: Vec<f64> = (0..m.vertex_count()).map(|i| depth_at(&frames[0], i)).collect();
    let (mut worst_reach, mut worst_extra_depth) = (0.0f64, f64::MIN);
    for f in frames {
        for s in 0..m.strand_count() {
            let r = m.range(s);
            let root = f.positions[r.start].cast::<f64>();
            for i in r {
                let p = f.positions[i].cast::<f64>();
                assert!(p.iter().all(|c| c.is_finite()), "frame {}: vertex {i}", f.frame);
                worst_reach = worst_reach.max((p - root).norm() / m.strand_length[s]);
                if !m.pinned[i] {
                    // Collisions resolved: a vertex that started outside the
                    // head stays outside, one that started inside (pushed out
                    // gently) never goes deeper.
                    worst_extra_depth = worst_extra_depth.max(depth_at(f, i) - start_depth[i].max(0.0));
                }
            }
        }
    }
    (worst_reach, worst_extra_depth)
}

/// Every effect of the scene reference at once, each at the strongest
/// setting the catalogue covers (the largest allowed value where the scene
/// caps it): 100 m/s wind with 100 % turbulence, springs with `k dt^2 / m`
/// near 1e6, drag 1e3/s, 64-pass smoothing at 1e6/s, a density target of
/// strength 1e3 on 8 coarse-to-fine levels, full friction, a fast-turning
/// head — at one step per 1/24 s frame, through the pipeline into a log. The
/// run must finish, or stop with a typed blow-up whose log keeps every good
/// frame; every logged frame is finite, within reach, and outside the head.
#[test]
fn every_effect_at_maximum_strength_at_once() {
    let dir = hair_testkit::files::scratch("hard-cases", "max-effects");
    let target = hair::core::sphere_groom(&hair::core::SphereGroomParams {
        strands: 30,
        vertices: 10,
        length_m: 0.2,
        center: [0.0, 1.5, 0.0],
        radius_m: 0.09,
        curl_radius_m: 0.01,
        curl_turns: 3.0,
        seed: 9,
    })
    .unwrap();
    hair::io::save_groom(&target, dir.join("target.hair")).unwrap();
    let text = format!(
        "frames = 6\n{}length_m = 0.2\nseed = 3\n[solver]\nsubsteps = 1\n{HEAD_SPHERE_TOML}{MAX_EFFECTS}",
        procedural_toml(30, 10)
    );
    let path = dir.join("max.toml");
    std::fs::write(&path, text).unwrap();
    let loaded = hair::pipeline::LoadedScene::load(&path).unwrap();
    assert_eq!(loaded.scene.effects.len(), 8);
    let out = dir.join("max.mcap");
    let report =
        hair::pipeline::simulate_to_log(&loaded, 6, &out, &hair::io::log::LogOptions::default(), |_| {
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    if let Some(e) = &report.stopped_by {
        // A stop must be a typed blow-up naming frame, strand and vertex.
        assert!(matches!(e, SimError::BlowUp { .. }), "{e}");
    }
    println!(
        "max effects: {} frames, stopped by {:?}, last {:?}",
        report.frames,
        report.stopped_by.as_ref().map(ToString::to_string),
        report
            .last
            .as_ref()
            .map(|l| (l.max_speed_m_s, l.max_strain, l.max_penetration_m))
    );
    assert_eq!(report.frames, 6, "stopped early: {:?}", report.stopped_by);
    let mut log = hair::io::log::FrameLogReader::open(&out).unwrap();
    assert_eq!(log.frame_count(), 7);
    let sim = Simulation::new(&loaded.scene, &loaded.groom, &[]).unwrap();
    let frames: Vec<_> = log.frames().map(Result::unwrap).collect();
    let (worst_reach, worst_extra_depth) = reach_and_new_depth(&sim, &frames);
    println!(
        "max effects: worst reach {worst_reach:.4} strand lengths, deepest new penetration {worst_extra_depth:e} m"
    );
    assert!(
        worst_reach <= 1.1 + 1e-6,
        "a strand reached {worst_reach} of its length"
    );
    assert!(
        worst_extra_depth <= 1e-5,
        "a vertex went {worst_extra_depth} m into the head"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// --- failure reporting ----------------------------------------------------------

/// An explicit run far above its stability limit blows up: the pipeline
/// stops with a typed error naming frame, step, strand, vertex and the
/// quantity that went wrong, and the log holds every frame before it, bit
/// for bit what a run stopped just before the blow-up gives.
#[test]
fn a_blow_up_names_frame_strand_vertex_and_quantity_and_the_log_keeps_every_good_frame() {
    let dir = hair_testkit::files::scratch("hard-cases", "blow-up");
    let text = "frames = 48\n".to_string()
        + &procedural_toml(5, 10)
        + r#"
        length_m = 0.1
        [strands]
        vertex_mass_kg = 1e-3
        [solver]
        substeps = 1
        integrator = "explicit"
        [[effects]]
        kind = "gravity"
        [[effects]]
        kind = "springs"
        stretch = 50.0
        bend = 50.0
        twist = 50.0
    "#;
    let path = dir.join("explicit.toml");
    std::fs::write(&path, text).unwrap();
    let loaded = hair::pipeline::LoadedScene::load(&path).unwrap();
    let out = dir.join("explicit.mcap");
    let report =
        hair::pipeline::simulate_to_log(&loaded, 48, &out, &hair::io::log::LogOptions::default(), |_| {
            std::ops::ControlFlow::Continue(())
        })
        .unwrap();
    let Some(
        e @ SimError::BlowUp {
            frame,
            strand,
            vertex,
            ..
        },
    ) = &report.stopped_by
    else {
        panic!("expected a blow-up, got {:?}", report.stopped_by);
    };
    let msg = e.to_string();
    for part in [
        format!("frame {frame}"),
        format!("strand {strand}"),
        format!("vertex {vertex}"),
    ] {
        assert!(msg.contains(&part), "{msg} does not name {part}");
    }
    assert!(*strand < 5 && *vertex < 10, "{msg}");
    assert_eq!(report.frames, *frame, "{msg}");
    // The log: the rest pose and every completed frame, each equal to a
    // fresh run's, and nothing after.
    let mut log = hair::io::log::FrameLogReader::open(&out).unwrap();
    assert_eq!(log.frame_count(), frame + 1);
    let mut sim = Simulation::new(&loaded.scene, &loaded.groom, &[]).unwrap();
    for f in log.frames() {
        let f = f.unwrap();
        if f.frame > 0 {
            sim.step_frame().unwrap();
        }
        assert_eq!(f.positions, sim.positions(), "frame {}", f.frame);
        assert_eq!(f.velocities, sim.velocities(), "frame {}", f.frame);
        assert!(f.positions.iter().all(|p| p.iter().all(|c| c.is_finite())));
    }
    assert!(sim.step_frame().is_err(), "the next frame must blow up again");
    let _ = std::fs::remove_dir_all(&dir);
}
