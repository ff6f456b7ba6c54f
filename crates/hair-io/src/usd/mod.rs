//! USD in and out.
//!
//! - [`write_usda`] ([`text`]): one groom as a static `.usda` layer, written
//!   as text by this crate (no library needed).
//! - With the `usd` feature (on by default), through the `openusd` crate:
//!   [`parse_usd_groom`], [`parse_usd_mesh`] and [`parse_usd_mesh_animation`]
//!   read `.usd`, `.usda` and `.usdc` stages (see [`read`]), and
//!   [`UsdCache`] writes a whole run as one stage with time-sampled points
//!   (see [`cache`]). A private `stage` module is the adapter that keeps the library's
//!   gaps and panics out of the rest of the crate.

pub mod text;

#[cfg(feature = "usd")]
pub mod cache;
#[cfg(feature = "usd")]
mod crate_fix;
#[cfg(feature = "usd")]
mod curves;
#[cfg(feature = "usd")]
mod from_log;
#[cfg(feature = "usd")]
pub mod read;
#[cfg(feature = "usd")]
mod stage;

#[cfg(feature = "usd")]
pub use cache::{UsdCache, UsdCacheOptions, UsdLayerFormat};
#[cfg(feature = "usd")]
pub use from_log::cache_from_log;
#[cfg(feature = "usd")]
pub use read::{UsdMeshAnimation, UsdReadOptions, parse_usd_groom, parse_usd_mesh, parse_usd_mesh_animation};
pub use text::{UsdCurveBasis, UsdOptions, write_usda};

/// Largest USD file read: 2 GiB. A `.usdc` cache of a long run of a dense
/// groom reaches gigabytes; the reader holds the file and the stage's
/// values at once, so this bounds a read to a few GiB.
pub const MAX_USD_BYTES: u64 = 2 << 30;
