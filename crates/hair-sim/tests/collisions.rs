//! Collisions: no vertex ends a step inside a collider; strands that start
//! inside leave gently; teleport and reset.

use hair_core::{Groom, Vec3};
use hair_sim::collider::ColliderShape;
use hair_sim::effects::CollisionsParams;
use hair_sim::scene::{ColliderSpec, EffectSpec};
use hair_sim::{RigidTransform, Simulation, V3};
use hair_testkit::meshes::closed_sphere;
use hair_testkit::scenes::*;
use hair_testkit::states::*;
use nalgebra::UnitQuaternion;

/// Strands that start above a ball and fall onto it.
fn rain(n: usize) -> Groom {
    let strands: Vec<Vec<_>> = (0..n)
        .map(|k| {
            let a = k as f64 * 2.399;
            let r = 0.06 * ((k as f64 + 0.5) / n as f64).sqrt();
            let top = V3::new(r * a.cos(), 0.2 + 0.002 * k as f64, r * a.sin());
            (0..20)
                .map(|i| (top + V3::new(0.01 * i as f64, 0.0, 0.0)).cast::<f32>())
                .collect()
        })
        .collect();
    Groom::from_strands(strands).unwrap()
}

#[test]
fn no_vertex_ends_a_step_inside_a_sphere_or_a_mesh() {
    let ball = ColliderSpec::Sphere {
        center: [0.0, 0.0, 0.0],
        radius_m: 0.1,
    };
    let mesh = ColliderSpec::Mesh {
        path: "ball.obj".into(),
        sdf_resolution: 48,
        exact: false,
        animation: None,
    };
    let ball_mesh = closed_sphere(Vec3::zeros(), 0.1, 24, 48);
    let exact = ColliderShape::mesh(&ball_mesh, 8, true).unwrap();
    for (collider, meshes) in [(ball, vec![]), (mesh, vec![ball_mesh.clone()])] {
        let mut s = supplied(vec![gravity(), springs(5.0, 0.05, 0.02, 1e-4), collisions()]).substeps(8);
        s.colliders = vec![collider.clone()];
        // Only the roots are kinematic, above the ball: the strands swing down and drape over it.
        s.strands.kinematic_vertices = 1;
        s.strands.vertex_mass_kg = Some(1e-5);
        let groom = rain(40);
        let mut sim = Simulation::new(&s, &groom, &meshes).unwrap();
        let mut contacts = 0;
        for frame in 0..24 {
            let st = sim.step_frame().unwrap();
            contacts += st.contacts;
            for (i, p) in sim.positions_f64().iter().enumerate() {
                if sim.model().pinned[i] {
                    continue;
                }
                let d = match &collider {
                    ColliderSpec::Sphere { .. } => p.norm() - 0.1,
                    _ => exact.query(p, 1.0).map_or(1.0, |(d, _)| d),
                };
                assert!(d > -1e-4, "{collider:?} frame {frame}: vertex {i} is {d} inside");
            }
        }
        assert!(contacts > 0, "the strands must touch the ball");
    }
}

/// A strand on top of a ball of radius 0.09, its free part 5 mm inside.
fn buried_strand() -> Groom {
    let r = 0.09 - 0.005;
    let mut pts = vec![V3::new(0.0, 0.095, 0.0)];
    pts.extend((1..12).map(|i| {
        let a = 0.03 * i as f64;
        V3::new(r * a.sin(), r * a.cos(), 0.0)
    }));
    Groom::from_strands([pts.iter().map(|p| p.cast::<f32>()).collect::<Vec<_>>()]).unwrap()
}

#[test]
fn strand_started_5mm_inside_leaves_within_10_frames_with_bounded_speed() {
    let mut s = supplied(vec![gravity(), springs(5.0, 0.05, 0.02, 1e-4), collisions()]).substeps(8);
    s.colliders = vec![ColliderSpec::Sphere {
        center: [0.0, 0.0, 0.0],
        radius_m: 0.09,
    }];
    s.strands.kinematic_vertices = 1;
    s.strands.vertex_mass_kg = Some(1e-5);
    let mut sim = Simulation::new(&s, &buried_strand(), &[]).unwrap();
    let first = sim.step_frame().unwrap();
    assert!(
        first.depenetrating > 0,
        "the push-out must be gradual, not one step"
    );
    let mut max_speed = first.max_speed_m_s;
    let mut out_at = None;
    for frame in 1..10 {
        let st = sim.step_frame().unwrap();
        max_speed = max_speed.max(st.max_speed_m_s);
        if st.depenetrating == 0 && out_at.is_none() {
            out_at = Some(frame);
        }
    }
    assert!(out_at.is_some(), "still inside after 10 frames");
    assert!(max_speed < 0.5, "push-out too violent: {max_speed} m/s");
    let thickness = CollisionsParams::default().thickness_m;
    for p in &sim.positions_f64()[1..] {
        assert!(p.norm() - 0.09 > thickness - 1e-6, "{}", p.norm());
    }
}

#[test]
fn static_friction_holds_a_particle_on_a_slope_and_kinetic_friction_slows_it() {
    // A particle (the free end of a strand with a negligible spring) resting
    // on a 1 m ball, 30 degrees from its top: tan 30° = 0.577.
    let r = 1.0 + 5e-4;
    let a = 30f64.to_radians();
    let tip = V3::new(r * a.sin(), r * a.cos(), 0.0);
    let root = V3::new(0.0, 1.5, 0.0);
    let groom = Groom::from_strands([vec![root.cast::<f32>(), tip.cast::<f32>()]]).unwrap();
    let slide = |mu_s: f64, mu_k: f64| {
        let mut s = supplied(vec![gravity(), springs(1e-12, 0.0, 0.0, 0.0)]).substeps(8);
        s.effects.push(EffectSpec::new(CollisionsParams {
            friction_static: mu_s,
            friction_kinetic: mu_k,
            ..Default::default()
        }));
        s.colliders = vec![ColliderSpec::Sphere {
            center: [0.0, 0.0, 0.0],
            radius_m: 1.0,
        }];
        s.strands.kinematic_vertices = 1;
        s.strands.vertex_mass_kg = Some(1e-5);
        let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
        for _ in 0..12 {
            sim.step_frame().unwrap();
        }
        (sim.positions_f64()[1] - tip).norm()
    };
    let stuck = slide(0.8, 0.6);
    let kinetic = slide(0.3, 0.3);
    let free = slide(0.0, 0.0);
    assert!(stuck < 1e-3, "static friction let it slide {stuck} m");
    assert!(free > 0.1, "frictionless slide only {free} m");
    assert!(
        kinetic > 2.0 * stuck && kinetic < 0.9 * free,
        "kinetic {kinetic}, free {free}"
    );
}

#[test]
fn teleport_10_m_keeps_shape_relative_to_head_and_has_no_bounce() {
    let s = generated(60, 12).head_sphere();
    let g = s.generate_groom().unwrap().unwrap();
    let mut sim = Simulation::new(&s, &g, &[]).unwrap();
    for _ in 0..6 {
        sim.step_frame().unwrap();
    }
    let before = sim.positions_f64().to_vec();
    let head_before = sim.head_at(sim.time_s());
    let jump = RigidTransform {
        rotation: UnitQuaternion::from_euler_angles(0.3, 1.2, -0.4),
        translation: V3::new(10.0, -3.0, 4.0),
    };
    sim.teleport(jump);
    let map = jump.compose(&head_before.inverse());
    let moved = before.iter().map(|p| map.apply(p)).collect::<Vec<_>>();
    assert!(max_abs_diff(sim.positions_f64(), &moved) < 1e-12);
    assert!(sim.velocities_f64().iter().all(|v| v.norm() == 0.0));
    // Shape relative to the head is kept: the next frame moves no faster
    // than the settled hair did before the jump (no bounce).
    let st = sim.step_frame().unwrap();
    assert!(
        st.max_speed_m_s < 0.5,
        "bounce after teleport: {} m/s",
        st.max_speed_m_s
    );
    assert!(st.max_strain < 0.2);
    // Reset returns to the rest shape on the (teleported) head.
    sim.reset();
    let head = sim.head_at(sim.time_s());
    let rest: Vec<V3> = sim.model().rest.iter().map(|p| head.apply(p)).collect();
    assert!(max_abs_diff(sim.positions_f64(), &rest) < 1e-12);
}

#[test]
fn teleport_and_reset_events_in_a_scene() {
    let text = r#"
        frames = 4
        [groom.generator]
        strand_count = 10
        vertices_per_strand = 8
        [groom.generator.scalp]
        center_m = [0.0, 1.5, 0.0]
        radii_m = [0.09, 0.09, 0.09]
        [[events]]
        action = "teleport"
        frame = 2
        translation = [10.0, 0.0, 0.0]
        [[events]]
        action = "reset"
        frame = 3
    "#;
    let s = hair_sim::Scene::from_toml_str(text, "events.toml").unwrap();
    let g = s.generate_groom().unwrap().unwrap();
    let mut sim = Simulation::new(&s, &g, &[]).unwrap();
    sim.step_frame().unwrap();
    sim.step_frame().unwrap();
    assert!(sim.positions_f64()[0].x < 1.0);
    sim.step_frame().unwrap();
    assert!(
        (sim.positions_f64()[0].x - 10.0).abs() < 0.2,
        "{}",
        sim.positions_f64()[0]
    );
    let st = sim.step_frame().unwrap();
    assert!(st.max_speed_m_s < 0.5);
}

/// A strand of 50 µm segments lying on a ball, its root 10 µm off the
/// surface (Ratboy's mohawk has such strands on the body mesh).
fn fine_strand_on_the_skin() -> Groom {
    let pts: Vec<_> = (0..30)
        .map(|i| V3::new(5e-5 * i as f64, 0.09 + 1e-5, 0.0).cast::<f32>())
        .collect();
    Groom::from_strands([pts]).unwrap()
}

#[test]
fn fine_segments_next_to_a_root_on_the_skin_are_not_stretched_by_the_contact_shell() {
    // The contact shell (0.5 mm) is ten segments thick: pushing vertex 2 out
    // to it would stretch segment 1 from 50 µm to 0.5 mm (strain 9, as
    // Ratboy's 9.8). Each vertex is pushed only as far as the strand reaches.
    let mut s = supplied(vec![gravity(), springs(5.0, 0.05, 0.02, 1e-4), collisions()]).substeps(8);
    s.colliders = vec![ColliderSpec::Sphere {
        center: [0.0, 0.0, 0.0],
        radius_m: 0.09,
    }];
    s.limits.max_strain = 100.0;
    let groom = fine_strand_on_the_skin();
    let mut sim = Simulation::new(&s, &groom, &[]).unwrap();
    let thickness = CollisionsParams::default().thickness_m;
    let mut max_strain: f64 = 0.0;
    for _ in 0..6 {
        max_strain = max_strain.max(sim.step_frame().unwrap().max_strain);
    }
    assert!(max_strain < 0.2, "max strain {max_strain}");
    // Vertices the strand can lift clear of the shell are outside it; the
    // others are at their reach (root distance plus arc length), not deeper.
    let x = sim.positions_f64();
    let root_d = 1e-5;
    for (i, p) in x.iter().enumerate().skip(2) {
        let d = p.norm() - 0.09;
        let reach = root_d + 5e-5 * (i - 1) as f64;
        let want = thickness.min(reach);
        assert!(d > want - 2e-5, "vertex {i}: {d} from the ball, wants {want}");
    }
    assert!(x[29].norm() - 0.09 > thickness - 1e-6);
}

/// The per-vertex clearance cache skips collider queries of vertices that
/// are certainly out of contact: on or off, the same bits, through contacts,
/// a moving head and a teleport.
#[test]
fn contact_cache_changes_no_result() {
    let mesh = ColliderSpec::Mesh {
        path: "ball.obj".into(),
        sdf_resolution: 32,
        exact: false,
        animation: None,
    };
    let ball = ColliderSpec::Sphere {
        center: [0.15, 0.0, 0.0],
        radius_m: 0.05,
    };
    let ball_mesh = closed_sphere(Vec3::zeros(), 0.1, 24, 48);
    for colliders in [vec![mesh.clone()], vec![mesh, ball]] {
        let mut s = supplied(vec![gravity(), springs(5.0, 0.05, 0.02, 1e-4), collisions()]).substeps(4);
        s.colliders = colliders;
        s.strands.kinematic_vertices = 1;
        s.strands.vertex_mass_kg = Some(1e-5);
        let groom = rain(30);
        let run = |cache: bool| {
            let mut sim = Simulation::new(&s, &groom, std::slice::from_ref(&ball_mesh)).unwrap();
            sim.set_contact_cache(cache);
            let mut contacts = 0;
            let mut states = Vec::new();
            for frame in 0..16 {
                if frame == 9 {
                    let turn = UnitQuaternion::from_axis_angle(&V3::z_axis(), 0.3);
                    sim.teleport(RigidTransform::about_pivot(
                        turn,
                        V3::new(0.0, 0.01, 0.0),
                        V3::zeros(),
                    ));
                }
                contacts += sim.step_frame().unwrap().contacts;
                states.push((bits(sim.positions_f64()), bits(sim.velocities_f64())));
            }
            (contacts, states)
        };
        let (with, without) = (run(true), run(false));
        assert!(
            with.0 > 100,
            "the strands must reach the collider: {} contacts",
            with.0
        );
        assert_eq!(with, without);
    }
}
