//! Scratch directories for tests that write files.

use std::path::PathBuf;

/// A fresh, empty directory `hair-<test>-<pid>-<name>` under the system's
/// temporary directory (the process id keeps concurrent runs apart).
pub fn scratch(test: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hair-{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    dir
}
