//! # hair-shade: shading and rendering of hair
//!
//! The illumination half of Petrovic, Henne and Anderson (paper section 4,
//! DESIGN 1.4-1.6).
//!
//! - **Shading** ([`shading`]): Kajiya-Kay from the tangent `T`
//!   (`Kd sin(T,L)`, `Ks (cos(T,L) cos(T,E) + sin(T,L) sin(T,E))^p`, `E` the
//!   viewing ray); the paper's *volumetric normal* model, Phong-like about the
//!   level-set normal `N = grad S` (eq. 2): `Kd max(0, N.L) + Ks max(0, R.V)^p`;
//!   and a linear blend of the two ([`ShadingModel`]).
//! - **Shadows** ([`shadow`]): deep shadow maps (Lokovic and Veach 2000), a
//!   compressed piecewise-linear transmittance of depth per light pixel built
//!   from the hair fragments (each multiplies by `1 - alpha`) and the opaque
//!   head; or Beer-Lambert transmittance `exp(-k integral D)` through a density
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
//! use hair_shade::{fixtures, render, RenderInput, RenderOptions, ShadowMode};
//! use hair_core::Vec3;
//! let head = fixtures::sphere_mesh(Vec3::zeros(), 0.1, 16, 24);
//! let hair = fixtures::falling_groom(Vec3::zeros(), 0.1, 300, 12, 1).unwrap();
//! let input = RenderInput { head: Some(&head), ..RenderInput::hair(&hair) };
//! let options = RenderOptions { width: 96, height: 72, shadows: ShadowMode::Deep, ..Default::default() };
//! let out = render(&input, &options).unwrap();
//! assert_eq!(out.image.pixels.len(), 96 * 72);
//! assert!(out.stats.fragments > 0);
//! ```

pub mod camera;
mod curves;
mod error;
pub mod fixtures;
mod image;
pub mod interpolate;
mod raster;
mod render;
pub mod shading;
pub mod shadow;
pub mod transport;
pub mod volumetric;

pub use camera::{Camera, DirectionalLight};
pub use error::ShadeError;
pub use image::Image;
pub use interpolate::{InterpolationParams, RenderHairs, interpolate_render_hairs};
pub use render::{RenderInput, RenderOptions, RenderStats, Rendered, render, render_shell};
pub use shading::{HairMaterial, ShadingModel, ShadingTerms, kajiya_kay, shade_hair, volumetric_phong};
pub use shadow::{BakedGridShadow, DeepShadowMap, DeepShadowParams, GridShadow, ShadowCaster, ShadowMode};
pub use transport::TransportedNormals;
pub use volumetric::{ShellNormals, ShellParams, angles_deg, shell_normals};
