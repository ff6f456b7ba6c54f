//! Reading files from disk without trusting their size: only regular files
//! are opened, binary grooms are read no further than their header
//! announces, and text is capped. Huge inputs are sparse files (set_len), so
//! they cost no disk; a reader that read them whole would take gigabytes of
//! memory and minutes, where these refuse them from the header.

use std::path::{Path, PathBuf};

use hair_core::Groom;
use hair_io::input::{self, MAX_GROOM_VERTICES, MAX_OBJ_BYTES, MAX_SCENE_BYTES, TFX_TRAILING_SLACK};
use hair_io::log::{FrameLogReader, LogOptions};
use hair_io::{ErrorKind, IoError, Location, load_groom, load_mesh, write_cyhair};
use hair_testkit::files::scratch;
use hair_testkit::logs::{log_groom, write_log};

const GIB: u64 = 1 << 30;

use hair_testkit::mutation::put_u32 as put;
use hair_testkit::strands::two_strands;

/// A TressFX 4 file of `g`: header and positions (roots pinned), nothing after.
fn tfx4(g: &Groom) -> Vec<u8> {
    let (n, v) = (g.strand_count() as u32, g.strand(0).len() as u32);
    let mut b = vec![0u8; 160];
    put(&mut b, 0, 4.0f32.to_bits());
    put(&mut b, 4, n);
    put(&mut b, 8, v);
    put(&mut b, 12, 160);
    for (i, p) in g.positions().iter().enumerate() {
        let w = if (i as u32).is_multiple_of(v) { 0.0 } else { 1.0 };
        for c in [p.x, p.y, p.z, w] {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b
}

/// A TressFX 3 file of `g`: 296-byte header and `3 x f32` positions.
fn tfx3(g: &Groom) -> Vec<u8> {
    let (n, v) = (g.strand_count() as u32, g.strand(0).len() as u32);
    let mut b = vec![0u8; 296];
    put(&mut b, 0, 3.0f32.to_bits());
    put(&mut b, 4, n);
    put(&mut b, 8, v);
    put(&mut b, 144, 296);
    for p in g.positions() {
        for c in p.iter() {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    b
}

fn cyhair(g: &Groom) -> Vec<u8> {
    let mut b = Vec::new();
    write_cyhair(g, &mut b).unwrap();
    b
}

/// Writes `bytes` to `dir/name`, then extends the file (sparsely) to `len`
/// bytes when given.
fn file(dir: &Path, name: &str, bytes: &[u8], len: Option<u64>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    if let Some(len) = len {
        std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(len)
            .unwrap();
    }
    path
}

fn assert_names(e: &IoError, path: &Path) {
    assert_eq!(e.path, path, "{e}");
    assert!(e.to_string().starts_with(&path.display().to_string()), "{e}");
}

#[cfg(unix)]
fn fifo(dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(name);
    let made = std::process::Command::new("mkfifo").arg(&path).status().unwrap();
    assert!(made.success());
    path
}

#[test]
fn only_regular_files_are_opened() {
    let dir = scratch("input", "kinds");
    let mut cases = vec![(dir.join("sub.tfx"), "a directory")];
    std::fs::create_dir(&cases[0].0).unwrap();
    #[cfg(unix)]
    {
        // Opening a FIFO with no writer would block the test forever.
        cases.push((fifo(&dir, "pipe.tfx"), "a FIFO"));
        cases.push((fifo(&dir, "pipe.mcap"), "a FIFO"));
        cases.push((fifo(&dir, "pipe.toml"), "a FIFO"));
        cases.push((PathBuf::from("/dev/zero"), "a character device"));
    }
    for (path, kind) in &cases {
        let errors = [
            load_groom(path).unwrap_err(),
            load_mesh(path).unwrap_err(),
            input::read_scene_text(path).unwrap_err(),
            input::read_capped(path, 16, "test file").unwrap_err(),
            FrameLogReader::open(path).unwrap_err(),
        ];
        for e in errors {
            assert_names(&e, path);
            assert!(
                matches!(e.kind, ErrorKind::NotRegularFile(k) if k == *kind),
                "{e}"
            );
            assert_eq!(e.at, Location::File);
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn huge_sparse_files_with_a_wrong_magic_are_refused_from_their_first_bytes() {
    let dir = scratch("input", "magic");
    for name in ["zero.tfx", "zero.hair", "zero.mcap", "zero"] {
        let path = file(&dir, name, &[], Some(2 * GIB));
        let e = if name.ends_with(".mcap") {
            FrameLogReader::open(&path).unwrap_err()
        } else {
            load_groom(&path).unwrap_err()
        };
        assert_names(&e, &path);
        match name {
            "zero" => assert!(matches!(e.kind, ErrorKind::UnknownFormat(_)), "{e}"),
            _ => assert!(matches!(e.kind, ErrorKind::BadMagic { .. }), "{e}"),
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn absurd_counts_in_a_valid_header_are_refused_before_reading_the_body() {
    let dir = scratch("input", "absurd");
    let g = two_strands();
    let mut cases = Vec::new();
    for (max, at) in [(u32::MAX, 4usize), (MAX_GROOM_VERTICES as u32 + 1, 8)] {
        let mut b = tfx4(&g);
        put(&mut b, at, max);
        cases.push((format!("v4-{at}.tfx"), b, 2 * GIB));
        let mut b = tfx3(&g);
        put(&mut b, at, max);
        cases.push((format!("v3-{at}.tfx"), b, 2 * GIB));
    }
    let mut b = cyhair(&g);
    put(&mut b, 8, u32::MAX);
    cases.push(("points.hair".into(), b, 128 * GIB));
    for (name, bytes, len) in cases {
        // The file is as long as the counts need (or longer): only the
        // limit on counts refuses it.
        let path = file(&dir, &name, &bytes, Some(len));
        let e = load_groom(&path).unwrap_err();
        assert_names(&e, &path);
        assert!(matches!(e.kind, ErrorKind::Header(_)), "{name}: {e}");
        assert!(
            e.to_string()
                .contains(&format!("more than the {MAX_GROOM_VERTICES}")),
            "{e}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_shorter_than_its_header_announces_is_truncated() {
    let dir = scratch("input", "short");
    let g = two_strands();
    for (name, bytes) in [("a.tfx", tfx4(&g)), ("b.tfx", tfx3(&g)), ("c.hair", cyhair(&g))] {
        let full = bytes.len() as u64;
        let path = file(&dir, name, &bytes[..bytes.len() - 5], None);
        let e = load_groom(&path).unwrap_err();
        assert_names(&e, &path);
        match e.kind {
            ErrorKind::Truncated {
                needed, available, ..
            } => {
                assert_eq!((needed, available), (full, full - 5), "{name}")
            }
            _ => panic!("{name}: {e}"),
        }
    }
    // A header announcing the most vertices allowed, in a file of a few
    // bytes more than the header.
    let mut b = tfx4(&g);
    put(&mut b, 4, (MAX_GROOM_VERTICES / 16) as u32);
    put(&mut b, 8, 16);
    let path = file(&dir, "big.tfx", &b, None);
    let e = load_groom(&path).unwrap_err();
    assert!(
        matches!(e.kind, ErrorKind::Truncated { needed, .. } if needed == 160 + 16 * MAX_GROOM_VERTICES),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_longer_than_its_header_announces_is_refused_past_the_slack() {
    let dir = scratch("input", "long");
    let g = two_strands();
    for (name, bytes, slack) in [
        ("a.tfx", tfx4(&g), TFX_TRAILING_SLACK),
        ("b.tfx", tfx3(&g), TFX_TRAILING_SLACK),
        ("c.hair", cyhair(&g), 0),
    ] {
        let announced = bytes.len() as u64;
        for extra in [1, TFX_TRAILING_SLACK, 2 * GIB] {
            let path = file(&dir, name, &bytes, Some(announced + extra));
            let read = load_groom(&path);
            if extra <= slack {
                assert_eq!(read.unwrap().positions(), g.positions(), "{name} + {extra}");
                continue;
            }
            let e = read.unwrap_err();
            assert_names(&e, &path);
            assert_eq!(e.at, Location::Byte(announced), "{e}");
            let says = format!(
                "the file is {} bytes but its header announces {announced}",
                announced + extra
            );
            assert!(e.to_string().contains(&says), "{name} + {extra}: {e}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn text_is_read_up_to_its_cap() {
    let dir = scratch("input", "text");
    let path = file(&dir, "s.toml", b"frames = 3\n", None);
    assert_eq!(input::read_text(&path, 11, "scene").unwrap(), "frames = 3\n");
    let e = input::read_text(&path, 10, "scene").unwrap_err();
    assert_names(&e, &path);
    assert!(
        matches!(
            e.kind,
            ErrorKind::TooLarge {
                size: 11,
                limit: 10,
                what: "scene"
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("11 bytes is over the limit of 10 bytes"),
        "{e}"
    );
    let bad = file(&dir, "bad.toml", b"a = \"\xff\"", None);
    let e = input::read_text(&bad, 100, "scene").unwrap_err();
    assert_eq!(e.at, Location::Byte(5), "{e}");
    // The real caps, on sparse files just over them.
    let scene = file(&dir, "big.toml", &[], Some(MAX_SCENE_BYTES + 1));
    let e = input::read_scene_text(&scene).unwrap_err();
    assert!(
        matches!(
            e.kind,
            ErrorKind::TooLarge {
                limit: MAX_SCENE_BYTES,
                ..
            }
        ),
        "{e}"
    );
    let obj = file(&dir, "big.obj", &[], Some(MAX_OBJ_BYTES + 1));
    for e in [load_mesh(&obj).unwrap_err(), load_groom(&obj).unwrap_err()] {
        assert!(
            matches!(
                e.kind,
                ErrorKind::TooLarge {
                    limit: MAX_OBJ_BYTES,
                    ..
                }
            ),
            "{e}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Offset of the Data End record (opcode 0x0F) of an MCAP file.
fn data_end(bytes: &[u8]) -> usize {
    let mut at = 8;
    while bytes[at] != 0x0F {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    at
}

#[test]
fn a_log_with_a_zero_filled_tail_recovers_its_frames_and_stops_at_the_zeros() {
    let dir = scratch("input", "log");
    let g = log_groom(3, 4);
    let bytes = write_log(&g, 6, &LogOptions::default(), false);
    let whole = FrameLogReader::from_bytes(bytes.clone(), Path::new("whole.mcap")).unwrap();
    // Cut before the Data End record (no summary), then pad with zeros to
    // 2 GiB, as a crash can leave a preallocated file.
    let data_end = data_end(&bytes);
    let path = file(&dir, "tail.mcap", &bytes[..data_end], Some(2 * GIB));
    let log = FrameLogReader::open(&path).unwrap();
    let rec = log.summary().recovered.clone().expect("recovered");
    assert!(rec.reason.contains("zero bytes from byte"), "{}", rec.reason);
    assert_eq!(rec.valid_bytes, data_end as u64);
    assert_eq!(log.frame_count(), whole.frame_count());
    // Only the magic, then zeros.
    let path = file(&dir, "magic.mcap", b"\x89MCAP0\r\n", Some(2 * GIB));
    let e = FrameLogReader::open(&path).unwrap_err();
    assert_names(&e, &path);
    assert!(e.to_string().contains("zero bytes from byte 8"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
