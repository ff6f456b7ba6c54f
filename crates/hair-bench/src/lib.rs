//! # hair-bench: every measurement of the hair workspace
//!
//! The library crates (hair-core, hair-grid, hair-levelset, hair-sim,
//! hair-shade, hair-io) carry no benchmark code; it all lives here:
//!
//! | module | what it measures |
//! |---|---|
//! | [`accuracy`] | `hair bench accuracy`: each accuracy knob's error next to its cost, with plots |
//! | [`speed`] | `hair bench speed`: throughput of every stage on the real grooms, 1 and 2 threads |
//! | [`history`] | the history file (`docs/benchmarks.md`) both reports update |
//! | [`splat`] | density and momentum splats (paper eq. 1, section 5.1), dense and sparse grids, memory |
//! | [`sdf`] | the narrow-band hair-shell SDF (section 4.1) against analytic shapes |
//! | [`step`] | implicit keyhair steps (section 5), split by stage |
//! | [`render`] | render-hair interpolation and shading (section 4), split by phase |
//! | [`plot`] | log-log figures of error against time, SVG and PNG |
//!
//! [`report`], [`timing`] and [`data`] hold what the reports, the criterion
//! benches of the workspace (`benches/` at its root) and the probe examples
//! (`examples/` here) share: markdown tables and the machine header, timed
//! runs on pools of a given size, and the shared real grooms.
//!
//! Every number a report prints is measured in the invocation that writes
//! it, against a reference computed in the same run where it is an error.

pub mod accuracy;
pub mod data;
pub mod history;
pub mod plot;
pub mod render;
pub mod report;
mod scenes;
pub mod sdf;
pub mod speed;
pub mod splat;
pub mod step;
pub mod timing;

pub use report::{Machine, Table, ms, sig};
pub use timing::{best_of, process_cpu_s, with_threads};

/// How much work a report does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effort {
    /// The full report (under 10 minutes on 2 cores).
    Full,
    /// Fewer and smaller settings, for CI (under 1 minute).
    Quick,
    /// The smallest run that still fills every table (integration tests).
    Smoke,
}

impl Effort {
    /// Picks one of three values by effort.
    pub fn pick<T>(self, full: T, quick: T, smoke: T) -> T {
        match self {
            Self::Full => full,
            Self::Quick => quick,
            Self::Smoke => smoke,
        }
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        self.pick("full", "quick", "smoke")
    }
}
