//! Parallel-transport (Bishop 1975) frames along strands, the frames that
//! carry shading normals with the hair (paper section 4.1).
//!
//! Each vertex `k` gets an orthonormal, right-handed [`Frame`]: the x axis is
//! the unit **tangent** `t_k`, the direction of the outgoing segment
//! `p_{k+1} - p_k` (the tip reuses the last segment's), then a **normal** `n_k`
//! and the **binormal** `b_k = t_k x n_k`.
//!
//! - The root frame is fixed to the head: `n_0` is the caller's reference
//!   direction projected off `t_0` ([`Frame::from_tangent`]). Without one, or
//!   when it is (nearly) parallel to `t_0`, the world axis least aligned with
//!   `t_0` is used, so the default is deterministic.
//! - Frames are propagated by the minimal rotation taking `t_k` to `t_{k+1}`
//!   (about `t_k x t_{k+1}`, by the angle between them), which never twists
//!   the frame about the hair: for `n` perpendicular to `t_k` it is
//!   `n' = n - (n . t_{k+1}) / (1 + t_k . t_{k+1}) (t_k + t_{k+1})`.
//! - Degenerate cases never produce NaN: a zero-length (or non-finite) segment
//!   reuses the previous tangent; a tangent that reverses by 180 degrees is
//!   rotated about the previous frame's normal (so `n` is kept and `b` flips).
//!   Each frame is re-orthonormalised (Gram-Schmidt against the exact new
//!   tangent), so errors do not accumulate along long strands.
//!
//! To carry a normal `N` computed at rest: `local = frame.to_local(N)` once,
//! then each simulated frame `N = frame.to_world(local)` with the rebuilt
//! frames ([`GroomFrames::to_local`], [`GroomFrames::to_world`]). Pass the
//! head's rotation applied to the rest reference directions, so that the root
//! frames follow the head.

use crate::bspline::{normalize_or, try_normalize};
use crate::{Groom, GroomError, Vec3};

/// Cross-product norm below which two unit tangents count as (anti)parallel.
const PARALLEL_SIN: f32 = 1e-6;
/// A reference direction whose part orthogonal to the tangent is shorter than
/// this (relative) is treated as parallel to it.
const REFERENCE_MIN_SIN: f32 = 1e-3;

/// An orthonormal right-handed frame: `tangent` (x, along the hair),
/// `normal` (y), `binormal = tangent x normal` (z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Unit tangent, along the hair towards the tip.
    pub tangent: Vec3,
    /// Unit normal, perpendicular to the tangent.
    pub normal: Vec3,
    /// `tangent x normal`.
    pub binormal: Vec3,
}

impl Frame {
    /// The frame with x axis `tangent` (normalised; `+x` if degenerate) and
    /// normal `reference` projected perpendicular to it. With no reference,
    /// or one within about 0.06 degrees of the tangent, the world axis least
    /// aligned with the tangent is used (ties go to x, then y, then z).
    pub fn from_tangent(tangent: Vec3, reference: Option<Vec3>) -> Frame {
        let t = normalize_or(tangent, Vec3::x());
        let normal = reference
            .and_then(|r| {
                let len = r.norm();
                let perp = r - t * t.dot(&r);
                let plen = perp.norm();
                (len.is_finite() && plen > REFERENCE_MIN_SIN * len).then(|| perp / plen)
            })
            .unwrap_or_else(|| default_normal(&t));
        Self::orthonormalize(t, normal)
    }

    /// The frame with tangent `t` (unit) and normal `n` made perpendicular to
    /// it; falls back to the default normal when `n` is (nearly) along `t`.
    fn orthonormalize(t: Vec3, n: Vec3) -> Frame {
        let perp = n - t * t.dot(&n);
        let normal = if perp.norm_squared() > REFERENCE_MIN_SIN * REFERENCE_MIN_SIN {
            try_normalize(perp)
        } else {
            None
        }
        .unwrap_or_else(|| default_normal(&t));
        Frame {
            tangent: t,
            normal,
            binormal: t.cross(&normal),
        }
    }

    /// World vector `v` in this frame's coordinates `(v.t, v.n, v.b)`.
    pub fn to_local(&self, v: &Vec3) -> Vec3 {
        Vec3::new(v.dot(&self.tangent), v.dot(&self.normal), v.dot(&self.binormal))
    }

    /// Local coordinates back to a world vector: `x t + y n + z b`.
    pub fn to_world(&self, local: &Vec3) -> Vec3 {
        self.tangent * local.x + self.normal * local.y + self.binormal * local.z
    }

    /// The rotation matrix with columns `t, n, b` (local to world).
    pub fn matrix(&self) -> nalgebra::Matrix3<f32> {
        nalgebra::Matrix3::from_columns(&[self.tangent, self.normal, self.binormal])
    }

    /// Largest deviation of `M^T M` from the identity and of `det M` from 1:
    /// 0 for an exact right-handed orthonormal frame.
    pub fn orthonormality_error(&self) -> f32 {
        let m = self.matrix();
        let gram = m.transpose() * m - nalgebra::Matrix3::identity();
        gram.abs().max().max((m.determinant() - 1.0).abs())
    }

    /// This frame moved by the minimal rotation that takes its tangent to
    /// `next_tangent` (parallel transport). A zero or non-finite
    /// `next_tangent` keeps the current tangent; a reversed one is reached by
    /// a half turn about the current normal.
    pub fn transported(&self, next_tangent: &Vec3) -> Frame {
        let t0 = self.tangent;
        let t1 = normalize_or(*next_tangent, t0);
        let cos = t0.dot(&t1);
        let n = if cos > 0.0 {
            // Closed form of the minimal rotation for n perpendicular to t0
            // (the composition of two reflections); 1 + cos > 1, so stable.
            self.normal - (t0 + t1) * (self.normal.dot(&t1) / (1.0 + cos))
        } else {
            let axis = t0.cross(&t1);
            let sin = axis.norm();
            if sin > PARALLEL_SIN {
                // Rodrigues about the unit axis k: n c + (k x n) s + k (k . n)(1 - c).
                let k = axis / sin;
                self.normal * cos + k.cross(&self.normal) * sin + k * (k.dot(&self.normal) * (1.0 - cos))
            } else {
                // Antiparallel: a half turn about the normal, which keeps the
                // normal (Gram-Schmidt below flips the binormal).
                self.normal
            }
        };
        Self::orthonormalize(t1, n)
    }
}

/// The normal used when no usable reference is given: the world axis least
/// aligned with `t`, projected perpendicular to it.
fn default_normal(t: &Vec3) -> Vec3 {
    let a = t.abs();
    let axis = if a.x <= a.y && a.x <= a.z {
        Vec3::x()
    } else if a.y <= a.z {
        Vec3::y()
    } else {
        Vec3::z()
    };
    // |axis - t (t . axis)| >= sqrt(2/3) for a unit t, so this cannot fail.
    normalize_or(axis - t * t.dot(&axis), Vec3::y())
}

/// Unit tangent of segment `k` (`positions[k+1] - positions[k]`), or `None`
/// when it is zero-length or not finite.
fn segment_tangent(positions: &[Vec3], k: usize) -> Option<Vec3> {
    try_normalize(positions[k + 1] - positions[k])
}

/// Parallel-transport frames of one strand, one per vertex (see the module
/// docs). `reference` sets the root normal; `None` picks the default.
pub fn strand_frames(positions: &[Vec3], reference: Option<Vec3>) -> Vec<Frame> {
    let placeholder = Frame::from_tangent(Vec3::x(), None);
    let mut out = vec![placeholder; positions.len()];
    strand_frames_into(positions, reference, &mut out);
    out
}

/// [`strand_frames`] into a caller's buffer, allocating nothing.
///
/// # Panics
/// If `out.len() != positions.len()`.
pub fn strand_frames_into(positions: &[Vec3], reference: Option<Vec3>, out: &mut [Frame]) {
    assert_eq!(out.len(), positions.len(), "one frame per vertex");
    let segments = positions.len().saturating_sub(1);
    if positions.is_empty() {
        return;
    }
    // Leading degenerate segments take the first usable tangent; a strand
    // with none points along +x.
    let first = (0..segments)
        .find_map(|k| segment_tangent(positions, k))
        .unwrap_or_else(Vec3::x);
    let mut frame = Frame::from_tangent(first, reference);
    out[0] = frame;
    for (k, slot) in out.iter_mut().enumerate().skip(1) {
        if k < segments
            && let Some(t) = segment_tangent(positions, k)
        {
            frame = frame.transported(&t);
        }
        *slot = frame;
    }
}

/// How the root frames of a groom are oriented.
#[derive(Debug, Clone, Copy, Default)]
pub enum RootReference<'a> {
    /// The deterministic default of [`Frame::from_tangent`] for every strand.
    #[default]
    Default,
    /// One reference direction for every strand (for example the head's
    /// forward axis, rotated with the head).
    Uniform(Vec3),
    /// One reference direction per strand.
    PerStrand(&'a [Vec3]),
}

impl RootReference<'_> {
    fn get(&self, strand: usize) -> Option<Vec3> {
        match self {
            RootReference::Default => None,
            RootReference::Uniform(r) => Some(*r),
            RootReference::PerStrand(r) => r.get(strand).copied(),
        }
    }
}

/// Frames for every vertex of a groom, in one flat array indexed like
/// [`Groom::positions`].
#[derive(Debug, Clone, PartialEq)]
pub struct GroomFrames {
    frames: Vec<Frame>,
    offsets: Vec<u32>,
}

impl GroomFrames {
    /// Frames of every strand of `groom`. Fails only when a per-strand
    /// reference array has the wrong length.
    pub fn compute(groom: &Groom, reference: RootReference<'_>) -> Result<GroomFrames, GroomError> {
        let placeholder = Frame::from_tangent(Vec3::x(), None);
        let mut frames = GroomFrames {
            frames: vec![placeholder; groom.vertex_count()],
            offsets: groom.strand_offsets().to_vec(),
        };
        frames.update(groom, reference)?;
        Ok(frames)
    }

    /// Recomputes the frames in place for new positions of the same strands
    /// (one simulated frame), allocating nothing.
    pub fn update(&mut self, groom: &Groom, reference: RootReference<'_>) -> Result<(), GroomError> {
        self.check_topology(groom, &reference)?;
        for s in groom.strands() {
            let range = groom.strand_range(s.index);
            strand_frames_into(s.positions, reference.get(s.index), &mut self.frames[range]);
        }
        Ok(())
    }

    /// [`GroomFrames::update`] with the strands spread over rayon's pool.
    /// Strands are independent, so the frames are bit-identical to the
    /// sequential ones for any number of threads. Allocates one slice table.
    pub fn update_parallel(&mut self, groom: &Groom, reference: RootReference<'_>) -> Result<(), GroomError> {
        use rayon::prelude::*;
        self.check_topology(groom, &reference)?;
        let mut slices: Vec<(usize, &mut [Frame])> = Vec::with_capacity(groom.strand_count());
        let mut rest: &mut [Frame] = &mut self.frames;
        for s in 0..groom.strand_count() {
            let (head, tail) = rest.split_at_mut(groom.strand_range(s).len());
            slices.push((s, head));
            rest = tail;
        }
        slices.into_par_iter().with_min_len(64).for_each(|(s, out)| {
            strand_frames_into(groom.strand(s).positions, reference.get(s), out);
        });
        Ok(())
    }

    fn check_topology(&self, groom: &Groom, reference: &RootReference<'_>) -> Result<(), GroomError> {
        if let RootReference::PerStrand(r) = reference
            && r.len() != groom.strand_count()
        {
            return Err(GroomError::LengthMismatch {
                array: "root reference directions",
                got: r.len(),
                expected: groom.strand_count(),
            });
        }
        if self.offsets != groom.strand_offsets() {
            return Err(GroomError::BadOffsets {
                reason: "the groom's strands differ from those the frames were built for".into(),
            });
        }
        Ok(())
    }

    /// All frames, strand after strand.
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// The frames of strand `i`. Panics if `i` is out of range.
    pub fn strand(&self, i: usize) -> &[Frame] {
        &self.frames[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Number of frames (the groom's vertex count).
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// The largest [`Frame::orthonormality_error`] over all frames (0 when
    /// empty; NaN would show as NaN): a diagnostic for tests and logs.
    pub fn max_orthonormality_error(&self) -> f32 {
        self.frames
            .iter()
            .map(Frame::orthonormality_error)
            .fold(0.0, |a, e| {
                if e.is_nan() || a.is_nan() {
                    f32::NAN
                } else {
                    a.max(e)
                }
            })
    }

    /// Per-vertex world vectors (for example rest-pose shading normals) in
    /// the local coordinates of their vertex's frame.
    pub fn to_local(&self, world: &[Vec3]) -> Result<Vec<Vec3>, GroomError> {
        self.check_len("world vectors", world.len())?;
        Ok(self
            .frames
            .iter()
            .zip(world)
            .map(|(f, v)| f.to_local(v))
            .collect())
    }

    /// Per-vertex local coordinates back to world vectors in these frames.
    pub fn to_world(&self, local: &[Vec3]) -> Result<Vec<Vec3>, GroomError> {
        self.check_len("local vectors", local.len())?;
        Ok(self
            .frames
            .iter()
            .zip(local)
            .map(|(f, v)| f.to_world(v))
            .collect())
    }

    fn check_len(&self, array: &'static str, got: usize) -> Result<(), GroomError> {
        if got == self.frames.len() {
            Ok(())
        } else {
            Err(GroomError::LengthMismatch {
                array,
                got,
                expected: self.frames.len(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Unit};
    use proptest::prelude::*;

    const TOL: f32 = 1e-5;

    fn assert_orthonormal(frames: &[Frame]) {
        for (k, f) in frames.iter().enumerate() {
            let e = f.orthonormality_error();
            assert!(e < TOL, "frame {k}: orthonormality error {e}: {f:?}");
        }
    }

    fn helix(n: usize, radius: f32, pitch: f32, turns: f32) -> Vec<Vec3> {
        let b = pitch / std::f32::consts::TAU;
        (0..n)
            .map(|k| {
                let th = std::f32::consts::TAU * turns * k as f32 / (n - 1) as f32;
                Vec3::new(radius * th.cos(), -b * th, radius * th.sin())
            })
            .collect()
    }

    #[test]
    fn straight_strand_gives_constant_frames() {
        let d = Vec3::new(0.3, -1.0, 0.2).normalize();
        let pts: Vec<Vec3> = (0..20)
            .map(|k| Vec3::new(0.1, 0.0, 0.0) + d * (0.01 * k as f32))
            .collect();
        let frames = strand_frames(&pts, Some(Vec3::z()));
        assert_orthonormal(&frames);
        for f in &frames {
            assert!((f.tangent - d).norm() < 1e-5);
            assert!((f.normal - frames[0].normal).norm() < 1e-5);
            assert!((f.binormal - frames[0].binormal).norm() < 1e-5);
        }
        // The root normal is the reference made perpendicular to the tangent.
        let r = Vec3::z() - d * d.z;
        assert!((frames[0].normal - r.normalize()).norm() < 1e-6);
    }

    #[test]
    fn every_step_is_the_minimal_rotation() {
        // Against nalgebra's rotation between the two tangents, on a coarse
        // helix (large turns) and a sharply zig-zagging strand (turns past 90 degrees).
        let zigzag: Vec<Vec3> = (0..30)
            .map(|k| {
                Vec3::new(
                    0.01 * (k % 2) as f32,
                    -0.004 * k as f32,
                    0.002 * (k * k % 7) as f32,
                )
            })
            .collect();
        for pts in [helix(60, 0.02, 0.05, 2.5), helix(12, 0.02, 0.01, 2.0), zigzag] {
            let frames = strand_frames(&pts, Some(Vec3::y()));
            assert_orthonormal(&frames);
            for k in 0..frames.len() - 2 {
                let (t0, t1) = (frames[k].tangent, frames[k + 1].tangent);
                let rot = Rotation3::rotation_between(&t0, &t1).unwrap();
                assert!(
                    (frames[k + 1].normal - rot * frames[k].normal).norm() < 1e-5,
                    "step {k}"
                );
                assert!((t1 - (pts[k + 2] - pts[k + 1]).normalize()).norm() < 1e-6);
            }
        }
    }

    #[test]
    fn minimal_rotation_closed_form_matches() {
        // The closed form in the module docs, on a helix.
        let pts = helix(60, 0.02, 0.05, 2.5);
        let frames = strand_frames(&pts, Some(Vec3::y()));
        assert_orthonormal(&frames);
        for k in 0..frames.len() - 2 {
            let (t0, t1) = (frames[k].tangent, frames[k + 1].tangent);
            let n = frames[k].normal;
            let expect = n - (t0 + t1) * (n.dot(&t1) / (1.0 + t0.dot(&t1)));
            assert!((frames[k + 1].normal - expect).norm() < TOL, "step {k}");
            assert!((t1 - (pts[k + 2] - pts[k + 1]).normalize()).norm() < 1e-6);
        }
    }

    #[test]
    fn helix_frames_rotate_against_frenet_at_the_torsion_rate() {
        // For a helix of radius a and pitch 2 pi b, torsion = b / (a^2 + b^2):
        // the Bishop normal turns relative to the Frenet frame by the
        // integral of the torsion along the arc.
        let (a, pitch, turns) = (0.02f32, 0.06f32, 3.0f32);
        let b = pitch / std::f32::consts::TAU;
        let n = 1500;
        let pts = helix(n, a, pitch, turns);
        let frames = strand_frames(&pts, None);
        assert_orthonormal(&frames);
        let torsion = b / (a * a + b * b);
        // Discrete Frenet binormal at vertex k: t_{k-1} x t_k, perpendicular to t_k.
        let mut total = 0.0f64;
        let mut prev: Option<f32> = None;
        let mut arc = 0.0f64;
        for k in 1..n - 2 {
            let beta = frames[k - 1].tangent.cross(&frames[k].tangent).normalize();
            let f = &frames[k];
            let angle = beta.dot(&f.binormal).atan2(beta.dot(&f.normal));
            if let Some(p) = prev {
                let mut d = angle - p;
                d -= std::f32::consts::TAU * (d / std::f32::consts::TAU).round();
                total += f64::from(d);
                arc += f64::from((pts[k + 1] - pts[k]).norm());
            }
            prev = Some(angle);
        }
        let expected = f64::from(torsion) * arc;
        assert!(
            (total.abs() - expected).abs() < 0.01 * expected,
            "rotated {total} rad, torsion * arc = {expected}"
        );
    }

    #[test]
    fn long_strands_do_not_drift_from_orthonormal() {
        let pts = helix(20_000, 0.01, 0.02, 200.0);
        let frames = strand_frames(&pts, None);
        assert_orthonormal(&frames);
        let worst = frames
            .iter()
            .map(|f| f.normal.dot(&f.tangent).abs())
            .fold(0.0f32, f32::max);
        assert!(worst < 1e-6, "normal leaves the tangent's plane by {worst}");
    }

    #[test]
    fn transport_commutes_with_rigid_motion() {
        let pts = helix(80, 0.015, 0.04, 2.0);
        let reference = Vec3::new(0.2, 0.9, -0.3);
        let frames = strand_frames(&pts, Some(reference));
        let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vec3::new(0.4, -0.7, 1.1)), 1.3);
        let shift = Vec3::new(0.5, -1.0, 2.0);
        let moved: Vec<Vec3> = pts.iter().map(|p| rot * p + shift).collect();
        let moved_frames = strand_frames(&moved, Some(rot * reference));
        for (k, (f, g)) in frames.iter().zip(&moved_frames).enumerate() {
            assert!((rot * f.tangent - g.tangent).norm() < 1e-4, "tangent {k}");
            assert!((rot * f.normal - g.normal).norm() < 1e-4, "normal {k}");
            assert!((rot * f.binormal - g.binormal).norm() < 1e-4, "binormal {k}");
        }
    }

    #[test]
    fn antiparallel_tangents_transport() {
        // The strand doubles back on itself: t reverses by exactly 180 degrees.
        let pts = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.0, -0.1, 0.0),
            Vec3::new(0.0, -0.2, 0.0),
            Vec3::new(0.0, -0.1, 0.0),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.05, 0.0, 0.0),
        ];
        let frames = strand_frames(&pts, Some(Vec3::x()));
        assert_orthonormal(&frames);
        assert!(frames.iter().all(|f| f.matrix().iter().all(|c| c.is_finite())));
        // Half turn about the previous normal: n kept, t and b flipped.
        assert_eq!(frames[1].normal, Vec3::x());
        assert!((frames[2].tangent - Vec3::y()).norm() < 1e-6);
        assert!((frames[2].normal - frames[1].normal).norm() < 1e-6);
        assert!((frames[2].binormal + frames[1].binormal).norm() < 1e-6);
        // Nearly antiparallel (below the threshold) behaves the same, finitely.
        let near = [Vec3::zeros(), Vec3::x(), Vec3::new(1e-8, 1e-9, 0.0)];
        let f = strand_frames(&near, None);
        assert_orthonormal(&f);
        let single = Frame::from_tangent(Vec3::z(), Some(Vec3::y())).transported(&-Vec3::z());
        assert!(single.orthonormality_error() < TOL);
        assert_eq!(single.tangent, -Vec3::z());
    }

    #[test]
    fn zero_length_segment_transport() {
        let p = Vec3::new(0.0, 0.1, 0.0);
        let pts = [
            Vec3::zeros(),
            Vec3::zeros(), // zero-length first segment: take the next tangent
            p,
            p, // zero-length middle segment: keep the previous tangent
            p + Vec3::new(0.1, 0.0, 0.0),
            p + Vec3::new(0.1, 0.0, 0.0),
        ];
        let frames = strand_frames(&pts, Some(Vec3::z()));
        assert_orthonormal(&frames);
        assert!((frames[0].tangent - Vec3::y()).norm() < 1e-6);
        assert!((frames[1].tangent - Vec3::y()).norm() < 1e-6);
        assert_eq!(frames[2], frames[1]);
        assert!((frames[3].tangent - Vec3::x()).norm() < 1e-6);
        assert_eq!(frames[4], frames[3]);
        assert_eq!(frames[5], frames[4]);
        // All vertices coincide, one vertex, none, and NaN: still finite.
        for pts in [
            vec![p; 4],
            vec![p],
            vec![],
            vec![p, Vec3::repeat(f32::NAN), p * 2.0],
        ] {
            let f = strand_frames(&pts, Some(Vec3::repeat(f32::NAN)));
            assert_eq!(f.len(), pts.len());
            assert_orthonormal(&f);
        }
    }

    #[test]
    fn reference_parallel_to_the_root_tangent_falls_back_to_the_default() {
        let f = Frame::from_tangent(Vec3::y(), Some(Vec3::y() * 3.0));
        assert_eq!(f, Frame::from_tangent(Vec3::y(), None));
        assert!(f.orthonormality_error() < TOL);
        // Default: the least aligned axis (x for a tangent along y).
        assert!((f.normal - Vec3::x()).norm() < 1e-6);
    }

    #[test]
    fn local_coordinates_round_trip() {
        let f = strand_frames(&helix(10, 0.02, 0.05, 1.0), Some(Vec3::z()))[4];
        let v = Vec3::new(0.3, -0.8, 0.5);
        let local = f.to_local(&v);
        assert!((f.to_world(&local) - v).norm() < 1e-6);
        assert!((local.norm() - v.norm()).abs() < 1e-6);
        assert!((f.to_local(&f.tangent) - Vec3::x()).norm() < 1e-6);
        assert!((f.to_local(&f.binormal) - Vec3::z()).norm() < 1e-6);
    }

    #[test]
    fn normals_carried_in_local_frames_follow_a_rigid_head_motion() {
        let g = Groom::from_strands([helix(12, 0.02, 0.05, 1.0), helix(7, 0.01, 0.03, 0.5)]).unwrap();
        let refs = [Vec3::z(), Vec3::x()];
        let rest = GroomFrames::compute(&g, RootReference::PerStrand(&refs)).unwrap();
        let normals: Vec<Vec3> = (0..g.vertex_count())
            .map(|i| Vec3::new((i as f32).sin(), 1.0, (i as f32).cos()).normalize())
            .collect();
        let local = rest.to_local(&normals).unwrap();
        let rot = Rotation3::from_euler_angles(0.3, -0.5, 0.9);
        let moved = g
            .with_positions(g.positions().iter().map(|p| rot * p).collect())
            .unwrap();
        let moved_refs = refs.map(|r| rot * r);
        let mut frames = rest.clone();
        frames
            .update(&moved, RootReference::PerStrand(&moved_refs))
            .unwrap();
        let carried = frames.to_world(&local).unwrap();
        for (i, (n, c)) in normals.iter().zip(&carried).enumerate() {
            assert!((rot * n - c).norm() < 1e-4, "vertex {i}");
        }
        assert_eq!(frames.strand(1).len(), 7);
        assert_eq!(frames.len(), 19);
        assert!(frames.max_orthonormality_error() < TOL);
    }

    #[test]
    fn parallel_update_is_bit_identical_on_one_and_two_threads() {
        let strands: Vec<Vec<Vec3>> = (0..300)
            .map(|i| helix(5 + i % 23, 0.01 + 0.0001 * i as f32, 0.03, 1.0 + 0.01 * i as f32))
            .collect();
        let g = Groom::from_strands(&strands).unwrap();
        let refs: Vec<Vec3> = (0..300).map(|i| Vec3::new(1.0, (i as f32).sin(), 0.3)).collect();
        let reference = RootReference::PerStrand(&refs);
        let serial = GroomFrames::compute(&g, reference).unwrap();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut par = GroomFrames::compute(&g, RootReference::Default).unwrap();
            pool.install(|| par.update_parallel(&g, reference)).unwrap();
            let bits = |f: &GroomFrames| -> Vec<u32> {
                f.frames()
                    .iter()
                    .flat_map(|f| f.matrix().iter().map(|c| c.to_bits()).collect::<Vec<_>>())
                    .collect()
            };
            assert_eq!(bits(&par), bits(&serial), "{threads} threads");
        }
        let mut f = serial.clone();
        assert!(matches!(
            f.update_parallel(&g, RootReference::PerStrand(&refs[1..])),
            Err(GroomError::LengthMismatch { .. })
        ));
    }

    #[test]
    fn mismatched_lengths_are_typed_errors() {
        let g = Groom::from_strands([helix(5, 0.02, 0.05, 1.0)]).unwrap();
        let frames = GroomFrames::compute(&g, RootReference::Default).unwrap();
        assert!(matches!(
            GroomFrames::compute(&g, RootReference::PerStrand(&[])),
            Err(GroomError::LengthMismatch {
                got: 0,
                expected: 1,
                ..
            })
        ));
        assert!(matches!(
            frames.to_local(&[Vec3::x()]),
            Err(GroomError::LengthMismatch {
                got: 1,
                expected: 5,
                ..
            })
        ));
        let other = Groom::from_strands([helix(6, 0.02, 0.05, 1.0)]).unwrap();
        let mut f = frames.clone();
        assert!(matches!(
            f.update(&other, RootReference::Default),
            Err(GroomError::BadOffsets { .. })
        ));
    }

    fn strand_strategy() -> impl Strategy<Value = Vec<Vec3>> {
        // Random walks with occasional repeated vertices and exact reversals.
        let step = (
            prop_oneof![
                6 => (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_map(|(x, y, z)| Some(Vec3::new(x, y, z))),
                1 => Just(Some(Vec3::zeros())),
                1 => Just(None),
            ],
            0.0f32..0.1,
        );
        (
            (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0),
            prop::collection::vec(step, 0..40),
        )
            .prop_map(|((x, y, z), steps)| {
                let mut pts = vec![Vec3::new(x, y, z)];
                let mut last = Vec3::new(0.0, -0.01, 0.0);
                for (s, len) in steps {
                    // None reverses the previous step exactly.
                    let d = s.map_or(-last, |d| d * len);
                    if d != Vec3::zeros() {
                        last = d;
                    }
                    let p = pts[pts.len() - 1] + d;
                    pts.push(p);
                }
                pts
            })
    }

    proptest! {
        #[test]
        fn random_strands_give_finite_orthonormal_frames(
            pts in strand_strategy(),
            reference in prop::option::of((-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)),
        ) {
            let reference = reference.map(|(x, y, z)| Vec3::new(x, y, z));
            let frames = strand_frames(&pts, reference);
            prop_assert_eq!(frames.len(), pts.len());
            for f in &frames {
                prop_assert!(f.matrix().iter().all(|c| c.is_finite()));
                prop_assert!(f.orthonormality_error() < TOL, "{:?}", f);
            }
            // Each non-degenerate segment's tangent is its direction.
            for k in 0..pts.len().saturating_sub(1) {
                let d = pts[k + 1] - pts[k];
                if d.norm() > 1e-4 {
                    prop_assert!((frames[k].tangent - d.normalize()).norm() < 1e-4);
                }
            }
        }
    }
}
