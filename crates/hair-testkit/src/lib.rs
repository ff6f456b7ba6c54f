//! The test fixtures of the hair workspace, in one place. A dev-dependency
//! only: no library or binary of the workspace depends on it.
//!
//! | module | what it holds |
//! |---|---|
//! | [`strands`] | analytic strands and grooms: straight, hanging chain, curly, two locks, Sintel-sized, falling over a head, random walks |
//! | [`meshes`] | a box mesh (the sphere is [`hair_core::TriangleMesh::uv_sphere`]) |
//! | [`shapes`] | shapes with a closed-form signed distance and density fields whose iso surface is that shape |
//! | [`grids`] | the sparse/dense backend parity harness, bitwise grid copies, random points, moments |
//! | [`logs`] | a small groom, deterministic frame states and in-memory frame logs of them |
//! | [`scenes`] | scene builders (supplied, procedural, generated grooms) with chainable settings, effect shorthands, shared scene text |
//! | [`states`] | comparisons of simulated positions and velocities |
//! | [`mutation`] | a seedable generator and the byte mutations of the robustness tests |
//! | [`data`] | the real data under `../shared/data` (or `HAIR_DATA_DIR`), skipping with `skipped: no real data` |
//! | [`threads`] | [`threads::with_threads`]: a closure on a rayon pool of a given size |
//! | [`files`] | scratch directories |
//!
//! Metres, `+y` up, gravity along `-y`, as in the rest of the workspace.
//!
//! Unit tests inside a crate's `src/` may use only items whose types come
//! from other crates (a dev-dependency cycle links a second copy of the
//! crate under test, whose types do not match the first's).

pub mod cli;
pub mod data;
pub mod deforming;
pub mod files;
pub mod grids;
pub mod logs;
pub mod meshes;
pub mod mutation;
pub mod scenes;
pub mod shapes;
pub mod skinning;
pub mod states;
pub mod strands;
pub mod threads;
