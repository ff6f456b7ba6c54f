//! Procedural scenes for tests, examples and benchmarks: a sphere head and a
//! groom of strands falling over it.

use hair_core::{Groom, GroomError, TriangleMesh, Vec3};

use crate::interpolate::hash01;

/// A UV sphere with outward normals: [`TriangleMesh::uv_sphere`].
pub fn sphere_mesh(center: Vec3, radius: f32, rings: u32, segments: u32) -> TriangleMesh {
    TriangleMesh::uv_sphere(center, radius, rings, segments)
}

/// `strands` strands of `vertices` vertices rooted on the upper back of a
/// sphere (`center`, `radius`) and falling under a bending "gravity", kept
/// outside the sphere; lengths vary with `seed`. Deterministic. Fails only
/// when the vertex count exceeds the groom's `u32` index range.
pub fn falling_groom(
    center: Vec3,
    radius: f32,
    strands: usize,
    vertices: usize,
    seed: u64,
) -> Result<Groom, GroomError> {
    let vertices = vertices.max(2);
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut all = Vec::with_capacity(strands);
    let mut i = 0u64;
    while all.len() < strands {
        // Fibonacci points on the sphere; keep the scalp (top and back, not the face).
        let k = i as f32 + 0.5;
        let y = 1.0 - 2.0 * (k / (3.2 * strands as f32)).min(1.0);
        let r = (1.0 - y * y).max(0.0).sqrt();
        let phi = golden * i as f32;
        let n = Vec3::new(r * phi.cos(), y, r * phi.sin());
        i += 1;
        if i as usize > 4 * strands + 16 {
            break;
        }
        if n.y < -0.25 || (n.z > 0.35 && n.y < 0.55) {
            continue;
        }
        let s = all.len() as u64;
        let length = radius * (1.3 + 0.7 * hash01(seed, s, 1));
        let seg = length / (vertices - 1) as f32;
        let wave = 0.25 * hash01(seed, s, 2);
        let mut p = center + n * (radius * 1.01);
        let mut dir = n;
        let mut strand = Vec::with_capacity(vertices);
        strand.push(p);
        for v in 1..vertices {
            let side = n.cross(&Vec3::y());
            let side = if side.norm() > 1e-6 {
                side.normalize()
            } else {
                Vec3::x()
            };
            let sway = side * (wave * (v as f32 * 0.9 + s as f32).sin());
            dir = (dir + Vec3::new(0.0, -0.35, 0.0) + sway * 0.3).normalize();
            let mut q = p + dir * seg;
            let d = q - center;
            let min_r = radius * (1.02 + 0.04 * v as f32 / vertices as f32);
            if d.norm() < min_r {
                q = center + d.normalize() * min_r;
                dir = (q - p).normalize();
            }
            p = q;
            strand.push(p);
        }
        all.push(strand);
    }
    Groom::from_strands(all)
}
