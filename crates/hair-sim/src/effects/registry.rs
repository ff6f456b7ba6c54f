//! The effect table: every effect a scene can list, by its `kind`.
//!
//! Each effect's file defines its parameters (one struct, read straight from
//! its `[[effects]]` table), implements [`EffectParams`] for them (their
//! checks, what the step must build for them, how they build the effect),
//! and has one line in [`EFFECTS`]. The scene parser looks every
//! `[[effects]]` table up here by its `kind`; nothing else names effects.

use std::any::Any;
use std::fmt::Debug;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer};

use super::{Effect, Needs};
use crate::SimError;
use crate::collider::ColliderSet;
use crate::model::StrandModel;
use crate::scene::{Invalid, KeyPath};
use crate::solver::Chunk;

/// What an effect is built from besides its parameters.
#[derive(Debug, Clone, Copy)]
pub struct EffectSetup<'a> {
    /// The strands it acts on.
    pub model: &'a StrandModel,
    /// The colliders, when some effect's [`EffectParams::needs`] asked for them.
    pub colliders: Option<&'a ColliderSet>,
    /// The fixed chunks of strands the stepper processes in parallel.
    pub chunks: &'a [Chunk],
}

/// The parameters of one effect as a scene lists them.
pub trait EffectParams: DeserializeOwned + Clone + PartialEq + Debug + Send + Sync + 'static {
    /// The `kind` naming the effect in a scene file (`"gravity"`).
    const KIND: &'static str;

    /// Checks the values; `at` is the effect's table (`effects[2]`), so the
    /// error names the key and the scene parser finds its line.
    fn check(&self, at: &KeyPath) -> Result<(), Invalid>;

    /// What the step must build for the effect.
    fn needs(&self) -> Needs {
        Needs::NOTHING
    }

    /// The effect itself, for a simulation of `setup.model`.
    fn build(&self, setup: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError>;
}

/// [`EffectParams`] behind a pointer: what a scene holds.
trait AnyParams: Debug + Send + Sync {
    fn kind(&self) -> &'static str;
    fn check(&self, at: &KeyPath) -> Result<(), Invalid>;
    fn needs(&self) -> Needs;
    fn build(&self, setup: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError>;
    fn clone_box(&self) -> Box<dyn AnyParams>;
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
    fn eq_params(&self, other: &dyn AnyParams) -> bool;
}

impl<T: EffectParams> AnyParams for T {
    fn kind(&self) -> &'static str {
        T::KIND
    }
    fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        EffectParams::check(self, at)
    }
    fn needs(&self) -> Needs {
        EffectParams::needs(self)
    }
    fn build(&self, setup: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        EffectParams::build(self, setup)
    }
    fn clone_box(&self) -> Box<dyn AnyParams> {
        Box::new(self.clone())
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
    fn eq_params(&self, other: &dyn AnyParams) -> bool {
        other.as_any().downcast_ref::<T>() == Some(self)
    }
}

/// One `[[effects]]` entry of a scene: some effect's parameters.
#[derive(Debug)]
pub struct EffectSpec(Box<dyn AnyParams>);

impl EffectSpec {
    /// The entry of `params`.
    pub fn new<T: EffectParams>(params: T) -> Self {
        Self(Box::new(params))
    }

    /// The effect's `kind`.
    pub fn kind(&self) -> &'static str {
        self.0.kind()
    }

    /// The parameters, if they are of effect `T`.
    pub fn get<T: EffectParams>(&self) -> Option<&T> {
        self.0.as_any().downcast_ref()
    }

    /// The parameters, mutably, if they are of effect `T`.
    pub fn get_mut<T: EffectParams>(&mut self) -> Option<&mut T> {
        self.0.as_any_mut().downcast_mut()
    }

    /// Whether the entry is of effect `T`.
    pub fn is<T: EffectParams>(&self) -> bool {
        self.get::<T>().is_some()
    }

    /// Checks the parameters; `at` is the entry's table.
    pub fn check(&self, at: &KeyPath) -> Result<(), Invalid> {
        self.0.check(at)
    }

    /// What the step must build for the effect.
    pub fn needs(&self) -> Needs {
        self.0.needs()
    }

    /// The effect.
    pub fn build(&self, setup: &EffectSetup<'_>) -> Result<Box<dyn Effect>, SimError> {
        self.0.build(setup)
    }
}

impl<T: EffectParams> From<T> for EffectSpec {
    fn from(params: T) -> Self {
        Self::new(params)
    }
}

impl Clone for EffectSpec {
    fn clone(&self) -> Self {
        Self(self.0.clone_box())
    }
}

impl PartialEq for EffectSpec {
    fn eq(&self, other: &Self) -> bool {
        self.0.eq_params(other.0.as_ref())
    }
}

/// One line of the effect table.
pub struct Registered {
    /// The `kind` of the effect.
    pub kind: &'static str,
    parse: fn(toml::Table) -> Result<EffectSpec, toml::de::Error>,
}

const fn register<T: EffectParams>() -> Registered {
    Registered {
        kind: T::KIND,
        parse: parse::<T>,
    }
}

/// Reads the parameters of effect `T` from its table (without `kind`).
fn parse<T: EffectParams>(table: toml::Table) -> Result<EffectSpec, toml::de::Error> {
    toml::Value::Table(table).try_into::<T>().map(EffectSpec::new)
}

/// Every effect a scene can list.
pub const EFFECTS: &[Registered] = &[
    register::<super::Gravity>(),
    register::<super::Springs>(),
    register::<super::Drag>(),
    register::<super::WindParams>(),
    register::<super::CollisionsParams>(),
    register::<super::StrainLimit>(),
    #[cfg(feature = "volumetric")]
    register::<super::Smoothing>(),
    #[cfg(feature = "volumetric")]
    register::<super::DensityTarget>(),
];

/// Effects that exist only in a build with the `volumetric` feature.
const VOLUMETRIC: [&str; 2] = ["smoothing", "density_target"];

impl<'de> Deserialize<'de> for EffectSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let kind = match table.remove("kind") {
            Some(toml::Value::String(k)) => k,
            Some(other) => {
                return Err(D::Error::custom(format!(
                    "`kind` must be a string naming the effect, got {other}"
                )));
            }
            None => return Err(D::Error::custom("missing field `kind`")),
        };
        let Some(registered) = EFFECTS.iter().find(|e| e.kind == kind) else {
            if VOLUMETRIC.contains(&kind.as_str()) {
                return Err(D::Error::custom(format!(
                    "`{kind}` is a volumetric effect: hair-sim was built without its `volumetric` feature"
                )));
            }
            let known: Vec<String> = EFFECTS.iter().map(|e| format!("`{}`", e.kind)).collect();
            return Err(D::Error::custom(format!(
                "unknown effect kind `{kind}`, expected one of {}",
                known.join(", ")
            )));
        };
        (registered.parse)(table).map_err(|e| D::Error::custom(e.message().trim()))
    }
}
