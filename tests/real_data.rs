//! The CLI on the real grooms in `../shared/data` (skipped when absent).

use std::process::Command;

use hair_testkit::data::data_dir;

fn hair_json(args: &[&str]) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_hair"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn inspect_reports_the_counts_of_the_data_readme() {
    let Some(d) = data_dir() else { return };
    for (file, strands, vertices) in [
        ("tressfx4_ratboy/Ratboy_mohawk.tfx", 2228, 2228 * 32),
        (
            "sintel/SintelHairOriginal-sintel_hair.16points.tfx",
            11400,
            11400 * 16,
        ),
        ("derived/sintel_lite_emit001.hair", 228, 228 * 32),
    ] {
        let v = hair_json(&["inspect", d.join(file).to_str().unwrap(), "--json"]);
        assert_eq!(v["strands"], strands, "{file}");
        assert_eq!(v["vertices"], vertices, "{file}");
    }
    let v = hair_json(&[
        "inspect",
        d.join("tressfx4_ratboy/Ratboy_body.tfxmesh").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(
        (v["vertices"].as_u64(), v["triangles"].as_u64()),
        (Some(12909), Some(25814))
    );
}

#[test]
fn sintel_shell_from_smoothed_curves_passes_the_eikonal_check() {
    let Some(d) = data_dir() else { return };
    let groom = d.join("sintel/SintelHairOriginal-sintel_hair.16points.tfx");
    let v = hair_json(&[
        "grid",
        groom.to_str().unwrap(),
        "--cell",
        "0.002",
        "--curves",
        "--smooth",
        "5",
        "--iso-rel",
        "0.3",
        "--json",
    ]);
    let diag = &v["shell"]["diagnose"];
    assert_eq!(diag["non_finite"], 0);
    let fail = diag["eikonal_failure_percent"].as_f64().unwrap();
    println!("Sintel 2 mm shell: {fail:.2}% of interior band voxels fail |grad S| in [0.99, 1.01]");
    assert!(fail < 10.0, "{fail}% fail (OpenVDB's fog-to-SDF bar is 10%)");
}
