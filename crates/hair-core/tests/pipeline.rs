//! The geometry pipeline end to end, within hair-core: a procedural groom
//! from a TOML scene, resampled along its B-splines, framed by parallel
//! transport, with rest normals carried through a rigid head motion.

use hair_core::{GroomFrames, GroomParams, HairStyle, RootReference, Vec3, generate_groom, resample_groom};
use nalgebra::{Rotation3, Unit};
use serde::Deserialize;

/// How a scene file embeds the generator's parameters.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Scene {
    groom: GroomParams,
}

const SCENE: &str = r#"
[groom]
seed = 42
strand_count = 120
vertices_per_strand = 12
style = "wavy"
amplitude_m = 0.006
[groom.scalp]
radii_m = [0.09, 0.1, 0.1]
"#;

#[test]
fn scene_groom_resamples_frames_and_carries_normals_with_the_head() {
    let scene: Scene = toml::from_str(SCENE).unwrap();
    assert_eq!(scene.groom.style, HairStyle::Wavy);
    let params = scene.groom;
    let scalp = params.scalp.ellipsoid();
    let groom = generate_groom(&params).unwrap();
    let fine = resample_groom(&groom, 40).unwrap();
    fine.validate(1e-5).unwrap();
    assert_eq!(fine.vertex_count(), 120 * 40);
    assert_eq!(fine.thickness(), groom.thickness());
    for (a, b) in groom.strands().zip(fine.strands()) {
        assert_eq!(a.positions[0], b.positions[0]);
        assert_eq!(a.positions[11], b.positions[39]);
        assert!(
            b.positions[1..].iter().all(|p| scalp.implicit(p) > 1.0),
            "strand {}",
            b.index
        );
        assert!(b.pinned[0] && !b.pinned[39]);
    }

    // Head-fixed reference: the face direction. Roots avoid the face cone,
    // so it is never parallel to a root tangent.
    let forward = Vec3::from(params.scalp.face_direction);
    let rest = GroomFrames::compute(&fine, RootReference::Uniform(forward)).unwrap();
    assert!(rest.max_orthonormality_error() < 1e-5);
    let rest_normals: Vec<Vec3> = fine
        .positions()
        .iter()
        .map(|p| (p - scalp.center).normalize())
        .collect();
    let local = rest.to_local(&rest_normals).unwrap();

    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vec3::new(0.2, 1.0, -0.3)), 0.8);
    let shift = Vec3::new(0.0, 1.6, 0.05);
    let posed = fine
        .with_positions(fine.positions().iter().map(|p| rot * p + shift).collect())
        .unwrap();
    let mut frames = rest.clone();
    frames
        .update(&posed, RootReference::Uniform(rot * forward))
        .unwrap();
    let carried = frames.to_world(&local).unwrap();
    let worst = rest_normals
        .iter()
        .zip(&carried)
        .map(|(n, c)| (rot * n - c).norm())
        .fold(0.0f32, f32::max);
    assert!(worst < 1e-4, "carried normals off by {worst}");
}

#[test]
fn unknown_scene_keys_are_rejected_with_their_name() {
    let bad = SCENE.replace("amplitude_m", "amplitude");
    let e = toml::from_str::<Scene>(&bad).unwrap_err();
    assert!(e.to_string().contains("amplitude"), "{e}");
}
