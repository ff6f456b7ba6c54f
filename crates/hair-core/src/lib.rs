//! # hair-core: strands and grooms
//!
//! The data model every other `hair-*` crate builds on:
//!
//! - [`Groom`]: strands as structure-of-arrays (flat vertex positions, strand
//!   offsets, per-vertex pinned flags, optional per-strand thickness), with
//!   cheap [`StrandRef`] views and [`Groom::validate`], which rejects
//!   non-finite coordinates, strands of fewer than two vertices and segments
//!   shorter than a tolerance, naming the strand and vertex.
//! - [`Aabb`]: bounding boxes; [`TriangleMesh`]: heads and colliders.
//!
//! Positions are `f32` (`Vec3 = nalgebra::Vector3<f32>`), in the groom's own
//! length unit (metres for the procedural grooms and the real data).
//!
//! ```
//! use hair_core::{Groom, Vec3};
//! let g = Groom::from_strands([vec![Vec3::zeros(), Vec3::new(0.0, -0.1, 0.0)]]).unwrap();
//! g.validate(Groom::DEFAULT_MIN_SEGMENT).unwrap();
//! assert_eq!(g.strand(0).length(), 0.1);
//! ```

mod bounds;
mod error;
mod groom;
mod mesh;

pub use bounds::Aabb;
pub use error::GroomError;
pub use groom::{Groom, SegmentStats, StrandRef};
pub use mesh::TriangleMesh;

/// A 3-vector of `f32`, the position and direction type of the workspace.
pub type Vec3 = nalgebra::Vector3<f32>;
