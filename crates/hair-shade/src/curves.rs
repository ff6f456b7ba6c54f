//! Tessellation of strands into raster-space samples along their uniform
//! cubic B-splines (hair-core [`BSplineCurve`]: the hull's phantom end points
//! make the curve start at the root and end at the tip), with widths tapering
//! linearly in the curve parameter and subdivision adapted to the projected
//! length of each span. Per-vertex normals are blended with the same basis.

use hair_core::{BSplineCurve, Groom, Vec3};
use rayon::prelude::*;

use crate::camera::{Projection, normalize_or};
use crate::raster::Sample;

/// How strands become ribbons.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StrandStyle {
    /// Half the root width, world units.
    pub root_half_width: f32,
    /// Tip width as a fraction of the root width.
    pub tip_ratio: f32,
    /// Narrower ribbons are widened to this half width (pixels) with their
    /// opacity scaled down by the same factor, so coverage is kept.
    pub min_half_width_px: f32,
    /// Longest tessellated segment, pixels.
    pub max_segment_px: f32,
    /// Most subdivisions of one B-spline span.
    pub max_subdivisions: u32,
}

/// A point on a strand's curve, for shading.
#[derive(Debug, Clone, Copy)]
pub(crate) struct CurvePoint {
    pub position: Vec3,
    pub tangent: Vec3,
    pub normal: Option<Vec3>,
}

/// Tessellates one strand; `shade` returns the colour and opacity of a point.
pub(crate) fn tessellate_strand<F>(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    proj: &Projection,
    style: &StrandStyle,
    shade: &F,
    out: &mut Vec<Sample>,
) where
    F: Fn(&CurvePoint) -> ([f32; 3], f32),
{
    let n = positions.len();
    let (Ok(curve), normal_curve) = (
        BSplineCurve::new(positions),
        normals.map(BSplineCurve::new).and_then(Result::ok),
    ) else {
        return;
    };
    let spans = n - 1;
    let mut prev_valid = false;
    for k in 0..spans {
        let subdiv = match (proj.project(positions[k]), proj.project(positions[k + 1])) {
            (Some(a), Some(b)) => {
                let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                ((d / style.max_segment_px).ceil() as u32).clamp(1, style.max_subdivisions)
            }
            _ => 1,
        };
        let chord = normalize_or(positions[k + 1] - positions[k], Vec3::x());
        let last_span = k + 1 == spans;
        let count = if last_span { subdiv + 1 } else { subdiv };
        for j in 0..count {
            let u = j as f32 / subdiv as f32;
            let position = curve.point_on_segment(k, u);
            let tangent = normalize_or(curve.derivative_on_segment(k, u), chord);
            let normal = normal_curve.map(|c| normalize_or(c.point_on_segment(k, u), tangent));
            let Some(q) = proj.project(position) else {
                if prev_valid && let Some(s) = out.last_mut() {
                    s.linked = false;
                    s.last = false;
                }
                prev_valid = false;
                continue;
            };
            let v = (k as f32 + u) / spans as f32;
            let half_world = style.root_half_width * (1.0 - v * (1.0 - style.tip_ratio));
            let mut half_px = half_world * proj.pixels_per_unit(q[2]);
            let (rgb, mut alpha) = shade(&CurvePoint {
                position,
                tangent,
                normal,
            });
            if half_px < style.min_half_width_px {
                alpha *= half_px / style.min_half_width_px;
                half_px = style.min_half_width_px;
            }
            let is_end = last_span && j + 1 == count;
            out.push(Sample {
                x: q[0],
                y: q[1],
                depth: q[2],
                half_width: half_px,
                rgb,
                alpha,
                linked: !is_end,
                last: false,
            });
            prev_valid = true;
        }
    }
    // Mark the final segment so that it owns its end point; drop a dangling link.
    if let Some(s) = out.last_mut() {
        s.linked = false;
    }
    let len = out.len();
    if len >= 2 && out[len - 2].linked {
        out[len - 1].last = true;
    }
}

/// Tessellates every strand of `groom` in parallel (results in strand order).
pub(crate) fn tessellate_groom<F>(
    groom: &Groom,
    normals: Option<&[Vec3]>,
    proj: &Projection,
    style: &StrandStyle,
    shade: &F,
) -> Vec<Sample>
where
    F: Fn(&CurvePoint) -> ([f32; 3], f32) + Sync,
{
    const CHUNK: usize = 256;
    let strands = groom.strand_count();
    let chunks: Vec<Vec<Sample>> = (0..strands.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            for s in c * CHUNK..((c + 1) * CHUNK).min(strands) {
                let r = groom.strand_range(s);
                let nv = normals.map(|n| &n[r.clone()]);
                tessellate_strand(&groom.positions()[r], nv, proj, style, shade, &mut out);
            }
            out
        })
        .collect();
    let mut all = Vec::with_capacity(chunks.iter().map(Vec::len).sum());
    for c in chunks {
        all.extend(c);
    }
    all
}
