//! The checked-in controllers under `generated/` are exactly what `tessera generate` writes
//! from today's code and problem files.

use std::path::PathBuf;

use tessera::generate::{run, Mode, REGENERATE_COMMAND};

#[test]
fn generated_controllers_are_fresh() {
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../generated/manifest.toml");
    let report = run(&manifest, Mode::Check, |_| {}).expect("generated/manifest.toml");
    assert!(!report.fresh.is_empty(), "the manifest produced no files");
    assert!(
        report.is_fresh(),
        "generated/ is stale: {:?} differ, {:?} are orphans; run `{REGENERATE_COMMAND}` and commit the result",
        report.stale,
        report.orphans
    );
}

/// Largest file `generated/` may hold: what git carries and a reviewer can open (no LFS).
const MAX_GENERATED_FILE_BYTES: u64 = 8 * 1024 * 1024;

#[test]
fn generated_files_fit_in_git() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../generated");
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).expect("generated/") {
        let entry = entry.expect("a directory entry");
        let bytes = entry.metadata().expect("metadata").len();
        assert!(
            bytes <= MAX_GENERATED_FILE_BYTES,
            "{} is {bytes} bytes, over the {MAX_GENERATED_FILE_BYTES} a file of generated/ may have",
            entry.path().display()
        );
        files += 1;
    }
    assert!(files > 0, "generated/ is empty");
}
