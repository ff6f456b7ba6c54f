//! The eikonal bar on real grooms (OpenVDB's fog-to-SDF bar: at least 90%
//! of band voxels with |grad S| in [0.99, 1.01]). The groom is read here with
//! a minimal TressFX 4 reader (hair-io sits above this crate), its segments
//! are sampled every half cell and splatted with hair-grid's tent splat.

use hair_core::Vec3;
use hair_grid::{GridGeometry, SparseGrid, passes_for_radius, smooth, splat_density, strand_samples};
use hair_levelset::{SdfOptions, Solver, density_to_sdf_with, diagnose, mean_positive_density};

/// The bar holds on a hair *volume*: the splatted density smoothed over
/// about 5 cells (hair-grid's `[1, 2, 1]` passes), the shell at 0.3 of the
/// mean positive density. Measured at 2 mm: the raw splat of single strands
/// is a sponge of one-cell tubes whose band is nearly all medial axis (96%
/// of Sintel's voxels fail, whatever the solver); smoothed over 2, 3, 4, 5
/// and 6 cells, Sintel fails 23%, 8%, 2.2%, 0.5% and 0.1%, Ratboy's mohawk
/// (wispier) 12.6% at 4 cells, 5.3% at 5 and 2.3% at 6. The per-axis
/// initialisation fails about 65% on the same volumes, the triangulated one
/// 40-55%; the refined one is what passes. At 1 mm Sintel fails 11% at 3
/// cells and 5% at 4 (not run here: the smoothing alone takes tens of seconds).
#[test]
fn eikonal_holds_on_90_percent_of_the_band_on_sintel_and_ratboy() {
    let Some(dir) = hair_testkit::data::data_dir() else {
        return;
    };
    let cases = [
        ("sintel/SintelHairOriginal-sintel_hair.16points.tfx", 0.002f32),
        ("tressfx4_ratboy/Ratboy_mohawk.tfx", 0.002),
    ];
    for (file, cell) in cases {
        let groom = hair_io::load_groom(dir.join(file)).unwrap();
        let points = strand_samples(&groom, 0.5 * cell);
        let mut splat = SparseGrid::new(GridGeometry::new(Vec3::zeros(), cell).unwrap());
        splat_density(&mut splat, &points).unwrap();
        let density = smooth(&splat, passes_for_radius(5.0)).unwrap();
        let iso = 0.3 * mean_positive_density(&density) as f32;
        // Both solvers on the same density (the splat and smoothing dominate).
        for solver in [Solver::FastMarching, Solver::ClosestTriangle] {
            let sdf = density_to_sdf_with(&density, iso, &SdfOptions::default(), solver).unwrap();
            let d = diagnose(&sdf);
            println!("{file} at {} mm, iso {iso:.4}, {solver:?}:\n{d}", cell * 1e3);
            assert_eq!(d.non_finite, 0);
            assert!(d.band_voxels > 10_000);
            assert!(
                d.eikonal_failure_percent <= 10.0,
                "{file} at {cell}, {solver:?}: {d}"
            );
        }
    }
}
