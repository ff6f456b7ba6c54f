//! Animated triangle meshes: one topology, a list of timed frames of vertex
//! positions (an OBJ sequence, a USD mesh's time-sampled points, or a rigid
//! motion baked onto a static mesh), positions between frames interpolated
//! linearly in time at each vertex so that substeps see a smooth motion.

use std::fmt;

use nalgebra::Vector3;

use super::TriangleMesh;
use crate::Vec3;

/// A vertex position in full precision (the interpolated state is `f64`:
/// the simulation compares it with `f64` strand positions).
pub type P64 = Vector3<f64>;

/// Why an animated mesh was refused. `frame` is the index in the list of
/// frames given (the caller maps it to a file and frame number).
#[derive(Debug, Clone, PartialEq)]
pub struct AnimatedMeshError {
    /// Index of the offending frame.
    pub frame: usize,
    /// What is wrong, naming the vertex or triangle where there is one.
    pub reason: String,
}

impl fmt::Display for AnimatedMeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "frame {}: {}", self.frame, self.reason)
    }
}

impl std::error::Error for AnimatedMeshError {}

/// A mesh whose vertex positions change over time with fixed topology.
///
/// Before the first frame and after the last the mesh holds still; between
/// two frames each vertex moves on the straight line between its two
/// positions, so its velocity is constant over the interval.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimatedMesh {
    triangles: Vec<[u32; 3]>,
    times_s: Vec<f64>,
    frames: Vec<Vec<Vec3>>,
}

impl AnimatedMesh {
    /// An animated mesh from its triangles and its frames (`times_s[k]` is
    /// the time of `frames[k]`). Refused: no frame, times that are not
    /// finite and strictly increasing, a frame whose vertex count differs
    /// from the first's, a non-finite coordinate, a triangle that indexes
    /// past the vertices.
    pub fn new(
        triangles: Vec<[u32; 3]>,
        times_s: Vec<f64>,
        frames: Vec<Vec<Vec3>>,
    ) -> Result<Self, AnimatedMeshError> {
        let refuse = |frame, reason: String| Err(AnimatedMeshError { frame, reason });
        if frames.is_empty() || frames.len() != times_s.len() {
            return refuse(
                0,
                format!(
                    "{} frames and {} frame times: need at least one frame and one time each",
                    frames.len(),
                    times_s.len()
                ),
            );
        }
        if triangles.is_empty() {
            return refuse(0, "the mesh has no triangle".into());
        }
        let n = frames[0].len();
        if let Some(t) = triangles.iter().position(|t| t.iter().any(|&i| i as usize >= n)) {
            return refuse(0, format!("triangle {t} indexes past the {n} vertices"));
        }
        for (k, (f, &t)) in frames.iter().zip(&times_s).enumerate() {
            if !t.is_finite() || (k > 0 && t <= times_s[k - 1]) {
                return refuse(
                    k,
                    format!("time {t} s is not finite and after the previous frame's"),
                );
            }
            if f.len() != n {
                return refuse(
                    k,
                    format!(
                        "{} vertices, the first frame has {n} (the topology must not change)",
                        f.len()
                    ),
                );
            }
            if let Some(i) = f.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
                return refuse(k, format!("vertex {i} is not finite ({:?})", f[i]));
            }
        }
        Ok(Self {
            triangles,
            times_s,
            frames,
        })
    }

    /// A mesh that does not move: one frame at time 0.
    pub fn still(mesh: &TriangleMesh) -> Result<Self, AnimatedMeshError> {
        Self::new(mesh.triangles.clone(), vec![0.0], vec![mesh.vertices.clone()])
    }

    /// The triangles (shared by every frame).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Vertices per frame.
    pub fn vertex_count(&self) -> usize {
        self.frames[0].len()
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    /// Frame times, seconds.
    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    /// The positions of frame `k`.
    pub fn frame(&self, k: usize) -> &[Vec3] {
        &self.frames[k]
    }

    /// Frame `k` as a static mesh.
    pub fn frame_mesh(&self, k: usize) -> TriangleMesh {
        TriangleMesh {
            vertices: self.frames[k].clone(),
            normals: None,
            triangles: self.triangles.clone(),
        }
    }

    /// The two frames around `time_s` and the fraction between them
    /// (`(k, k, 0)` before the first and after the last frame).
    pub fn interval(&self, time_s: f64) -> (usize, usize, f64) {
        let t = &self.times_s;
        let i = t.partition_point(|&k| k <= time_s);
        if i == 0 {
            (0, 0, 0.0)
        } else if i == t.len() {
            (i - 1, i - 1, 0.0)
        } else {
            let s = ((time_s - t[i - 1]) / (t[i] - t[i - 1])).clamp(0.0, 1.0);
            (i - 1, i, s)
        }
    }

    /// Positions at `time_s` into `out` (resized to the vertex count).
    pub fn positions_at(&self, time_s: f64, out: &mut Vec<P64>) {
        let (a, b, s) = self.interval(time_s);
        let (fa, fb) = (&self.frames[a], &self.frames[b]);
        out.clear();
        out.extend(fa.iter().zip(fb).map(|(pa, pb)| {
            let (pa, pb): (P64, P64) = (pa.cast(), pb.cast());
            pa + (pb - pa) * s
        }));
    }

    /// Largest L1 displacement `|Δp|₁` of any vertex between frames `k` and
    /// `k + 1`, metres (0 for the last frame): over the interval no point of
    /// the surface moves farther, since every point of a triangle is a
    /// fixed convex combination of its vertices.
    pub fn max_step_l1(&self, k: usize) -> f64 {
        let Some(next) = self.frames.get(k + 1) else {
            return 0.0;
        };
        self.frames[k]
            .iter()
            .zip(next)
            .map(|(a, b)| {
                let d: P64 = b.cast::<f64>() - a.cast::<f64>();
                d.x.abs() + d.y.abs() + d.z.abs()
            })
            .fold(0.0, f64::max)
    }

    /// Bounds of every frame's vertices (min, max), frame by frame.
    pub fn bounds_per_frame(&self) -> Vec<crate::Aabb> {
        self.frames.iter().map(crate::Aabb::from_points).collect()
    }
}

/// Area-weighted vertex normals of `positions` over `triangles` into `out`
/// (zero-area neighbourhoods get `+y`).
pub fn vertex_normals_f64(positions: &[P64], triangles: &[[u32; 3]], out: &mut Vec<P64>) {
    out.clear();
    out.resize(positions.len(), P64::zeros());
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let face = (b - a).cross(&(c - a));
        for &i in t {
            out[i as usize] += face;
        }
    }
    for n in out.iter_mut() {
        let l = n.norm();
        *n = if l > 0.0 { *n / l } else { P64::y() };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(z: f32) -> Vec<Vec3> {
        vec![
            Vec3::new(0.0, 0.0, z),
            Vec3::new(1.0, 0.0, z),
            Vec3::new(0.0, 1.0, z),
        ]
    }

    #[test]
    fn positions_interpolate_linearly_and_hold_outside() {
        let m = AnimatedMesh::new(vec![[0, 1, 2]], vec![1.0, 2.0], vec![tri(0.0), tri(1.0)]).unwrap();
        let mut p = Vec::new();
        m.positions_at(1.25, &mut p);
        assert!((p[2].z - 0.25).abs() < 1e-12 && (p[1].x - 1.0).abs() < 1e-12);
        m.positions_at(-3.0, &mut p);
        assert_eq!(p[0].z, 0.0);
        m.positions_at(9.0, &mut p);
        assert_eq!(p[0].z, 1.0);
        assert!((m.max_step_l1(0) - 1.0).abs() < 1e-12);
        assert_eq!(m.max_step_l1(1), 0.0);
    }

    #[test]
    fn bad_frames_are_refused_naming_frame_and_vertex() {
        let mut short = tri(1.0);
        short.pop();
        let e = AnimatedMesh::new(vec![[0, 1, 2]], vec![0.0, 1.0], vec![tri(0.0), short]).unwrap_err();
        assert_eq!(e.frame, 1);
        assert!(e.reason.contains("2 vertices") && e.reason.contains("3"), "{e}");
        let mut nan = tri(1.0);
        nan[2].y = f32::NAN;
        let e = AnimatedMesh::new(
            vec![[0, 1, 2]],
            vec![0.0, 1.0, 2.0],
            vec![tri(0.0), tri(0.5), nan],
        )
        .unwrap_err();
        assert_eq!(e.frame, 2);
        assert!(e.reason.contains("vertex 2"), "{e}");
        let e = AnimatedMesh::new(vec![[0, 1, 3]], vec![0.0], vec![tri(0.0)]).unwrap_err();
        assert!(e.reason.contains("triangle 0"), "{e}");
        let e = AnimatedMesh::new(vec![[0, 1, 2]], vec![0.0, 0.0], vec![tri(0.0), tri(1.0)]).unwrap_err();
        assert_eq!(e.frame, 1);
    }
}
