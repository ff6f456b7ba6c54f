//! # hair-levelset: the hair shell as a narrow-band signed distance field
//!
//! The volumetric shading normal of Petrovic, Henne and Anderson
//! ("Volumetric Methods for Simulation and Rendering of Hair", paper section
//! 4.1) comes from a surface that does not exist: the iso surface
//! `D = D_iso` of the hair density (the *hair shell*). This crate turns a
//! density grid from `hair-grid` (paper eq. 1) into the signed distance `S`
//! to that shell, the operation OpenVDB calls `fogToSdf`, and reads the
//! normal of paper eq. 2 from it:
//!
//! ```text
//! |grad S| = 1,   S = 0 on {D = D_iso},   S < 0 where D > D_iso,
//! N = grad S / |grad S|
//! ```
//!
//! solved only in a narrow band `|S| < K h` (default `K = 3` cells); beyond
//! it `S` is clamped to `+-K h`, OpenVDB's background convention. The band is
//! stored in 8^3 blocks, only where it goes, so cost and memory follow the
//! band, not the bounding box.
//!
//! 1. **Sub-cell initialisation.** Edges whose ends straddle the iso value
//!    get a crossing by linear interpolation, `t = (D_a - iso) / (D_a -
//!    D_b)`. [`Init::AxisCrossings`] combines a node's axes as `1/d^2 =
//!    sum_a 1/d_a^2`; [`Init::Triangulated`] triangulates the cells around
//!    the crossings (marching tetrahedra) and takes exact point-triangle
//!    distances; [`Init::Refined`] (default) then moves each closest point
//!    onto the iso surface of a tricubic interpolant of `D` by Chopp's
//!    Newton iteration, removing the chord error of flat triangles. Cells
//!    holding a kink of the density (a sharp edge or corner of the shell)
//!    are rebuilt from subcell crossings and a feature point instead, and
//!    are not refined (rounding is what the tricubic would do there).
//! 2. **Fast marching** (Sethian, the level set approach the paper follows)
//!    from those frozen nodes, both sides at once; the queue is exact (same
//!    pop order as one binary heap) but keeps only the current 1/16-cell
//!    bucket as a heap, so it stays in cache. Per axis the upwind difference
//!    is first order, `T - t1`, or second order, `(3T - 4 t1 + t2) / 2`, when
//!    two upwind nodes are known ([`Order`]); the update solves
//!    `sum_a (D_a T)^2 = 1`. Stencils
//!    reaching across the shell read the far node's value with its sign, so
//!    second-order differences stay smooth there. Around sharp features the
//!    march rounds (outside a convex edge or corner the distance is a
//!    cylinder or sphere of a few cells; stencils across the kink read
//!    another face's distance), so the nodes within `K + 1` cells of a
//!    feature cell are frozen first at their exact distance to the
//!    reconstructed shell (closest-triangle propagation, as in
//!    [`Solver::ClosestTriangle`], restricted to them). Smooth shells have
//!    no feature cells (the smoothed Sintel groom none, Ratboy 335 of 313k
//!    shell cells), so this costs nothing there.
//! 3. **Normals** `N = grad S / |grad S|` by central differences inside the
//!    band, one-sided at its edge ([`SdfGrid::normal_at_node`]), and
//!    trilinear sampling of `S` and `N` at any world point.
//! 4. **Diagnostics** ([`diagnose()`]): non-finite values, band size, and the
//!    share of band voxels with `|grad S|` outside `[0.99, 1.01]`.
//!
//! On an analytic sphere of radius 20 cells the default settings reach a
//! maximum error of about 0.004 cell and a mean of 0.001 (scikit-fmm: 0.4
//! cell maximum), with every band voxel passing the eikonal check; see
//! `hair bench accuracy` (crate hair-bench) for the table against order, band width and
//! initialisation. At convex edges and corners a reconstruction from node
//! samples cuts the corner (0.64 cell); cells holding a kink of the density
//! are rebuilt as sharp features instead (found per cell and per grid edge;
//! subcell crossings past the kink, a feature point from the crossings'
//! tangent planes, fan triangles with flipped edges between feature cells;
//! see the `sharp` module). Over every band voxel, edges and corners included, an
//! axis-aligned box then reaches 0.04-0.06 cell maximum and a mean under
//! 0.0001 cell, a box turned 30 degrees about (1, 2, 3) 0.13 and 0.0006
//! (order 2, K = 2-5; the rest is the reconstruction's, next to corners).
//!
//! **Second solver** ([`Solver::ClosestTriangle`], through
//! [`density_to_sdf_with`]): instead of marching, every band node gets the
//! exact distance to the same triangles (Batty's SDFGen: closest triangles
//! propagated between face neighbours to a fixed point, then each node
//! searches the cells around its closest point), with the closest point
//! refined onto the tricubic iso surface away from sharp features. On the
//! sphere it reaches 0.0001 cell maximum with no eikonal failure; on the
//! boxes it matches the march (which takes the same distances near the
//! features). About 2x the time per band voxel of the march; fast marching
//! stays the default.
//!
//! Both solvers are sequential, and so deterministic; because every grid
//! backend walks its blocks in the same canonical order, dense and sparse
//! densities give bit-identical fields.
//!
//! ```
//! use hair_core::Vec3;
//! use hair_grid::{Grid, GridGeometry, SparseGrid};
//! use hair_levelset::{SdfOptions, density_to_sdf, diagnose};
//!
//! // A blob of density 2 in a 6^3 cube of nodes, 1 mm cells.
//! let mut density = SparseGrid::new(GridGeometry::new(Vec3::zeros(), 0.001).unwrap());
//! for z in 0..6 { for y in 0..6 { for x in 0..6 { density.set([x, y, z], 2.0).unwrap(); } } }
//! let sdf = density_to_sdf(&density, 1.0, &SdfOptions::default()).unwrap();
//! assert!(sdf.value([3, 3, 3]) < 0.0);          // inside the hair
//! assert!(sdf.value([3, 3, 7]) > 0.0);          // outside
//! assert_eq!(sdf.value([3, 3, 40]), sdf.background()); // clamped to K h = 3 mm beyond the band
//! let n = sdf.sample_normal(&Vec3::new(0.0025, 0.0025, 0.0062)).unwrap();
//! assert!(n.z > 0.9);                           // points out of the hair
//! assert_eq!(diagnose(&sdf).non_finite, 0);
//! ```

mod blocks;
mod build;
mod diagnose;
mod error;
mod exact;
mod init;
mod march;
mod refine;
mod sdf;
mod sharp;
mod shell;

use hair_grid::Grid;

pub use diagnose::{EIKONAL_TOLERANCE, KINK_CELLS, SdfDiagnostics, diagnose};
pub use error::LevelSetError;
pub use march::Order;
pub use sdf::SdfGrid;

/// Writes `data` as a C-order `<f4` `.npy` of `shape` with hair-grid's
/// writer ([`hair_grid::save_npy`]: atomic, no partial file on failure); its
/// I/O errors become [`LevelSetError::Io`] naming `path`.
pub(crate) fn write_npy_f32(
    path: &std::path::Path,
    shape: &[usize],
    data: &[f32],
) -> Result<(), LevelSetError> {
    hair_grid::save_npy(path, shape, data).map_err(|e| match e {
        hair_grid::GridError::Io { source, .. } => LevelSetError::Io {
            path: path.to_path_buf(),
            source,
        },
        e => e.into(),
    })
}

/// How [`density_to_sdf`] builds the field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct SdfOptions {
    /// Half-width `K` of the narrow band in cells (default 3).
    pub band_cells: u32,
    /// Upwind order of the fast-marching update (default second).
    pub order: Order,
    /// How the nodes next to the shell are initialised (default refined).
    pub init: Init,
}

impl Default for SdfOptions {
    fn default() -> Self {
        Self {
            band_cells: 3,
            order: Order::Second,
            init: Init::Refined,
        }
    }
}

/// Sub-cell initialisation of the nodes next to the shell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Init {
    /// Crossings by linear interpolation along each axis, combined per node
    /// as `1/d^2 = sum_a 1/d_a^2` (exact for a plane).
    AxisCrossings,
    /// Distance to the shell triangulated by marching tetrahedra from the
    /// same linear crossings; also seeds the cell corners diagonal to the
    /// shell. Tighter where the shell cuts only some of a node's axes.
    Triangulated,
    /// `Triangulated`, then each closest point refined onto the iso surface
    /// of a tricubic interpolant of the density by Chopp's Newton iteration;
    /// removes the chord error of flat triangles on a curved shell.
    #[default]
    Refined,
}

/// The signed distance to the iso surface `density = iso`, negative inside
/// (where `density > iso`), in a narrow band of `options.band_cells` cells.
///
/// The field lives on the density grid's nodes (same geometry). Errors:
/// [`LevelSetError::EmptyGrid`] when no node holds a positive density,
/// [`LevelSetError::NoShell`] when none exceeds `iso`,
/// [`LevelSetError::ZeroBand`], [`LevelSetError::InvalidIso`] for a
/// negative or non-finite iso value, [`LevelSetError::NonFiniteDensity`]
/// naming the first bad node. Deterministic, and the same on either grid
/// backend.
pub fn density_to_sdf(density: &impl Grid, iso: f32, options: &SdfOptions) -> Result<SdfGrid, LevelSetError> {
    build::build(density, iso, options, Solver::default())
}

/// How the band beyond the initialised nodes is filled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum Solver {
    /// Fast marching from the initialised nodes ([`SdfOptions::order`]
    /// chooses the upwind order). With a triangulated initialisation, the
    /// nodes within `K + 1` cells of a sharp-feature cell are frozen first
    /// at their exact distance to the triangles, as below (the march rounds
    /// there). What [`density_to_sdf`] uses.
    #[default]
    FastMarching,
    /// The exact distance to the shell's triangles (marching tetrahedra with
    /// the sharp-feature fans), found for every band node by closest-triangle
    /// propagation as in Batty's SDFGen; [`SdfOptions::order`] is unused, and
    /// [`Init::AxisCrossings`] is read as [`Init::Triangulated`]. Exact
    /// where fronts meet and on curved shells, where the march carries its
    /// discretisation error; the nodes next to the shell keep the refined
    /// distance under [`Init::Refined`].
    ClosestTriangle,
}

/// [`density_to_sdf`] with a choice of [`Solver`]; same errors, same sparse
/// storage and clamping, also deterministic.
pub fn density_to_sdf_with(
    density: &impl Grid,
    iso: f32,
    options: &SdfOptions,
    solver: Solver,
) -> Result<SdfGrid, LevelSetError> {
    build::build(density, iso, options, solver)
}

/// [`density_to_sdf`] followed by [`diagnose()`]: the eikonal check of the
/// shell of a density grid in one call (what the real-groom tests assert on).
pub fn diagnose_density(
    density: &impl Grid,
    iso: f32,
    options: &SdfOptions,
) -> Result<SdfDiagnostics, LevelSetError> {
    Ok(diagnose(&density_to_sdf(density, iso, options)?))
}

/// Mean of the positive densities of a grid (0 if there are none): the
/// reference for an iso value given relative to the density (`--iso-rel`),
/// since absolute densities scale with the cell size.
pub fn mean_positive_density(density: &impl Grid) -> f64 {
    let (mut sum, mut n) = (0.0f64, 0u64);
    for key in density.active_blocks() {
        if let Some(block) = density.block(key) {
            for &d in block.iter().filter(|&&d| d > 0.0 && d.is_finite()) {
                sum += f64::from(d);
                n += 1;
            }
        }
    }
    if n == 0 { 0.0 } else { sum / n as f64 }
}
