//! Outputs that would destroy inputs. `hair simulate scene.toml --out
//! scene.toml` would turn the scene into an MCAP file; the same through a
//! symbolic or hard link, or a render over its groom. A file is compared by
//! identity (device and inode), not by name, before anything is written.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};

/// Whether `a` and `b` are the same file (through links too). A path that
/// does not exist is no file, so it is no other path either.
pub fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(a), Ok(b)) => same_identity(&a, &b),
        _ => false,
    }
}

#[cfg(unix)]
fn same_identity(a: &std::fs::Metadata, b: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_identity(_: &std::fs::Metadata, _: &std::fs::Metadata) -> bool {
    // Without inode numbers there is no identity to compare (equal length
    // and time would refuse unrelated files); callers compare canonical paths.
    false
}

/// Refuses to write `output` when it is (a link to) one of `inputs`,
/// naming both.
pub fn refuse_overwriting<'a>(output: &Path, inputs: impl IntoIterator<Item = &'a PathBuf>) -> Result<()> {
    for input in inputs {
        let canonical = |p: &Path| std::fs::canonicalize(p).ok();
        if same_file(output, input) || canonical(output).is_some_and(|o| Some(o) == canonical(input)) {
            bail!(
                "{}: this output is the input {} (the same file); it would be overwritten, so nothing was written: choose another output path",
                output.display(),
                input.display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_its_hard_link_and_its_symlink_are_the_same_file() {
        let dir = std::env::temp_dir().join(format!("hair-outputs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, hard, soft, other) = (dir.join("a"), dir.join("hard"), dir.join("soft"), dir.join("b"));
        for p in [&a, &other] {
            std::fs::write(p, b"x").unwrap();
        }
        for p in [&hard, &soft] {
            let _ = std::fs::remove_file(p);
        }
        std::fs::hard_link(&a, &hard).unwrap();
        #[cfg(unix)]
        std::os::unix::fs::symlink(&a, &soft).unwrap();
        assert!(same_file(&a, &hard));
        #[cfg(unix)]
        assert!(same_file(&a, &soft));
        assert!(!same_file(&a, &other));
        assert!(!same_file(&a, &dir.join("missing")));
        let err = refuse_overwriting(&hard, &[other.clone(), a.clone()]).unwrap_err();
        assert!(err.to_string().contains("is the input"), "{err}");
        assert!(refuse_overwriting(&dir.join("new"), &[a, other]).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
