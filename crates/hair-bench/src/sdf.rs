//! The hair shell's signed distance (paper section 4.1) against analytic
//! shapes, next to the time taken: the level-set rows of `hair bench
//! accuracy`, the levelset criterion bench and the `accuracy_table` example.

use std::time::Instant;

use hair_core::Vec3;
use hair_grid::Grid;
use hair_levelset::{
    EIKONAL_TOLERANCE, Init, LevelSetError, Order, SdfGrid, SdfOptions, Solver, density_to_sdf_with, diagnose,
};
use hair_testkit::shapes::{Shape, dense_density};
use serde::Serialize;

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
    /// Wall time of [`hair_levelset::density_to_sdf_with`] (best of three runs), in seconds.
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

/// The eikonal failure percent of `sdf` (cell `cell`) and the band nodes
/// checked: interior band nodes off the medial axis of `shape` (within
/// 0.71 cell) and off the nodes where the exact field's own central
/// difference fails (outside convex edges and corners, where the distance
/// is a cylinder or sphere of a few cells), as the analytic tests count.
pub fn eikonal_off_medial_axis(sdf: &SdfGrid, shape: &Shape, cell: f32) -> (f64, usize) {
    let geo = *sdf.geometry();
    let grad = |f: &dyn Fn([i32; 3]) -> f32, ijk: [i32; 3]| {
        let mut g2 = 0.0f32;
        for a in 0..3 {
            let (mut lo, mut hi) = (ijk, ijk);
            lo[a] -= 1;
            hi[a] += 1;
            g2 += ((f(hi) - f(lo)) / (2.0 * cell)).powi(2);
        }
        g2.sqrt()
    };
    let exact = |q: [i32; 3]| shape.exact_sdf(&geo.vertex_to_world(q));
    let value = |q: [i32; 3]| sdf.value(q);
    let (mut bad, mut n) = (0usize, 0usize);
    sdf.for_each_band_node(|ijk, _| {
        let interior = (0..6).all(|d| {
            let mut q = ijk;
            q[d / 2] += if d % 2 == 0 { -1 } else { 1 };
            sdf.in_band(q)
        });
        if !interior
            || shape.near_medial_axis(&geo.vertex_to_world(ijk), 0.71 * cell)
            || (grad(&exact, ijk) - 1.0).abs() > EIKONAL_TOLERANCE
        {
            return;
        }
        n += 1;
        bad += usize::from((grad(&value, ijk) - 1.0).abs() > EIKONAL_TOLERANCE);
    });
    (100.0 * bad as f64 / n.max(1) as f64, n)
}
