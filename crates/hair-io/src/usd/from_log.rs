//! A frame log's keyhairs as a [`UsdCache`]: one time sample per frame,
//! exactly the logged `f32` positions and velocities.

use crate::log::FrameLogReader;
use crate::{IoError, UsdCache, UsdCacheOptions};

/// The keyhairs of `frames` of `log` as a cache, at time codes equal to the
/// frame numbers. Strands without a logged thickness get `default_width_m`.
pub fn cache_from_log(
    log: &mut FrameLogReader,
    frames: &[u64],
    options: UsdCacheOptions,
    default_width_m: f32,
) -> Result<UsdCache, IoError> {
    let topology = log.topology().clone();
    let strands = topology.strand_offsets.len().saturating_sub(1);
    let widths = topology
        .thickness
        .clone()
        .unwrap_or_else(|| vec![default_width_m; strands]);
    let mut cache = UsdCache::new(&topology.strand_offsets, &widths, options);
    for &f in frames {
        let frame = log.read_frame(f)?;
        cache
            .add_frame(f as f64, &frame.positions, Some(&frame.velocities))
            .map_err(|reason| super::stage::usd_error(log.path(), "/hair/curves", reason))?;
    }
    Ok(cache)
}
