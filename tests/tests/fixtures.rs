//! The checked-in fixture artifacts are what `tessera_tests` builds. Rewrite them with
//! `TESSERA_WRITE_FIXTURES=1 cargo test -p tessera-tests --release --test fixtures` (which fails
//! for every file it rewrote; the rerun without the variable passes once they are accepted).

use tessera::artifact::Artifact;
use tessera_tests::{fixtures_dir, scalar_clip, scalar_overlap, with_flat_tree};

fn check(file: &str, expected: &Artifact) {
    let path = fixtures_dir().join(file);
    let text = expected.to_json();
    let found = std::fs::read_to_string(&path).unwrap_or_default();
    if std::env::var_os("TESSERA_WRITE_FIXTURES").is_some() && found != text {
        // Rewritten, and still a failure: a run that changes a golden file never passes, so
        // the new file is looked at (`git diff`) before a rerun without the variable accepts it.
        std::fs::write(&path, &text).unwrap();
        panic!(
            "{} rewritten; review it with `git diff` and rerun without TESSERA_WRITE_FIXTURES",
            path.display()
        );
    }
    assert!(
        found == text,
        "{} is stale; rewrite it with `TESSERA_WRITE_FIXTURES=1 cargo test -p tessera-tests --release --test fixtures`",
        path.display()
    );
}

#[test]
fn hand_built_fixtures_are_current() {
    check("scalar_clip.json", &scalar_clip());
    check("scalar_overlap.json", &scalar_overlap());
}

/// The double integrators are synthesised artifacts with the stand-in tree of `with_flat_tree`
/// (`tessera synth problems/double_integrator_n{2,5}.toml` for the regions).
#[test]
fn synthesised_fixtures_have_the_flat_tree() {
    for file in ["double_integrator_n2.json", "double_integrator_n5.json"] {
        let path = fixtures_dir().join(file);
        let mut artifact = Artifact::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
        artifact.tree = None;
        check(file, &with_flat_tree(artifact));
    }
}

/// The overlapping PWA fixture (a forest of 8 trees, one per mode sequence) is
/// `tessera synth problems/pwa_two_mode_n3.toml` as it stands.
#[test]
fn pwa_fixture_is_the_current_synthesis() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let problem = tessera::problem::load(&root.join("problems/pwa_two_mode_n3.toml")).unwrap();
    let artifact = tessera::synth::synthesize(&problem, &Default::default()).unwrap();
    assert!(artifact.tree.as_ref().is_some_and(|t| t.roots.len() == 8));
    check("pwa_two_mode_n3.json", &artifact);
}
