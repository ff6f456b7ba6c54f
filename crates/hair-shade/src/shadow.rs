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
//! the light, with `sigma = k * D(x)` from a tent-splatted density `D`
//! (DESIGN 1.1) of hair vertices each weighted by its share of strand length,
//! so that `D / h^3` is the hair length per unit volume `lambda`. A strand of
//! width `w` and opacity `alpha` seen side-on removes `alpha w` of the light
//! per unit length, so `k = alpha * w / h^3`: on a uniform slab of strands
//! crossing the light, the grid and the deep map both give Beer-Lambert
//! `exp(-lambda alpha w z)`.

use hair_core::{Aabb, Groom, TriangleMesh, Vec3};
use rayon::prelude::*;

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

/// A dense scalar grid of hair density (points per cell, tent-splatted),
/// vertex-centred: value `(i, j, k)` sits at `origin + h * (i, j, k)`.
#[derive(Debug, Clone, PartialEq)]
pub struct DensityVolume {
    /// World position of vertex `(0, 0, 0)`.
    pub origin: Vec3,
    /// Cell size `h` (world units).
    pub cell_size: f32,
    /// Vertices along x, y, z.
    pub dims: [usize; 3],
    /// Values, x fastest, then y, then z.
    pub values: Vec<f32>,
}

impl DensityVolume {
    /// Splats `points` with tent weights (DESIGN 1.1) onto a grid of cell
    /// `cell_size` covering their bounds plus two cells.
    pub fn splat(points: &[Vec3], cell_size: f32) -> Self {
        Self::splat_weighted(points, None, cell_size)
    }

    /// Like [`DensityVolume::splat`], each point carrying `weights[i]` (1 when `None`
    /// or when the weights do not match the points).
    pub fn splat_weighted(points: &[Vec3], weights: Option<&[f32]>, cell_size: f32) -> Self {
        let weights = weights.filter(|w| w.len() == points.len());
        let h = if cell_size.is_finite() && cell_size > 0.0 {
            cell_size
        } else {
            1.0
        };
        let b = Aabb::from_points(points.iter().filter(|p| p.iter().all(|c| c.is_finite())));
        if b.is_empty() {
            return Self {
                origin: Vec3::zeros(),
                cell_size: h,
                dims: [1, 1, 1],
                values: vec![0.0],
            };
        }
        let origin = b.min.add_scalar(-2.0 * h);
        let ext = b.extent();
        let dims = [0, 1, 2].map(|a| (ext[a] / h).ceil() as usize + 5);
        let mut values = vec![0.0f32; dims[0] * dims[1] * dims[2]];
        for (n, p) in points.iter().enumerate() {
            let g = (p - origin) / h;
            let weight = weights.map_or(1.0, |w| w[n]);
            if !g.iter().all(|c| c.is_finite()) || !weight.is_finite() {
                continue;
            }
            let (i, j, k) = (g.x.floor() as usize, g.y.floor() as usize, g.z.floor() as usize);
            let (fx, fy, fz) = (g.x - i as f32, g.y - j as f32, g.z - k as f32);
            for dk in 0..2 {
                let wz = if dk == 0 { 1.0 - fz } else { fz };
                for dj in 0..2 {
                    let wy = if dj == 0 { 1.0 - fy } else { fy };
                    let row = ((k + dk) * dims[1] + j + dj) * dims[0] + i;
                    values[row] += weight * (1.0 - fx) * wy * wz;
                    values[row + 1] += weight * fx * wy * wz;
                }
            }
        }
        Self {
            origin,
            cell_size: h,
            dims,
            values,
        }
    }

    /// Trilinear sample at a world point (0 outside).
    pub fn sample(&self, p_world: Vec3) -> f32 {
        self.sample_inside(p_world).unwrap_or(0.0)
    }

    /// Trilinear sample at a world point, `None` outside the grid.
    pub fn sample_inside(&self, p_world: Vec3) -> Option<f32> {
        let g = (p_world - self.origin) / self.cell_size;
        let [nx, ny, nz] = self.dims;
        if !(g.x >= 0.0 && g.y >= 0.0 && g.z >= 0.0) {
            return None;
        }
        let (i, j, k) = (g.x.floor() as usize, g.y.floor() as usize, g.z.floor() as usize);
        if i + 1 >= nx || j + 1 >= ny || k + 1 >= nz {
            return None;
        }
        let (fx, fy, fz) = (g.x - i as f32, g.y - j as f32, g.z - k as f32);
        let at = |a: usize, b: usize, c: usize| self.values[((k + c) * ny + j + b) * nx + i + a];
        let lerp = |a: f32, b: f32, t: f32| a + t * (b - a);
        let x00 = lerp(at(0, 0, 0), at(1, 0, 0), fx);
        let x10 = lerp(at(0, 1, 0), at(1, 1, 0), fx);
        let x01 = lerp(at(0, 0, 1), at(1, 0, 1), fx);
        let x11 = lerp(at(0, 1, 1), at(1, 1, 1), fx);
        Some(lerp(lerp(x00, x10, fy), lerp(x01, x11, fy), fz))
    }

    /// The world-space box of the grid.
    pub fn bounds(&self) -> Aabb {
        let far = self.origin
            + Vec3::new(
                (self.dims[0] - 1) as f32,
                (self.dims[1] - 1) as f32,
                (self.dims[2] - 1) as f32,
            ) * self.cell_size;
        Aabb {
            min: self.origin,
            max: far,
        }
    }
}

/// Transmittance through a density grid: `exp(-k * integral D ds)` toward the light.
#[derive(Debug, Clone)]
pub struct GridShadow {
    /// The hair density.
    pub volume: DensityVolume,
    /// Extinction per unit density per unit length, `k` (see the module docs).
    pub extinction_per_density: f32,
    /// Distance moved toward the light before integrating (world units).
    pub bias: f32,
}

impl GridShadow {
    /// Splats the vertices of `hair.groom` on a grid of cell `cell_size`, each
    /// weighted by its share of its strand's length (half of each adjacent
    /// segment), so that `D / h^3` is the hair length per unit volume, and sets
    /// `k = opacity * mean width / h^3`.
    pub fn from_hair(hair: &ShadowCaster<'_>, cell_size: f32) -> Self {
        let g = hair.groom;
        let mut weights = vec![0.0f32; g.vertex_count()];
        for s in g.strands() {
            let base = g.strand_range(s.index).start;
            for (k, l) in s.segment_lengths().enumerate() {
                weights[base + k] += 0.5 * l;
                weights[base + k + 1] += 0.5 * l;
            }
        }
        let volume = DensityVolume::splat_weighted(g.positions(), Some(&weights), cell_size);
        let mean_width = hair.root_width * 0.5 * (1.0 + hair.tip_ratio);
        let h = volume.cell_size;
        Self {
            extinction_per_density: hair.opacity.clamp(0.0, 1.0) * mean_width / (h * h * h),
            bias: 0.5 * h,
            volume,
        }
    }

    /// Fraction of the light from direction `to_light` reaching `p_world`.
    pub fn transmittance(&self, p_world: Vec3, to_light: Vec3) -> f32 {
        let l = normalize_or(to_light, Vec3::y());
        let b = self.volume.bounds();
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
        let step = 0.5 * self.volume.cell_size;
        let n = ((t_exit - self.bias) / step).ceil() as usize;
        let mut integral = 0.0f32;
        for s in 0..n {
            let t = self.bias + (s as f32 + 0.5) * step;
            integral += self.volume.sample(p_world + l * t);
        }
        (-self.extinction_per_density * integral * step).exp()
    }

    /// The transmittance toward `to_light` precomputed at every grid vertex
    /// (one march each, in parallel), so that a lookup is one trilinear sample.
    pub fn bake(&self, to_light: Vec3) -> BakedGridShadow {
        let v = &self.volume;
        let [nx, ny, nz] = v.dims;
        let values: Vec<f32> = (0..nz)
            .into_par_iter()
            .flat_map_iter(|k| {
                (0..ny).flat_map(move |j| {
                    (0..nx).map(move |i| {
                        let p = v.origin + Vec3::new(i as f32, j as f32, k as f32) * v.cell_size;
                        self.transmittance(p, to_light)
                    })
                })
            })
            .collect();
        BakedGridShadow {
            transmittance: DensityVolume { values, ..v.clone() },
            grid: self.clone(),
            to_light,
        }
    }
}

/// [`GridShadow`] transmittance toward one light, baked on the grid vertices.
#[derive(Debug, Clone)]
pub struct BakedGridShadow {
    transmittance: DensityVolume,
    grid: GridShadow,
    to_light: Vec3,
}

impl BakedGridShadow {
    /// Fraction of the light reaching `p_world`: trilinear in the baked
    /// values inside the grid, an exact march from points outside it.
    pub fn transmittance(&self, p_world: Vec3) -> f32 {
        self.transmittance
            .sample_inside(p_world)
            .unwrap_or_else(|| self.grid.transmittance(p_world, self.to_light))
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

    #[test]
    fn splat_conserves_the_point_count() {
        let pts: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new(i as f32 * 0.013, (i % 7) as f32 * 0.02, 0.1))
            .collect();
        let v = DensityVolume::splat(&pts, 0.05);
        let sum: f32 = v.values.iter().sum();
        assert!((sum - 100.0).abs() < 1e-3);
    }
}
