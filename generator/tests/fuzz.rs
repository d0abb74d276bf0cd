//! Property tests over the inputs a user hands Tessera (issue: hostile input): arbitrary and
//! mutated text for the problem parsers, the artifact loader and the points reader never panic;
//! random small mpQPs synthesised into artifacts give one answer from the search tree (which the
//! generated Rust and C mirror, held to it by the differential tests) and the reference
//! evaluator. Each property runs a bounded number of cases ([`CASES`]) from a fixed seed
//! ([`SEED`]), so the suite's time is bounded and every run tests the same cases; a failure
//! proptest finds is shrunk and printed, and becomes a regression test here.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use proptest::prelude::*;
use tessera::artifact::Artifact;
use tessera::evaluate::{evaluate, Evaluation};
use tessera::points::{parse_points, Header};

/// Cases per property: enough to reach past the parsers' first checks, few enough that the
/// whole file runs in seconds.
const CASES: u32 = 256;
/// The fixed seed of every property's cases.
const SEED: u64 = 0x7e55_e7a0;

fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(repo(rel)).unwrap()
}

/// A valid text with a few byte-level edits: a byte replaced, inserted or a span removed.
fn mutated(base: String) -> impl Strategy<Value = Vec<u8>> {
    let len = base.len().max(1);
    proptest::collection::vec((0..len, 0u8..=255, 0u8..3), 1..6).prop_map(move |edits| {
        let mut bytes = base.clone().into_bytes();
        for (at, byte, kind) in edits {
            let at = at.min(bytes.len().saturating_sub(1));
            match kind {
                0 if !bytes.is_empty() => bytes[at] = byte,
                1 => bytes.insert(at, byte),
                _ => {
                    let end = (at + byte as usize % 16).min(bytes.len());
                    bytes.drain(at..end);
                }
            }
        }
        bytes
    })
}

fn no_panic(what: &str, f: impl FnOnce()) {
    assert!(
        catch_unwind(AssertUnwindSafe(f)).is_ok(),
        "{what} panicked on the input above"
    );
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: CASES,
        // The same cases on every run and machine: a red run is reproducible, and a green one
        // is not luck of the draw. (Change the seed to explore further; keep what it finds.)
        rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn problem_parsers_never_panic_on_mutated_files(
        toml in mutated(read("problems/double_integrator_n5.toml")),
        json in mutated(read("tests/fixtures/scalar_clip.json")),
    ) {
        no_panic("parse_toml", || {
            let _ = tessera::problem::parse_toml(&String::from_utf8_lossy(&toml));
        });
        no_panic("parse_json", || {
            let _ = tessera::problem::parse_json(&String::from_utf8_lossy(&json));
        });
    }

    #[test]
    fn problem_parsers_never_panic_on_arbitrary_text(text in "\\PC{0,400}") {
        no_panic("parse_toml", || { let _ = tessera::problem::parse_toml(&text); });
        no_panic("parse_json", || { let _ = tessera::problem::parse_json(&text); });
    }

    #[test]
    fn the_artifact_loader_never_panics_and_what_loads_evaluates(
        bytes in mutated(read("tests/fixtures/scalar_overlap.json")),
        theta in proptest::collection::vec(-3.0f64..3.0, 1..3),
    ) {
        no_panic("Artifact::from_bytes", || {
            if let Ok(a) = Artifact::from_bytes(&bytes) {
                // What loads passed its content hash and checks: it evaluates without a panic.
                let _ = evaluate(&a, &theta);
                if let Some(tree) = &a.tree {
                    let _ = tessera::tree::evaluate_tree(tree, &a.domain, &theta);
                }
            }
        });
    }

    #[test]
    fn the_points_reader_never_panics_and_every_state_is_whole(
        text in "[0-9eE+\\-.,; \\t\"a-z\\n\\r]{0,300}",
        header in prop_oneof![Just(Header::Auto), Just(Header::Present)],
    ) {
        let names = vec!["x1".to_string(), "x2".to_string()];
        let result = catch_unwind(AssertUnwindSafe(|| parse_points(&text, &names, header)));
        prop_assert!(result.is_ok(), "parse_points panicked");
        if let Ok(Ok(points)) = result {
            // Every accepted row is a state of the right length.
            prop_assert!(points.states.iter().all(|r| r.len() == names.len()));
        }
    }

    #[test]
    fn random_small_mpqps_give_one_answer_by_tree_and_by_search(
        seed in 0u64..1_000_000,
        states in proptest::collection::vec(proptest::collection::vec(-1.2f64..1.2, 2), 40),
    ) {
        let mpqp = tessera::random_mpqp::random_mpqp(seed, 2, 3, 6);
        let json = tessera::random_mpqp::to_raw_json("fuzz", &mpqp).to_string();
        let problem = tessera::problem::parse_json(&json).unwrap();
        let artifact = tessera::synth::synthesize(&problem, &Default::default()).unwrap();
        let tree = artifact.tree.as_ref().unwrap();
        for theta in &states {
            let by_tree = tessera::tree::evaluate_tree(tree, &artifact.domain, theta).unwrap();
            let sequential = evaluate(&artifact, theta).unwrap();
            match (&by_tree, &sequential) {
                (Evaluation::Ok { output: t, .. }, Evaluation::Ok { output: s, .. }) => {
                    prop_assert!(
                        t.iter().zip(s).all(|(a, b)| (a - b).abs() <= 1e-9),
                        "seed {seed} at {theta:?}: tree {t:?}, search {s:?}"
                    );
                }
                (Evaluation::Outside, Evaluation::Outside) => {}
                _ => prop_assert!(false, "seed {seed} at {theta:?}: tree {by_tree:?}, search {sequential:?}"),
            }
        }
    }
}
