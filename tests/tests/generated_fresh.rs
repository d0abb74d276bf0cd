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
