//! The real Sintel groom (every 20th strand) on its head collider: roots start
//! just inside the collider (about 0.4 mm from the bust) but are kinematic; the
//! run stays stable, the hair drapes onto the head, and no free vertex ends
//! inside. Skipped when ../shared/data is absent.

use std::path::PathBuf;

use hair_core::{Groom, TriangleMesh, Vec3};
use hair_sim::{Scene, Simulation};

fn data_dir() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/sintel");
    d.is_dir().then_some(d)
}

/// TressFX 4: 160-byte header, then 4 x f32 per vertex (w = 0: immovable).
fn read_tfx4(bytes: &[u8], every: usize) -> Option<Groom> {
    let u32_at = |o: usize| Some(u32::from_le_bytes(bytes.get(o..o + 4)?.try_into().ok()?) as usize);
    let (strands, verts, offset) = (u32_at(4)?, u32_at(8)?, u32_at(12)?);
    let mut positions = Vec::new();
    let mut offsets = vec![0u32];
    let mut pinned = Vec::new();
    for s in (0..strands).step_by(every) {
        for v in 0..verts {
            let o = offset + 16 * (s * verts + v);
            let f = |k: usize| {
                Some(f32::from_le_bytes(
                    bytes.get(o + 4 * k..o + 4 * k + 4)?.try_into().ok()?,
                ))
            };
            positions.push(Vec3::new(f(0)?, f(1)?, f(2)?));
            pinned.push(f(3)? == 0.0);
        }
        offsets.push(positions.len() as u32);
    }
    Groom::new(positions, offsets, pinned, None).ok()
}

fn read_obj(text: &str) -> TriangleMesh {
    let mut mesh = TriangleMesh::default();
    for line in text.lines() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let c: Vec<f32> = it.take(3).filter_map(|s| s.parse().ok()).collect();
                mesh.vertices.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let idx: Vec<u32> = it
                    .filter_map(|s| s.split('/').next()?.parse::<u32>().ok())
                    .map(|i| i - 1)
                    .collect();
                for k in 1..idx.len() - 1 {
                    mesh.triangles.push([idx[0], idx[k], idx[k + 1]]);
                }
            }
            _ => {}
        }
    }
    mesh
}

#[test]
fn sintel_on_its_collider_stays_stable_and_outside() {
    let Some(dir) = data_dir() else {
        println!("skipped: no real data");
        return;
    };
    let groom = read_tfx4(
        &std::fs::read(dir.join("SintelHairOriginal-sintel_hair.16points.tfx")).unwrap(),
        20,
    )
    .unwrap();
    let mesh = read_obj(&std::fs::read_to_string(dir.join("sintel-collider.obj")).unwrap());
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
