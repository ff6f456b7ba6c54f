//! The high-level renderer: head mesh and hair curves, shadows, shading,
//! compositing, with per-phase timings.

use std::time::Instant;

use hair_core::{Aabb, Groom, TriangleMesh, Vec3};
use hair_levelset::SdfGrid;
use rayon::prelude::*;

use crate::camera::{Camera, DirectionalLight, Projection, normalize_or};
use crate::curves::{CurvePoint, StrandStyle, tessellate_groom};
use crate::raster::{
    ROTATED_GRID_4, Sample, SurfaceHit, Tiling, bin_segments, project_triangles, raster_triangles,
    tile_fragments,
};
use crate::shading::{HairMaterial, ShadingModel, shade_hair, volumetric_phong};
use crate::shadow::{BakedGridShadow, DeepShadowMap, DeepShadowParams, GridShadow, ShadowCaster, ShadowMode};
use crate::{Image, ShadeError};

/// What to draw.
#[derive(Debug, Clone, Copy)]
pub struct RenderInput<'a> {
    /// The strands to draw (render hairs, or keyhairs).
    pub hair: &'a Groom,
    /// Volumetric normals, one per vertex of `hair` (for [`ShadingModel::Volumetric`]
    /// and [`ShadingModel::Blend`]).
    pub normals: Option<&'a [Vec3]>,
    /// An opaque head or body.
    pub head: Option<&'a TriangleMesh>,
    /// A prebuilt grid shadow for [`ShadowMode::Grid`]; built from `hair` when absent.
    pub grid_shadow: Option<&'a GridShadow>,
}

impl<'a> RenderInput<'a> {
    /// Hair alone, no normals, no head.
    pub fn hair(hair: &'a Groom) -> Self {
        Self {
            hair,
            normals: None,
            head: None,
            grid_shadow: None,
        }
    }
}

/// How to draw it.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The camera; `None` frames the hair and head from `view_from`.
    pub camera: Option<Camera>,
    /// Direction from the scene toward the default camera.
    pub view_from: Vec3,
    /// Lights (at least one for anything but ambient light).
    pub lights: Vec<DirectionalLight>,
    /// Hair illumination model.
    pub shading: ShadingModel,
    /// Hair reflectance and opacity.
    pub material: HairMaterial,
    /// Head albedo (linear RGB).
    pub head_color: Vec3,
    /// Shadowing.
    pub shadows: ShadowMode,
    /// Deep shadow map parameters.
    pub deep_shadows: DeepShadowParams,
    /// Cell size of the grid built for [`ShadowMode::Grid`]; `None` is 1/64 of
    /// the hair's largest extent.
    pub grid_cell: Option<f32>,
    /// Root width of a strand in world units; `None` makes it one pixel at the
    /// centre of the scene.
    pub hair_width: Option<f32>,
    /// Tip width as a fraction of the root width.
    pub tip_ratio: f32,
    /// Longest tessellated curve segment, pixels.
    pub max_segment_px: f32,
    /// Background colour (linear RGB).
    pub background: Vec3,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            camera: None,
            view_from: Vec3::new(0.35, 0.1, 1.0),
            lights: vec![DirectionalLight::key()],
            shading: ShadingModel::KajiyaKay,
            material: HairMaterial::default(),
            head_color: Vec3::new(0.72, 0.52, 0.42),
            shadows: ShadowMode::Deep,
            deep_shadows: DeepShadowParams::default(),
            grid_cell: None,
            hair_width: None,
            tip_ratio: 0.25,
            max_segment_px: 4.0,
            background: Vec3::new(0.06, 0.065, 0.08),
        }
    }
}

/// Counts and per-phase wall-clock times of one render.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RenderStats {
    /// Building the shadow maps or grid (seconds).
    pub shadow_s: f64,
    /// Rasterising the head and the hair fragments, sorting and compositing (seconds).
    pub raster_s: f64,
    /// Tessellating and shading hair samples and shading head pixels (seconds).
    pub shading_s: f64,
    /// The whole call (seconds).
    pub total_s: f64,
    /// Strands drawn.
    pub curves: usize,
    /// Tessellated curve samples (each shaded once).
    pub samples: usize,
    /// Hair fragments composited.
    pub fragments: usize,
    /// Vertices of all deep shadow functions.
    pub shadow_nodes: usize,
    /// Hair fragments that went into the deep shadow maps.
    pub shadow_fragments: usize,
}

/// An image and how it was made.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The picture (linear RGB).
    pub image: Image,
    /// Timings and counts.
    pub stats: RenderStats,
    /// The camera used (the framing one when none was given).
    pub camera: Camera,
}

enum Shadows {
    None,
    Deep(Vec<DeepShadowMap>),
    Grid(Vec<BakedGridShadow>),
}

impl Shadows {
    #[inline]
    fn transmittance(&self, light: usize, p: Vec3) -> f32 {
        match self {
            Shadows::None => 1.0,
            Shadows::Deep(maps) => maps[light].transmittance(p),
            Shadows::Grid(g) => g[light].transmittance(p),
        }
    }
}

fn check_options(o: &RenderOptions) -> Result<(), ShadeError> {
    let bad = |option: &'static str, reason: String| Err(ShadeError::BadOption { option, reason });
    if o.width == 0 || o.height == 0 || o.width > 16384 || o.height > 16384 {
        return bad(
            "size",
            format!("{}x{} is not within 1..=16384 per side", o.width, o.height),
        );
    }
    if !(o.max_segment_px.is_finite() && o.max_segment_px > 0.0) {
        return bad("max_segment_px", format!("{} is not positive", o.max_segment_px));
    }
    if let Some(w) = o.hair_width
        && !(w.is_finite() && w > 0.0)
    {
        return bad("hair_width", format!("{w} is not positive"));
    }
    if !(o.tip_ratio.is_finite() && (0.0..=1.0).contains(&o.tip_ratio)) {
        return bad("tip_ratio", format!("{} is not in [0, 1]", o.tip_ratio));
    }
    if !(o.material.opacity > 0.0 && o.material.opacity <= 1.0) {
        return bad(
            "material.opacity",
            format!("{} is not in (0, 1]", o.material.opacity),
        );
    }
    if o.deep_shadows.resolution == 0 || o.deep_shadows.resolution > 8192 {
        return bad(
            "deep_shadows.resolution",
            format!("{} is not in 1..=8192", o.deep_shadows.resolution),
        );
    }
    Ok(())
}

/// Renders hair (and a head) with shadows; see the crate docs for the method.
pub fn render(input: &RenderInput<'_>, options: &RenderOptions) -> Result<Rendered, ShadeError> {
    render_impl(input, options, None)
}

/// Renders the hair shell, the zero level set of `sdf`, as an opaque surface
/// shaded Phong-like with its normal `grad S` in the hair's colour, over the
/// head, shadowed by the hair of `input` (paper figure 3a). Rays are
/// sphere-traced through the field and the crossing refined by bisection.
pub fn render_shell(
    sdf: &SdfGrid,
    input: &RenderInput<'_>,
    options: &RenderOptions,
) -> Result<Rendered, ShadeError> {
    render_impl(input, options, Some(sdf))
}

/// The phases of a render: shadows from the lights' side, the head's
/// z-buffer, shading (head pixels, then hair samples or the shell), then the
/// hair fragments sorted per pixel and composited over the head.
fn render_impl(
    input: &RenderInput<'_>,
    options: &RenderOptions,
    shell: Option<&SdfGrid>,
) -> Result<Rendered, ShadeError> {
    let t_start = Instant::now();
    check_input(input, options)?;
    let frame = Frame::new(input, options);
    let mut stats = RenderStats::default();

    let t0 = Instant::now();
    let shadows = build_shadows(&frame, input.grid_shadow, &mut stats)?;
    stats.shadow_s = t0.elapsed().as_secs_f64();

    let t1 = Instant::now();
    let tiling = Tiling::new(options.width, options.height);
    let head = HeadBuffer::raster(&frame, &tiling);
    let mut raster_s = t1.elapsed().as_secs_f64();

    let t2 = Instant::now();
    let head_rgb = shade_head_pixels(&frame, &shadows, &head.gbuffer);
    let samples = if shell.is_some() {
        Vec::new()
    } else {
        shade_hair_samples(&frame, &shadows)
    };
    let shell_rgb = shell.map(|sdf| shade_shell(&frame, &shadows, sdf, &tiling, &head.opaque));
    stats.shading_s = t2.elapsed().as_secs_f64();

    let t3 = Instant::now();
    let behind = Behind {
        head: &head_rgb,
        shell: shell_rgb.as_deref(),
    };
    let tiles = composite(&samples, &tiling, &head.opaque, &behind);
    let image = assemble_image(options, &tiling, &tiles);
    raster_s += t3.elapsed().as_secs_f64();
    stats.raster_s = raster_s;
    stats.curves = input.hair.strand_count();
    stats.samples = samples.len();
    stats.fragments = tiles.iter().map(|t| t.fragments).sum();
    stats.total_s = t_start.elapsed().as_secs_f64();
    Ok(Rendered {
        image,
        stats,
        camera: frame.camera,
    })
}

/// Rejects bad options, a normals array of the wrong length, a non-finite
/// hair position and a head mesh with a bad triangle.
fn check_input(input: &RenderInput<'_>, options: &RenderOptions) -> Result<(), ShadeError> {
    check_options(options)?;
    let hair = input.hair;
    if let Some(n) = input.normals
        && n.len() != hair.vertex_count()
    {
        return Err(ShadeError::LengthMismatch {
            array: "normals",
            got: n.len(),
            expected: hair.vertex_count(),
        });
    }
    if let Some(i) = hair
        .positions()
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        let strand = hair.strand_offsets().partition_point(|&o| o as usize <= i) - 1;
        return Err(ShadeError::NonFinite {
            strand,
            vertex: i - hair.strand_offsets()[strand] as usize,
            what: "position",
        });
    }
    if let Some(m) = input.head
        && let Some(triangle) = m.first_bad_triangle()
    {
        return Err(ShadeError::BadMesh {
            triangle,
            vertices: m.vertices.len(),
        });
    }
    Ok(())
}

/// What every phase of one render reads: the input, the framing, the
/// projection, the strand width and the lights.
struct Frame<'a> {
    hair: &'a Groom,
    normals: Option<&'a [Vec3]>,
    /// The head, if it has triangles.
    head: Option<&'a TriangleMesh>,
    options: &'a RenderOptions,
    /// Hair and head bounds (a unit box around the origin when empty).
    bounds: Aabb,
    camera: Camera,
    proj: Projection,
    /// Root width of a strand in world units.
    hair_width: f32,
    /// The lights, directions normalised.
    lights: Vec<DirectionalLight>,
}

impl<'a> Frame<'a> {
    fn new(input: &RenderInput<'a>, options: &'a RenderOptions) -> Self {
        let (w, h) = (options.width, options.height);
        let hair = input.hair;
        let head = input.head.filter(|m| !m.triangles.is_empty());
        let mut bounds = hair.bounds();
        if let Some(m) = head {
            bounds = bounds.union(&m.bounds());
        }
        if bounds.is_empty() {
            bounds = Aabb::from_points(&[Vec3::zeros()]).padded(1.0);
        }
        let camera = options
            .camera
            .unwrap_or_else(|| Camera::framing(&bounds, options.view_from, w, h));
        let near = 1e-4 * bounds.extent().norm().max(1e-6);
        let proj = Projection::perspective(&camera, w, h, near);
        let center_depth = (bounds.center() - proj.eye()).dot(&proj.forward()).max(near);
        let hair_width = options
            .hair_width
            .unwrap_or(1.0 / proj.pixels_per_unit(center_depth));
        let lights: Vec<DirectionalLight> = options
            .lights
            .iter()
            .map(|l| DirectionalLight::new(l.direction, l.color))
            .collect();
        Self {
            hair,
            normals: input.normals,
            head,
            options,
            bounds,
            camera,
            proj,
            hair_width,
            lights,
        }
    }

    /// The hair's ambient term, `color * ambient`.
    fn ambient(&self) -> Vec3 {
        self.options.material.color * self.options.material.ambient
    }
}

/// Deep shadow maps, or a grid shadow baked per light (the given one or one
/// built from the hair), as [`RenderOptions::shadows`] asks; counts the deep
/// maps' nodes and fragments into `stats`.
fn build_shadows(
    frame: &Frame<'_>,
    grid_shadow: Option<&GridShadow>,
    stats: &mut RenderStats,
) -> Result<Shadows, ShadeError> {
    let options = frame.options;
    let caster = ShadowCaster {
        groom: frame.hair,
        root_width: frame.hair_width,
        tip_ratio: options.tip_ratio,
        opacity: options.material.opacity,
    };
    Ok(match options.shadows {
        ShadowMode::None => Shadows::None,
        ShadowMode::Deep => {
            let maps: Vec<DeepShadowMap> = frame
                .lights
                .iter()
                .map(|l| {
                    DeepShadowMap::build(
                        l.direction,
                        &frame.bounds,
                        &caster,
                        frame.head,
                        &options.deep_shadows,
                    )
                })
                .collect();
            stats.shadow_nodes = maps.iter().map(DeepShadowMap::node_count).sum();
            stats.shadow_fragments = maps.iter().map(DeepShadowMap::fragment_count).sum();
            Shadows::Deep(maps)
        }
        ShadowMode::Grid => {
            let built;
            let grid = match grid_shadow {
                Some(g) => g,
                None => {
                    let cell = options
                        .grid_cell
                        .unwrap_or(frame.hair.bounds().extent().max() / 64.0)
                        .max(1e-6);
                    built = GridShadow::from_hair(&caster, cell)?;
                    &built
                }
            };
            Shadows::Grid(
                frame
                    .lights
                    .iter()
                    .map(|l| grid.bake(l.direction))
                    .collect::<Result<_, _>>()?,
            )
        }
    })
}

/// Samples per pixel of the head: four antialias its edges.
const SS: usize = ROTATED_GRID_4.len();

/// The head rasterised per tile.
struct HeadBuffer {
    /// [`SS`] surface hits per pixel of each tile.
    gbuffer: Vec<Vec<SurfaceHit>>,
    /// The farthest of each pixel's hits: hair is hidden only behind all
    /// four.
    opaque: Vec<Vec<f32>>,
}

impl HeadBuffer {
    fn raster(frame: &Frame<'_>, tiling: &Tiling) -> Self {
        let tris = frame
            .head
            .map(|m| project_triangles(&m.vertices, &m.triangles, &frame.proj))
            .unwrap_or_default();
        let gbuffer: Vec<Vec<SurfaceHit>> = (0..tiling.count())
            .into_par_iter()
            .map(|t| raster_triangles(&tris, &tiling.rect(t), true, &ROTATED_GRID_4))
            .collect();
        let opaque: Vec<Vec<f32>> = gbuffer
            .par_iter()
            .map(|hits| {
                hits.chunks(SS)
                    .map(|s| s.iter().map(|h| h.depth).fold(f32::NEG_INFINITY, f32::max))
                    .collect()
            })
            .collect();
        Self { gbuffer, opaque }
    }
}

/// The colour of every head pixel of every tile (the background where no
/// sample hits the head): shaded once at the mean sample position inside
/// one triangle, else the mean of the samples' colours.
fn shade_head_pixels(
    frame: &Frame<'_>,
    shadows: &Shadows,
    gbuffer: &[Vec<SurfaceHit>],
) -> Vec<Vec<[f32; 3]>> {
    let head = frame.head.map(|m| {
        let normals = match &m.normals {
            Some(n) if n.len() == m.vertices.len() => n.clone(),
            _ => m.vertex_normals(),
        };
        (m, normals)
    });
    let background: [f32; 3] = frame.options.background.into();
    let shade_hit = |hit: &SurfaceHit| -> [f32; 3] {
        match &head {
            Some((m, normals)) if hit.triangle != u32::MAX => head_hit_color(frame, shadows, m, normals, hit),
            _ => background,
        }
    };
    gbuffer
        .par_iter()
        .map(|hits| {
            hits.chunks(SS)
                .map(|s| {
                    if s.iter().all(|h| h.triangle == s[0].triangle) {
                        let mean = SurfaceHit {
                            b1: s.iter().map(|h| h.b1).sum::<f32>() / SS as f32,
                            b2: s.iter().map(|h| h.b2).sum::<f32>() / SS as f32,
                            ..s[0]
                        };
                        return shade_hit(&mean);
                    }
                    let mut c = [0.0f32; 3];
                    for h in s {
                        let v = shade_hit(h);
                        for k in 0..3 {
                            c[k] += v[k] / SS as f32;
                        }
                    }
                    c
                })
                .collect()
        })
        .collect()
}

/// The head's colour at a surface hit, its normal interpolated from the
/// vertex normals and turned toward the eye.
fn head_hit_color(
    frame: &Frame<'_>,
    shadows: &Shadows,
    m: &TriangleMesh,
    normals: &[Vec3],
    hit: &SurfaceHit,
) -> [f32; 3] {
    let t = m.triangles[hit.triangle as usize].map(|i| i as usize);
    let b0 = 1.0 - hit.b1 - hit.b2;
    let p = m.vertices[t[0]] * b0 + m.vertices[t[1]] * hit.b1 + m.vertices[t[2]] * hit.b2;
    let n = normals[t[0]] * b0 + normals[t[1]] * hit.b1 + normals[t[2]] * hit.b2;
    let ray = normalize_or(p - frame.camera.eye, frame.proj.forward());
    let mut n = normalize_or(n, -ray);
    if n.dot(&ray) > 0.0 {
        n = -n;
    }
    shade_head(
        &frame.lights,
        shadows,
        frame.options.head_color,
        p,
        n,
        ray,
        frame.hair_width,
    )
    .into()
}

/// The hair tessellated into ribbon samples, each shaded once with the
/// options' model (Kajiya-Kay, volumetric normals, or a blend) under every
/// light, shadowed.
fn shade_hair_samples(frame: &Frame<'_>, shadows: &Shadows) -> Vec<Sample> {
    let options = frame.options;
    let material = options.material;
    let style = StrandStyle {
        root_half_width: 0.5 * frame.hair_width,
        tip_ratio: options.tip_ratio,
        min_half_width_px: 0.35,
        max_segment_px: options.max_segment_px,
        max_subdivisions: 16,
    };
    let ambient = frame.ambient();
    let eye = frame.camera.eye;
    let shade = |c: &CurvePoint| {
        let ray = normalize_or(c.position - eye, frame.proj.forward());
        let mut rgb = ambient;
        for (li, l) in frame.lights.iter().enumerate() {
            let tr = shadows.transmittance(li, c.position);
            rgb += shade_hair(
                options.shading,
                &material,
                c.tangent,
                c.normal,
                l.direction,
                ray,
                l.color,
                tr,
            );
        }
        (rgb.into(), material.opacity)
    };
    tessellate_groom(frame.hair, frame.normals, &frame.proj, &style, &shade)
}

/// The shell's colour at every pixel of every tile whose ray enters the
/// shell in front of the head (`None` elsewhere): Phong-like about `grad S`
/// (paper eq. 2) in the hair's colour, shadowed.
fn shade_shell(
    frame: &Frame<'_>,
    shadows: &Shadows,
    sdf: &SdfGrid,
    tiling: &Tiling,
    opaque: &[Vec<f32>],
) -> Vec<Vec<Option<[f32; 3]>>> {
    let proj = &frame.proj;
    let eye = frame.camera.eye;
    (0..tiling.count())
        .into_par_iter()
        .map(|t| {
            let rect = tiling.rect(t);
            let mut out = Vec::with_capacity(rect.pixel_count());
            for y in rect.y0..rect.y1 {
                for x in rect.x0..rect.x1 {
                    let local = ((y - rect.y0) * rect.width() + (x - rect.x0)) as usize;
                    let dir = proj.ray_direction(x as f32 + 0.5, y as f32 + 0.5);
                    let max_t = opaque[t][local] / dir.dot(&proj.forward()).max(1e-6);
                    out.push(
                        trace_shell(sdf, eye, dir, max_t).map(|p| shell_color(frame, shadows, sdf, p, dir)),
                    );
                }
            }
            out
        })
        .collect()
}

/// The shell's colour at `p`, seen along `dir`.
fn shell_color(frame: &Frame<'_>, shadows: &Shadows, sdf: &SdfGrid, p: Vec3, dir: Vec3) -> [f32; 3] {
    let material = &frame.options.material;
    let n = sdf.sample_normal(&p).unwrap_or(-dir);
    let mut rgb = frame.ambient();
    for (li, l) in frame.lights.iter().enumerate() {
        let tr = shadows.transmittance(li, p);
        let k = volumetric_phong(n, l.direction, dir, material.kd, material.ks, material.shininess);
        rgb +=
            (material.color * k.diffuse + material.specular_color * k.specular).component_mul(&l.color) * tr;
    }
    rgb.into()
}

/// What lies behind the hair at each pixel of each tile: the shell where a
/// ray hit it, else the head (or background).
struct Behind<'a> {
    head: &'a [Vec<[f32; 3]>],
    shell: Option<&'a [Vec<Option<[f32; 3]>>]>,
}

/// One tile's composited pixels.
struct TilePixels {
    pixels: Vec<[f32; 3]>,
    /// Hair fragments composited.
    fragments: usize,
}

/// The hair fragments of each tile, sorted per pixel by depth and
/// composited front to back over what lies behind (stopping once the
/// transmittance falls under 1e-4).
fn composite(
    samples: &[Sample],
    tiling: &Tiling,
    opaque: &[Vec<f32>],
    behind: &Behind<'_>,
) -> Vec<TilePixels> {
    let bins = bin_segments(samples, tiling);
    (0..tiling.count())
        .into_par_iter()
        .map(|t| {
            let rect = tiling.rect(t);
            let (offs, frags) = tile_fragments(samples, &bins[t], &rect, &opaque[t]);
            let pixels = (0..rect.pixel_count())
                .map(|p| {
                    let mut c = [0.0f32; 3];
                    let mut tr = 1.0f32;
                    for f in &frags[offs[p] as usize..offs[p + 1] as usize] {
                        let a = f.alpha.min(1.0);
                        for (ck, fk) in c.iter_mut().zip(f.rgb) {
                            *ck += tr * a * fk;
                        }
                        tr *= 1.0 - a;
                        if tr < 1e-4 {
                            break;
                        }
                    }
                    let back = match behind.shell.and_then(|s| s[t][p]) {
                        Some(rgb) => rgb,
                        None => behind.head[t][p],
                    };
                    [c[0] + tr * back[0], c[1] + tr * back[1], c[2] + tr * back[2]]
                })
                .collect();
            TilePixels {
                pixels,
                fragments: frags.len(),
            }
        })
        .collect()
}

/// The tiles' pixels copied into one image.
fn assemble_image(options: &RenderOptions, tiling: &Tiling, tiles: &[TilePixels]) -> Image {
    let w = options.width;
    let mut image = Image::filled(w, options.height, options.background.into());
    for (t, tile) in tiles.iter().enumerate() {
        let px = &tile.pixels;
        let rect = tiling.rect(t);
        for y in rect.y0..rect.y1 {
            let row = ((y - rect.y0) * rect.width()) as usize;
            let dst = (y * w + rect.x0) as usize;
            image.pixels[dst..dst + rect.width() as usize]
                .copy_from_slice(&px[row..row + rect.width() as usize]);
        }
    }
    image
}

/// Lambert plus Blinn-Phong for the head, shadowed by the hair.
fn shade_head(
    lights: &[DirectionalLight],
    shadows: &Shadows,
    albedo: Vec3,
    p: Vec3,
    n: Vec3,
    ray: Vec3,
    offset: f32,
) -> Vec3 {
    let mut rgb = albedo * 0.15;
    for (li, l) in lights.iter().enumerate() {
        let n_dot_l = n.dot(&l.direction);
        if n_dot_l <= 0.0 {
            continue;
        }
        let tr = shadows.transmittance(li, p + n * offset);
        let half = normalize_or(l.direction - ray, n);
        let spec = 0.15 * n.dot(&half).max(0.0).powf(30.0);
        rgb += (albedo * (0.85 * n_dot_l) + Vec3::repeat(spec)).component_mul(&l.color) * tr;
    }
    rgb
}

/// The first point where the ray `eye + t dir`, `t < max_t`, enters the
/// shell (`S <= 0`), by sphere tracing then bisection.
fn trace_shell(sdf: &SdfGrid, eye: Vec3, dir: Vec3, max_t: f32) -> Option<Vec3> {
    let h = sdf.cell_size();
    let (lo, hi) = sdf.stored_bounds()?;
    let g = sdf.geometry();
    let origin = g.origin();
    let bmin = origin + Vec3::new(lo[0] as f32, lo[1] as f32, lo[2] as f32) * h;
    let bmax = origin + Vec3::new(hi[0] as f32, hi[1] as f32, hi[2] as f32) * h;
    let (mut t0, mut t1) = (0.0f32, max_t);
    for a in 0..3 {
        if dir[a].abs() < 1e-12 {
            if eye[a] < bmin[a] || eye[a] > bmax[a] {
                return None;
            }
            continue;
        }
        let (ta, tb) = ((bmin[a] - eye[a]) / dir[a], (bmax[a] - eye[a]) / dir[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    if t0.partial_cmp(&t1) != Some(std::cmp::Ordering::Less) {
        return None;
    }
    let min_step = 0.25 * h;
    let mut t = t0;
    let mut prev = (t, sdf.sample(&(eye + dir * t))?);
    if prev.1 <= 0.0 {
        return Some(eye + dir * t);
    }
    while t < t1 {
        t += prev.1.max(min_step);
        let s = sdf.sample(&(eye + dir * t.min(t1)))?;
        if s <= 0.0 {
            let (mut a, mut b) = (prev.0, t.min(t1));
            for _ in 0..10 {
                let m = 0.5 * (a + b);
                if sdf.sample(&(eye + dir * m)).is_some_and(|v| v <= 0.0) {
                    b = m;
                } else {
                    a = m;
                }
            }
            return Some(eye + dir * b);
        }
        prev = (t, s);
    }
    None
}
