//! Without the `volumetric` feature: no grids. `Volume` has no value, so
//! every `Option<Volume>` of the stepper is `None` and its grid paths are
//! dead code the compiler removes.

use hair_core::Vec3;

use super::{GridCounters, GridStep, TargetSchedule, VolumeFields, VolumeUse};
use crate::SimError;
use crate::transform::V3;

/// The stepper's grids: uninhabited in a build without the `volumetric` feature.
#[derive(Debug)]
pub(crate) enum Volume {}

impl Volume {
    /// `None` when no effect uses a grid; an error otherwise (no effect of
    /// this build does: the volumetric effects are not compiled).
    pub(crate) fn new(uses: &[VolumeUse]) -> Result<Option<Self>, SimError> {
        if uses.is_empty() {
            Ok(None)
        } else {
            Err(SimError::Parameter {
                key: "effects".into(),
                reason: "volumetric effects need hair-sim built with the `volumetric` feature".into(),
            })
        }
    }

    pub(crate) fn fields(&self) -> &VolumeFields {
        match *self {}
    }

    pub(crate) fn counters(&self) -> GridCounters {
        match *self {}
    }

    pub(crate) fn has_target(&self) -> bool {
        match *self {}
    }

    pub(crate) fn schedule(&self) -> Option<TargetSchedule> {
        match *self {}
    }

    pub(crate) fn set_schedule(&mut self, _: Option<TargetSchedule>) {
        match *self {}
    }

    pub(crate) fn target_cell_m(&self) -> Option<f64> {
        match *self {}
    }

    pub(crate) fn check_fits(&mut self, _: &[V3]) -> Result<(), SimError> {
        match *self {}
    }

    pub(crate) fn set_target(&mut self, _: &[Vec3]) -> Result<(), SimError> {
        match *self {}
    }

    pub(crate) fn prepare(&mut self, _: &[V3], _: &[V3], _: &[f64]) -> Result<GridStep, SimError> {
        match *self {}
    }

    pub(crate) fn finest_energy(&mut self, _: &[V3]) -> Result<Option<f64>, SimError> {
        match *self {}
    }
}
