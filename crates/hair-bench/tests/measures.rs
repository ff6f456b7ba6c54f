//! The timed entry points the reports and benches share: the splat report
//! covers every configuration, and the level-set rows support the claims
//! made from them (order 2 beats order 1, the refined initialisation beats
//! the others).

use hair_bench::sdf::accuracy_rows;
use hair_bench::splat::{run_splat_bench, shell_cloud, splat_flat_baseline};
use hair_core::Vec3;
use hair_grid::GridGeometry;
use hair_levelset::{Init, Order};

#[test]
fn splat_report_covers_every_configuration() {
    let points = shell_cloud(200, 16, 7);
    assert_eq!(points.len(), 3200);
    assert_eq!(
        points,
        shell_cloud(200, 16, 7),
        "synthetic groom must be deterministic"
    );
    let r = run_splat_bench(&points, 0.004, 1).unwrap();
    for backend in ["dense", "sparse"] {
        for channels in [1, 4] {
            for threads in [1, 2] {
                let row = r.row(backend, channels, threads).expect("row");
                assert!(row.median_ms > 0.0 && row.points_per_s.is_finite());
            }
        }
    }
    assert!(r.row("dense-direct", 1, 1).is_some());
    assert!(r.row("flat-direct", 1, 1).is_some());
    let g = GridGeometry::new(Vec3::zeros(), 0.004).unwrap();
    let flat_total = splat_flat_baseline(&g, &points).unwrap();
    assert!((flat_total - points.len() as f64).abs() < 1e-3, "{flat_total}");
    assert!(r.rows.iter().any(|row| row.op == "smooth") && r.rows.iter().any(|row| row.op == "target"));
    // Sparse memory follows occupied blocks: the 10x box adds only the markers' blocks.
    assert!(r.memory.sparse_wide_bytes < r.memory.sparse_bytes * 12 / 10);
    assert!(r.memory.dense_wide_bytes > 100 * r.memory.dense_bytes);
    let md = r.to_markdown();
    assert!(md.contains("| splat | sparse | 4 | 2 |"), "{md}");
}

#[test]
fn accuracy_rows_rank_order_and_initialisation_as_claimed() {
    let rows = accuracy_rows().unwrap();
    assert_eq!(rows.len(), 8);
    for r in &rows {
        assert!(
            r.max_error_cells.is_finite() && r.mean_error_cells <= r.max_error_cells,
            "{r:?}"
        );
        assert!(r.seconds > 0.0 && r.band_voxels > 1000, "{r:?}");
    }
    let find = |order: Order, band: u32, init: Init| {
        rows.iter()
            .find(|r| r.order == order && r.band_cells == band && r.init == init)
            .unwrap()
    };
    for band in [2, 3, 5] {
        let (first, second) = (
            find(Order::First, band, Init::Refined),
            find(Order::Second, band, Init::Refined),
        );
        assert!(second.max_error_cells < first.max_error_cells, "K={band}");
        assert!(
            second.max_error_cells < 0.15 && second.mean_error_cells < 0.03,
            "K={band}"
        );
    }
    let axis = find(Order::Second, 3, Init::AxisCrossings);
    let tri = find(Order::Second, 3, Init::Triangulated);
    let refined = find(Order::Second, 3, Init::Refined);
    assert!(refined.max_error_cells < tri.max_error_cells && tri.max_error_cells < axis.max_error_cells);
    let json = serde_json::to_string(&rows).unwrap();
    assert!(json.contains("\"max_error_cells\""));
}
