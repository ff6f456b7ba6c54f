//! Deforming characters built in code, so that tests of a deforming
//! collider and scalp need no data files: an ellipsoid head that turns,
//! nods and breathes ([`deforming_head`]), a rigid motion baked into a mesh
//! sequence ([`bake_rigid`]), a slab that moves ([`moving_slab`]), grooms
//! rooted exactly on a mesh's triangles ([`groom_on_mesh`]), and a scene
//! that names them ([`deforming_scene`]).

use hair_core::{AnimatedMesh, Groom, TriangleMesh, Vec3};
use hair_sim::scene::{ColliderSpec, MeshAnimationSpec};
use hair_sim::{HeadMotion, Scene, V3};

use crate::meshes::{box_mesh, closed_sphere};

/// Centre of the deforming ellipsoid head, metres.
pub const ELLIPSOID_CENTER: [f64; 3] = [0.0, 1.5, 0.0];
/// Semi-axes of the deforming ellipsoid head at rest, metres.
pub const ELLIPSOID_RADII: [f64; 3] = [0.08, 0.1, 0.09];

/// A closed ellipsoid mesh (a welded UV sphere, scaled).
pub fn ellipsoid(center: V3, radii: V3, rings: u32, segments: u32) -> TriangleMesh {
    let mut m = closed_sphere(Vec3::zeros(), 1.0, rings, segments);
    for v in &mut m.vertices {
        let p = center + v.cast::<f64>().component_mul(&radii);
        *v = p.cast();
    }
    m.normals = None;
    m
}

/// `frames` frames of `mesh` at `fps`, frame `k` at time `k / fps`, each
/// vertex moved by `motion(rest position, time)`.
pub fn bake(mesh: &TriangleMesh, frames: usize, fps: f64, motion: impl Fn(V3, f64) -> V3) -> AnimatedMesh {
    let times: Vec<f64> = (0..frames).map(|k| k as f64 / fps).collect();
    let positions = times
        .iter()
        .map(|&t| mesh.vertices.iter().map(|v| motion(v.cast(), t).cast()).collect())
        .collect();
    AnimatedMesh::new(mesh.triangles.clone(), times, positions).unwrap_or_else(|e| panic!("{e}"))
}

/// A rigid head motion baked onto a static mesh, one frame every `1 / fps`.
pub fn bake_rigid(mesh: &TriangleMesh, motion: &HeadMotion, frames: usize, fps: f64) -> AnimatedMesh {
    bake(mesh, frames, fps, |p, t| motion.at(t).apply(&p))
}

/// Where the deforming ellipsoid head puts the rest point `p` at time `t`:
/// it breathes (squashes along y, bulges in x and z), its top nods forward
/// more than its bottom (a bend, not a rotation), it turns about y, and it
/// drifts sideways.
pub fn deform_head(p: V3, t: f64) -> V3 {
    let c = V3::from(ELLIPSOID_CENTER);
    let q = p - c;
    let squash = 1.0 + 0.08 * (std::f64::consts::TAU * t).sin();
    let q = V3::new(q.x / squash.sqrt(), q.y * squash, q.z / squash.sqrt());
    // Nod: rotation about x growing with height.
    let up = (q.y / ELLIPSOID_RADII[1] + 1.0) * 0.5;
    let nod = 0.25 * t * up;
    let (s, co) = nod.sin_cos();
    let q = V3::new(q.x, co * q.y - s * q.z, s * q.y + co * q.z);
    // Turn about y.
    let turn = 0.35 * t;
    let (s, co) = turn.sin_cos();
    let q = V3::new(co * q.x + s * q.z, q.y, -s * q.x + co * q.z);
    c + q + V3::new(0.02 * t, 0.0, 0.0)
}

/// The deforming ellipsoid head: its rest mesh (frame 0) and `frames`
/// frames at `fps`.
pub fn deforming_head(frames: usize, fps: f64) -> (TriangleMesh, AnimatedMesh) {
    let rest = ellipsoid(V3::from(ELLIPSOID_CENTER), V3::from(ELLIPSOID_RADII), 16, 32);
    let anim = bake(&rest, frames, fps, deform_head);
    (rest, anim)
}

/// An axis-aligned box from `lo` to `hi` moving at `velocity`, `frames`
/// frames at `fps`.
pub fn moving_slab(lo: V3, hi: V3, velocity: V3, frames: usize, fps: f64) -> AnimatedMesh {
    bake(&box_mesh(lo, hi), frames, fps, |p, t| p + velocity * t)
}

/// A groom of up to `strands` straight strands of `vertices` vertices and
/// `length_m`, rooted at the centroids of triangles of `mesh` whose
/// centroid is at least `min_y` high, growing along the face normal.
pub fn groom_on_mesh(
    mesh: &TriangleMesh,
    strands: usize,
    vertices: usize,
    length_m: f64,
    min_y: f64,
) -> Groom {
    let candidates: Vec<(V3, V3)> = mesh
        .triangles
        .iter()
        .filter_map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices[i as usize].cast::<f64>());
            let centroid = (a + b + c) / 3.0;
            let n = (b - a).cross(&(c - a)).try_normalize(1e-20)?;
            (centroid.y >= min_y).then_some((centroid, n))
        })
        .collect();
    let step = (candidates.len() / strands.max(1)).max(1);
    let seg = length_m / (vertices - 1) as f64;
    let lists: Vec<Vec<Vec3>> = candidates
        .iter()
        .step_by(step)
        .take(strands)
        .map(|(root, n)| {
            (0..vertices)
                .map(|i| (root + n * (seg * i as f64)).cast())
                .collect()
        })
        .collect();
    Groom::from_strands(lists).unwrap_or_else(|e| panic!("{e}"))
}

/// A mesh collider that deforms: an OBJ sequence of `frames` frames at
/// `fps` named `path` (the test passes the mesh itself).
pub fn sequence_collider(path: &str, frames: usize, fps: f64, exact: bool) -> ColliderSpec {
    ColliderSpec::Mesh {
        path: path.into(),
        sdf_resolution: 64,
        exact,
        animation: Some(MeshAnimationSpec::ObjSequence {
            first_frame: 0,
            last_frame: frames as u64 - 1,
            frame_rate: fps,
            start_time_s: 0.0,
        }),
    }
}

/// `scene` with its colliders replaced by one deforming mesh (`frames` at
/// `fps`), which is also the scalp.
pub fn deforming_scene(mut scene: Scene, frames: usize, fps: f64) -> Scene {
    scene.colliders = vec![sequence_collider("head.%04d.obj", frames, fps, true)];
    scene
}
