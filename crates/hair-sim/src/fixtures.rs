//! Analytic fixtures shared by tests, benches and the procedural groom:
//! straight and curly strands, a hanging chain, scalp grooms, box and sphere
//! meshes.

use hair_core::{Groom, TriangleMesh, Vec3};

use crate::transform::V3;

fn f32v(p: V3) -> Vec3 {
    p.cast::<f32>()
}

/// A vertical chain of `n` vertices hanging from `top`, `segment_m` apart.
pub fn hanging_chain(top: V3, n: usize, segment_m: f64) -> Vec<Vec3> {
    (0..n)
        .map(|i| f32v(top - V3::y() * (segment_m * i as f64)))
        .collect()
}

/// A helix of `n` vertices starting at `root`, going down, with `radius_m`,
/// `turns` turns over a height of `length_m`.
pub fn curly_strand(root: V3, n: usize, length_m: f64, radius_m: f64, turns: f64) -> Vec<Vec3> {
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1).max(1) as f64;
            let a = std::f64::consts::TAU * turns * s;
            f32v(root + V3::new(radius_m * (a.cos() - 1.0), -length_m * s, radius_m * a.sin()))
        })
        .collect()
}

/// A Sintel-sized synthetic groom: `strands` strands of `vertices` vertices,
/// 0.25 m long, on a 9 cm scalp at y = 1.5 m.
pub fn sintel_like(strands: usize, vertices: usize) -> Groom {
    hair_core::sphere_groom(&hair_core::SphereGroomParams {
        strands,
        vertices,
        length_m: 0.25,
        center: [0.0, 1.5, 0.0],
        radius_m: 0.09,
        curl_radius_m: 0.0,
        curl_turns: 0.0,
        seed: 0,
    })
    .expect("a Sintel-like groom of at most 2^26 vertices")
}

/// An axis-aligned box mesh, outward-facing triangles.
pub fn box_mesh(lo: V3, hi: V3) -> TriangleMesh {
    let v = |x: f64, y: f64, z: f64| Vec3::new(x as f32, y as f32, z as f32);
    let vertices = vec![
        v(lo.x, lo.y, lo.z),
        v(hi.x, lo.y, lo.z),
        v(hi.x, hi.y, lo.z),
        v(lo.x, hi.y, lo.z),
        v(lo.x, lo.y, hi.z),
        v(hi.x, lo.y, hi.z),
        v(hi.x, hi.y, hi.z),
        v(lo.x, hi.y, hi.z),
    ];
    let triangles = vec![
        [0, 2, 1],
        [0, 3, 2],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [3, 7, 6],
        [3, 6, 2],
        [0, 4, 7],
        [0, 7, 3],
        [1, 2, 6],
        [1, 6, 5],
    ];
    TriangleMesh {
        vertices,
        normals: None,
        triangles,
    }
}

/// A UV sphere mesh with `rings` rings (and twice as many segments).
pub fn sphere_mesh(center: V3, radius: f64, rings: usize) -> TriangleMesh {
    let rings = rings.max(3);
    let segs = 2 * rings;
    let mut vertices = vec![f32v(center + V3::y() * radius)];
    for r in 1..rings {
        let th = std::f64::consts::PI * r as f64 / rings as f64;
        for s in 0..segs {
            let ph = std::f64::consts::TAU * s as f64 / segs as f64;
            vertices.push(f32v(
                center + V3::new(th.sin() * ph.cos(), th.cos(), th.sin() * ph.sin()) * radius,
            ));
        }
    }
    vertices.push(f32v(center - V3::y() * radius));
    let bottom = (vertices.len() - 1) as u32;
    let idx = |r: usize, s: usize| (1 + (r - 1) * segs + s % segs) as u32;
    let mut triangles = Vec::new();
    for s in 0..segs {
        triangles.push([0, idx(1, s + 1), idx(1, s)]);
        triangles.push([bottom, idx(rings - 1, s), idx(rings - 1, s + 1)]);
    }
    for r in 1..rings - 1 {
        for s in 0..segs {
            let (a, b, c, d) = (idx(r, s), idx(r, s + 1), idx(r + 1, s), idx(r + 1, s + 1));
            triangles.push([a, b, d]);
            triangles.push([a, d, c]);
        }
    }
    TriangleMesh {
        vertices,
        normals: None,
        triangles,
    }
}
