//! Every reader reads every matching file in `../shared/data` with the counts
//! and bounds the data README gives.

use std::path::Path;

use hair_core::{Aabb, Groom, Vec3};
use hair_io::{load_groom, load_mesh};
use hair_testkit::data::data_dir;

/// Bounds within the README's three printed decimals.
fn assert_bounds(b: &Aabb, min: [f32; 3], max: [f32; 3], tol: f32, what: &str) {
    for a in 0..3 {
        assert!(
            (b.min[a] - min[a]).abs() <= tol,
            "{what}: min {:?} vs {min:?}",
            b.min
        );
        assert!(
            (b.max[a] - max[a]).abs() <= tol,
            "{what}: max {:?} vs {max:?}",
            b.max
        );
    }
}

fn assert_uniform(g: &Groom, strands: usize, per_strand: usize, what: &str) {
    assert_eq!(g.strand_count(), strands, "{what}");
    assert_eq!(g.vertex_count(), strands * per_strand, "{what}");
    assert!(g.strands().all(|s| s.len() == per_strand), "{what}");
    assert!(g.strands().all(|s| s.pinned[0]), "{what}: every root pinned");
}

#[test]
fn ratboy_mohawk_tfx4() {
    let Some(d) = data_dir() else { return };
    let g = load_groom(d.join("tressfx4_ratboy/Ratboy_mohawk.tfx")).unwrap();
    assert_uniform(&g, 2228, 32, "mohawk");
    // The mohawk pins two vertices per strand (w = 0).
    assert_eq!(g.pinned_count(), 2 * 2228);
    assert_bounds(
        &g.bounds(),
        [-0.095, 0.214, -0.336],
        [0.117, 1.110, 0.271],
        1e-3,
        "mohawk",
    );
    assert_eq!(
        hair_io::detect_tfx(&std::fs::read(d.join("tressfx4_ratboy/Ratboy_mohawk.tfx")).unwrap()),
        Some(hair_io::TfxVersion::V4)
    );
}

#[test]
fn sintel_tfx4() {
    let Some(d) = data_dir() else { return };
    let g = load_groom(d.join("sintel/SintelHairOriginal-sintel_hair.16points.tfx")).unwrap();
    assert_uniform(&g, 11400, 16, "sintel");
    assert_eq!(g.pinned_count(), 11400);
    assert_bounds(
        &g.bounds(),
        [-0.116, 1.396, -0.130],
        [0.103, 1.675, 0.133],
        1e-3,
        "sintel",
    );
}

#[test]
fn emit001_tfx_and_derived_hair_agree() {
    let Some(d) = data_dir() else { return };
    let tfx = load_groom(d.join("sintel/sintel_lite_emit001_hair.tfx")).unwrap();
    assert_uniform(&tfx, 228, 32, "emit001.tfx");
    assert_bounds(
        &tfx.bounds(),
        [-10.6, 20.7, -13.0],
        [9.8, 47.7, 11.7],
        0.05,
        "emit001",
    );
    let hair = load_groom(d.join("derived/sintel_lite_emit001.hair")).unwrap();
    assert_uniform(&hair, 228, 32, "emit001.hair");
    assert_eq!(
        hair.positions(),
        tfx.positions(),
        "converted from the .tfx bit for bit"
    );
    assert_eq!(hair.thickness(), None, "no thickness array in the file");
}

#[test]
fn mohawk_hair_without_segments_array() {
    let Some(d) = data_dir() else { return };
    let hair = load_groom(d.join("derived/ratboy_mohawk_noseg.hair")).unwrap();
    assert_uniform(&hair, 2228, 32, "mohawk.hair");
    let tfx = load_groom(d.join("tressfx4_ratboy/Ratboy_mohawk.tfx")).unwrap();
    assert_eq!(hair.positions(), tfx.positions());
    // cyHair has no pin flags: only the roots.
    assert_eq!(hair.pinned_count(), 2228);
}

#[test]
fn obj_meshes() {
    let Some(d) = data_dir() else { return };
    for (file, v, t, min, max, tol) in [
        (
            "sintel/sintel-collider.obj",
            341,
            678,
            [-0.082, 1.329, -0.098],
            [0.082, 1.652, 0.125],
            1e-3,
        ),
        (
            "sintel/sintel.obj",
            3046,
            5952,
            [-0.197, 1.225, -0.101],
            [0.197, 1.655, 0.119],
            1e-3,
        ),
        (
            "sintel/sintel_lite_bust_tressfx_opengl.obj",
            3046,
            5952,
            [-19.7, 2.5, -10.1],
            [19.7, 45.5, 11.9],
            0.05,
        ),
    ] {
        let m = load_mesh(d.join(file)).unwrap();
        assert_eq!((m.vertices.len(), m.triangles.len()), (v, t), "{file}");
        assert_eq!(m.first_bad_triangle(), None, "{file}");
        assert_bounds(&m.bounds(), min, max, tol, file);
    }
}

#[test]
fn ratboy_body_tfxmesh() {
    let Some(d) = data_dir() else { return };
    let m = load_mesh(d.join("tressfx4_ratboy/Ratboy_body.tfxmesh")).unwrap();
    assert_eq!(m.vertices.len(), 12909);
    assert_eq!(m.triangles.len(), 25814);
    assert_eq!(m.first_bad_triangle(), None);
    let normals = m.normals.as_ref().unwrap();
    assert_eq!(normals.len(), 12909);
    assert!(
        normals.iter().all(|n| (n.norm() - 1.0).abs() < 1e-2),
        "unit normals"
    );
    assert_bounds(
        &m.bounds(),
        [-0.248, 0.000, -0.108],
        [0.248, 0.913, 0.344],
        1e-3,
        "ratboy body",
    );
}

#[test]
fn real_grooms_round_trip_through_both_writers() {
    let Some(d) = data_dir() else { return };
    let dir = std::env::temp_dir().join(format!("hair-io-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for file in [
        "sintel/sintel_lite_emit001_hair.tfx",
        "tressfx4_ratboy/Ratboy_mohawk.tfx",
    ] {
        let g = load_groom(d.join(file)).unwrap();
        // Writers keep positions and offsets; the pin flags come back as roots only.
        let roots_only = {
            let mut r = g.clone();
            let offsets: Vec<usize> = r.strand_offsets().iter().map(|&o| o as usize).collect();
            r.pinned_mut().fill(false);
            for &o in &offsets[..offsets.len() - 1] {
                r.pinned_mut()[o] = true;
            }
            r
        };
        for ext in ["hair", "obj"] {
            let out = dir.join(format!("rt.{ext}"));
            hair_io::save_groom(&g, &out).unwrap();
            let back = load_groom(&out).unwrap();
            assert_eq!(back, roots_only, "{file} via .{ext}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn obj_polylines_are_not_a_mesh_and_faces_are_not_a_groom() {
    let Some(d) = data_dir() else { return };
    let err = load_groom(d.join("sintel/sintel-collider.obj")).unwrap_err();
    assert!(err.to_string().contains("no polylines"), "{err}");
    let g = Groom::from_strands([vec![Vec3::zeros(), Vec3::x()]]).unwrap();
    let mut bytes = Vec::new();
    hair_io::write_obj_polylines(&g, &mut bytes).unwrap();
    let err = hair_io::parse_mesh(&bytes, Path::new("g.obj")).unwrap_err();
    assert!(err.to_string().contains("no faces"), "{err}");
}

/// The numbers of a `name = [ ... ]` array in a `.usda` text.
fn usda_array(text: &str, name: &str) -> Vec<f64> {
    let start = text.find(name).unwrap_or_else(|| panic!("no {name}")) + name.len();
    let open = start + text[start..].find('[').unwrap();
    let close = open + text[open..].find(']').unwrap();
    text[open + 1..close]
        .split(|c: char| c == ',' || c == '(' || c == ')' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| t.parse().unwrap())
        .collect()
}

#[test]
fn usda_export_of_a_real_groom_reads_back_with_counts_and_bounds() {
    let Some(d) = data_dir() else { return };
    let g = load_groom(d.join("sintel/sintel_lite_emit001_hair.tfx")).unwrap();
    for basis in [
        hair_io::UsdCurveBasis::Linear,
        hair_io::UsdCurveBasis::BsplinePinned,
    ] {
        let mut out = Vec::new();
        let options = hair_io::UsdOptions {
            basis,
            ..Default::default()
        };
        hair_io::write_usda(&g, &options, &mut out).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.starts_with("#usda 1.0"));
        assert!(text.contains("def BasisCurves \"hair\""));
        assert_eq!(
            text.contains("wrap = \"pinned\""),
            basis == hair_io::UsdCurveBasis::BsplinePinned
        );
        let counts = usda_array(&text, "int[] curveVertexCounts");
        assert_eq!(counts.len(), 228);
        assert!(counts.iter().all(|&c| c == 32.0));
        let points = usda_array(&text, "point3f[] points");
        assert_eq!(points.len(), 3 * 228 * 32);
        let back: Vec<Vec3> = points
            .chunks(3)
            .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
            .collect();
        assert_eq!(back, g.positions(), "shortest round-trip printing is exact");
        let b = Aabb::from_points(&back);
        assert_bounds(&b, [-10.6, 20.7, -13.0], [9.8, 47.7, 11.7], 0.05, "usda");
        let extent = usda_array(&text, "float3[] extent");
        assert_eq!(extent.len(), 6);
        assert_eq!(extent[4] as f32, b.max.y);
        assert_eq!(usda_array(&text, "float[] widths"), vec![1e-4]);
    }
}
