//! The level-set knob: upwind order, band width and initialisation of the
//! hair shell's signed distance (paper section 4.1) on an analytic sphere.

use anyhow::Result;
use hair_levelset::{Init, Order, SdfOptions};

use super::Section;
use crate::Effort;
use crate::plot::{Figure, Series};
use crate::report::{Table, ms, sig};
use crate::sdf::{AccuracyRow, accuracy_rows, measure_accuracy, report_sphere};

/// The rows of the knob: all of [`accuracy_rows`], or in a smoke run the
/// default band at both orders.
fn rows(effort: Effort) -> Result<Vec<AccuracyRow>> {
    if effort != Effort::Smoke {
        return Ok(accuracy_rows()?);
    }
    let (shape, n, cell) = report_sphere();
    let rows = [Order::First, Order::Second]
        .into_iter()
        .map(|order| {
            let options = SdfOptions {
                band_cells: 3,
                order,
                init: Init::Refined,
            };
            measure_accuracy(&shape, n, cell, &options)
        })
        .collect::<Result<_, _>>()?;
    Ok(rows)
}

/// Error against build time of the refined-init rows of `order`, one
/// point per band width.
fn order_series(rows: &[AccuracyRow], order: Order, label: &str) -> Series {
    let refined: Vec<&AccuracyRow> = rows
        .iter()
        .filter(|r| r.init == Init::Refined && r.order == order)
        .collect();
    Series::new(
        label,
        refined.iter().map(|r| (r.seconds, r.max_error_cells)).collect(),
    )
    .labelled(refined.iter().map(|r| format!("band {}", r.band_cells)).collect())
}

/// The level-set section: table and the error-against-time plot.
pub fn level_set(effort: Effort) -> Result<Section> {
    let rows = rows(effort)?;
    let mut table = Table::new(&[
        "setting",
        "max error (cells)",
        "mean error (cells)",
        "eikonal failures %",
        "band voxels",
        "time (ms)",
        "ns / band voxel",
    ]);
    for r in &rows {
        table.row(vec![
            r.setting.clone(),
            sig(r.max_error_cells),
            sig(r.mean_error_cells),
            sig(r.eikonal_failure_percent),
            r.band_voxels.to_string(),
            ms(r.seconds),
            sig(r.seconds * 1e9 / r.band_voxels.max(1) as f64),
        ]);
    }
    let markdown = format!(
        "## Level-set order and band width\n\n`hair_bench::sdf::accuracy_rows` on its analytic sphere (radius 20.3 \
         cells, 64^3 grid): the narrow-band SDF against the exact distance over every band voxel (best of 3 \
         builds).\n\n{}\n",
        table.to_markdown()
    );
    let series = vec![
        order_series(&rows, Order::First, "order 1, refined init"),
        order_series(&rows, Order::Second, "order 2, refined init"),
    ];
    Ok(Section {
        markdown,
        figures: vec![Figure::new(
            "level_set",
            "SDF error vs time (analytic sphere)",
            "SDF build time, s",
            "max |S - exact|, cells",
            series,
        )],
    })
}
