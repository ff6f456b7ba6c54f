//! # hair: volumetric hair simulation and shading
//!
//! An implementation of Petrovic, Henne and Anderson, *Volumetric Methods for
//! Simulation and Rendering of Hair* (Pixar). This facade re-exports the
//! workspace crates so that one dependency gives the whole pipeline; each crate
//! can also be used on its own:
//!
//! | crate | what it does |
//! |---|---|
//! | [`core`] (`hair-core`) | grooms as structure-of-arrays, validation, bounds, meshes |
//! | [`grid`] (`hair-grid`) | sparse-block and dense voxel grids: density/velocity splats, filters, density targets |
//! | [`levelset`] (`hair-levelset`) | density to narrow-band signed distance (the hair shell) and its normals |
//! | [`sim`] (`hair-sim`) | keyhair dynamics: springs, implicit steps, collisions, effects, scenes |
//! | [`shade`] (`hair-shade`) | Kajiya-Kay and volumetric-normal shading, deep shadows, PNG |
//! | [`io`] (`hair-io`) | groom and mesh readers/writers, MCAP frame logs |
//! | [`pipeline`] (`hair-pipeline`) | scene file to frame log: load, simulate, log, resume |

pub use hair_core as core;
pub use hair_grid as grid;
pub use hair_io as io;
pub use hair_levelset as levelset;
pub use hair_pipeline as pipeline;
pub use hair_shade as shade;
pub use hair_sim as sim;
/// The exact simulation state as checkpoint bytes (the layout the log's
/// checkpoint channel names).
pub use hair_sim::checkpoint;

/// The README's Rust examples, compiled and run as doc-tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
