//! Robustness of every groom and mesh parser: each real file in
//! `../shared/data` is flipped, truncated, extended, spliced and overwritten
//! many thousands of times (deterministically), and every result must be a
//! typed error or a valid parse, never a panic. An absurd header count is
//! refused before allocating (were it not, the allocation itself would abort
//! the test process).
//!
//! `HAIR_IO_MUTATIONS=N` sets the count per small input (default 10,000 per
//! format); big files get a tenth of it.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use hair_core::Groom;
use hair_io::{IoError, parse_cyhair, parse_obj_mesh, parse_obj_polylines, parse_tfx, parse_tfxmesh};
use hair_testkit::data::data_dir;
use hair_testkit::mutation::{Rng, mutate};

/// Runs `count` mutations of `base` through `parse`, checking that an `Ok`
/// passes `check`. Returns (ok, err) counts.
fn fuzz<T>(
    name: &str,
    base: &[u8],
    count: usize,
    seed: u64,
    header_len: usize,
    parse: impl Fn(&[u8]) -> Result<T, IoError>,
    check: impl Fn(&T) -> bool,
) -> (usize, usize) {
    let mut rng = Rng(seed);
    let (mut ok, mut err) = (0, 0);
    for i in 0..count {
        let input = mutate(base, &mut rng, Some(header_len));
        match catch_unwind(AssertUnwindSafe(|| parse(&input))) {
            Ok(Ok(v)) => {
                assert!(
                    check(&v),
                    "{name}: mutation {i} (seed {seed}) parsed to an invalid result"
                );
                ok += 1;
            }
            Ok(Err(e)) => {
                // Errors name the file.
                assert!(e.to_string().starts_with(name), "{e}");
                err += 1;
            }
            Err(_) => panic!("{name}: mutation {i} (seed {seed}) panicked"),
        }
    }
    println!("{name}: {count} mutations, {ok} parsed, {err} refused");
    (ok, err)
}

/// [`fuzz`] with a mutation of the caller's choosing.
#[cfg(feature = "usd")]
fn fuzz_with<T>(
    name: &str,
    base: &[u8],
    count: usize,
    seed: u64,
    mutate: impl Fn(&[u8], &mut Rng) -> Vec<u8>,
    parse: impl Fn(&[u8]) -> Result<T, IoError>,
    check: impl Fn(&T) -> bool,
) -> (usize, usize) {
    let mut rng = Rng(seed);
    let (mut ok, mut err) = (0, 0);
    for i in 0..count {
        let input = mutate(base, &mut rng);
        match catch_unwind(AssertUnwindSafe(|| parse(&input))) {
            Ok(Ok(v)) => {
                assert!(
                    check(&v),
                    "{name}: mutation {i} (seed {seed}) parsed to an invalid result"
                );
                ok += 1;
            }
            Ok(Err(e)) => {
                assert!(e.to_string().starts_with(name), "{e}");
                err += 1;
            }
            Err(_) => panic!("{name}: mutation {i} (seed {seed}) panicked"),
        }
    }
    println!("{name}: {count} mutations, {ok} parsed, {err} refused");
    (ok, err)
}

/// Mutations per small input: `HAIR_IO_MUTATIONS` or `default`.
fn mutation_count(default: usize) -> usize {
    hair_testkit::mutation::mutation_count("HAIR_IO_MUTATIONS", default)
}

fn groom_ok(g: &Groom) -> bool {
    g.validate(hair_io::READ_MIN_SEGMENT).is_ok()
}

fn mesh_ok(m: &hair_core::TriangleMesh) -> bool {
    m.first_bad_triangle().is_none() && m.vertices.iter().all(|v| v.iter().all(|c| c.is_finite()))
}

#[test]
fn tfx_mutations_never_panic() {
    let Some(d) = data_dir() else { return };
    let n = mutation_count(10_000);
    for (file, count, seed) in [
        ("sintel/sintel_lite_emit001_hair.tfx", n, 1),
        ("tressfx4_ratboy/Ratboy_mohawk.tfx", n / 20, 2),
        // The full groom parses in about 0.2 s: a few mutations of it show a
        // large file is handled like the small ones, the rest go to those.
        ("sintel/SintelHairOriginal-sintel_hair.16points.tfx", n / 500, 3),
    ] {
        let base = std::fs::read(d.join(file)).unwrap();
        let name = Path::new(file);
        let (_, err) = fuzz(file, &base, count, seed, 160, |b| parse_tfx(b, name), groom_ok);
        assert!(err > 0, "some mutations must be refused");
    }
}

#[test]
fn tfx3_mutations_never_panic() {
    // No public TressFX 3 file is in the data set: convert the emitter.
    let Some(d) = data_dir() else { return };
    let g = hair_io::load_groom(d.join("sintel/sintel_lite_emit001_hair.tfx")).unwrap();
    let base = formats_support::tfx3_bytes(&g, true);
    assert_eq!(
        parse_tfx(&base, Path::new("v3.tfx")).unwrap().positions(),
        g.positions()
    );
    fuzz(
        "v3.tfx",
        &base,
        mutation_count(10_000) / 2,
        4,
        296,
        |b| parse_tfx(b, Path::new("v3.tfx")),
        groom_ok,
    );
}

#[test]
fn cyhair_mutations_never_panic() {
    let Some(d) = data_dir() else { return };
    let n = mutation_count(10_000);
    for (file, count, seed) in [
        ("derived/sintel_lite_emit001.hair", n, 5),
        ("derived/ratboy_mohawk_noseg.hair", n / 20, 6),
    ] {
        let base = std::fs::read(d.join(file)).unwrap();
        let name = Path::new(file);
        fuzz(file, &base, count, seed, 128, |b| parse_cyhair(b, name), groom_ok);
    }
}

#[test]
fn obj_mutations_never_panic() {
    let Some(d) = data_dir() else { return };
    let n = mutation_count(10_000);
    let collider = std::fs::read(d.join("sintel/sintel-collider.obj")).unwrap();
    // The bulk runs on an excerpt of the real file (text parsing is the
    // slow part), a share on the whole files.
    let excerpt = formats_support::obj_excerpt(&collider, 60);
    let m = parse_obj_mesh(&excerpt, Path::new("excerpt.obj")).unwrap();
    assert_eq!(m.vertices.len(), 60);
    assert!(!m.triangles.is_empty());
    fuzz(
        "excerpt.obj",
        &excerpt,
        n,
        7,
        4096,
        |b| parse_obj_mesh(b, Path::new("excerpt.obj")),
        mesh_ok,
    );
    for (file, count, seed) in [
        ("sintel/sintel-collider.obj", n / 20, 8),
        ("sintel/sintel.obj", n / 200, 9),
    ] {
        let base = std::fs::read(d.join(file)).unwrap();
        let name = Path::new(file);
        fuzz(
            file,
            &base,
            count,
            seed,
            4096,
            |b| parse_obj_mesh(b, name),
            mesh_ok,
        );
    }
    // Polylines: 20 strands of the emitter written as OBJ.
    let g = hair_io::load_groom(d.join("sintel/sintel_lite_emit001_hair.tfx")).unwrap();
    let g = Groom::from_strands(g.strands().take(20).map(|s| s.positions.to_vec())).unwrap();
    let mut base = Vec::new();
    hair_io::write_obj_polylines(&g, &mut base).unwrap();
    fuzz(
        "lines.obj",
        &base,
        n / 4,
        9,
        4096,
        |b| parse_obj_polylines(b, Path::new("lines.obj")),
        groom_ok,
    );
}

#[test]
fn tfxmesh_mutations_never_panic() {
    let Some(d) = data_dir() else { return };
    let n = mutation_count(10_000);
    let full = std::fs::read(d.join("tressfx4_ratboy/Ratboy_body.tfxmesh")).unwrap();
    // A small excerpt of the real file keeps 10k mutations fast: all bones,
    // the first 400 vertices and the triangles among them.
    let base = formats_support::tfxmesh_excerpt(&full, 60);
    let m = parse_tfxmesh(&base, Path::new("excerpt.tfxmesh")).unwrap();
    assert_eq!(m.vertices.len(), 60);
    assert!(!m.triangles.is_empty());
    fuzz(
        "excerpt.tfxmesh",
        &base,
        n,
        10,
        4096,
        |b| parse_tfxmesh(b, Path::new("excerpt.tfxmesh")),
        mesh_ok,
    );
    fuzz(
        "full.tfxmesh",
        &full,
        n / 500,
        11,
        4096,
        |b| parse_tfxmesh(b, Path::new("full.tfxmesh")),
        mesh_ok,
    );
}

/// The USD readers (text and binary layers, curves and meshes). A panic
/// inside the library is caught by the reader and reported as an error
/// ("the USD reader failed"); the count of those is printed.
#[cfg(feature = "usd")]
#[test]
fn usd_mutations_never_panic() {
    use hair_io::{UsdCache, UsdCacheOptions, UsdCurveBasis, UsdLayerFormat, UsdReadOptions};
    let n = mutation_count(10_000) / 5;
    let opts = UsdReadOptions::default();
    let hand =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/hand_groom.usda")).unwrap();
    let g = match hair_testkit::data::groom("sintel/sintel_lite_emit001_hair.tfx") {
        Some(g) => g.select_strands(0..20),
        None => hair_testkit::logs::log_groom(20, 8),
    };
    let widths = vec![1e-4; g.strand_count()];
    let mut cache = UsdCache::new(
        g.strand_offsets(),
        &widths,
        UsdCacheOptions {
            frames_per_second: 24.0,
            basis: UsdCurveBasis::BsplinePinned,
        },
    );
    for f in 0..3 {
        cache
            .add_frame(f as f64, g.positions(), Some(g.positions()))
            .unwrap();
    }
    let usdc = cache
        .to_bytes(UsdLayerFormat::Usdc, Path::new("cache.usdc"))
        .unwrap();
    let mesh = b"#usda 1.0\n(\n    metersPerUnit = 1\n)\ndef Mesh \"M\"\n{\n    int[] faceVertexCounts = [4, 3]\n    int[] faceVertexIndices = [0, 1, 2, 3, 0, 2, 4]\n    point3f[] points.timeSamples = {\n        1: [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1)],\n        2: [(0, 1, 0), (1, 1, 0), (1, 2, 0), (0, 2, 0), (0, 1, 1)],\n    }\n}\n".to_vec();
    let caught = std::cell::Cell::new(0usize);
    let count_caught = |e: &IoError| {
        if e.to_string().contains("the USD reader failed") {
            caught.set(caught.get() + 1);
        }
    };
    let opts = &opts;
    let count_caught = &count_caught;
    let groom = |name: &'static str| {
        move |b: &[u8]| {
            let r = hair_io::parse_usd_groom(b, Path::new(name), opts);
            if let Err(e) = &r {
                count_caught(e);
            }
            r
        }
    };
    fuzz("hand.usda", &hand, n, 20, 64, groom("hand.usda"), groom_ok);
    // Binary: truncations and splices only. openusd 0.6.0's crate reader
    // allocates whatever an array or section count says before reading it,
    // so a count corrupted to an absurd value aborts the process (an
    // allocation failure cannot be caught); see the README's USD section.
    fuzz_with(
        "cache.usdc",
        &usdc,
        n,
        21,
        |b, rng| {
            let mut b = b.to_vec();
            match rng.below(2) {
                0 => b.truncate(rng.below(b.len())),
                _ => {
                    let from = rng.below(b.len());
                    let to = (from + 1 + rng.below(64)).min(b.len());
                    b.drain(from..to);
                }
            }
            b
        },
        groom("cache.usdc"),
        groom_ok,
    );
    fuzz(
        "mesh.usda",
        &mesh,
        n,
        22,
        64,
        |b| {
            let r = hair_io::parse_usd_mesh_animation(b, Path::new("mesh.usda"), opts);
            if let Err(e) = &r {
                count_caught(e);
            }
            r
        },
        |a| {
            a.samples
                .iter()
                .all(|(_, p)| p.iter().all(|v| v.iter().all(|c| c.is_finite())))
        },
    );
    println!(
        "USD: {} panics inside the library caught and reported",
        caught.get()
    );
}

/// Mutations of real grooms written to disk, with absurd counts put in
/// otherwise valid headers and the file extended (sparsely) to sizes up to
/// 64 GiB: reading from disk must refuse them from the header, never read
/// them whole, and never panic.
#[test]
fn groom_files_with_absurd_sizes_never_panic() {
    let Some(d) = data_dir() else { return };
    let n = mutation_count(10_000) / 50;
    let emitter = std::fs::read(d.join("sintel/sintel_lite_emit001_hair.tfx")).unwrap();
    let g = parse_tfx(&emitter, Path::new("emitter.tfx")).unwrap();
    let cyhair = std::fs::read(d.join("derived/sintel_lite_emit001.hair")).unwrap();
    let dir = hair_testkit::files::scratch("mutation", "sizes");
    // (file name, bytes, header length, count fields)
    let inputs: [(&str, Vec<u8>, usize, &[usize]); 3] = [
        ("v4.tfx", emitter, 160, &[4, 8, 12, 16, 20, 24, 28]),
        (
            "v3.tfx",
            formats_support::tfx3_bytes(&g, true),
            296,
            &[4, 8, 144, 148],
        ),
        ("c.hair", cyhair, 128, &[4, 8, 16]),
    ];
    let absurd = [
        u32::MAX,
        1 << 31,
        (hair_io::input::MAX_GROOM_VERTICES + 1) as u32,
        0,
    ];
    let mut rng = Rng(12);
    for (name, base, header_len, fields) in inputs {
        let path = dir.join(name);
        let (mut ok, mut err) = (0, 0);
        for i in 0..n {
            let mut input = mutate(&base, &mut rng, Some(header_len));
            if input.len() >= header_len && rng.below(2) == 0 {
                let at = fields[rng.below(fields.len())];
                let v = absurd[rng.below(absurd.len())];
                input[at..at + 4].copy_from_slice(&v.to_le_bytes());
            }
            std::fs::write(&path, &input).unwrap();
            // No header can announce 64 GiB (at most 2^32 + 2^24 vertices x
            // 48 bytes), so that size is always refused; sizes a header could
            // cover (2 GiB) are left out, as reading them is legitimate but slow.
            let extra = [0, 1, 4097, 1 << 36][rng.below(4)];
            let file = std::fs::OpenOptions::new().write(true).open(&path).unwrap();
            file.set_len(input.len() as u64 + extra).unwrap();
            match catch_unwind(AssertUnwindSafe(|| hair_io::load_groom(&path))) {
                Ok(Ok(g)) => {
                    assert!(groom_ok(&g), "{name}: mutation {i} read to an invalid groom");
                    assert!(extra < 1 << 36, "{name}: mutation {i} read a 64 GiB file");
                    ok += 1;
                }
                Ok(Err(e)) => {
                    assert_eq!(e.path, path, "{e}");
                    err += 1;
                }
                Err(_) => panic!("{name}: mutation {i} panicked"),
            }
        }
        println!("{name} on disk: {n} mutations, {ok} read, {err} refused");
        assert!(err > 0);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Helpers that build inputs from real files.
mod formats_support {
    use hair_core::Groom;

    /// A TressFX 3 file of a uniform groom (296-byte header, 3 x f32 positions,
    /// per-strand thickness 1).
    pub fn tfx3_bytes(g: &Groom, with_thickness: bool) -> Vec<u8> {
        let n = g.strand_count() as u32;
        let v = g.strand(0).len() as u32;
        let mut h = vec![0u8; 296];
        let mut put = |at: usize, x: u32| h[at..at + 4].copy_from_slice(&x.to_le_bytes());
        put(0, 3.0f32.to_bits());
        put(4, n);
        put(8, v);
        put(144, 296);
        if with_thickness {
            put(148, 296 + 12 * n * v);
        }
        for p in g.positions() {
            for c in p.iter() {
                h.extend_from_slice(&c.to_le_bytes());
            }
        }
        if with_thickness {
            for _ in 0..n {
                h.extend_from_slice(&1.0f32.to_le_bytes());
            }
        }
        h
    }

    /// The first `keep` vertices of an OBJ file and the faces among them
    /// (texture and normal lines dropped; face corners keep their `i/t/n` form).
    pub fn obj_excerpt(full: &[u8], keep: usize) -> Vec<u8> {
        let text = std::str::from_utf8(full).unwrap();
        let mut out = String::new();
        let mut v = 0;
        for line in text.lines() {
            let mut tok = line.split_whitespace();
            let keep_line = match tok.next() {
                Some("v") => {
                    v += 1;
                    v <= keep
                }
                Some("f") => tok.all(|t| {
                    t.split('/')
                        .next()
                        .and_then(|i| i.parse::<usize>().ok())
                        .is_some_and(|i| i <= keep)
                }),
                Some("vn" | "vt") => false,
                _ => true,
            };
            if keep_line {
                out.push_str(line);
                out.push('\n');
            }
        }
        out.into_bytes()
    }

    /// The bones, the first `keep` vertices and the triangles among them.
    pub fn tfxmesh_excerpt(full: &[u8], keep: usize) -> Vec<u8> {
        let text = std::str::from_utf8(full).unwrap();
        let mut out = String::new();
        let mut section = "";
        let mut tris = Vec::new();
        for line in text.lines() {
            let first = line.split_whitespace().next().unwrap_or("");
            match first {
                "numOfBones" => section = "bones",
                "numOfVertices" => {
                    section = "vertices";
                    out.push_str(&format!("numOfVertices {keep}\n"));
                    continue;
                }
                "numOfTriangles" => {
                    section = "triangles";
                    continue;
                }
                _ => {}
            }
            match section {
                "vertices" if !first.starts_with('#') => {
                    if first.parse::<usize>().is_ok_and(|i| i < keep) {
                        out.push_str(line);
                        out.push('\n');
                    }
                }
                "triangles" if !first.starts_with('#') => {
                    let ix: Vec<usize> = line
                        .split_whitespace()
                        .skip(1)
                        .filter_map(|t| t.parse().ok())
                        .collect();
                    if ix.len() == 3 && ix.iter().all(|&i| i < keep) {
                        tris.push(format!("{} {} {} {}", tris.len(), ix[0], ix[1], ix[2]));
                    }
                }
                _ => {
                    out.push_str(line);
                    out.push('\n');
                }
            }
        }
        out.push_str(&format!("numOfTriangles {}\n", tris.len()));
        for t in tris {
            out.push_str(&t);
            out.push('\n');
        }
        out.into_bytes()
    }
}
