//! insta snapshots: a human-readable summary of every controller in `generated/` (regions, laws,
//! tree shape, bytes) and the generated sources of a small problem, so that every change of a
//! generated table shows up in review (`cargo insta review`, or `INSTA_UPDATE=always cargo test`
//! and read the diff).

use std::path::PathBuf;

use tessera::artifact::Artifact;
use tessera::emit::rust::{emit_rust_file, RustOptions};
use tessera::review::summary;
use tessera::synth::{synthesize, SynthOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn generated_controller_summaries() {
    let dir = root().join("generated");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no artifacts under {}", dir.display());
    for f in files {
        let a = Artifact::from_json(&std::fs::read_to_string(&f).unwrap()).unwrap();
        insta::assert_snapshot!(format!("summary_{}", a.name), summary(&a));
    }
}

#[test]
fn generated_rust_source_of_a_small_problem() {
    let p = tessera::problem::load(&root().join("problems/double_integrator_n2.toml")).unwrap();
    let a = synthesize(&p, &SynthOptions::default()).unwrap();
    insta::assert_snapshot!(
        "double_integrator_n2_rs",
        emit_rust_file(&a, &RustOptions::default()).unwrap()
    );
}

#[test]
fn generated_c_source_of_a_small_problem() {
    let p = tessera::problem::load(&root().join("problems/double_integrator_n2.toml")).unwrap();
    let a = synthesize(&p, &SynthOptions::default()).unwrap();
    let files = tessera::emit::c::emit_c(&a, &Default::default()).unwrap();
    insta::assert_snapshot!("double_integrator_n2_h", files.header);
    insta::assert_snapshot!("double_integrator_n2_c", files.source);
}
