//! Format details on small hand-made files: layouts, flags, index forms, and
//! the error (kind and position) each kind of damage gives.

use std::path::Path;

use hair_core::{Groom, Vec3};
use hair_io::{
    ErrorKind, Location, TfxVersion, detect_tfx, parse_cyhair, parse_groom, parse_mesh, parse_obj_mesh,
    parse_obj_polylines, parse_tfx, parse_tfxmesh, write_cyhair,
};

use hair_testkit::mutation::put_u32 as put;
use hair_testkit::strands::two_strands;

/// A TressFX 4 file: header, positions with `w`, strand UVs.
fn tfx4(g: &Groom, pinned: &[bool]) -> Vec<u8> {
    let (n, v) = (g.strand_count() as u32, g.strand(0).len() as u32);
    let mut b = vec![0u8; 160];
    put(&mut b, 0, 4.0f32.to_bits());
    put(&mut b, 4, n);
    put(&mut b, 8, v);
    put(&mut b, 12, 160);
    put(&mut b, 16, 160 + 16 * n * v);
    for (p, &pin) in g.positions().iter().zip(pinned) {
        for c in [p.x, p.y, p.z, if pin { 0.0 } else { 1.0 }] {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b.extend(std::iter::repeat_n(0u8, 8 * n as usize));
    b
}

/// A TressFX 3 file: 296-byte header, 3 x f32 positions.
fn tfx3(g: &Groom, both_ends: bool) -> Vec<u8> {
    let (n, v) = (g.strand_count() as u32, g.strand(0).len() as u32);
    let mut b = vec![0u8; 296];
    put(&mut b, 0, 3.0f32.to_bits());
    put(&mut b, 4, n);
    put(&mut b, 8, v);
    put(&mut b, 16, both_ends as u32);
    put(&mut b, 144, 296);
    for p in g.positions() {
        for c in p.iter() {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b
}

#[test]
fn tfx4_w_zero_marks_pinned_vertices() {
    let g = two_strands();
    let pinned = [true, true, false, true, false, false];
    let b = tfx4(&g, &pinned);
    assert_eq!(detect_tfx(&b), Some(TfxVersion::V4));
    let r = parse_tfx(&b, Path::new("a.tfx")).unwrap();
    assert_eq!(r.positions(), g.positions());
    assert_eq!(r.pinned(), &pinned);
    assert_eq!(r.strand_offsets(), &[0, 3, 6]);
}

#[test]
fn tfx3_pins_roots_and_optionally_tips() {
    let g = two_strands();
    let r = parse_tfx(&tfx3(&g, false), Path::new("a.tfx")).unwrap();
    assert_eq!(r.positions(), g.positions());
    assert_eq!(r.pinned(), &[true, false, false, true, false, false]);
    let r = parse_tfx(&tfx3(&g, true), Path::new("a.tfx")).unwrap();
    assert_eq!(r.pinned(), &[true, false, true, true, false, true]);
}

#[test]
fn tfx_version_field_damaged_falls_back_to_the_layout_that_fits() {
    let g = two_strands();
    let mut b = tfx3(&g, false);
    put(&mut b, 0, 0); // version 0.0
    assert_eq!(detect_tfx(&b), Some(TfxVersion::V3));
    assert_eq!(
        parse_tfx(&b, Path::new("a.tfx")).unwrap().positions(),
        g.positions()
    );
    let mut b = tfx4(&g, &[true; 6]);
    put(&mut b, 0, 7.5f32.to_bits());
    assert_eq!(detect_tfx(&b), Some(TfxVersion::V4));
    put(&mut b, 4, 1000); // and now nothing fits
    let e = parse_tfx(&b, Path::new("a.tfx")).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::BadMagic { .. }), "{e}");
}

#[test]
fn absurd_counts_are_refused_before_allocating() {
    let g = two_strands();
    for (name, mut b, at, parse) in [
        (
            "a.tfx",
            tfx4(&g, &[true; 6]),
            4,
            parse_tfx as fn(&[u8], &Path) -> _,
        ),
        ("b.tfx", tfx3(&g, false), 4, parse_tfx),
        ("c.hair", cyhair(&g), 8, parse_cyhair),
    ] {
        put(&mut b, at, u32::MAX);
        if name == "a.tfx" {
            put(&mut b, 8, u32::MAX); // u32::MAX^2 x 16 bytes
        }
        let e = parse(&b, Path::new(name)).unwrap_err();
        assert!(
            matches!(
                e.kind,
                ErrorKind::PastEnd { .. } | ErrorKind::Header(_) | ErrorKind::BadMagic { .. }
            ),
            "{name}: {e}"
        );
        assert!(matches!(e.at, Location::Byte(_)), "{name}: {e}");
    }
}

#[test]
fn offsets_past_the_end_name_the_array_and_offset() {
    let g = two_strands();
    let mut b = tfx4(&g, &[true; 6]);
    let len = b.len() as u32;
    put(&mut b, 16, len - 4); // strand UVs start 4 bytes before the end
    let e = parse_tfx(&b, Path::new("a.tfx")).unwrap_err();
    assert!(
        matches!(
            e.kind,
            ErrorKind::PastEnd {
                what: "strand UVs",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(e.at, Location::Byte(b.len() as u64 - 4));
    assert!(e.to_string().starts_with("a.tfx at byte"), "{e}");
}

#[test]
fn truncated_header_is_reported() {
    let g = two_strands();
    let b = cyhair(&g);
    let e = parse_cyhair(&b[..100], Path::new("x.hair")).unwrap_err();
    assert!(
        matches!(
            e.kind,
            ErrorKind::Truncated {
                needed: 128,
                available: 100,
                ..
            }
        ),
        "{e}"
    );
    let e = parse_cyhair(b"HAI", Path::new("x.hair")).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::Truncated { .. }), "{e}");
    let e = parse_cyhair(b"ABCD but longer", Path::new("x.hair")).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::BadMagic { .. }), "{e}");
}

#[test]
fn nan_coordinate_is_reported_at_its_byte_offset() {
    let g = two_strands();
    let mut b = tfx4(&g, &[true; 6]);
    // strand 1, vertex 2 = vertex 5: y at 160 + 5 * 16 + 4
    put(&mut b, 160 + 5 * 16 + 4, f32::NAN.to_bits());
    let e = parse_tfx(&b, Path::new("a.tfx")).unwrap_err();
    assert_eq!(e.at, Location::Byte(160 + 5 * 16), "{e}");
    assert!(
        matches!(
            e.kind,
            ErrorKind::Groom(hair_core::GroomError::NonFinite {
                strand: 1,
                vertex: 2,
                ..
            })
        ),
        "{e}"
    );
    let mut b = cyhair(&g);
    let at = 128 + 2 * 2 + 4 * 12;
    put(&mut b, at, f32::INFINITY.to_bits());
    let e = parse_cyhair(&b, Path::new("a.hair")).unwrap_err();
    assert_eq!(e.at, Location::Byte(at as u64), "{e}");
}

fn cyhair(g: &Groom) -> Vec<u8> {
    let mut b = Vec::new();
    write_cyhair(g, &mut b).unwrap();
    b
}

#[test]
fn cyhair_round_trip_keeps_thickness() {
    let g = two_strands();
    let g = Groom::new(
        g.positions().to_vec(),
        g.strand_offsets().to_vec(),
        g.pinned().to_vec(),
        Some(vec![0.5, 0.25]),
    )
    .unwrap();
    let back = parse_cyhair(&cyhair(&g), Path::new("t.hair")).unwrap();
    assert_eq!(back, g);
}

/// A cyHair file with every array (and the given segments array or none).
fn cyhair_all_arrays(g: &Groom, with_segments: bool, d_segments: u32) -> Vec<u8> {
    let mut b = vec![0u8; 128];
    b[..4].copy_from_slice(b"HAIR");
    put(&mut b, 4, g.strand_count() as u32);
    put(&mut b, 8, g.vertex_count() as u32);
    put(&mut b, 12, if with_segments { 31 } else { 30 });
    put(&mut b, 16, d_segments);
    if with_segments {
        for s in g.strands() {
            b.extend_from_slice(&(s.len() as u16 - 1).to_le_bytes());
        }
    }
    for p in g.positions() {
        for c in p.iter() {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    // thickness tapering 0.3, 0.2, 0.1 along each strand
    for s in g.strands() {
        for i in 0..s.len() {
            b.extend_from_slice(&(0.3 - 0.1 * i as f32).to_le_bytes());
        }
    }
    b.extend(std::iter::repeat_n(0u8, g.vertex_count() * 4)); // transparency
    b.extend(std::iter::repeat_n(0u8, g.vertex_count() * 12)); // colour
    b
}

#[test]
fn cyhair_all_array_flags_and_default_segments() {
    let g = two_strands();
    for with_segments in [true, false] {
        let r = parse_cyhair(&cyhair_all_arrays(&g, with_segments, 2), Path::new("a.hair")).unwrap();
        assert_eq!(r.positions(), g.positions());
        assert_eq!(r.strand_offsets(), g.strand_offsets());
        assert_eq!(r.thickness(), Some(&[0.3f32, 0.3][..]), "root thickness");
        assert_eq!(r.pinned(), g.pinned());
    }
    // A wrong default segment count cannot cover the points.
    let e = parse_cyhair(&cyhair_all_arrays(&g, false, 3), Path::new("a.hair")).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::Header(_)), "{e}");
    // Trailing bytes mean the header's counts are wrong.
    let mut b = cyhair(&g);
    b.push(0);
    assert!(parse_cyhair(&b, Path::new("a.hair")).is_err());
}

#[test]
fn cyhair_writer_refuses_unrepresentable_strands() {
    let long: Vec<Vec3> = (0..70_000).map(|i| Vec3::new(0.0, i as f32, 0.0)).collect();
    let g = Groom::from_strands([long]).unwrap();
    let e = write_cyhair(&g, Vec::new()).unwrap_err();
    assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
}

#[test]
fn obj_faces_fan_negative_indices_and_corner_forms() {
    let text = b"# quad and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n\
f 1/1/1 2/1/1 3/1/1 4/1/1\nv 2 2 2 1.0\r\nf -1//1 -2//1 -3//1\ng x\nusemtl m\nf 1 3 5\n";
    let m = parse_obj_mesh(text, Path::new("m.obj")).unwrap();
    assert_eq!(m.vertices.len(), 5);
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [4, 3, 2], [0, 2, 4]]);
    assert_eq!(m.normals, None);
}

#[test]
fn obj_errors_carry_line_numbers() {
    let cases: [(&[u8], usize, &str); 6] = [
        (b"v 0 0 0\nv 1 0 0\nf 1 2 3\n", 3, "out of range"),
        (b"v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 -4 2\n", 5, "out of range"),
        (b"v 0 0\n", 1, "missing"),
        (b"v 0 0 0\nv nan 0 0\n", 2, "not finite"),
        (b"v 0 0 0\nv 1 0 0\nf 1 2\n", 3, "3 corners"),
        (b"v 0 0 0\nf 1 0 1\n", 2, "out of range"),
    ];
    for (text, line, what) in cases {
        let e = parse_obj_mesh(text, Path::new("m.obj")).unwrap_err();
        assert_eq!(e.at, Location::Line(line), "{e}");
        assert!(e.to_string().contains(what), "{e}");
        assert!(e.to_string().starts_with(&format!("m.obj:{line}:")), "{e}");
    }
}

#[test]
fn obj_polylines_read_strands_and_round_trip() {
    let text = b"v 0 0 0\nv 0 -1 0\nv 0 -2 0\nv 1 0 0\nv 1 -1 0\nl 1 2 3\nl 4/1 -1/2\n";
    let g = parse_obj_polylines(text, Path::new("l.obj")).unwrap();
    assert_eq!(g.strand_offsets(), &[0, 3, 5]);
    assert_eq!(g.pinned(), &[true, false, false, true, false]);
    let mut out = Vec::new();
    hair_io::write_obj_polylines(&two_strands(), &mut out).unwrap();
    assert_eq!(parse_groom(&out, Path::new("x.obj")).unwrap(), two_strands());
    // A one-vertex polyline is not a strand.
    let e = parse_obj_polylines(b"v 0 0 0\nv 1 1 1\nl 1 2\nl 2\n", Path::new("l.obj")).unwrap_err();
    assert_eq!(e.at, Location::Line(4), "{e}");
}

#[test]
fn tfxmesh_reads_sections_and_refuses_bad_indices() {
    let ok = b"# mesh\nnumOfBones 1\n0 root\nnumOfVertices 3\n\
0 0 0 0 0 0 1 0 0 0 0 1 0 0 0\n1 1 0 0 0 0 1 0 0 0 0 1 0 0 0\n2 0 1 0 0 0 1 0 0 0 0 1 0 0 0\n\
numOfTriangles 1\n0 0 1 2\n";
    let m = parse_tfxmesh(ok, Path::new("m.tfxmesh")).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2]]);
    assert_eq!(m.normals.as_ref().unwrap()[1], Vec3::z());
    assert_eq!(
        parse_mesh(ok, Path::new("m.bin")).unwrap(),
        m,
        "sniffed by content"
    );
    let text = std::str::from_utf8(ok).unwrap();
    for (bad, line, what) in [
        (text.replace("0 0 1 2\n", "0 0 1 3\n"), 9, "out of range"),
        (
            text.replace("numOfVertices 3", "numOfVertices 4000000000"),
            4,
            "file ends",
        ),
        (
            text.replace("2 0 1 0 0 0 1 0", "2 0 1 0 0 0 1 7"),
            7,
            "bone index 7",
        ),
        (
            text.replace("numOfTriangles 1\n0 0 1 2\n", ""),
            7,
            "numOfTriangles",
        ),
    ] {
        let e = parse_tfxmesh(bad.as_bytes(), Path::new("m.tfxmesh")).unwrap_err();
        assert_eq!(e.at, Location::Line(line), "{e}");
        assert!(e.to_string().contains(what), "{e}");
    }
}

#[test]
fn unknown_groom_format_is_an_error() {
    let e = parse_groom(b"hello", Path::new("x.txt")).unwrap_err();
    assert!(matches!(e.kind, ErrorKind::UnknownFormat(_)), "{e}");
    let e = hair_io::load_groom("/nonexistent/dir/x.tfx").unwrap_err();
    assert!(matches!(e.kind, ErrorKind::Io(_)), "{e}");
    let e = hair_io::save_groom(&two_strands(), "/tmp/x.usd").unwrap_err();
    assert!(matches!(e.kind, ErrorKind::UnknownFormat(_)), "{e}");
}

#[test]
fn tfx4_non_finite_inverse_mass_is_refused_at_its_vertex() {
    let g = two_strands();
    for w in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut b = tfx4(&g, &[true; 6]);
        // Strand 1, vertex 2: the sixth vertex, its fourth component.
        let at = 160 + 16 * 5 + 12;
        put(&mut b, at, w.to_bits());
        let e = parse_tfx(&b, Path::new("w.tfx")).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::Value(_)), "{e}");
        assert_eq!(e.at, Location::Byte(at as u64), "{e}");
        assert!(e.to_string().contains("strand 1, vertex 2"), "{e}");
    }
}

#[test]
fn grooms_of_no_strands_are_refused() {
    let g = two_strands();
    let empty = Groom::from_strands(Vec::<Vec<Vec3>>::new()).unwrap();
    let mut v4 = tfx4(&g, &[true; 6]);
    put(&mut v4, 4, 0);
    let mut v3 = tfx3(&g, false);
    put(&mut v3, 4, 0);
    v3.truncate(296);
    for (name, b) in [("a.tfx", v4), ("b.tfx", v3), ("c.hair", cyhair(&empty))] {
        let e = parse_groom(&b, Path::new(name)).unwrap_err();
        assert!(e.to_string().contains("0 strands"), "{name}: {e}");
        assert_eq!(e.at, Location::Byte(4), "{name}: {e}");
    }
    let e = parse_obj_polylines(b"v 0 0 0\nv 0 1 0\n", Path::new("d.obj")).unwrap_err();
    assert!(e.to_string().contains("no polylines"), "{e}");
}

/// With no vertices per strand no array bounds the strand count; the
/// strand offsets of a billion strands alone would take 4 GB.
#[test]
fn strands_of_fewer_than_two_vertices_are_refused_before_allocating() {
    let g = two_strands();
    for per_strand in [0, 1] {
        let mut v4 = tfx4(&g, &[true; 6]);
        put(&mut v4, 4, 1 << 30);
        put(&mut v4, 8, per_strand);
        let mut v3 = tfx3(&g, false);
        put(&mut v3, 4, 1 << 30);
        put(&mut v3, 8, per_strand);
        for (name, b) in [("a.tfx", v4), ("b.tfx", v3)] {
            let e = parse_groom(&b, Path::new(name)).unwrap_err();
            assert!(e.to_string().contains("at least 2"), "{name}: {e}");
        }
    }
}
