//! The tile rasteriser shared by the camera and the deep shadow maps.
//!
//! Hair is tessellated into screen-space polyline samples (position, depth,
//! half width in pixels, colour, opacity); each pair of linked samples is a
//! segment. Segments are binned into square tiles in their input order, tiles
//! are resolved in parallel, and every tile's fragments are ordered by
//! `(pixel, depth, insertion)`: the result does not depend on the number of
//! threads.
//!
//! Coverage: a pixel centre `c` belongs to the segment `a b` whose
//! perpendicular slab holds it (`t = (c - a).(b - a) / |b - a|^2` in `[0, 1)`,
//! so consecutive segments of a strand never count a pixel twice), and the
//! segment covers the fraction of the pixel's 1-pixel box across the line that
//! overlaps the hair's width: `clamp(min(d + 1/2, w/2) - max(d - 1/2, -w/2), 0, 1)`
//! with `d` the distance from `c` to the line. A hair of width `w < 1` pixel
//! thus contributes `w` of a pixel, the total coverage being preserved.

use hair_core::Vec3;

use crate::camera::Projection;

/// Side of a square tile in pixels.
pub(crate) const TILE: u32 = 32;

/// One tessellated point of a hair curve in raster space.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Sample {
    pub x: f32,
    pub y: f32,
    pub depth: f32,
    /// Half the hair width, in pixels.
    pub half_width: f32,
    pub rgb: [f32; 3],
    /// Opacity where the strand covers the whole pixel.
    pub alpha: f32,
    /// Whether a segment joins this sample to the next.
    pub linked: bool,
    /// Whether that segment is the last of its strand (it then owns `t = 1`).
    pub last: bool,
}

/// A pixel rectangle `[x0, x1) x [y0, y1)`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Rect {
    pub(crate) fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub(crate) fn pixel_count(&self) -> usize {
        (self.width() * (self.y1 - self.y0)) as usize
    }
}

/// The tiling of a `width x height` raster.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tiling {
    pub width: u32,
    pub height: u32,
    pub tiles_x: u32,
    pub tiles_y: u32,
}

impl Tiling {
    pub(crate) fn new(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            tiles_x: width.div_ceil(TILE),
            tiles_y: height.div_ceil(TILE),
        }
    }

    pub(crate) fn count(&self) -> usize {
        (self.tiles_x * self.tiles_y) as usize
    }

    pub(crate) fn rect(&self, tile: usize) -> Rect {
        let tx = tile as u32 % self.tiles_x;
        let ty = tile as u32 / self.tiles_x;
        Rect {
            x0: tx * TILE,
            y0: ty * TILE,
            x1: ((tx + 1) * TILE).min(self.width),
            y1: ((ty + 1) * TILE).min(self.height),
        }
    }
}

/// Pixel footprint `[x0, x1] x [y0, y1]` (inclusive pixel indices, possibly
/// outside the raster) of a segment.
#[inline]
fn segment_footprint(a: &Sample, b: &Sample) -> [i64; 4] {
    let r = a.half_width.max(b.half_width) + 0.5;
    [
        (a.x.min(b.x) - r - 0.5).floor() as i64,
        (a.y.min(b.y) - r - 0.5).floor() as i64,
        (a.x.max(b.x) + r - 0.5).ceil() as i64,
        (a.y.max(b.y) + r - 0.5).ceil() as i64,
    ]
}

/// For each tile, the indices of the segments (their first sample) that may
/// touch it, in sample order.
pub(crate) fn bin_segments(samples: &[Sample], tiling: &Tiling) -> Vec<Vec<u32>> {
    let mut bins = vec![Vec::new(); tiling.count()];
    let (w, h) = (i64::from(tiling.width), i64::from(tiling.height));
    let t = i64::from(TILE);
    for (i, a) in samples.iter().enumerate() {
        if !a.linked {
            continue;
        }
        let b = &samples[i + 1];
        let [x0, y0, x1, y1] = segment_footprint(a, b);
        if x1 < 0 || y1 < 0 || x0 >= w || y0 >= h {
            continue;
        }
        let (tx0, ty0) = (x0.max(0) / t, y0.max(0) / t);
        let (tx1, ty1) = (x1.min(w - 1) / t, y1.min(h - 1) / t);
        for ty in ty0..=ty1 {
            for tx in tx0..=tx1 {
                bins[(ty * i64::from(tiling.tiles_x) + tx) as usize].push(i as u32);
            }
        }
    }
    bins
}

/// A hair fragment inside one tile.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fragment {
    pub depth: f32,
    /// Pixel index local to the tile.
    pub pixel: u32,
    pub rgb: [f32; 3],
    pub alpha: f32,
}

/// Emits the fragments of segment `a b` inside `rect`, skipping those at or
/// behind `opaque_depth` (tile-local, row-major).
#[inline]
pub(crate) fn raster_segment(
    a: &Sample,
    b: &Sample,
    rect: &Rect,
    opaque_depth: &[f32],
    out: &mut Vec<Fragment>,
) {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    if len2 < 1e-12 {
        return;
    }
    let inv_len2 = 1.0 / len2;
    let [x0, y0, x1, y1] = segment_footprint(a, b);
    let x0 = x0.max(i64::from(rect.x0)) as u32;
    let y0 = y0.max(i64::from(rect.y0)) as u32;
    let x1 = x1.min(i64::from(rect.x1) - 1);
    let y1 = y1.min(i64::from(rect.y1) - 1);
    if x1 < i64::from(x0) || y1 < i64::from(y0) {
        return;
    }
    let (x1, y1) = (x1 as u32, y1 as u32);
    let t_max = if b.last { 1.0 } else { 1.0 - f32::EPSILON };
    let tile_w = rect.width();
    // Per row, only the pixel centres within `r` of the line and inside the
    // segment's slab can pass the tests below; find that x range (widened by
    // `SLACK` pixels against rounding, so it only prunes pixels the exact
    // tests would reject).
    const SLACK: f32 = 1e-3;
    let len = len2.sqrt();
    let (ux, uy) = (dx / len, dy / len);
    let r = a.half_width.max(b.half_width) + 0.5;
    for py in y0..=y1 {
        let cy = py as f32 + 0.5 - a.y;
        let (mut lo, mut hi) = (x0 as f32, x1 as f32);
        if uy.abs() > 1e-6 {
            // |(cx) uy - cy ux| <= r  (cx relative to a.x)
            let (e0, e1) = ((cy * ux - r) / uy, (cy * ux + r) / uy);
            lo = lo.max(e0.min(e1) + a.x - 0.5 - SLACK);
            hi = hi.min(e0.max(e1) + a.x - 0.5 + SLACK);
        } else if (cy * ux).abs() > r {
            continue;
        }
        if dx.abs() > 1e-6 {
            // 0 <= (cx dx + cy dy) / len2 <= 1
            let (e0, e1) = (-cy * dy / dx, (len2 - cy * dy) / dx);
            lo = lo.max(e0.min(e1) + a.x - 0.5 - SLACK);
            hi = hi.min(e0.max(e1) + a.x - 0.5 + SLACK);
        }
        if hi < lo {
            continue;
        }
        // Both bounds are >= x0 >= 0 here, so truncation is floor.
        let (px0, px1) = (lo.ceil() as u32, (hi as u32).min(x1));
        if px1 < px0 {
            continue;
        }
        for px in px0..=px1 {
            let cx = px as f32 + 0.5 - a.x;
            let t = (cx * dx + cy * dy) * inv_len2;
            if !(0.0..=t_max).contains(&t) {
                continue;
            }
            let (ex, ey) = (cx - t * dx, cy - t * dy);
            let d = (ex * ex + ey * ey).sqrt();
            let hw = a.half_width + t * (b.half_width - a.half_width);
            let cov = ((d + 0.5).min(hw) - (d - 0.5).max(-hw)).min(1.0);
            if cov <= 0.0 {
                continue;
            }
            let depth = a.depth + t * (b.depth - a.depth);
            let pixel = (py - rect.y0) * tile_w + (px - rect.x0);
            if depth >= opaque_depth[pixel as usize] {
                continue;
            }
            let alpha = (a.alpha + t * (b.alpha - a.alpha)) * cov;
            let rgb = [
                a.rgb[0] + t * (b.rgb[0] - a.rgb[0]),
                a.rgb[1] + t * (b.rgb[1] - a.rgb[1]),
                a.rgb[2] + t * (b.rgb[2] - a.rgb[2]),
            ];
            out.push(Fragment {
                depth,
                pixel,
                rgb,
                alpha,
            });
        }
    }
}

/// Rasterises the binned segments of one tile and orders the fragments by
/// pixel then depth (ties keep insertion order). Returns per-pixel offsets
/// (`pixel_count + 1`) into the returned fragments, whose `pixel` field then
/// holds the insertion rank.
pub(crate) fn tile_fragments(
    samples: &[Sample],
    bin: &[u32],
    rect: &Rect,
    opaque_depth: &[f32],
) -> (Vec<u32>, Vec<Fragment>) {
    let mut frags = Vec::new();
    for &i in bin {
        let i = i as usize;
        raster_segment(&samples[i], &samples[i + 1], rect, opaque_depth, &mut frags);
    }
    let n = rect.pixel_count();
    let mut offsets = vec![0u32; n + 1];
    for f in &frags {
        offsets[f.pixel as usize + 1] += 1;
    }
    for p in 0..n {
        offsets[p + 1] += offsets[p];
    }
    let mut cursor = offsets.clone();
    let mut sorted = vec![
        Fragment {
            depth: 0.0,
            pixel: 0,
            rgb: [0.0; 3],
            alpha: 0.0
        };
        frags.len()
    ];
    // Once bucketed, a fragment's pixel is implied by its bucket: the field
    // then holds its insertion rank, the tie-break that makes the (unstable,
    // allocation-free) depth sort deterministic.
    for (rank, f) in frags.iter().enumerate() {
        let c = &mut cursor[f.pixel as usize];
        sorted[*c as usize] = Fragment {
            pixel: rank as u32,
            ..*f
        };
        *c += 1;
    }
    for p in 0..n {
        let s = &mut sorted[offsets[p] as usize..offsets[p + 1] as usize];
        if s.len() > 1 {
            s.sort_unstable_by(|x, y| x.depth.total_cmp(&y.depth).then(x.pixel.cmp(&y.pixel)));
        }
    }
    (offsets, sorted)
}

/// A triangle in raster space.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ScreenTriangle {
    pub v: [[f32; 3]; 3],
    pub bbox: [f32; 4],
}

/// Projects the triangles of a mesh; triangles crossing the near plane are
/// dropped.
pub(crate) fn project_triangles(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    proj: &Projection,
) -> Vec<Option<ScreenTriangle>> {
    let projected: Vec<Option<[f32; 3]>> = vertices.iter().map(|&p| proj.project(p)).collect();
    triangles
        .iter()
        .map(|t| {
            let v = [
                projected.get(t[0] as usize).copied().flatten()?,
                projected.get(t[1] as usize).copied().flatten()?,
                projected.get(t[2] as usize).copied().flatten()?,
            ];
            let bbox = [
                v[0][0].min(v[1][0]).min(v[2][0]),
                v[0][1].min(v[1][1]).min(v[2][1]),
                v[0][0].max(v[1][0]).max(v[2][0]),
                v[0][1].max(v[1][1]).max(v[2][1]),
            ];
            Some(ScreenTriangle { v, bbox })
        })
        .collect()
}

/// One opaque surface sample: depth, triangle and perspective-correct
/// barycentric weights of vertices 1 and 2.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SurfaceHit {
    pub depth: f32,
    pub triangle: u32,
    pub b1: f32,
    pub b2: f32,
}

impl SurfaceHit {
    pub(crate) const EMPTY: SurfaceHit = SurfaceHit {
        depth: f32::INFINITY,
        triangle: u32::MAX,
        b1: 0.0,
        b2: 0.0,
    };
}

/// One sample at the pixel centre.
pub(crate) const CENTRE_SAMPLE: [(f32, f32); 1] = [(0.5, 0.5)];

/// Four rotated-grid samples per pixel, for antialiased surface edges.
pub(crate) const ROTATED_GRID_4: [(f32, f32); 4] =
    [(0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875)];

/// Z-buffers the triangles into a tile at `samples` positions within each
/// pixel (nearest wins, the earlier triangle on exact ties). The result holds
/// `samples.len()` hits per pixel, pixel-major.
pub(crate) fn raster_triangles(
    tris: &[Option<ScreenTriangle>],
    rect: &Rect,
    perspective: bool,
    samples: &[(f32, f32)],
) -> Vec<SurfaceHit> {
    let ns = samples.len();
    let mut hits = vec![SurfaceHit::EMPTY; rect.pixel_count() * ns];
    let (rx0, ry0, rx1, ry1) = (rect.x0 as f32, rect.y0 as f32, rect.x1 as f32, rect.y1 as f32);
    for (ti, tri) in tris.iter().enumerate() {
        let Some(tri) = tri else { continue };
        let [bx0, by0, bx1, by1] = tri.bbox;
        if bx1 < rx0 || by1 < ry0 || bx0 >= rx1 || by0 >= ry1 {
            continue;
        }
        let [a, b, c] = tri.v;
        let area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if area.abs() < 1e-12 {
            continue;
        }
        let inv_area = 1.0 / area;
        let iz = if perspective {
            [1.0 / a[2], 1.0 / b[2], 1.0 / c[2]]
        } else {
            [a[2], b[2], c[2]]
        };
        let x0 = (bx0 - 1.0).floor().max(rx0) as u32;
        let y0 = (by0 - 1.0).floor().max(ry0) as u32;
        let x1 = (bx1.ceil() as i64).min(i64::from(rect.x1) - 1);
        let y1 = (by1.ceil() as i64).min(i64::from(rect.y1) - 1);
        if x1 < i64::from(x0) || y1 < i64::from(y0) {
            continue;
        }
        for py in y0..=y1 as u32 {
            for px in x0..=x1 as u32 {
                let pixel = ((py - rect.y0) * rect.width() + (px - rect.x0)) as usize;
                for (si, &(ox, oy)) in samples.iter().enumerate() {
                    let (cx, cy) = (px as f32 + ox, py as f32 + oy);
                    let l0 = ((b[0] - cx) * (c[1] - cy) - (b[1] - cy) * (c[0] - cx)) * inv_area;
                    let l1 = ((c[0] - cx) * (a[1] - cy) - (c[1] - cy) * (a[0] - cx)) * inv_area;
                    let l2 = 1.0 - l0 - l1;
                    if l0 < 0.0 || l1 < 0.0 || l2 < 0.0 {
                        continue;
                    }
                    let (depth, b1, b2) = if perspective {
                        let s = l0 * iz[0] + l1 * iz[1] + l2 * iz[2];
                        (1.0 / s, l1 * iz[1] / s, l2 * iz[2] / s)
                    } else {
                        (l0 * iz[0] + l1 * iz[1] + l2 * iz[2], l1, l2)
                    };
                    let h = &mut hits[pixel * ns + si];
                    if depth < h.depth {
                        *h = SurfaceHit {
                            depth,
                            triangle: ti as u32,
                            b1,
                            b2,
                        };
                    }
                }
            }
        }
    }
    hits
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(x: f32, y: f32, hw: f32, linked: bool, last: bool) -> Sample {
        Sample {
            x,
            y,
            depth: 1.0,
            half_width: hw,
            rgb: [1.0; 3],
            alpha: 1.0,
            linked,
            last,
        }
    }

    #[test]
    fn a_thin_line_covers_its_width_times_its_length() {
        // A horizontal polyline of 4 segments, 20 px long, 0.3 px wide, at a generic height.
        let xs = [4.0, 9.0, 14.0, 19.0, 24.0];
        let s: Vec<Sample> = xs
            .iter()
            .enumerate()
            .map(|(i, &x)| sample(x, 10.3, 0.15, i < 4, i == 3))
            .collect();
        let rect = Rect {
            x0: 0,
            y0: 0,
            x1: 32,
            y1: 32,
        };
        let opaque = vec![f32::INFINITY; 1024];
        let mut f = Vec::new();
        for i in 0..4 {
            raster_segment(&s[i], &s[i + 1], &rect, &opaque, &mut f);
        }
        let total: f32 = f.iter().map(|f| f.alpha).sum();
        assert!((total - 20.0 * 0.3).abs() < 0.31, "{total}");
        // No pixel is hit twice along a straight chain.
        let mut px: Vec<u32> = f.iter().map(|f| f.pixel).collect();
        px.sort_unstable();
        px.dedup();
        assert_eq!(px.len(), f.len());
    }

    #[test]
    fn fragments_behind_the_opaque_depth_are_dropped() {
        let s = [
            sample(2.0, 2.5, 1.0, true, true),
            sample(20.0, 2.5, 1.0, false, false),
        ];
        let rect = Rect {
            x0: 0,
            y0: 0,
            x1: 32,
            y1: 32,
        };
        let mut f = Vec::new();
        raster_segment(&s[0], &s[1], &rect, &vec![0.5; 1024], &mut f);
        assert!(f.is_empty());
        raster_segment(&s[0], &s[1], &rect, &vec![2.0; 1024], &mut f);
        assert!(!f.is_empty());
    }

    #[test]
    fn tile_fragments_come_out_per_pixel_in_depth_order() {
        // Three overlapping horizontal segments at depths 3, 1, 2 (in that order).
        let mut s = Vec::new();
        for depth in [3.0, 1.0, 2.0] {
            let mut a = sample(1.0, 5.5, 2.0, true, true);
            let mut b = sample(30.0, 5.5, 2.0, false, false);
            a.depth = depth;
            b.depth = depth;
            b.last = true;
            s.extend([a, b]);
        }
        let rect = Rect {
            x0: 0,
            y0: 0,
            x1: 32,
            y1: 32,
        };
        let (offs, frags) = tile_fragments(&s, &[0, 2, 4], &rect, &[f32::INFINITY; 1024]);
        let px = 5 * 32 + 10;
        let here = &frags[offs[px] as usize..offs[px + 1] as usize];
        let depths: Vec<f32> = here.iter().map(|f| f.depth).collect();
        assert_eq!(depths, vec![1.0, 2.0, 3.0]);
        assert_eq!(offs[1024] as usize, frags.len());
    }

    #[test]
    fn binning_lists_segments_in_every_tile_they_touch() {
        let tiling = Tiling::new(100, 40);
        let s = [
            sample(10.0, 10.0, 1.0, true, true),
            sample(70.0, 10.0, 1.0, false, false),
        ];
        let bins = bin_segments(&s, &tiling);
        let touched: Vec<usize> = (0..tiling.count()).filter(|&t| !bins[t].is_empty()).collect();
        assert_eq!(touched, vec![0, 1, 2]);
    }
}
