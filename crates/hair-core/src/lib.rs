//! # hair-core: strands, grooms and their geometry
//!
//! The data model every other `hair-*` crate builds on (Petrovic, Henne,
//! Anderson, "Volumetric Methods for Simulation and Rendering of Hair"):
//!
//! - [`Groom`]: strands as structure-of-arrays (flat vertex positions, strand
//!   offsets, per-vertex pinned flags, optional per-strand thickness), with
//!   cheap [`StrandRef`] views and [`Groom::validate`], which rejects
//!   non-finite coordinates, strands of fewer than two vertices and segments
//!   shorter than a tolerance, naming the strand and vertex.
//! - [`Aabb`]: bounding boxes; [`TriangleMesh`]: heads and colliders.
//! - [`bspline`]: each keyhair is the control hull of a uniform cubic
//!   B-spline, `C_i(u) = sum_j b_j(u) P_{i-1+j}` with
//!   `b = ((1-u)^3, 3u^3 - 6u^2 + 4, -3u^3 + 3u^2 + 3u + 1, u^3) / 6`, made
//!   end-interpolating by reflected phantom points `P_{-1} = 2 P_0 - P_1`;
//!   [`resample`] / [`resample_groom`] space points evenly in arc length.
//! - [`frames`]: parallel-transport (Bishop 1975) frames along strands, in
//!   which the shading normals computed at the rest pose are carried with
//!   the hair (paper section 4.1): tangent as x axis, the root normal from a
//!   head-fixed reference, then the minimal rotation taking `t_k` to
//!   `t_{k+1}`, `n' = n - (n . t_{k+1}) / (1 + t_k . t_{k+1}) (t_k + t_{k+1})`,
//!   robust to zero-length segments and reversing tangents. Normals are
//!   stored as local coordinates in these frames.
//! - [`procedural`]: deterministic grooms on an ellipsoidal scalp
//!   `sum((p - c) / r)^2 = 1` (straight, wavy, curly), each strand's root
//!   and first segment pinned to the head (paper section 5), its direction
//!   bent towards gravity `g` at `droop` radians per metre per segment of
//!   length `h`, `d <- normalize(d + droop h (g - (g . d) d))`, with TOML-deserialisable
//!   [`GroomParams`].
//!
//! Positions are `f32` (`Vec3 = nalgebra::Vector3<f32>`), in the groom's own
//! length unit (metres for the procedural grooms and the real data); `+y` is
//! up.
//!
//! ```
//! use hair_core::{generate_groom, resample_groom, Groom, GroomFrames, GroomParams, RootReference, Vec3};
//!
//! let g = Groom::from_strands([vec![Vec3::zeros(), Vec3::new(0.0, -0.1, 0.0)]]).unwrap();
//! g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
//! assert_eq!(g.strand(0).length(), 0.1);
//!
//! // A small procedural head of hair, resampled and framed.
//! let params = GroomParams { strand_count: 20, vertices_per_strand: 12, ..GroomParams::default() };
//! let groom = generate_groom(&params).unwrap();
//! groom.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
//! let fine = resample_groom(&groom, 32).unwrap();
//! let frames = GroomFrames::compute(&fine, RootReference::Uniform(Vec3::z())).unwrap();
//! assert_eq!(frames.len(), 20 * 32);
//! // A rest-pose normal in the local frame of vertex 5, and back.
//! let n = Vec3::new(0.0, 1.0, 0.0);
//! let local = frames.frames()[5].to_local(&n);
//! assert!((frames.frames()[5].to_world(&local) - n).norm() < 1e-6);
//! ```

mod bounds;
pub mod bspline;
mod error;
pub mod frames;
mod groom;
mod mesh;
pub mod procedural;

pub use bounds::Aabb;
pub use bspline::{BSplineCurve, resample, resample_groom};
pub use error::{GroomError, ParamsError, SplineError};
pub use frames::{Frame, GroomFrames, RootReference, strand_frames, strand_frames_into};
pub use groom::{Groom, SegmentStats, StrandRef};
pub use mesh::{AnimatedMesh, AnimatedMeshError, MeshDiagnosis, P64, TriangleMesh, vertex_normals_f64};
pub use procedural::{
    Ellipsoid, GroomParams, HairStyle, ScalpParams, SphereGroomParams, generate_groom, sphere_groom,
};

/// A 3-vector of `f32`, the position and direction type of the workspace.
pub type Vec3 = nalgebra::Vector3<f32>;
