//! # hair-pipeline: scene file to frame log
//!
//! What `hair simulate` and `hair demo` do, for any program: load a scene
//! file and what it names ([`LoadedScene`]: the groom, the collider meshes,
//! the density target's points, paths relative to the scene file), step a
//! [`hair_sim::Simulation`] frame by frame and record every frame in an
//! MCAP log ([`simulate_to_log`]), the log written on a thread of its own
//! while the next frame steps. A run that blows up stops with every good
//! frame logged; a run that was killed continues from the newest checkpoint
//! in its log ([`resume_log`]) to the file an uninterrupted run writes, byte
//! for byte. No output may overwrite an input ([`refuse_overwriting`]).
//!
//! ```no_run
//! use hair_io::log::LogOptions;
//! use hair_pipeline::{LoadedScene, simulate_to_log};
//! let loaded = LoadedScene::load("scenes/procedural.toml".as_ref())?;
//! let report = simulate_to_log(&loaded, 12, "run.mcap".as_ref(), &LogOptions::default(), |_| {
//!     std::ops::ControlFlow::Continue(())
//! })?;
//! println!("{} frames, stages {:?}", report.frames, report.stages);
//! # Ok::<(), anyhow::Error>(())
//! ```

mod load;
mod log_thread;
mod outputs;
mod run;
mod viz;

pub use load::{LoadedScene, SOURCE_METADATA};
pub use outputs::{refuse_overwriting, same_file};
pub use run::{RUN_METADATA, ResumeInfo, RunReport, resume_log, simulate_to_log};
