//! What the log's Foxglove channels need from a run: the colliders as
//! triangle meshes in head coordinates and the head's pose per frame.

use hair_core::{TriangleMesh, Vec3};
use hair_io::log::{HeadPose, LogOptions};
use hair_sim::RigidTransform;
use hair_sim::scene::ColliderSpec;

use crate::LoadedScene;

/// `options` with [`LogOptions::foxglove_colliders`] filled from the
/// scene, when the Foxglove channels are on and the caller gave none.
pub(crate) fn with_colliders(options: &LogOptions, loaded: &LoadedScene) -> LogOptions {
    let mut options = options.clone();
    if options.foxglove_every > 0 && options.foxglove_colliders.is_empty() {
        options.foxglove_colliders = collider_meshes(loaded);
    }
    options
}

/// The scene's colliders as meshes, in scene order: the loaded meshes, and
/// spheres tessellated coarsely (a viewer's stand-in, not the collision
/// shape). Capsules are left out.
fn collider_meshes(loaded: &LoadedScene) -> Vec<TriangleMesh> {
    let mut meshes = loaded.meshes.iter();
    let mut out = Vec::new();
    for c in &loaded.scene.colliders {
        match c {
            ColliderSpec::Sphere { center, radius_m } => {
                let [x, y, z] = center.map(|c| c as f32);
                out.push(TriangleMesh::uv_sphere(
                    Vec3::new(x, y, z),
                    *radius_m as f32,
                    16,
                    32,
                ));
            }
            ColliderSpec::Mesh { .. } => out.extend(meshes.next().cloned()),
            ColliderSpec::Capsule { .. } => {}
        }
    }
    out
}

/// The head transform as the log's pose.
pub(crate) fn head_pose(t: &RigidTransform) -> HeadPose {
    let q = t.rotation.quaternion();
    HeadPose {
        translation: [t.translation.x, t.translation.y, t.translation.z],
        rotation_xyzw: [q.i, q.j, q.k, q.w],
    }
}
