//! # hair-shade: shading and rendering of hair
//!
//! The illumination half of Petrovic, Henne and Anderson, "Volumetric
//! Methods for Simulation and Rendering of Hair" (paper section 4): hair
//! drawn as B-spline curves, lit by Kajiya and Kay's model with deep-shadow
//! self-shadowing, and the paper's addition, a volumetric normal from the
//! hair shell (paper section 4.1) that approximates light scattered by
//! neighbouring hairs. With `T` the hair tangent, `L` the direction to the
//! light, `E` the viewing ray, `V = -E` and `R = 2 (N.L) N - L`:
//!
//! ```text
//! Kajiya-Kay:   Kd sin(T,L) + Ks max(0, cos(T,L) cos(T,E) + sin(T,L) sin(T,E))^p
//! volumetric:   Kd max(0, N.L) + Ks max(0, R.V)^p,   N = grad S  (paper eq. 2)
//! blend:        (1 - b) Kajiya-Kay + b volumetric
//! radiance:     ka albedo + sum_lights T(x) light (diffuse albedo + specular specular_colour)
//! deep shadow:  T(z) = prod_{fragments i in front of z} (1 - alpha_i)
//! grid shadow:  T = exp(-integral k D dx),   k = alpha w l / h^3
//! transport:    N' = F' c,   c = F^-1 N   (F the rest frame, F' the posed one)
//! render hairs: x_j = p + sum_k w_k (P_k(s_j) - r_k),   w_k ~ 1 / (|p - r_k|^2 + e^2)
//! ```
//!
//! where `S` is the signed distance to the hair shell `D = D_iso` of the
//! density `D` (paper eq. 1).
//!
//! - **Shading** ([`shading`]): Kajiya-Kay from the tangent, the paper's
//!   *volumetric normal* model, Phong-like about the level-set normal, and a
//!   linear blend of the two ([`ShadingModel`]).
//! - **Shadows** ([`shadow`]): deep shadow maps (Lokovic and Veach 2000), a
//!   compressed piecewise-linear transmittance of depth per light pixel built
//!   from the hair fragments (each multiplies by `1 - alpha`) and the opaque
//!   head; or Beer-Lambert transmittance `exp(-integral k D)` through a density
//!   grid ([`ShadowMode`]).
//! - **Renderer** ([`render()`]): a tile rasteriser (rayon, deterministic for
//!   any thread count) for a z-buffered head mesh and hair drawn as tapering
//!   ribbons along each strand's uniform cubic B-spline (hair-core
//!   [`hair_core::BSplineCurve`]), with coverage antialiasing and per-pixel
//!   depth-sorted compositing of every fragment over the head.
//!   [`render_shell`] draws the hair shell itself as a surface (paper fig. 3a).
//!   [`Image::write_png`] writes 8-bit sRGB. Per-phase timings come back in
//!   [`RenderStats`]; hair-bench's `render::time_render` times the whole pipeline.
//! - **Volumetric normals** ([`volumetric`]): density splat (hair-grid) ->
//!   signed distance to the iso surface (hair-levelset) -> `N = grad S` at
//!   each keyhair vertex ([`shell_normals`]).
//! - **Transport** ([`transport`]): rest normals stored in the vertices'
//!   parallel-transport frames (hair-core [`hair_core::GroomFrames`]) and
//!   re-posed on a deformed groom ([`TransportedNormals`]); the rest path is
//!   bit-exact.
//! - **Render hairs** ([`interpolate`]): `K` per keyhair, roots jittered over
//!   the local root spacing, shapes and normals blended from the three
//!   nearest keyhairs ([`interpolate_render_hairs`]).
//!
//! Pipeline: `shell_normals(keyhairs)` once at rest ->
//! `TransportedNormals::at_rest` -> per frame `pose(frame)` ->
//! `interpolate_render_hairs(frame, normals)` -> `render`.
//!
//! ```
//! use hair_core::{TriangleMesh, Vec3};
//! use hair_shade::{
//!     InterpolationParams, RenderInput, RenderOptions, ShadingModel, ShadowMode, ShellParams,
//!     interpolate_render_hairs, render, shell_normals,
//! };
//! let head = TriangleMesh::uv_sphere(Vec3::zeros(), 0.1, 16, 24);
//! // A test groom: 300 keyhairs falling over the upper back of the head.
//! let keys = hair_testkit::strands::falling_groom(Vec3::zeros(), 0.1, 300, 12, 1).unwrap();
//! // N = grad S at every keyhair vertex, then three render hairs per keyhair
//! // blended from the nearest keyhairs, normals included.
//! let shell = shell_normals(&keys, &ShellParams::default()).unwrap();
//! let params = InterpolationParams { per_keyhair: 3, ..Default::default() };
//! let hairs = interpolate_render_hairs(&keys, Some(&shell.normals), &params).unwrap();
//! let input = RenderInput {
//!     normals: hairs.normals.as_deref(),
//!     head: Some(&head),
//!     ..RenderInput::hair(&hairs.groom)
//! };
//! let options = RenderOptions {
//!     width: 96,
//!     height: 72,
//!     shading: ShadingModel::Volumetric,
//!     shadows: ShadowMode::Deep,
//!     ..Default::default()
//! };
//! let out = render(&input, &options).unwrap();
//! assert_eq!(out.image.pixels.len(), 96 * 72);
//! assert!(out.stats.fragments > 0);
//! ```

pub mod camera;
mod curves;
mod error;
mod image;
pub mod interpolate;
pub mod picture;
mod raster;
mod render;
pub mod shading;
pub mod shadow;
pub mod transport;
pub mod volumetric;

pub use camera::{Camera, DirectionalLight};
pub use error::ShadeError;
pub use image::Image;
pub use interpolate::{
    BYTES_PER_RENDER_VERTEX, InterpolationParams, MAX_RENDER_VERTICES, RenderHairs, interpolate_render_hairs,
};
pub use render::{RenderInput, RenderOptions, RenderStats, Rendered, render, render_shell};
pub use shading::{HairMaterial, ShadingModel, ShadingTerms, kajiya_kay, shade_hair, volumetric_phong};
pub use shadow::{BakedGridShadow, DeepShadowMap, DeepShadowParams, GridShadow, ShadowCaster, ShadowMode};
pub use transport::TransportedNormals;
pub use volumetric::{ShellNormals, ShellParams, angles_deg, shell_normals};
