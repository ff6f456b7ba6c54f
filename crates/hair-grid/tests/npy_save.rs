//! `save_npy` on failing writes: a write that fails part-way, a rename that
//! fails after the whole array is written, a directory that does not exist;
//! none may leave a partial `.npy` or a temporary behind. A target that is
//! not a regular file (a FIFO, `/dev/null`) is written in place, never
//! replaced.

use std::path::Path;

use hair_grid::{GridError, save_npy, write_npy};
use hair_testkit::files::scratch;

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn assert_io_error_names(r: Result<(), GridError>, path: &Path) {
    match r {
        Err(GridError::Io { what, .. }) => assert_eq!(what, path.display().to_string()),
        other => panic!("expected an I/O error, got {other:?}"),
    }
}

const CHILD: &str = "HAIR_GRID_NPY_FSIZE_CHILD";

/// A write that fails part-way: this test runs itself again under a file
/// size limit of a few kilobytes (`ulimit -f`, with `SIGXFSZ` ignored so the
/// write fails with `EFBIG` instead of killing the process), where saving a
/// 4 MB array fails after the first bytes reach the temporary.
#[cfg(unix)]
#[test]
fn a_write_that_fails_part_way_leaves_no_partial_file() {
    if let Some(dir) = std::env::var_os(CHILD) {
        let dir = Path::new(&dir);
        let path = dir.join("d.npy");
        let data = vec![1.5f32; 1 << 20];
        assert_io_error_names(save_npy(&path, &[1 << 20], &data), &path);
        assert_eq!(names(dir), ["old.npy"], "a partial file or temporary remains");
        return;
    }
    let dir = scratch("npy", "fsize");
    // An unrelated file, proof the directory listing is read right.
    std::fs::write(dir.join("old.npy"), b"x").unwrap();
    let exe = std::env::current_exe().unwrap();
    // The child's output is piped: the limit would also fail its writes to
    // a standard output redirected to a file already past it (a CI log).
    let child = std::process::Command::new("sh")
        .arg("-c")
        .arg("ulimit -f 8 && trap '' XFSZ && exec \"$0\" --exact a_write_that_fails_part_way_leaves_no_partial_file --test-threads 1")
        .arg(&exe)
        .env(CHILD, &dir)
        .output()
        .unwrap();
    assert!(
        child.status.success(),
        "the child run failed: {}\n{}{}",
        child.status,
        String::from_utf8_lossy(&child.stdout),
        String::from_utf8_lossy(&child.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_rename_after_a_complete_write_leaves_no_temporary() {
    let dir = scratch("npy", "rename");
    // The target is a directory: the temporary is written whole, then the
    // rename over a non-empty directory fails.
    let target = dir.join("out.npy");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("keep"), b"").unwrap();
    assert_io_error_names(save_npy(&target, &[3], &[1.0, 2.0, 3.0]), &target);
    assert_eq!(names(&dir), ["out.npy"]);
    assert_eq!(names(&target), ["keep"]);
    // A directory that does not exist: nothing is created.
    let missing = dir.join("no/such/dir/x.npy");
    assert_io_error_names(save_npy(&missing, &[1], &[1.0]), &missing);
    assert_eq!(names(&dir), ["out.npy"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(unix)]
#[test]
fn a_fifo_target_is_written_in_place_not_replaced() {
    use std::io::Read;
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("npy", "fifo");
    let path = dir.join("pipe.npy");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&path)
            .status()
            .unwrap()
            .success()
    );
    let reader = {
        let path = path.clone();
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            std::fs::File::open(&path)
                .unwrap()
                .read_to_end(&mut bytes)
                .unwrap();
            bytes
        })
    };
    save_npy(&path, &[2], &[1.0, 2.0]).unwrap();
    // Checked before joining: had the FIFO been replaced, the reader would
    // wait for a writer forever.
    let kind = std::fs::symlink_metadata(&path).unwrap().file_type();
    assert!(kind.is_fifo(), "the FIFO was replaced by {kind:?}");
    let mut expected = Vec::new();
    write_npy(&mut expected, &[2], &[1.0, 2.0]).unwrap();
    assert_eq!(reader.join().unwrap(), expected);
    assert_eq!(names(&dir), ["pipe.npy"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
