//! The core issue's acceptance checks: region counts cross-checked with PPOPT, and every
//! artifact verified against the online oracle (0 holes, input error ≤ 1e-6). Sample counts are
//! CI-sized; `tessera verify --samples 100000` runs the full check (docs/benchmarks.md).

use std::path::PathBuf;

use tessera::artifact::Artifact;
use tessera::problem::{self, Problem};
use tessera::synth::{synthesize, SynthOptions};
use tessera::verify::{verify, VerifyOptions};

fn problem(name: &str) -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../problems")
        .join(format!("{name}.toml"));
    problem::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn synth(p: &Problem) -> Artifact {
    synthesize(p, &SynthOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", p.name))
}

fn assert_verified(artifact: &Artifact, p: &Problem, samples: usize) {
    let report = verify(
        artifact,
        p,
        &VerifyOptions {
            samples,
            ..Default::default()
        },
    );
    assert!(
        report.passed,
        "{}: verification failed: {:?}",
        p.name, report.failures
    );
    assert_eq!(report.holes, 0, "{}", p.name);
    assert_eq!(report.overlaps, 0, "{}", p.name);
    assert!(
        report.max_input_error <= 1e-6,
        "{}: input error {}",
        p.name,
        report.max_input_error
    );
    assert!(
        report.random_feasible >= samples,
        "{}: only {} feasible samples",
        p.name,
        report.random_feasible
    );
}

#[test]
fn double_integrator_region_counts_match_ppopt_and_verify() {
    for (n, regions) in [(2, 9), (5, 39), (10, 83), (15, 85)] {
        let p = problem(&format!("double_integrator_n{n}"));
        let a = synth(&p);
        assert_eq!(a.regions.len(), regions, "double integrator N = {n}");
        assert_eq!(a.solver.stats.slivers_ignored, 0);
        assert_verified(&a, &p, 5_000);
    }
}

#[test]
fn quadrotor_without_terminal_constraint_has_45_regions() {
    let p = problem("quadrotor_m1_torques_ts01_n4");
    let a = synth(&p);
    assert_eq!(a.regions.len(), 45);
    assert_verified(&a, &p, 5_000);
}

#[test]
fn quadrotor_with_terminal_equality_has_225_regions_and_no_holes() {
    // PPOPT's geometric algorithm finds 225; its faster algorithms leave holes here.
    let p = problem("quadrotor_m1_torques_ts01_n4_xN0");
    let a = synth(&p);
    assert_eq!(a.regions.len(), 225);
    assert!(a
        .solver
        .conditioning
        .actions
        .iter()
        .any(|s| s.contains("equality rows eliminated")));
    assert_verified(&a, &p, 5_000);
}

#[test]
fn paper_literal_five_input_quadrotor_is_scaled_and_verifies() {
    let p = problem("quadrotor_m1_paper_ts05_n4_xN0");
    let a = synth(&p);
    let c = &a.solver.conditioning;
    // The paper's ≈5e8 is reproduced; Jacobi scaling removes the part that comes from the
    // inputs' units (δU1 and δΩr barely act on the attitude). What remains (≈2e7) is the
    // Q/R = 1e4 ratio over a 0.5 s step, intrinsic to the cost; verification below shows the
    // tolerances still hold.
    assert!(
        c.hessian_condition_before > 1e8,
        "condition before scaling {}",
        c.hessian_condition_before
    );
    assert!(
        c.hessian_condition_after < c.hessian_condition_before / 10.0,
        "scaling gained too little: {} -> {}",
        c.hessian_condition_before,
        c.hessian_condition_after
    );
    assert!(c.actions.iter().any(|a| a.contains("Jacobi scaling")));
    assert!(!a.regions.is_empty());
    assert_verified(&a, &p, 3_000);
}

/// A linear problem (one tree) and a PWA one (a forest of 8 trees, grown in parallel).
#[test]
fn artifacts_are_byte_identical_serial_and_parallel() {
    for name in ["quadrotor_m1_torques_ts01_n4_xN0", "pwa_two_mode_n3"] {
        let p = problem(name);
        let serial = rayon_pool(1).install(|| synth(&p).to_json());
        let parallel = rayon_pool(4).install(|| synth(&p).to_json());
        let again = synth(&p).to_json();
        assert!(
            serial == parallel,
            "{name}: serial and parallel artifacts differ"
        );
        assert!(serial == again, "{name}: two runs differ");
    }
}

fn rayon_pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}
