//! A deforming character: roots riding on the scalp, a rigid motion given
//! as a mesh sequence against the same motion as keyframes, push-out and
//! friction against a moving surface, determinism, and refused inputs.

use hair_core::{AnimatedMesh, Groom, TriangleMesh, Vec3};
use hair_sim::effects::{CollisionsParams, EffectSpec};
use hair_sim::scene::{KeyframeSpec, ScalpSpec};
use hair_sim::{Simulation, V3};
use hair_testkit::deforming::{
    ELLIPSOID_CENTER, bake_rigid, deforming_head, deforming_scene, groom_on_mesh, moving_slab,
    sequence_collider,
};
use hair_testkit::scenes::{SceneExt, collisions, default_springs, gravity, springs, supplied};
use hair_testkit::threads::with_threads;
use parry3d::math::Vector as G;
use parry3d::query::{PointQuery, PointQueryWithLocation};
use parry3d::shape::{TriMesh, TriMeshFlags};

const FPS: f64 = 24.0;

/// The mesh at `time_s` as an oriented parry mesh (triangle order kept).
fn parry_at(anim: &AnimatedMesh, time_s: f64) -> TriMesh {
    let mut p = Vec::new();
    anim.positions_at(time_s, &mut p);
    let v: Vec<G> = p
        .iter()
        .map(|p| G::new(p.x as f32, p.y as f32, p.z as f32))
        .collect();
    TriMesh::with_flags(
        v,
        anim.triangles().to_vec(),
        TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES,
    )
    .unwrap()
}

fn g(p: &V3) -> G {
    G::new(p.x as f32, p.y as f32, p.z as f32)
}

fn head_setup(frames: usize) -> (AnimatedMesh, Groom, hair_sim::Scene) {
    let (rest, anim) = deforming_head(frames + 1, FPS);
    let groom = groom_on_mesh(&rest, 40, 10, 0.12, ELLIPSOID_CENTER[1] + 0.03);
    let scene = deforming_scene(
        supplied([gravity(), default_springs(), collisions()]).frames(frames as u64),
        frames + 1,
        FPS,
    );
    (anim, groom, scene)
}

#[test]
fn roots_ride_on_the_deforming_scalp_and_first_segments_keep_their_angle() {
    let frames = 48;
    let (anim, groom, scene) = head_setup(frames);
    let mut sim = Simulation::with_animated(&scene, &groom, &[], std::slice::from_ref(&anim)).unwrap();
    let offsets = groom.strand_offsets().to_vec();
    let angle = |tm: &TriMesh, x: &[V3], s: usize| {
        let (r, n1) = (offsets[s] as usize, offsets[s] as usize + 1);
        let (_, (tri, _)) = tm.project_local_point_and_get_location(g(&x[r]), false);
        let normal = tm.triangle(tri).normal().unwrap();
        let seg = (x[n1] - x[r]).normalize();
        let n = V3::new(f64::from(normal.x), f64::from(normal.y), f64::from(normal.z));
        seg.dot(&n).clamp(-1.0, 1.0).acos().to_degrees()
    };
    let tm0 = parry_at(&anim, 0.0);
    let start: Vec<f64> = (0..groom.strand_count())
        .map(|s| angle(&tm0, sim.positions_f64(), s))
        .collect();
    let (mut worst_d, mut worst_a) = (0.0f64, 0.0f64);
    for _ in 0..frames {
        sim.step_frame().unwrap();
        let tm = parry_at(&anim, sim.time_s());
        let x = sim.positions_f64();
        for s in 0..groom.strand_count() {
            let root = x[offsets[s] as usize];
            let q = tm.project_local_point(g(&root), false).point;
            let d = (V3::new(f64::from(q.x), f64::from(q.y), f64::from(q.z)) - root).norm();
            worst_d = worst_d.max(d);
            worst_a = worst_a.max((angle(&tm, x, s) - start[s]).abs());
        }
    }
    assert!(worst_d < 1e-5, "a root left the scalp by {worst_d} m");
    assert!(
        worst_a < 0.5,
        "a first segment turned {worst_a} degrees against the surface"
    );
    // The head did move: the last frame's roots are far from the first's.
    let moved = (sim.positions_f64()[0] - groom.positions()[0].cast::<f64>()).norm();
    assert!(moved > 0.01, "roots moved only {moved} m");
}

/// The same rigid motion (a 40° turn and a drift over 2 s) as head
/// keyframes on a rigid mesh and as a mesh sequence baked at 24 frames per
/// second: the strands agree to the linear interpolation's error between
/// the sequence's frames.
#[test]
fn a_rigid_motion_as_a_mesh_sequence_matches_the_same_keyframes() {
    let frames = 48;
    let (rest, _) = deforming_head(1, FPS);
    let groom = groom_on_mesh(&rest, 40, 10, 0.12, ELLIPSOID_CENTER[1] + 0.03);
    let base = supplied([gravity(), default_springs(), collisions()]).frames(frames as u64);
    let pivot = [0.0, 1.45, 0.0];
    let half = 20f64.to_radians().sin_cos();
    let keys = vec![
        KeyframeSpec {
            time_s: 0.0,
            translation: [0.0; 3],
            rotation: [1.0, 0.0, 0.0, 0.0],
        },
        KeyframeSpec {
            time_s: 2.0,
            translation: [0.03, 0.01, 0.0],
            rotation: [half.1, 0.0, half.0, 0.0],
        },
    ];
    let mut rigid = base.clone();
    rigid.head.pivot = pivot;
    rigid.head.keyframes = keys;
    rigid.colliders = vec![hair_sim::scene::ColliderSpec::Mesh {
        path: "head.obj".into(),
        sdf_resolution: 64,
        exact: true,
        animation: None,
    }];
    let motion = rigid.head_motion();
    let baked = bake_rigid(&rest, &motion, frames + 1, FPS);
    let deforming = deforming_scene(base, frames + 1, FPS);
    let mut a = Simulation::new(&rigid, &groom, std::slice::from_ref(&rest)).unwrap();
    let mut b = Simulation::with_animated(&deforming, &groom, &[], std::slice::from_ref(&baked)).unwrap();
    let mut worst = 0.0f64;
    for _ in 0..frames {
        a.step_frame().unwrap();
        b.step_frame().unwrap();
        let (xa, xb) = (a.positions_f64(), b.positions_f64());
        let ms = xa
            .iter()
            .zip(xb)
            .map(|(p, q)| (p - q).norm_squared())
            .sum::<f64>()
            / xa.len() as f64;
        worst = worst.max(ms.sqrt());
    }
    assert!(
        worst < 1e-4,
        "state RMS {worst} m between keyframes and the baked sequence"
    );
    // The motion was not trivial: the tips travelled centimetres.
    let travel = (a.positions_f64()[9] - groom.positions()[9].cast::<f64>()).norm();
    assert!(travel > 0.02, "tip moved only {travel} m");
}

/// Strands laid over a block that rises 3 cm in a second (a shoulder
/// lifting): they are carried up, never left inside, and no vertex of the
/// hair on the deforming head ends a frame deeper than the contact shell.
#[test]
fn a_rising_shoulder_lifts_the_strands_lying_on_it() {
    let thickness = CollisionsParams::default().thickness_m;
    let frames = 24;
    let rise = V3::new(0.0, 0.03, 0.0);
    let slab = moving_slab(
        V3::new(0.0, -0.1, -0.1),
        V3::new(0.3, 0.0, 0.1),
        rise,
        frames + 1,
        FPS,
    );
    // Each strand: a root on a still scalp triangle 5 cm above the block's
    // edge, then a run lying on the block's top.
    let lists: Vec<Vec<Vec3>> = (0..5)
        .map(|k| {
            let z = -0.04 + 0.02 * k as f32;
            let mut v = vec![Vec3::new(0.0, 0.05, z)];
            v.extend((1..12).map(|i| Vec3::new(0.02 * i as f32, thickness as f32, z)));
            v
        })
        .collect();
    let groom = Groom::from_strands(lists).unwrap();
    let scalp = AnimatedMesh::still(&TriangleMesh {
        vertices: vec![
            Vec3::new(-0.1, 0.05, -0.2),
            Vec3::new(0.0, 0.05, 0.2),
            Vec3::new(0.1, 0.05, -0.2),
        ],
        normals: None,
        triangles: vec![[0, 1, 2]],
    })
    .unwrap();
    let mut scene = supplied([gravity(), springs(2.0, 0.02, 0.0, 1e-4), collisions()])
        .frames(frames as u64)
        .kinematic_vertices(1);
    scene.colliders = vec![sequence_collider("block.%04d.obj", frames + 1, FPS, true)];
    scene.scalp = Some(still_scalp());
    let mut sim = Simulation::with_animated(&scene, &groom, &[], &[slab, scalp]).unwrap();
    let mut lowest_above_top = f64::INFINITY;
    for f in 1..=frames {
        sim.step_frame().unwrap();
        let top = rise.y * f as f64 / FPS;
        for (i, p) in sim.positions_f64().iter().enumerate() {
            // Over the block's top (a strand sliding off its side hangs there).
            if i % 12 != 0 && p.x > 0.01 && p.x < 0.29 && p.z.abs() < 0.095 {
                lowest_above_top = lowest_above_top.min(p.y - top);
            }
        }
    }
    assert!(
        lowest_above_top > -thickness,
        "a vertex is {lowest_above_top} m below the risen top"
    );
    let x = sim.positions_f64();
    // The middle strand (z = 0) stays on the top and rises with it.
    assert!(
        x[30].y > 0.025,
        "the middle of a strand was not lifted: {:?}",
        x[30]
    );

    let (anim, groom, scene) = head_setup(24);
    let mut sim = Simulation::with_animated(&scene, &groom, &[], std::slice::from_ref(&anim)).unwrap();
    let mut deepest = 0.0f64;
    for _ in 0..24 {
        sim.step_frame().unwrap();
        let tm = parry_at(&anim, sim.time_s());
        for (i, p) in sim.positions_f64().iter().enumerate() {
            if sim.model().pinned[i] {
                continue;
            }
            let q = tm.project_local_point(g(p), false);
            if q.is_inside {
                let d =
                    (V3::new(f64::from(q.point.x), f64::from(q.point.y), f64::from(q.point.z)) - p).norm();
                deepest = deepest.max(d);
            }
        }
    }
    assert!(
        deepest <= thickness,
        "a vertex ended {deepest} m inside the deforming head"
    );
}

fn still_scalp() -> ScalpSpec {
    ScalpSpec {
        collider: None,
        path: Some("scalp.obj".into()),
        animation: None,
        tolerance_m: 5e-3,
    }
}

/// A particle (the free end of a strand with a negligible spring) resting
/// on a block sliding at 2 cm/s: static friction carries it at the block's
/// speed; without friction it stays behind.
#[test]
fn static_friction_carries_a_particle_at_the_moving_surface_speed() {
    let thickness = CollisionsParams::default().thickness_m;
    let speed = 0.02;
    let frames = 24;
    let run = |mu: f64| {
        let slab = moving_slab(
            V3::new(-0.2, -0.1, -0.2),
            V3::new(0.2, 0.0, 0.2),
            V3::new(speed, 0.0, 0.0),
            frames + 1,
            FPS,
        );
        let tip = Vec3::new(0.0, thickness as f32, 0.0);
        let groom = Groom::from_strands([vec![Vec3::new(0.0, 0.3, 0.0), tip]]).unwrap();
        let scalp = AnimatedMesh::still(&TriangleMesh {
            vertices: vec![
                Vec3::new(-0.1, 0.3, -0.1),
                Vec3::new(0.0, 0.3, 0.1),
                Vec3::new(0.1, 0.3, -0.1),
            ],
            normals: None,
            triangles: vec![[0, 1, 2]],
        })
        .unwrap();
        let mut scene = supplied([
            gravity(),
            springs(1e-12, 0.0, 0.0, 0.0),
            EffectSpec::new(CollisionsParams {
                friction_static: mu,
                friction_kinetic: mu * 0.75,
                ..Default::default()
            }),
        ])
        .frames(frames as u64)
        .kinematic_vertices(1)
        .vertex_mass(1e-5);
        scene.colliders = vec![sequence_collider("block.%04d.obj", frames + 1, FPS, true)];
        scene.scalp = Some(still_scalp());
        let mut sim = Simulation::with_animated(&scene, &groom, &[], &[slab, scalp]).unwrap();
        for _ in 0..frames {
            sim.step_frame().unwrap();
        }
        let moved = sim.positions_f64()[1].x;
        moved / (speed * sim.time_s())
    };
    let stuck = run(0.8);
    let free = run(0.0);
    assert!(
        (stuck - 1.0).abs() < 0.02,
        "static friction carried it at {stuck} of the surface speed"
    );
    assert!(
        free.abs() < 0.05,
        "without friction it still moved at {free} of the surface speed"
    );
}

#[test]
fn a_deforming_run_is_bit_identical_on_one_and_two_threads() {
    let (anim, groom, scene) = head_setup(12);
    let run = |cache: bool| {
        let mut sim = Simulation::with_animated(&scene, &groom, &[], std::slice::from_ref(&anim)).unwrap();
        sim.set_contact_cache(cache);
        for _ in 0..12 {
            sim.step_frame().unwrap();
        }
        sim.positions_f64()
            .iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()))
            .collect::<Vec<u64>>()
    };
    let one = with_threads(1, || run(true));
    let two = with_threads(2, || run(true));
    assert!(one == two, "1 and 2 threads differ");
    // The contact cache (clearances and bounded queries) changes no bit.
    assert!(
        with_threads(2, || run(false)) == two,
        "the contact cache changed the result"
    );
}

#[test]
fn a_root_far_from_the_scalp_is_refused_naming_the_strand() {
    let (anim, groom, scene) = head_setup(4);
    let mut strands: Vec<Vec<Vec3>> = (0..groom.strand_count())
        .map(|s| groom.strand(s).positions.to_vec())
        .collect();
    for v in &mut strands[3] {
        *v += Vec3::new(0.0, 0.05, 0.0);
    }
    let far = Groom::from_strands(strands).unwrap();
    let e = Simulation::with_animated(&scene, &far, &[], std::slice::from_ref(&anim)).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("strand 3") && text.contains("from the scalp"),
        "{text}"
    );
    // Head keyframes with a deforming collider are refused, not mixed.
    let mut keyed = scene.clone();
    keyed = keyed.head_keys(
        [0.0; 3],
        &[(0.0, [1.0, 0.0, 0.0, 0.0]), (1.0, [1.0, 0.0, 0.0, 0.0])],
    );
    let e = Simulation::with_animated(&keyed, &groom, &[], std::slice::from_ref(&anim)).unwrap_err();
    assert!(e.to_string().contains("keyframes"), "{e}");
    // The wrong number of animated meshes.
    assert!(Simulation::with_animated(&scene, &groom, &[], &[]).is_err());
}

#[test]
fn bad_animation_and_scalp_keys_are_refused_naming_the_key() {
    let base = "[groom.procedural]\nstrands = 4\nvertices = 4\n[[colliders]]\nkind = \"mesh\"\n";
    let refused = |extra: &str, key: &str| {
        let text = format!("{base}{extra}");
        let e = hair_sim::Scene::from_toml_str(&text, "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{extra}: {e}");
    };
    refused(
        "path = \"bust.obj\"\n[colliders.animation]\nkind = \"obj_sequence\"\nfirst_frame = 1\nlast_frame = 4\n",
        "colliders[0].animation.kind",
    );
    refused(
        "path = \"bust.%04d.obj\"\n[colliders.animation]\nkind = \"obj_sequence\"\nfirst_frame = 5\nlast_frame = 4\n",
        "colliders[0].animation.last_frame",
    );
    refused(
        "path = \"bust.%04d.obj\"\n[colliders.animation]\nkind = \"obj_sequence\"\nfirst_frame = 1\nlast_frame = 4\nframe_rate = 0.0\n",
        "frame_rate",
    );
    refused("path = \"head.obj\"\n[scalp]\ncollider = 0\n", "scalp.collider");
    refused("path = \"head.obj\"\n[scalp]\n", "scalp");
    refused(
        "path = \"head.obj\"\n[scalp]\npath = \"scalp.obj\"\n[[head.keyframes]]\ntime_s = 0.0\n",
        "head.keyframes",
    );
    let ok = format!(
        "{base}path = \"bust.%04d.obj\"\n[colliders.animation]\nkind = \"obj_sequence\"\nfirst_frame = 1\nlast_frame = 4\n"
    );
    let s = hair_sim::Scene::from_toml_str(&ok, "s.toml").unwrap();
    assert_eq!(s.deforming_colliders(), vec![0]);
    assert!(s.mesh_paths().is_empty());
    assert_eq!(s.animated_mesh_sources().len(), 1);
}
