//! A callable speed measurement: interpolate render hairs and render them on
//! a chosen number of threads, reporting the time of each phase.

use hair_core::{Groom, TriangleMesh, Vec3};

use crate::{InterpolationParams, RenderInput, RenderOptions, RenderStats, Rendered, ShadeError};

/// What one timed render measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedReport {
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

impl std::fmt::Display for SpeedReport {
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

/// Runs `f` on a fresh rayon pool of `threads` threads.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Result<T, ShadeError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| ShadeError::BadOption {
            option: "threads",
            reason: e.to_string(),
        })?;
    Ok(pool.install(f))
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
) -> Result<(Rendered, SpeedReport), ShadeError> {
    with_threads(threads, || {
        let t = std::time::Instant::now();
        let params = InterpolationParams {
            per_keyhair,
            ..Default::default()
        };
        let hairs = crate::interpolate_render_hairs(keyhairs, normals, &params)?;
        let interpolate_s = t.elapsed().as_secs_f64();
        let input = RenderInput {
            hair: &hairs.groom,
            normals: hairs.normals.as_deref(),
            head,
            grid_shadow: None,
        };
        let rendered = crate::render(&input, options)?;
        let report = SpeedReport {
            threads: threads.max(1),
            keyhairs: keyhairs.strand_count(),
            curves: hairs.groom.strand_count(),
            interpolate_s,
            render: rendered.stats,
        };
        Ok((rendered, report))
    })?
}
