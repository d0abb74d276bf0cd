//! PWA synthesis acceptance checks: the classic two-mode benchmark and the quadrotor
//! (M = 3) synthesised and verified against the independent PWA oracle. Sample counts are
//! CI-sized; `tessera verify OUT.json --samples 100000` runs the full check (docs/pwa.md).

use std::path::PathBuf;

use tessera::artifact::Artifact;
use tessera::problem::{self, Problem};
use tessera::synth::{synthesize, SynthOptions};
use tessera::verify::{verify, VerifyOptions};

/// Largest accepted |u_explicit − u_online| (absolute), as the issue requires.
const MAX_INPUT_ERROR: f64 = 1e-6;
/// Largest accepted relative gap between the explicit and the online optimal value.
const MAX_VALUE_GAP: f64 = 1e-6;

fn problem(name: &str) -> Problem {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../problems")
        .join(format!("{name}.toml"));
    problem::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn synth(p: &Problem) -> Artifact {
    synthesize(p, &SynthOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", p.name))
}

/// ≈ 13 000 overlapping regions: the search tree is not needed to verify (the evaluator uses
/// the region list), and building it dominates the run time.
fn synth_without_tree(p: &Problem) -> Artifact {
    let options = SynthOptions {
        skip_tree: true,
        ..SynthOptions::default()
    };
    synthesize(p, &options).unwrap_or_else(|e| panic!("{}: {e}", p.name))
}

/// `facets`: also the two samples per facet of every region (off for the quadrotor, whose
/// ≈ 15 000 regions would need ≈ 4e5 PWA-oracle solves); `near`: states around randomly chosen
/// regions (the quadrotor's feasible set is 2 % of its bounding box).
fn assert_verified(a: &Artifact, p: &Problem, samples: usize, facets: bool, near: usize) {
    let r = verify(
        a,
        p,
        &VerifyOptions {
            samples,
            facet_samples: facets,
            near_region_samples: near,
            max_input_error: MAX_INPUT_ERROR,
            max_value_gap: MAX_VALUE_GAP,
            ..Default::default()
        },
    );
    assert!(
        r.passed,
        "{}: verification failed: {:?}",
        p.name, r.failures
    );
    assert_eq!(r.holes, 0, "{}: holes", p.name);
    assert_eq!(r.oracle_failures, 0, "{}: oracle failures", p.name);
    assert!(
        r.max_input_error <= MAX_INPUT_ERROR,
        "{}: input error {}",
        p.name,
        r.max_input_error
    );
    assert!(
        r.max_value_gap <= MAX_VALUE_GAP,
        "{}: value gap {}",
        p.name,
        r.max_value_gap
    );
    assert!(
        r.random_feasible >= samples,
        "{}: only {} feasible samples",
        p.name,
        r.random_feasible
    );
}

fn assert_report_consistent(a: &Artifact) {
    let w = a
        .solver
        .pwa
        .as_ref()
        .expect("a PWA artifact has a PWA report");
    assert_eq!(
        w.sequences_pruned + w.sequences_infeasible + w.sequences_feasible,
        w.sequences_total
    );
    assert_eq!(
        w.regions_after_pruning + w.regions_dominated,
        w.regions_before_pruning
    );
    assert_eq!(w.regions_after_pruning, a.regions.len());
    assert!(a.overlapping);
    assert!(a.regions.iter().all(|r| r.mode_sequence.len() == w.horizon));
}

#[test]
fn two_mode_benchmark_n3_and_n4_verify() {
    for n in [3, 4] {
        let p = problem(&format!("pwa_two_mode_n{n}"));
        let a = synth(&p);
        assert_report_consistent(&a);
        let w = a.solver.pwa.as_ref().unwrap();
        assert_eq!(w.sequences_total, 1 << n);
        assert_verified(&a, &p, 3_000, true, 0);
    }
}

#[test]
fn two_mode_synthesis_is_deterministic() {
    let p = problem("pwa_two_mode_n3");
    assert_eq!(synth(&p).to_json(), synth(&p).to_json());
}

#[test]
fn quadrotor_m3_torques_verifies() {
    let p = problem("quadrotor_m3_torques_ts05");
    let a = synth_without_tree(&p);
    assert_report_consistent(&a);
    assert_eq!(a.solver.pwa.as_ref().unwrap().sequences_total, 81);
    assert_verified(&a, &p, 300, false, 300);
}

/// The paper-literal M = 3 (five inputs, Hessian condition 5e8, rotor-speed rows at 1e7 after
/// scaling): every one of the 81 sequences is feasible and contributes regions, and the explicit
/// law matches the PWA oracle. It used to miss [2, 2, 0, 0]: the LP's feasibility tolerance was
/// relative to the largest |b|, so its Chebyshev centre lay 1e-2 outside the domain.
#[test]
fn quadrotor_m3_paper_verifies() {
    let p = problem("quadrotor_m3_paper_ts05");
    let a = synth_without_tree(&p);
    assert_report_consistent(&a);
    let w = a.solver.pwa.as_ref().unwrap();
    assert_eq!((w.sequences_total, w.sequences_feasible), (81, 81));
    assert_verified(&a, &p, 150, false, 400);
}

/// Measured parameters end to end on a PWA problem: θ = [x; w] in the artifact, the dominance
/// pruning and the PWA oracle (which ignored w before), verified over the whole range of w.
#[test]
fn two_mode_with_measured_disturbance_verifies() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../problems/pwa_two_mode_n3.toml");
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("horizon = 3", "horizon = 2")
        .replace("name = \"pwa_two_mode_n3\"", "name = \"pwa_two_mode_w\"")
        + "\n[[parameters]]\nname = \"w\"\nE = [[0], [1]]\nmin = [-0.5]\nmax = [0.5]\n";
    let p = problem::parse_toml(&text).unwrap();
    let a = synth(&p);
    assert_report_consistent(&a);
    assert_eq!(a.dimensions.ntheta, 3);
    assert_eq!(a.dimensions.theta_names, ["x1", "x2", "w"]);
    assert_eq!((a.domain.min[2], a.domain.max[2]), (-0.5, 0.5));
    assert_verified(&a, &p, 2_000, true, 0);
}

/// Whether x satisfies the state rows (those without an input term) of `mode`'s guard.
fn in_guard(m: &tessera::problem::Mode, x: &[f64]) -> bool {
    let g = m
        .guard
        .as_ref()
        .expect("every mode of a PWA problem has a guard");
    (0..g.k.len()).all(|i| {
        let state_row = (0..g.hu.ncols()).all(|j| g.hu[(i, j)] == 0.0);
        let hx: f64 = (0..x.len()).map(|j| g.hx[(i, j)] * x[j]).sum();
        !state_row || hx <= g.k[i]
    })
}

#[test]
fn the_literal_guards_leave_mixed_sign_rates_without_a_mode() {
    // The paper-literal M = 3 schedules all three rates together: hover |rate| ≤ 0.01, or every
    // rate in [0.01, 0.05], or every rate in [−0.05, −0.01]. A state whose roll and pitch
    // rates have opposite signs (as a drag-at-a-lever gust gives them) lies in none, although
    // every rate is inside ±0.05: that, not the guards' outer ends, is why the literal M = 3
    // and M = 5 find no feasible control in the gust (docs/paper-reproduction.md).
    for name in ["quadrotor_m3_paper_ts05", "quadrotor_m5_paper_ts05"] {
        let p = problem(name);
        let problem::ProblemKind::Cftoc(c) = &p.kind else {
            panic!("{name} is a CFTOC")
        };
        // (φ, φ̇, θ, θ̇, ψ, ψ̇): the literal M = 3's first infeasible state in the weak gust.
        let mixed = [0.0, 0.027, 0.0, -0.0035, 0.0, 0.0];
        let same_sign = [0.0, 0.027, 0.0, 0.035, 0.0, 0.02];
        assert!(
            c.modes.iter().all(|m| !in_guard(m, &mixed)),
            "{name}: the mixed-sign state is in a mode"
        );
        assert!(
            c.modes.iter().any(|m| in_guard(m, &same_sign)),
            "{name}: the same-sign state is in no mode"
        );
        let (at_mixed, _) = tessera::oracle::solve_pwa_at(&p, &mixed).unwrap();
        assert_eq!(
            at_mixed,
            tessera::oracle::OracleResult::Infeasible,
            "{name}: the online PWA optimum at the mixed-sign state"
        );
        let (at_same, _) = tessera::oracle::solve_pwa_at(&p, &same_sign).unwrap();
        assert!(
            matches!(at_same, tessera::oracle::OracleResult::Optimal { .. }),
            "{name}: the same-sign state should be feasible: {at_same:?}"
        );
    }
}
