//! Accuracy against an analytic shape next to the time taken: the rows of
//! the accuracy-versus-time report (`hair bench accuracy`).

use std::time::Instant;

use hair_core::Vec3;
use hair_grid::Grid;
use serde::Serialize;

use crate::fixtures::{Shape, dense_density};
use crate::{Init, LevelSetError, Order, SdfOptions, Solver, density_to_sdf_with, diagnose};

/// One setting of the solver measured on an analytic shape.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AccuracyRow {
    /// Short description, e.g. `"sphere r=20.3, order 2, K=3, refined"`.
    pub setting: String,
    /// Upwind order.
    pub order: Order,
    /// Band half-width in cells.
    pub band_cells: u32,
    /// Initialisation of the nodes next to the shell.
    pub init: Init,
    /// Solver filling the band.
    pub solver: Solver,
    /// Largest `|S - exact|` over the band, in cells.
    pub max_error_cells: f64,
    /// Mean `|S - exact|` over the band, in cells.
    pub mean_error_cells: f64,
    /// Band voxels compared.
    pub band_voxels: usize,
    /// Share of interior band voxels with `|grad S|` outside `[0.99, 1.01]`.
    pub eikonal_failure_percent: f64,
    /// Wall time of [`crate::density_to_sdf_with`] (best of three runs), in seconds.
    pub seconds: f64,
}

/// Builds the field of `shape` sampled on `0 ..= n - 1` (cell `cell_size`,
/// density `Shape::distance_density` with iso 8) and compares it with the
/// exact distance on every band voxel.
pub fn measure_accuracy(
    shape: &Shape,
    n: i32,
    cell_size: f32,
    options: &SdfOptions,
) -> Result<AccuracyRow, LevelSetError> {
    measure_accuracy_with(shape, n, cell_size, options, Solver::FastMarching)
}

/// [`measure_accuracy`] with a choice of [`Solver`].
pub fn measure_accuracy_with(
    shape: &Shape,
    n: i32,
    cell_size: f32,
    options: &SdfOptions,
    solver: Solver,
) -> Result<AccuracyRow, LevelSetError> {
    const ISO: f32 = 8.0;
    let density = dense_density(shape, n, cell_size, ISO)?;
    let mut seconds = f64::INFINITY;
    let mut sdf = None;
    for _ in 0..3 {
        let t = Instant::now();
        let s = density_to_sdf_with(&density, ISO, options, solver)?;
        seconds = seconds.min(t.elapsed().as_secs_f64());
        sdf = Some(s);
    }
    let sdf = sdf.ok_or(LevelSetError::EmptyGrid)?;
    let geometry = *density.geometry();
    let (mut max, mut sum, mut count) = (0.0f64, 0.0f64, 0usize);
    sdf.for_each_band_node(|ijk, s| {
        let exact = shape.exact_sdf(&geometry.vertex_to_world(ijk));
        let e = f64::from((s - exact).abs() / cell_size);
        max = max.max(e);
        sum += e;
        count += 1;
    });
    let method = match (solver, options.order) {
        (Solver::FastMarching, Order::First) => "order 1".to_string(),
        (Solver::FastMarching, Order::Second) => "order 2".to_string(),
        (Solver::ClosestTriangle, _) => "closest triangle".to_string(),
    };
    let shape_txt = match shape {
        Shape::Sphere { radius, .. } => format!("sphere r={:.1}", radius / cell_size),
        Shape::Box { .. } => "box".to_string(),
        Shape::RotatedBox { .. } => "rotated box".to_string(),
        Shape::Shell { .. } => "shell".to_string(),
        Shape::BoxUnion { .. } => "box union".to_string(),
        Shape::Cylinder { .. } => "cylinder".to_string(),
        Shape::SphereUnion { .. } => "sphere union".to_string(),
    };
    Ok(AccuracyRow {
        setting: format!(
            "{shape_txt}, {method}, K={}, {:?}",
            options.band_cells, options.init
        ),
        order: options.order,
        band_cells: options.band_cells,
        init: options.init,
        solver,
        max_error_cells: max,
        mean_error_cells: if count == 0 { 0.0 } else { sum / count as f64 },
        band_voxels: count,
        eikonal_failure_percent: diagnose(&sdf).eikonal_failure_percent,
        seconds,
    })
}

/// The analytic sphere of the report: radius 20.3 cells, centre off the
/// grid, in a 64^3 grid of 1/64 cells.
pub fn report_sphere() -> (Shape, i32, f32) {
    let cell = 1.0 / 64.0;
    (
        Shape::Sphere {
            center: Vec3::new(0.503, 0.49, 0.511),
            radius: 20.3 * cell,
        },
        64,
        cell,
    )
}

/// Order 1 and 2 at band widths 2, 3 and 5 (refined initialisation), then
/// the other two initialisations at order 2, K = 3, all on [`report_sphere`].
pub fn accuracy_rows() -> Result<Vec<AccuracyRow>, LevelSetError> {
    let (shape, n, cell) = report_sphere();
    let mut rows = Vec::new();
    for order in [Order::First, Order::Second] {
        for band_cells in [2, 3, 5] {
            rows.push(measure_accuracy(
                &shape,
                n,
                cell,
                &SdfOptions {
                    band_cells,
                    order,
                    init: Init::Refined,
                },
            )?);
        }
    }
    for init in [Init::AxisCrossings, Init::Triangulated] {
        let options = SdfOptions {
            band_cells: 3,
            order: Order::Second,
            init,
        };
        rows.push(measure_accuracy(&shape, n, cell, &options)?);
    }
    Ok(rows)
}
