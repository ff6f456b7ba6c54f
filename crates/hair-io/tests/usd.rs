//! USD import (grooms, meshes, mesh animation) and the time-sampled cache
//! export: round trips, units and axes, a hand-written stage, a 48-frame
//! cache read back through the library, and bad stages refused by file and
//! prim.
#![cfg(feature = "usd")]

use std::io::Cursor;
use std::path::Path;

use hair_core::{Groom, Vec3};
use hair_io::log::{FrameLogReader, LogOptions};
use hair_io::usd::cache_from_log;
use hair_io::{
    UsdCache, UsdCacheOptions, UsdCurveBasis, UsdLayerFormat, UsdReadOptions, parse_usd_groom,
    parse_usd_mesh, parse_usd_mesh_animation,
};
use hair_testkit::logs::{log_groom, write_log};
use openusd::sdf::{self, AbstractData, Value};

fn options() -> UsdCacheOptions {
    UsdCacheOptions {
        frames_per_second: 24.0,
        basis: UsdCurveBasis::Linear,
    }
}

fn read(text: &str, name: &str) -> Result<Groom, hair_io::IoError> {
    parse_usd_groom(text.as_bytes(), Path::new(name), &UsdReadOptions::default())
}

fn close(a: Vec3, b: [f32; 3]) -> bool {
    (a - Vec3::from(b)).norm() < 1e-7
}

#[test]
fn hand_written_groom_imports_with_counts_widths_and_units() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hand_groom.usda");
    let g = hair_io::load_groom(&path).unwrap();
    let lens: Vec<usize> = g.strands().map(|s| s.len()).collect();
    // A pinned bspline of 5 control vertices has 4 segments: 5 samples.
    assert_eq!(lens, [5, 3, 2]);
    let p = g.positions();
    // Centimetres, Z up: (x, y, z) cm -> (x, z, -y) / 100 m.
    assert!(close(p[0], [0.0, 0.10, 0.0]), "{:?}", p[0]);
    assert!(close(p[4], [0.0, 0.02, 0.0]), "{:?}", p[4]);
    assert!(close(p[5], [0.01, 0.10, 0.0]), "{:?}", p[5]);
    assert!(close(p[9], [0.02, 0.09, 0.0]), "{:?}", p[9]);
    // The pinned curve leaves the line x = 0 between its ends (y in the
    // file becomes -z).
    assert!(p[1].z < -1e-4, "{:?}", p[1]);
    let t = g.thickness().unwrap();
    let want = [0.018e-2, 0.02e-2, 0.04e-2];
    for (a, b) in t.iter().zip(want) {
        assert!((a - b).abs() < 1e-9, "{t:?}");
    }
    assert_eq!(g.pinned_count(), 3);
}

/// `hand_groom_pixar.usdc` is `hand_groom.usda` converted to a crate file by
/// Pixar's own USD library (`Sdf.Layer.Export`): the reader must read what
/// DCC tools write, not only what this crate writes.
#[test]
fn a_crate_file_written_by_pixar_usd_reads_like_its_text() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
    let text = hair_io::load_groom(dir.join("hand_groom.usda")).unwrap();
    let binary = hair_io::load_groom(dir.join("hand_groom_pixar.usdc")).unwrap();
    assert_eq!(binary, text);
}

#[test]
fn groom_round_trips_through_a_one_sample_cache() {
    let g = log_groom(9, 6);
    for format in [UsdLayerFormat::Usdc, UsdLayerFormat::Usda] {
        let mut cache = UsdCache::new(g.strand_offsets(), g.thickness().unwrap(), options());
        cache.add_frame(0.0, g.positions(), None).unwrap();
        let bytes = cache.to_bytes(format, Path::new("g.usd")).unwrap();
        let back = parse_usd_groom(&bytes, Path::new("g.usd"), &UsdReadOptions::default()).unwrap();
        assert_eq!(back.positions(), g.positions(), "{format:?}");
        assert_eq!(back.strand_offsets(), g.strand_offsets());
        assert_eq!(back.thickness(), g.thickness());
    }
}

#[test]
fn a_centimetre_z_up_stage_with_a_transform_lands_in_metres_y_up() {
    let text = r#"#usda 1.0
(
    metersPerUnit = 0.01
    upAxis = "Z"
)
def Xform "World" (
)
{
    double3 xformOp:translate = (0, 0, 100)
    uniform token[] xformOpOrder = ["xformOp:translate"]
    def BasisCurves "Hair"
    {
        uniform token type = "linear"
        int[] curveVertexCounts = [2]
        point3f[] points = [(10, 20, 30), (10, 20, 0)]
    }
}
"#;
    let g = read(text, "cm.usda").unwrap();
    // (10, 20, 130) cm, Z up -> (0.1, 1.3, -0.2) m, Y up.
    assert!(
        close(g.positions()[0], [0.1, 1.3, -0.2]),
        "{:?}",
        g.positions()[0]
    );
    assert!(
        close(g.positions()[1], [0.1, 1.0, -0.2]),
        "{:?}",
        g.positions()[1]
    );
    assert!(g.thickness().is_none());
}

#[test]
fn catmull_rom_periodic_and_prim_selection() {
    let text = r#"#usda 1.0
(
    metersPerUnit = 1
)
def Scope "A"
{
    def BasisCurves "Loop"
    {
        uniform token type = "cubic"
        uniform token basis = "catmullRom"
        uniform token wrap = "periodic"
        int[] curveVertexCounts = [4]
        point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        float[] widths = [0.001] (interpolation = "constant")
    }
}
def Scope "B"
{
    def BasisCurves "Other"
    {
        uniform token type = "linear"
        int[] curveVertexCounts = [2]
        point3f[] points = [(5, 0, 0), (6, 0, 0)]
        float[] widths = [0.002, 0.004] (interpolation = "vertex")
    }
}
"#;
    let all = read(text, "two.usda").unwrap();
    assert_eq!(all.strand_count(), 2);
    let only_a = UsdReadOptions {
        prim: Some("/A".into()),
        samples_per_segment: 2,
    };
    let a = parse_usd_groom(text.as_bytes(), Path::new("two.usda"), &only_a).unwrap();
    // 4 periodic segments x 2 samples, closed by repeating the first.
    assert_eq!(a.vertex_count(), 9);
    assert!(close(a.positions()[0], [1.0, 0.0, 0.0]));
    assert_eq!(a.positions()[0], a.positions()[8]);
    assert_eq!(a.thickness(), Some(&[0.001f32][..]));
    let b = UsdReadOptions {
        prim: Some("/B".into()),
        ..UsdReadOptions::default()
    };
    let b = parse_usd_groom(text.as_bytes(), Path::new("two.usda"), &b).unwrap();
    assert_eq!(b.thickness(), Some(&[0.003f32][..]));
    let missing = UsdReadOptions {
        prim: Some("/C".into()),
        ..UsdReadOptions::default()
    };
    let e = parse_usd_groom(text.as_bytes(), Path::new("two.usda"), &missing).unwrap_err();
    assert!(
        e.to_string().contains("two.usda") && e.to_string().contains("/C"),
        "{e}"
    );
}

fn samples(data: &dyn AbstractData, prop: &str) -> Vec<(f64, Value)> {
    let p = sdf::Path::new(prop).unwrap();
    match data.get_field(&p, "timeSamples").unwrap().into_owned() {
        Value::TimeSamples(s) => s,
        other => panic!("{prop}: {other:?}"),
    }
}

#[test]
fn a_48_frame_cache_holds_the_logged_states_exactly() {
    let g = log_groom(20, 8);
    let log = write_log(&g, 48, &LogOptions::default(), false);
    let frames: Vec<u64> = (0..48).collect();
    let mut bytes = Vec::new();
    for format in [UsdLayerFormat::Usdc, UsdLayerFormat::Usda] {
        let mut r = FrameLogReader::from_bytes(log.clone(), "run.mcap".as_ref()).unwrap();
        let cache = cache_from_log(&mut r, &frames, options(), 1e-4).unwrap();
        let out = cache.to_bytes(format, Path::new("run.usd")).unwrap();
        let data: Box<dyn AbstractData> = match format {
            UsdLayerFormat::Usdc => {
                Box::new(openusd::usdc::CrateData::open(Cursor::new(out.clone()), true).unwrap())
            }
            UsdLayerFormat::Usda => {
                Box::new(openusd::usda::parse(std::str::from_utf8(&out).unwrap()).unwrap())
            }
        };
        let points = samples(data.as_ref(), "/hair/curves.points");
        let velocities = samples(data.as_ref(), "/hair/curves.velocities");
        let extents = samples(data.as_ref(), "/hair/curves.extent");
        assert_eq!(
            (points.len(), velocities.len(), extents.len()),
            (48, 48, 48),
            "{format:?}"
        );
        let counts = data
            .get_field(
                &sdf::Path::new("/hair/curves.curveVertexCounts").unwrap(),
                "default",
            )
            .unwrap()
            .into_owned();
        let Value::IntVec(counts) = counts else {
            panic!("{counts:?}")
        };
        let total: i32 = counts.iter().sum();
        for ((t, p), (_, v)) in points.iter().zip(&velocities) {
            let frame = r.read_frame(*t as u64).unwrap();
            let (Value::Vec3fVec(p), Value::Vec3fVec(v)) = (p, v) else {
                panic!("{p:?}")
            };
            assert_eq!(p.len() as i32, total, "frame {t}");
            // The binary layer keeps every bit; text keeps every value (the
            // library's text writer prints -0 as 0, equal but not the same bits).
            let same = |a: &openusd::gf::Vec3f, b: &Vec3| match format {
                UsdLayerFormat::Usdc => {
                    [a.x, a.y, a.z].map(f32::to_bits) == [b.x, b.y, b.z].map(f32::to_bits)
                }
                UsdLayerFormat::Usda => [a.x, a.y, a.z] == [b.x, b.y, b.z],
            };
            assert!(
                p.iter().zip(&frame.positions).all(|(a, b)| same(a, b)),
                "{format:?} frame {t}"
            );
            assert!(
                v.iter().zip(&frame.velocities).all(|(a, b)| same(a, b)),
                "{format:?} frame {t}"
            );
        }
        let root = sdf::Path::abs_root();
        let meta = |k: &str| data.get_field(&root, k).unwrap().into_owned();
        assert_eq!(meta("timeCodesPerSecond"), Value::Double(24.0));
        assert_eq!(meta("startTimeCode"), Value::Double(0.0));
        assert_eq!(meta("endTimeCode"), Value::Double(47.0));
        assert_eq!(meta("upAxis"), Value::Token("Y".into()));
        assert_eq!(meta("metersPerUnit"), Value::Double(1.0));
        assert_eq!(meta("defaultPrim"), Value::Token("hair".into()));
        let interp = data
            .get_field(&sdf::Path::new("/hair/curves.widths").unwrap(), "interpolation")
            .unwrap()
            .into_owned();
        assert_eq!(interp, Value::Token("vertex".into()));
        if format == UsdLayerFormat::Usdc {
            bytes = out;
        }
    }
    // The same log gives the same bytes.
    let mut r = FrameLogReader::from_bytes(log, "run.mcap".as_ref()).unwrap();
    let again = cache_from_log(&mut r, &frames, options(), 1e-4).unwrap();
    assert_eq!(
        again
            .to_bytes(UsdLayerFormat::Usdc, Path::new("run.usdc"))
            .unwrap(),
        bytes
    );
    // And the importer reads the cache's first sample as a groom.
    let first = parse_usd_groom(&bytes, Path::new("run.usdc"), &UsdReadOptions::default()).unwrap();
    assert_eq!(first.positions(), r.read_frame(0).unwrap().positions.as_slice());
}

/// Pixar's USD reads a prim's children only as a token vector (value type
/// 41); `openusd` writes a token array, which the cache writer rewrites.
#[test]
fn cache_crate_files_store_children_as_token_vectors() {
    let g = log_groom(3, 4);
    let mut cache = UsdCache::new(g.strand_offsets(), g.thickness().unwrap(), options());
    cache.add_frame(0.0, g.positions(), None).unwrap();
    cache.set_head(
        hair_testkit::meshes::closed_sphere(Vec3::zeros(), 0.1, 4, 6),
        vec![(0.0, [0.0; 16])],
    );
    let bytes = cache.to_bytes(UsdLayerFormat::Usdc, Path::new("c.usdc")).unwrap();
    let file = openusd::usdc::CrateFile::open(Cursor::new(&bytes[..])).unwrap();
    let mut seen = 0;
    for f in &file.fields {
        if matches!(file.tokens[f.token_index].as_str(), "primChildren" | "properties") {
            assert_eq!((f.value_rep.0 >> 48) & 0xff, 41, "{}", file.tokens[f.token_index]);
            assert_eq!(f.value_rep.0 >> 63, 0);
            seen += 1;
        }
    }
    assert!(seen >= 2, "{seen}");
    // Still a valid layer for the library, with every prim in place.
    let back = parse_usd_groom(&bytes, Path::new("c.usdc"), &UsdReadOptions::default()).unwrap();
    assert_eq!(back.positions(), g.positions());
    let head = UsdReadOptions {
        prim: Some("/hair/head".into()),
        ..UsdReadOptions::default()
    };
    assert!(
        !parse_usd_mesh(&bytes, Path::new("c.usdc"), &head)
            .unwrap()
            .triangles
            .is_empty()
    );
}

const MESH: &str = r#"#usda 1.0
(
    metersPerUnit = 1
)
def Mesh "Head"
{
    int[] faceVertexCounts = [4, 3]
    int[] faceVertexIndices = [0, 1, 2, 3, 0, 2, 4]
    point3f[] points.timeSamples = {
        1: [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1)],
        2: [(0, 1, 0), (1, 1, 0), (1, 2, 0), (0, 2, 0), (0, 1, 1)],
    }
}
"#;

#[test]
fn meshes_fan_their_faces_and_keep_their_samples() {
    let m = parse_usd_mesh(
        MESH.as_bytes(),
        Path::new("head.usda"),
        &UsdReadOptions::default(),
    )
    .unwrap();
    assert_eq!(m.triangles, [[0, 1, 2], [0, 2, 3], [0, 2, 4]]);
    assert_eq!(m.vertices.len(), 5);
    let a = parse_usd_mesh_animation(
        MESH.as_bytes(),
        Path::new("head.usda"),
        &UsdReadOptions::default(),
    )
    .unwrap();
    assert_eq!(a.triangles, m.triangles);
    assert_eq!(a.samples.len(), 2);
    assert_eq!(a.samples[0].0, 1.0);
    assert_eq!(a.samples[1].1[4], Vec3::new(0.0, 1.0, 1.0));
    assert_eq!(a.time_codes_per_second, 24.0);
}

/// Stages that must be refused, the prim the error names and a phrase of it.
const BAD: &[(&str, &str, &str)] = &[
    (
        "def Xform \"World\" {}\ndef Mesh \"M\" {}",
        "/",
        "no BasisCurves prim here (prim types found: Mesh, Xform)",
    ),
    (
        "def BasisCurves \"H\" { uniform token type = \"linear\"\n int[] curveVertexCounts = [2, 2]\n point3f[] points = [(0,0,0), (0,1,0), (0,2,0)] }",
        "/H",
        "curveVertexCounts sum to 4 but points has 3 entries",
    ),
    (
        "def BasisCurves \"H\" { uniform token type = \"linear\"\n int[] curveVertexCounts = [2]\n point3f[] points = [(0,0,0), (0,1,0)]\n float[] widths = [1, 2, 3] }",
        "/H",
        "widths has 3 values but vertex interpolation needs 2",
    ),
    (
        "def BasisCurves \"H\" { uniform token type = \"linear\"\n int[] curveVertexCounts = [2] }",
        "/H",
        "no points attribute",
    ),
    (
        "def BasisCurves \"H\" { uniform token type = \"linear\"\n int[] curveVertexCounts = [2]\n point3f[] points = [(0,0,0), (0,nan,0)] }",
        "/H",
        "not finite",
    ),
    (
        "def BasisCurves \"H\" { int[] curveVertexCounts = [4]\n point3f[] points = [(0,0,0), (0,1,0), (0,2,0), (0,3,0)] }",
        "/H",
        "cubic basis \"bezier\" is not read",
    ),
    (
        "def BasisCurves \"H\" { uniform token type = \"cubic\"\n uniform token basis = \"bspline\"\n int[] curveVertexCounts = [3]\n point3f[] points = [(0,0,0), (0,1,0), (0,2,0)] }",
        "/H",
        "needs at least 4",
    ),
    (
        "def BasisCurves \"H\" { uniform token type = \"linear\"\n int[] curveVertexCounts = [2]\n point3f[] points = [(0,0,0), (0,1,0)]\n double3 xformOp:shear = (1, 2, 3)\n uniform token[] xformOpOrder = [\"xformOp:shear\"] }",
        "/H",
        "is not a transform this reader composes",
    ),
    (
        "def BasisCurves \"H\" ( references = @other.usda@ ) { uniform token type = \"linear\" }",
        "/",
        "only the file given is read",
    ),
];

#[test]
fn bad_stages_are_refused_naming_file_and_prim() {
    for (body, prim, phrase) in BAD {
        let text = format!("#usda 1.0\n(\n    metersPerUnit = 1\n)\n{body}\n");
        let e = read(&text, "bad.usda").unwrap_err().to_string();
        assert!(e.starts_with("bad.usda"), "{e}");
        assert!(e.contains(&format!("USD prim {prim}:")), "{prim}: {e}");
        assert!(e.contains(phrase), "{phrase}: {e}");
    }
    let mesh = "#usda 1.0\ndef Mesh \"M\" { int[] faceVertexCounts = [3]\n int[] faceVertexIndices = [0, 1, 7]\n point3f[] points = [(0,0,0), (1,0,0), (0,1,0)] }\n";
    let e = parse_usd_mesh(mesh.as_bytes(), Path::new("m.usda"), &UsdReadOptions::default()).unwrap_err();
    let e = e.to_string();
    assert!(
        e.starts_with("m.usda") && e.contains("/M") && e.contains("vertex 7"),
        "{e}"
    );
}

#[test]
fn truncated_and_corrupt_usdc_are_refused() {
    let g = log_groom(4, 5);
    let mut cache = UsdCache::new(g.strand_offsets(), g.thickness().unwrap(), options());
    cache.add_frame(0.0, g.positions(), None).unwrap();
    let bytes = cache.to_bytes(UsdLayerFormat::Usdc, Path::new("c.usdc")).unwrap();
    for cut in [0, 8, 88, bytes.len() / 2, bytes.len() - 1] {
        let e = parse_usd_groom(&bytes[..cut], Path::new("c.usdc"), &UsdReadOptions::default()).unwrap_err();
        assert!(e.to_string().starts_with("c.usdc"), "{e}");
    }
    let mut flipped = bytes.clone();
    for b in flipped.iter_mut().skip(88).step_by(7) {
        *b ^= 0x5a;
    }
    let r = std::panic::catch_unwind(|| {
        parse_usd_groom(&flipped, Path::new("c.usdc"), &UsdReadOptions::default())
    });
    assert!(r.is_ok(), "a corrupt file panicked");
}
