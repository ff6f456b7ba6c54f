//! The workspace's one `.npy` writer (NumPy format 1.0): little-endian
//! `f32`, C order, any shape. Density grids ([`crate::DenseArray`]), signed
//! distances and normals (hair-levelset) are all written through it, so
//! NumPy reads every export the same way.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::GridError;

/// The NumPy 1.0 header of a C-order `<f4` array of `shape`: magic, version,
/// header length, the dictionary, then spaces and a newline so the data
/// starts on a 64-byte boundary, as NumPy writes it.
fn npy_header(shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    // A 1-tuple needs its trailing comma to stay a tuple in Python.
    let shape_txt = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let dict = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // Magic (6) + version (2) + length (2) + dict + padding + '\n', to a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let mut text = dict.into_bytes();
    text.resize(unpadded.next_multiple_of(64) - 10 - 1, b' ');
    text.push(b'\n');
    let mut header = Vec::with_capacity(10 + text.len());
    header.extend_from_slice(b"\x93NUMPY\x01\x00");
    header.extend_from_slice(&(text.len() as u16).to_le_bytes());
    header.extend_from_slice(&text);
    header
}

/// Writes `data` as a `.npy` array of `shape` (C order: the last axis
/// fastest) to `w`, then flushes it. Fails with
/// [`std::io::ErrorKind::InvalidInput`], before writing anything, when
/// `shape` does not hold exactly `data.len()` values.
pub fn write_npy<W: Write>(mut w: W, shape: &[usize], data: &[f32]) -> std::io::Result<()> {
    let count = shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    if count != Some(data.len()) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("shape {shape:?} does not hold {} values", data.len()),
        ));
    }
    w.write_all(&npy_header(shape))?;
    let mut buf = Vec::with_capacity(data.len().min(1 << 18) * 4);
    for chunk in data.chunks(1 << 18) {
        buf.clear();
        chunk.iter().for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
        w.write_all(&buf)?;
    }
    w.flush()
}

/// [`write_npy`] to the file `path`, atomically: the array is written to a
/// temporary file beside `path` and renamed over it only once complete, so
/// a failed write leaves no partial `.npy` (and an existing file intact).
/// An existing `path` that is not a regular file or directory (a FIFO,
/// `/dev/null`) is written in place instead. Errors name `path`.
pub fn save_npy(path: &Path, shape: &[usize], data: &[f32]) -> Result<(), GridError> {
    let io = |source| GridError::Io {
        what: path.display().to_string(),
        source,
    };
    if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) {
        // Renaming over a device or FIFO would replace the node itself (as
        // root, /dev/null with a regular file); a stream holds no partial
        // file to clean up anyway.
        let file = std::fs::OpenOptions::new().write(true).open(path).map_err(io)?;
        return write_npy(std::io::BufWriter::new(file), shape, data).map_err(io);
    }
    let tmp = temp_path(path).map_err(io)?;
    let written = (|| {
        let file = std::fs::File::create(&tmp)?;
        write_npy(std::io::BufWriter::new(&file), shape, data)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        // Best effort: the temporary may not exist (creation failed).
        let _ = std::fs::remove_file(&tmp);
    }
    written.map_err(io)
}

/// A temporary name beside `path` (same directory, so the rename cannot
/// cross file systems), unique to this process.
fn temp_path(path: &Path) -> std::io::Result<PathBuf> {
    let Some(name) = path.file_name() else {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "the path names no file",
        ));
    };
    let mut tmp = std::ffi::OsString::from(".");
    tmp.push(name);
    tmp.push(format!(".{}.tmp", std::process::id()));
    Ok(path.with_file_name(tmp))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Header length field and dictionary text of a written array.
    fn header_of(bytes: &[u8]) -> (usize, &str) {
        assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
        let hlen = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        (hlen, std::str::from_utf8(&bytes[10..10 + hlen]).unwrap())
    }

    #[test]
    fn header_is_aligned_and_data_follows_in_order() {
        for (shape, txt) in [
            (vec![6], "(6,)"),
            (vec![2, 3], "(2, 3)"),
            (vec![1, 2, 3], "(1, 2, 3)"),
            (vec![1, 1, 2, 3], "(1, 1, 2, 3)"),
        ] {
            let mut bytes = Vec::new();
            write_npy(&mut bytes, &shape, &[0.0, 1.0, 2.0, 3.0, 4.0, -5.5]).unwrap();
            let (hlen, header) = header_of(&bytes);
            assert_eq!((10 + hlen) % 64, 0);
            assert_eq!(
                header.trim_end(),
                format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {txt}, }}")
            );
            assert!(header.ends_with(" \n"), "{header:?}");
            assert_eq!(bytes.len(), 10 + hlen + 24);
            let data: Vec<f32> = bytes[10 + hlen..]
                .chunks(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect();
            assert_eq!(data, [0.0, 1.0, 2.0, 3.0, 4.0, -5.5]);
        }
        // An empty array keeps its shape.
        let mut bytes = Vec::new();
        write_npy(&mut bytes, &[0, 0, 0], &[]).unwrap();
        let (hlen, header) = header_of(&bytes);
        assert!(header.contains("'shape': (0, 0, 0)"));
        assert_eq!(bytes.len(), 10 + hlen);
    }

    #[test]
    fn a_failed_save_leaves_the_old_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("hair-grid-npy-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.npy");
        save_npy(&path, &[2], &[1.0, 2.0]).unwrap();
        let before = std::fs::read(&path).unwrap();
        let mut direct = Vec::new();
        write_npy(&mut direct, &[2], &[1.0, 2.0]).unwrap();
        assert_eq!(before, direct);
        match save_npy(&path, &[4], &[1.0]) {
            Err(GridError::Io { what, source }) => {
                assert!(what.contains("a.npy"), "{what}");
                assert_eq!(source.kind(), std::io::ErrorKind::InvalidInput);
            }
            other => panic!("expected an I/O error, got {other:?}"),
        }
        assert_eq!(std::fs::read(&path).unwrap(), before);
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["a.npy"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
