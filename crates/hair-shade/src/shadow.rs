//! Shadowing: deep shadow maps (Lokovic and Veach 2000) and transmittance
//! through a density grid.
//!
//! **Deep shadow map.** From a directional light, an orthographic map of
//! `R x R` pixels. Each pixel stores a piecewise-linear *transmittance
//! function* of depth `T(z)`: the hair fragments that cover the pixel, sorted
//! by depth, each multiply the light by `1 - alpha_i` (alpha = strand opacity x
//! pixel coverage), and the head (opaque) drops it to 0. The step function is
//! compressed by Lokovic and Veach's greedy algorithm: the longest segments
//! that stay within `error_tolerance` of every input vertex. A lookup projects
//! the point into the map, evaluates the four neighbouring pixels' functions at
//! the point's depth minus a bias, and filters them bilinearly.
//!
//! **Grid transmittance.** `T = exp(-integral sigma(x) dx)` along the ray to
//! the light, with `sigma = k * D(x)` from hair-grid's tent-splatted density
//! `D` (paper eq. 1) of points spaced along the strands, each standing for a
//! fixed length `l` of hair, so that `D l / h^3` is the hair length per unit
//! volume `lambda`. A strand of
//! width `w` and opacity `alpha` seen side-on removes `alpha w` of the light
//! per unit length, so `k = alpha * w * l / h^3`: on a uniform slab of strands
//! crossing the light, the grid and the deep map both give Beer-Lambert
//! `exp(-lambda alpha w z)`.

use hair_core::{Aabb, Groom, TriangleMesh, Vec3};
use hair_grid::{DenseGrid, Grid, GridGeometry, Vertex, splat_density, strand_samples};
use rayon::prelude::*;

use crate::ShadeError;

use crate::camera::{Projection, normalize_or};
use crate::curves::{StrandStyle, tessellate_groom};
use crate::raster::{
    CENTRE_SAMPLE, Tiling, bin_segments, project_triangles, raster_triangles, tile_fragments,
};

/// Which shadowing the renderer computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShadowMode {
    /// Deep shadow maps from the hair and the head.
    Deep,
    /// Ray-marched transmittance through a hair density grid (hair only).
    Grid,
    /// No shadows.
    None,
}

/// Parameters of a deep shadow map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeepShadowParams {
    /// Map resolution (pixels per side).
    pub resolution: u32,
    /// Largest error of the compressed transmittance at the input vertices.
    pub error_tolerance: f32,
    /// Depth bias of lookups (world units); `None` picks 1.5 map pixels.
    pub bias: Option<f32>,
}

impl Default for DeepShadowParams {
    fn default() -> Self {
        Self {
            resolution: 512,
            error_tolerance: 0.01,
            bias: None,
        }
    }
}

/// One tile's compressed functions: per-pixel offsets, vertices, fragment count.
type TileFunctions = (Vec<u32>, Vec<(f32, f32)>, usize);

/// A deep shadow map for one directional light.
#[derive(Debug, Clone)]
pub struct DeepShadowMap {
    proj: Projection,
    resolution: u32,
    bias: f32,
    /// `resolution^2 + 1` offsets into `nodes`, row-major.
    offsets: Vec<u32>,
    /// `(depth, transmittance)` vertices of each pixel's function.
    nodes: Vec<(f32, f32)>,
    fragments: usize,
}

/// The hair to cast shadows: strands, their width and opacity.
#[derive(Debug, Clone, Copy)]
pub struct ShadowCaster<'a> {
    /// Strands (render hairs).
    pub groom: &'a Groom,
    /// Root width of a strand (world units).
    pub root_width: f32,
    /// Tip width as a fraction of the root width.
    pub tip_ratio: f32,
    /// Opacity of a strand covering a whole pixel.
    pub opacity: f32,
}

impl DeepShadowMap {
    /// Builds the map of the light shining from `to_light` over `bounds`.
    pub fn build(
        to_light: Vec3,
        bounds: &Aabb,
        hair: &ShadowCaster<'_>,
        head: Option<&TriangleMesh>,
        params: &DeepShadowParams,
    ) -> Self {
        let res = params.resolution.max(1);
        let proj = Projection::orthographic(to_light, bounds, res);
        let pixel_world = 1.0 / proj.pixels_per_unit(0.0);
        let bias = params.bias.unwrap_or(1.5 * pixel_world);
        let style = StrandStyle {
            root_half_width: 0.5 * hair.root_width,
            tip_ratio: hair.tip_ratio,
            min_half_width_px: 0.0,
            max_segment_px: 3.0,
            max_subdivisions: 8,
        };
        let opacity = hair.opacity.clamp(0.0, 1.0);
        let samples = tessellate_groom(hair.groom, None, &proj, &style, &|_| ([0.0; 3], opacity));
        let tiling = Tiling::new(res, res);
        let bins = bin_segments(&samples, &tiling);
        let tris = head
            .map(|m| project_triangles(&m.vertices, &m.triangles, &proj))
            .unwrap_or_default();
        let depth_range = 2.0 * (0.5 * bounds.extent().norm()).max(1e-6);
        let dz = depth_range * 1e-5;
        let eps = params.error_tolerance.max(0.0);
        let tiles: Vec<TileFunctions> = (0..tiling.count())
            .into_par_iter()
            .map(|t| {
                let rect = tiling.rect(t);
                let hits = raster_triangles(&tris, &rect, false, &CENTRE_SAMPLE);
                let opaque: Vec<f32> = hits.iter().map(|h| h.depth).collect();
                let (offs, frags) = tile_fragments(&samples, &bins[t], &rect, &opaque);
                let mut counts = Vec::with_capacity(rect.pixel_count() + 1);
                let mut nodes = Vec::new();
                let mut steps = Vec::new();
                counts.push(0u32);
                for p in 0..rect.pixel_count() {
                    steps.clear();
                    let mut tr = 1.0f32;
                    let mut last_z = f32::NEG_INFINITY;
                    for f in &frags[offs[p] as usize..offs[p + 1] as usize] {
                        let z = f.depth.max(last_z + dz);
                        steps.push((z, tr));
                        tr *= 1.0 - f.alpha.min(1.0);
                        steps.push((z + dz, tr));
                        last_z = z + dz;
                    }
                    if opaque[p].is_finite() {
                        let z = opaque[p].max(last_z + dz);
                        steps.push((z, tr));
                        steps.push((z + dz, 0.0));
                    }
                    compress_transmittance(&steps, eps, &mut nodes);
                    counts.push(nodes.len() as u32);
                }
                (counts, nodes, frags.len())
            })
            .collect();
        // Gather the tiles' functions in global row-major pixel order.
        let mut offsets = Vec::with_capacity((res * res) as usize + 1);
        let mut nodes = Vec::new();
        offsets.push(0u32);
        for y in 0..res {
            for x in 0..res {
                let t = ((y / crate::raster::TILE) * tiling.tiles_x + x / crate::raster::TILE) as usize;
                let rect = tiling.rect(t);
                let local = ((y - rect.y0) * rect.width() + (x - rect.x0)) as usize;
                let (counts, tile_nodes, _) = &tiles[t];
                nodes.extend_from_slice(&tile_nodes[counts[local] as usize..counts[local + 1] as usize]);
                offsets.push(nodes.len() as u32);
            }
        }
        Self {
            proj,
            resolution: res,
            bias,
            offsets,
            nodes,
            fragments: tiles.iter().map(|t| t.2).sum(),
        }
    }

    /// Map resolution (pixels per side).
    pub fn resolution(&self) -> u32 {
        self.resolution
    }

    /// Total vertices of all compressed functions.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Hair fragments that went into the map (before compression).
    pub fn fragment_count(&self) -> usize {
        self.fragments
    }

    /// The depth bias of lookups (world units).
    pub fn bias(&self) -> f32 {
        self.bias
    }

    /// Transmittance function of map pixel `(x, y)` at light-space depth `z`.
    pub fn pixel_transmittance(&self, x: u32, y: u32, z: f32) -> f32 {
        if x >= self.resolution || y >= self.resolution {
            return 1.0;
        }
        let p = (y * self.resolution + x) as usize;
        eval_transmittance(
            &self.nodes[self.offsets[p] as usize..self.offsets[p + 1] as usize],
            z,
        )
    }

    /// Light-space `(x_px, y_px, depth)` of a world point.
    pub fn light_space(&self, p_world: Vec3) -> [f32; 3] {
        self.proj
            .project(p_world)
            .unwrap_or([0.0, 0.0, f32::NEG_INFINITY])
    }

    /// Fraction of the light reaching `p_world` (bilinear over map pixels,
    /// depth biased toward the light).
    pub fn transmittance(&self, p_world: Vec3) -> f32 {
        let [x, y, z] = self.light_space(p_world);
        let z = z - self.bias;
        let (fx, fy) = (x - 0.5, y - 0.5);
        let (x0, y0) = (fx.floor(), fy.floor());
        let (tx, ty) = (fx - x0, fy - y0);
        let lookup = |ix: f32, iy: f32| {
            if ix < 0.0 || iy < 0.0 {
                1.0
            } else {
                self.pixel_transmittance(ix as u32, iy as u32, z)
            }
        };
        let a = lookup(x0, y0) * (1.0 - tx) + lookup(x0 + 1.0, y0) * tx;
        let b = lookup(x0, y0 + 1.0) * (1.0 - tx) + lookup(x0 + 1.0, y0 + 1.0) * tx;
        a * (1.0 - ty) + b * ty
    }
}

/// Evaluates a piecewise-linear transmittance (1 before the first vertex,
/// constant after the last).
fn eval_transmittance(nodes: &[(f32, f32)], z: f32) -> f32 {
    match nodes.first() {
        None => return 1.0,
        Some(&(z0, t0)) if z <= z0 => return t0.clamp(0.0, 1.0),
        _ => {}
    }
    let i = nodes.partition_point(|n| n.0 <= z);
    if i >= nodes.len() {
        return nodes[nodes.len() - 1].1.clamp(0.0, 1.0);
    }
    let (za, ta) = nodes[i - 1];
    let (zb, tb) = nodes[i];
    let s = if zb > za { (z - za) / (zb - za) } else { 1.0 };
    (ta + s * (tb - ta)).clamp(0.0, 1.0)
}

/// Lokovic-Veach compression: appends to `out` a piecewise-linear function
/// within `eps` of every vertex of `input` (depths strictly increasing).
fn compress_transmittance(input: &[(f32, f32)], eps: f32, out: &mut Vec<(f32, f32)>) {
    let Some(&first) = input.first() else { return };
    out.push(first);
    let mut origin = first;
    let (mut lo, mut hi) = (f32::NEG_INFINITY, f32::INFINITY);
    let mut accepted = false;
    let mut i = 1;
    while i < input.len() {
        let (z, t) = input[i];
        let dz = z - origin.0;
        if dz <= 0.0 {
            // Not strictly increasing (should not happen): keep the vertex as is.
            out.push((z, t));
            origin = (z, t);
            (lo, hi, accepted) = (f32::NEG_INFINITY, f32::INFINITY, false);
            i += 1;
            continue;
        }
        let nlo = lo.max((t - eps - origin.1) / dz);
        let nhi = hi.min((t + eps - origin.1) / dz);
        if nlo <= nhi {
            (lo, hi, accepted) = (nlo, nhi, true);
            i += 1;
        } else {
            // Close the segment at the previous vertex's depth; restart there.
            let zp = input[i - 1].0;
            let v = (origin.1 + 0.5 * (lo + hi) * (zp - origin.0)).clamp(0.0, 1.0);
            origin = (zp, v);
            out.push(origin);
            (lo, hi, accepted) = (f32::NEG_INFINITY, f32::INFINITY, false);
        }
    }
    if accepted {
        let zp = input[input.len() - 1].0;
        let v = (origin.1 + 0.5 * (lo + hi) * (zp - origin.0)).clamp(0.0, 1.0);
        out.push((zp, v));
    }
}

/// Transmittance through a density grid: `exp(-k * integral D ds)` toward the light.
///
/// The density is hair-grid's (paper eq. 1: [`splat_density`] of
/// [`strand_samples`] on a [`DenseGrid`], sampled trilinearly with
/// [`hair_grid::sample`]); this type adds only the march toward the light.
#[derive(Debug, Clone)]
pub struct GridShadow {
    /// The hair density: tent-splatted points spaced along the strands.
    pub density: DenseGrid,
    /// Extinction per unit density per unit length, `k` (see the module docs).
    pub extinction_per_density: f32,
    /// Distance moved toward the light before integrating (world units).
    pub bias: f32,
    /// The vertex box the density covers (`None` for no hair).
    vertices: Option<(Vertex, Vertex)>,
}

impl GridShadow {
    /// Splats points at most a cell apart along the strands of `hair.groom`
    /// onto a grid of cell `cell_size`. Each point stands for the groom's
    /// length divided by the number of points on segments (the tips are
    /// extra; about the spacing, up to the rounding of each segment's point
    /// count), so that
    /// `D * length_per_point / h^3` is the hair length per unit volume, and
    /// `k = opacity * mean width * length_per_point / h^3`. Fails on
    /// non-finite or absurdly distant hair.
    pub fn from_hair(hair: &ShadowCaster<'_>, cell_size: f32) -> Result<Self, ShadeError> {
        let h = if cell_size.is_finite() && cell_size > 0.0 {
            cell_size
        } else {
            1.0
        };
        let g = hair.groom;
        let bounds = g.bounds();
        let origin = if bounds.is_empty() {
            Vec3::zeros()
        } else {
            bounds.min
        };
        let geometry = GridGeometry::new(origin, h)?;
        let points = strand_samples(g, h);
        let vertices = geometry.vertex_bounds(&points, 2)?;
        let mut density = DenseGrid::covering(geometry, &points, 2)?;
        splat_density(&mut density, &points)?;
        let length: f64 = g
            .strands()
            .map(|s| s.segment_lengths().map(f64::from).sum::<f64>())
            .sum();
        // `strand_samples` puts `ceil(l / spacing)` points on each segment and
        // adds each strand's last vertex: the segment points carry the length.
        let segment_points = points
            .len()
            .saturating_sub(g.strands().filter(|s| !s.is_empty()).count());
        let length_per_point = if segment_points == 0 {
            0.0
        } else {
            (length / segment_points as f64) as f32
        };
        let mean_width = hair.root_width * 0.5 * (1.0 + hair.tip_ratio);
        Ok(Self {
            extinction_per_density: hair.opacity.clamp(0.0, 1.0) * mean_width * length_per_point
                / (h * h * h),
            bias: 0.5 * h,
            density,
            vertices,
        })
    }

    /// The world box of the density grid's vertices (`None` for no hair).
    pub fn bounds(&self) -> Option<Aabb> {
        let geometry = self.density.geometry();
        self.vertices.map(|(lo, hi)| Aabb {
            min: geometry.vertex_to_world(lo),
            max: geometry.vertex_to_world(hi),
        })
    }

    /// Fraction of the light from direction `to_light` reaching `p_world`.
    pub fn transmittance(&self, p_world: Vec3, to_light: Vec3) -> f32 {
        let Some(b) = self.bounds() else { return 1.0 };
        let l = normalize_or(to_light, Vec3::y());
        // Distance to leave the box along l.
        let mut t_exit = f32::INFINITY;
        for a in 0..3 {
            if l[a] > 1e-12 {
                t_exit = t_exit.min((b.max[a] - p_world[a]) / l[a]);
            } else if l[a] < -1e-12 {
                t_exit = t_exit.min((b.min[a] - p_world[a]) / l[a]);
            }
        }
        if !t_exit.is_finite() || t_exit <= self.bias {
            return 1.0;
        }
        let step = 0.5 * self.density.geometry().cell_size();
        let n = ((t_exit - self.bias) / step).ceil() as usize;
        let mut integral = 0.0f32;
        for s in 0..n {
            let t = self.bias + (s as f32 + 0.5) * step;
            integral += hair_grid::sample(&self.density, &(p_world + l * t)).unwrap_or(0.0);
        }
        (-self.extinction_per_density * integral * step).exp()
    }

    /// The transmittance toward `to_light` precomputed at every grid vertex
    /// (one march each, in parallel), so that a lookup is one trilinear sample.
    pub fn bake(&self, to_light: Vec3) -> Result<BakedGridShadow, ShadeError> {
        let geometry = *self.density.geometry();
        let transmittance = match self.vertices {
            None => None,
            Some((lo, hi)) => {
                let [nx, ny, nz] = [0, 1, 2].map(|a| (hi[a] - lo[a] + 1).max(0) as usize);
                let values: Vec<f32> = (0..nz * ny * nx)
                    .into_par_iter()
                    .map(|i| {
                        let v = [
                            lo[0] + (i % nx) as i32,
                            lo[1] + ((i / nx) % ny) as i32,
                            lo[2] + (i / (nx * ny)) as i32,
                        ];
                        self.transmittance(geometry.vertex_to_world(v), to_light)
                    })
                    .collect();
                let mut grid = DenseGrid::with_background(geometry, lo, hi, 1.0)?;
                for (i, t) in values.into_iter().enumerate() {
                    let v = [
                        lo[0] + (i % nx) as i32,
                        lo[1] + ((i / nx) % ny) as i32,
                        lo[2] + (i / (nx * ny)) as i32,
                    ];
                    grid.set(v, t)?;
                }
                Some((grid, lo, hi))
            }
        };
        Ok(BakedGridShadow {
            transmittance,
            grid: self.clone(),
            to_light,
        })
    }
}

/// [`GridShadow`] transmittance toward one light, baked on the grid vertices.
#[derive(Debug, Clone)]
pub struct BakedGridShadow {
    /// The baked values and their vertex box.
    transmittance: Option<(DenseGrid, Vertex, Vertex)>,
    grid: GridShadow,
    to_light: Vec3,
}

impl BakedGridShadow {
    /// Fraction of the light reaching `p_world`: trilinear in the baked
    /// values inside the grid, an exact march from points outside it.
    pub fn transmittance(&self, p_world: Vec3) -> f32 {
        if let Some((grid, lo, hi)) = &self.transmittance
            && let Some(c) = grid.geometry().locate(&p_world)
            && (0..3).all(|a| c.lower[a] >= lo[a] && c.lower[a] < hi[a])
        {
            return hair_grid::sample(grid, &p_world).unwrap_or(1.0);
        }
        self.grid.transmittance(p_world, self.to_light)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compression_stays_within_tolerance_and_shrinks_a_smooth_ramp() {
        let input: Vec<(f32, f32)> = (0..200)
            .map(|i| (i as f32 * 0.01, (-(i as f32) * 0.01).exp()))
            .collect();
        let mut out = Vec::new();
        compress_transmittance(&input, 0.01, &mut out);
        assert!(out.len() < 20, "{}", out.len());
        for &(z, t) in &input {
            assert!((eval_transmittance(&out, z) - t).abs() <= 0.0101, "z {z}");
        }
    }

    #[test]
    fn empty_function_is_fully_lit_and_head_is_opaque() {
        assert_eq!(eval_transmittance(&[], 3.0), 1.0);
        let mut out = Vec::new();
        compress_transmittance(&[(1.0, 1.0), (1.001, 0.0)], 0.01, &mut out);
        assert_eq!(eval_transmittance(&out, 0.5), 1.0);
        assert_eq!(eval_transmittance(&out, 2.0), 0.0);
    }
}
