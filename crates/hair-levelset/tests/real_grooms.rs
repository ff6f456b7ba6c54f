//! The eikonal bar on real grooms (OpenVDB's fog-to-SDF bar: at least 90%
//! of band voxels with |grad S| in [0.99, 1.01]). The groom is read here with
//! a minimal TressFX 4 reader (hair-io sits above this crate), its segments
//! are sampled every half cell and splatted with hair-grid's tent splat.

use std::path::PathBuf;

use hair_core::Vec3;
use hair_grid::{GridGeometry, SparseGrid, passes_for_radius, smooth, splat_density};
use hair_levelset::{SdfOptions, diagnose_density, mean_positive_density};

fn data_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    dir.is_dir().then_some(dir)
}

/// Strands of a TressFX 4 file: header `f32 version; u32 strands, verts,
/// offset_positions, ...`, positions as 4 x f32 per vertex.
fn read_tfx4(bytes: &[u8]) -> Vec<Vec<Vec3>> {
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
    let f32_at = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    let (strands, verts, offset) = (u32_at(4), u32_at(8), u32_at(12));
    assert!(
        offset + strands * verts * 16 <= bytes.len(),
        "positions past the end of the file"
    );
    (0..strands)
        .map(|s| {
            (0..verts)
                .map(|v| {
                    let o = offset + 16 * (s * verts + v);
                    Vec3::new(f32_at(o), f32_at(o + 4), f32_at(o + 8))
                })
                .collect()
        })
        .collect()
}

/// Points along every segment, at most `spacing` apart.
fn sample_strands(strands: &[Vec<Vec3>], spacing: f32) -> Vec<Vec3> {
    let mut out = Vec::new();
    for s in strands {
        for w in s.windows(2) {
            let n = ((w[1] - w[0]).norm() / spacing).ceil().max(1.0) as usize;
            out.extend((0..n).map(|i| w[0].lerp(&w[1], i as f32 / n as f32)));
        }
        out.extend(s.last());
    }
    out
}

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
    let Some(dir) = data_dir() else {
        println!("skipped: no real data");
        return;
    };
    let cases = [
        ("sintel/SintelHairOriginal-sintel_hair.16points.tfx", 0.002f32),
        ("tressfx4_ratboy/Ratboy_mohawk.tfx", 0.002),
    ];
    for (file, cell) in cases {
        let strands = read_tfx4(&std::fs::read(dir.join(file)).unwrap());
        let points = sample_strands(&strands, 0.5 * cell);
        let mut splat = SparseGrid::new(GridGeometry::new(Vec3::zeros(), cell).unwrap());
        splat_density(&mut splat, &points).unwrap();
        let density = smooth(&splat, passes_for_radius(5.0)).unwrap();
        let iso = 0.3 * mean_positive_density(&density) as f32;
        let d = diagnose_density(&density, iso, &SdfOptions::default()).unwrap();
        println!("{file} at {} mm, iso {iso:.4}:\n{d}", cell * 1e3);
        assert_eq!(d.non_finite, 0);
        assert!(d.band_voxels > 10_000);
        assert!(d.eikonal_failure_percent <= 10.0, "{file} at {cell}: {d}");
    }
}
