//! The real Sintel groom (every 20th strand) on its head collider: roots start
//! just inside the collider (about 0.4 mm from the bust) but are kinematic; the
//! run stays stable, the hair drapes onto the head, and no free vertex ends
//! inside. Skipped when ../shared/data is absent.

use hair_sim::{Scene, Simulation};
use hair_testkit::data;

#[test]
fn sintel_on_its_collider_stays_stable_and_outside() {
    let (Some(full), Some(mesh)) = (data::groom(data::SINTEL_GROOM), data::mesh(data::SINTEL_COLLIDER))
    else {
        return;
    };
    let groom = full.select_strands((0..full.strand_count()).step_by(20));
    let text = r#"
        frames = 12
        [groom]
        path = "SintelHairOriginal-sintel_hair.16points.tfx"
        [solver]
        substeps = 4
        [[colliders]]
        kind = "mesh"
        path = "sintel-collider.obj"
        sdf_resolution = 64
    "#;
    let scene = Scene::from_toml_str(text, "sintel.toml").unwrap();
    assert_eq!(scene.mesh_paths(), vec!["sintel-collider.obj"]);
    let mut sim = Simulation::new(&scene, &groom, std::slice::from_ref(&mesh)).unwrap();
    let exact = hair_sim::collider::ColliderShape::mesh(&mesh, 8, true).unwrap();
    let first = sim.step_frame().unwrap();
    println!(
        "sintel/20: frame 0 contacts {} depenetrating {} max speed {:.3}",
        first.contacts, first.depenetrating, first.max_speed_m_s
    );
    let mut max_speed = first.max_speed_m_s;
    let mut last = first.clone();
    for _ in 1..12 {
        last = sim.step_frame().unwrap();
        max_speed = max_speed.max(last.max_speed_m_s);
    }
    println!(
        "sintel/20: frame 11 contacts {} depenetrating {} penetration {:.2e} max speed {max_speed:.3}",
        last.contacts, last.depenetrating, last.max_penetration_m
    );
    assert!(first.contacts > 0, "the hair must touch the head");
    assert!(max_speed < 2.0, "max speed {max_speed} m/s");
    assert!(
        last.max_penetration_m < 2e-3,
        "left {} m deep",
        last.max_penetration_m
    );
    // Free vertices end outside the mesh (exact parry distance), up to the
    // baked field's error, except those still being pushed out.
    let inside = sim
        .positions_f64()
        .iter()
        .enumerate()
        .filter(|(i, p)| !sim.model().pinned[*i] && exact.query(p, 1.0).is_some_and(|(d, _)| d < -1e-3))
        .count();
    assert!(
        inside as u64 <= last.depenetrating,
        "{inside} inside, {} depenetrating",
        last.depenetrating
    );
}

/// Ratboy's mohawk on his body mesh, as `scenes/ratboy.toml` (every strand):
/// strands of 50 µm segments whose roots lie on the skin used to be stretched
/// tenfold in the first frame by the 0.5 mm contact shell (max strain 9.79);
/// vertices are now pushed out only as far as their strand reaches.
#[test]
fn ratboy_on_his_body_is_not_stretched_by_the_contact_shell() {
    let (Some(groom), Some(mesh)) = (data::groom(data::RATBOY_GROOM), data::mesh(data::RATBOY_BODY)) else {
        return;
    };
    let text = std::fs::read_to_string(data::workspace_root().join("scenes/ratboy.toml")).unwrap();
    let scene = Scene::from_toml_str(&text, "ratboy.toml").unwrap();
    let mut sim = Simulation::new(&scene, &groom, std::slice::from_ref(&mesh)).unwrap();
    let mut max_strain: f64 = 0.0;
    let mut contacts = 0;
    for _ in 0..2 {
        let st = sim.step_frame().unwrap();
        max_strain = max_strain.max(st.max_strain);
        contacts += st.contacts;
    }
    println!("ratboy: 2 frames, max strain {max_strain:.3}, contacts {contacts}");
    assert!(contacts > 0, "the mohawk must touch the body");
    assert!(max_strain < 1.0, "max strain {max_strain}");
}

/// Sintel's groom (every 20th strand) on her collider skinned by
/// [`hair_testkit::skinning::skinned_bust`]: every root binds within the
/// scene's tolerance, rides on the bent and turned surface, and the run
/// stays stable. Skipped when ../shared/data is absent.
#[test]
fn sintel_on_the_skinned_bust_binds_every_root_and_rides_on_it() {
    let (Some(full), Some(mesh)) = (data::groom(data::SINTEL_GROOM), data::mesh(data::SINTEL_COLLIDER))
    else {
        return;
    };
    let groom = full.select_strands((0..full.strand_count()).step_by(20));
    let anim =
        hair_testkit::skinning::skinned_bust(&mesh, &hair_testkit::skinning::BustRig::SINTEL, 13, 24.0);
    let text = r#"
        frames = 12
        [groom]
        path = "sintel.tfx"
        [solver]
        substeps = 4
        [[colliders]]
        kind = "mesh"
        path = "bust.%04d.obj"
        [colliders.animation]
        kind = "obj_sequence"
        first_frame = 0
        last_frame = 12
        [scalp]
        collider = 0
        tolerance_m = 0.01
    "#;
    let scene = Scene::from_toml_str(text, "sintel_skinned.toml").unwrap();
    let mut sim = Simulation::with_animated(&scene, &groom, &[], std::slice::from_ref(&anim)).unwrap();
    for _ in 0..12 {
        sim.step_frame().unwrap();
    }
    // The roots went with the skin: each keeps its distance to the surface
    // (bound at about 0.4 mm) on the bent and turned mesh.
    let distance = |frame: usize, p: &hair_sim::V3| {
        use parry3d::query::PointQuery;
        let v: Vec<parry3d::math::Vector> = anim
            .frame(frame)
            .iter()
            .map(|v| parry3d::math::Vector::new(v.x, v.y, v.z))
            .collect();
        let tm = parry3d::shape::TriMesh::new(v, anim.triangles().to_vec()).unwrap();
        let q = tm
            .project_local_point(
                parry3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32),
                false,
            )
            .point;
        (hair_sim::V3::new(f64::from(q.x), f64::from(q.y), f64::from(q.z)) - p).norm()
    };
    let mut worst = 0.0f64;
    let mut moved = 0.0f64;
    for s in (0..groom.strand_count()).step_by(7) {
        let r = groom.strand_offsets()[s] as usize;
        let p0 = groom.positions()[r].cast::<f64>();
        let p = sim.positions_f64()[r];
        worst = worst.max((distance(12, &p) - distance(0, &p0)).abs());
        moved = moved.max((p - p0).norm());
    }
    println!(
        "sintel/20 on the skinned bust: roots moved up to {moved:.4} m; their distance to the surface changed by at most {worst:.2e} m"
    );
    assert!(moved > 0.05, "the roots barely moved: {moved}");
    assert!(worst < 1e-3, "a root's distance to the skin changed by {worst} m");
}
