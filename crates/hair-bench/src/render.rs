//! Render speed: interpolate render hairs from the keyhairs and shade them
//! (paper section 4) on a chosen number of threads, with the time of each
//! phase. Used by `hair bench speed` and the shade criterion bench.

use anyhow::Result;
use hair_core::{Groom, TriangleMesh, Vec3};
use hair_shade::{InterpolationParams, RenderInput, RenderOptions, RenderStats, Rendered};

use crate::with_threads;

/// What one timed render measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderTiming {
    /// Rayon threads used.
    pub threads: usize,
    /// Keyhairs in the input.
    pub keyhairs: usize,
    /// Render hairs drawn.
    pub curves: usize,
    /// Seconds to interpolate the render hairs.
    pub interpolate_s: f64,
    /// The renderer's own phase timings and counts.
    pub render: RenderStats,
}

impl std::fmt::Display for RenderTiming {
    /// One line: the total and its split between shadow map, rasterisation
    /// and shading, then the interpolation time and the counts.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = &self.render;
        write!(
            f,
            "{} keyhairs -> {} curves, {} threads: render {:.2} s = shadow map {:.2} s + rasterisation {:.2} s \
             + shading {:.2} s (interpolation {:.2} s); {} samples, {} fragments, {} shadow fragments, \
             {} shadow nodes",
            self.keyhairs,
            self.curves,
            self.threads,
            s.total_s,
            s.shadow_s,
            s.raster_s,
            s.shading_s,
            self.interpolate_s,
            s.samples,
            s.fragments,
            s.shadow_fragments,
            s.shadow_nodes
        )
    }
}

/// Interpolates `per_keyhair` render hairs per keyhair (normals, if given,
/// with them) and renders them over `head`, on `threads` threads.
pub fn time_render(
    keyhairs: &Groom,
    normals: Option<&[Vec3]>,
    head: Option<&TriangleMesh>,
    per_keyhair: usize,
    options: &RenderOptions,
    threads: usize,
) -> Result<(Rendered, RenderTiming)> {
    with_threads(threads, || -> Result<_> {
        let t = std::time::Instant::now();
        let params = InterpolationParams {
            per_keyhair,
            ..Default::default()
        };
        let hairs = hair_shade::interpolate_render_hairs(keyhairs, normals, &params)?;
        let interpolate_s = t.elapsed().as_secs_f64();
        let input = RenderInput {
            hair: &hairs.groom,
            normals: hairs.normals.as_deref(),
            head,
            grid_shadow: None,
        };
        let rendered = hair_shade::render(&input, options)?;
        let report = RenderTiming {
            threads: threads.max(1),
            keyhairs: keyhairs.strand_count(),
            curves: hairs.groom.strand_count(),
            interpolate_s,
            render: rendered.stats,
        };
        Ok((rendered, report))
    })?
}
