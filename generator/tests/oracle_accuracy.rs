//! The PWA oracle's optimum is exactly feasible where the problem is badly conditioned, and no
//! dearer than it must be.
//!
//! At `M5_STATE` of the measured-wind M = 5 quadrotor (`problems/quadrotor_m5_paper_ts05_wind.toml`)
//! `tessera verify` once reported a value gap of 1.19e-6: the oracle's polished point violated
//! the terminal equality x(N) = 0 by 1.7e-9 (one LU solve of the KKT system at cond(H) ≈ 5e8),
//! and that row's multiplier of 5e6 made it 5.4e-3 cheaper than the true optimum, which the
//! explicit law had. The polishing step now refines its KKT solve (`KKT_REFINEMENT_STEPS`).
//!
//! At `M3_STATE` of the measured-wind M = 3 quadrotor verify reported the explicit value 7.0e-6
//! (relative) *below* the oracle's. The oracle is right there: its point is feasible to rounding,
//! while the condensed solve (and the explicit law, which reproduces it) violates the last step's
//! guard (row 7) by 3.7e-9, within the synthesis tolerances, and a sensitivity of ≈ 0.097 / 3.7e-9 ≈ 2.6e7
//! turns the violation into the 0.097 of cost. "Below online" measures this, not an error of
//! the oracle (docs/pwa.md).
//!
//! At `M3_TORQUES_WIND_STATE` of the torque-input measured-wind M = 3 quadrotor, the 1e5
//! near-region verification had one oracle failure: clarabel ends `AlmostSolved` on the
//! sequence (1, 0, 1, 0) at both tolerances (33–35 of its 36 inequalities active at once,
//! polishing meets singular KKT systems). The oracle now sets such a sequence aside with the
//! weak-duality bound of clarabel's dual iterate, and it is ruled out when that bound is dearer
//! than the optimum found: here by 1.6e2 (2e-5 relative), far beyond the pruning margin.

use std::path::PathBuf;

use nalgebra::DVector;
use tessera::oracle::{solve_pwa_at, OracleResult};
use tessera::problem::{self, Cftoc, ProblemKind};
use tessera::qp::QpStatus;

/// Where verify found the gap; all three rates just above the guard at 0.01, no wind.
const M5_STATE: [f64; 8] = [
    -0.008661084344602617,
    0.010000379510501605,
    0.02244848758015048,
    0.010000230217284014,
    0.002499869211000017,
    0.010000222752732801,
    -1.0167904844110825e-07,
    9.147975126848207e-08,
];

/// Where verify found the explicit value 7.0e-6 below the oracle's; the rates just inside the
/// guard at −0.01.
const M3_STATE: [f64; 8] = [
    0.047609271487543396,
    -0.009996806855569477,
    -0.00833375120642265,
    -0.009978994470438369,
    -0.008262143385977251,
    -0.009969107786957124,
    9.396856276429413e-06,
    -9.406940771316978e-06,
];

/// Where clarabel cannot solve one of the sequences (see the module docs).
const M3_TORQUES_WIND_STATE: [f64; 8] = [
    1.4998839287747403,
    0.00037232253775317187,
    -0.06637313542866688,
    0.0004945384936415394,
    -0.021986683380102193,
    0.010389949433366167,
    0.00019718143039999981,
    0.0005525220818001898,
];

#[test]
fn a_sequence_clarabel_cannot_solve_is_ruled_out_by_its_dual_bound() {
    let c = compare(
        "quadrotor_m3_torques_ts05_wind",
        &M3_TORQUES_WIND_STATE,
        &[1, 1, 1, 0],
    );
    assert!(c.oracle_violation <= 1e-12, "{c:?}");
    let relative = (c.oracle_cost - c.dense_cost) / c.dense_cost;
    assert!(relative.abs() <= 1e-10, "{c:?}: {relative:e} relative");
}

#[test]
fn m5_optimum_is_feasible_and_matches_a_dense_solve_of_its_sequence() {
    let c = compare("quadrotor_m5_paper_ts05_wind", &M5_STATE, &[1, 2, 1, 0]);
    assert!(c.oracle_violation <= 1e-12, "{c:?}");
    let relative = (c.oracle_cost - c.dense_cost) / c.dense_cost;
    assert!(relative.abs() <= 1e-10, "{c:?}: {relative:e} relative");
}

#[test]
fn m3_optimum_is_feasible_and_dearer_only_than_an_infeasible_dense_point() {
    let c = compare("quadrotor_m3_paper_ts05_wind", &M3_STATE, &[0, 2, 1, 2]);
    assert!(c.oracle_violation <= 1e-12, "{c:?}");
    // Where the oracle is dearer than the dense solve, the dense point is infeasible by more
    // than the oracle's own feasibility tolerance: the difference is not the oracle's.
    let relative = (c.oracle_cost - c.dense_cost) / c.dense_cost;
    assert!(
        relative <= 1e-10 || c.dense_violation > tessera::oracle::POLISH_FEASIBILITY,
        "{c:?}: the oracle is {relative:e} dearer than a dense point feasible to rounding"
    );
    assert!(relative <= 1e-5, "{c:?}: {relative:e} relative");
}

#[derive(Debug)]
struct Comparison {
    oracle_cost: f64,
    dense_cost: f64,
    /// Largest violation (absolute) of any constraint along the simulated trajectory.
    oracle_violation: f64,
    dense_violation: f64,
}

/// The oracle's optimum at `state` (which must come from `expected_sequence`) against a dense
/// Goldfarb–Idnani solve of that sequence's condensed QP, both inputs simulated through the
/// modes of the problem and checked against every constraint, costs recomputed from the
/// trajectory.
fn compare(name: &str, state: &[f64], expected_sequence: &[usize]) -> Comparison {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../problems/{name}.toml"));
    let p = problem::load(&path).unwrap();
    let ProblemKind::Cftoc(cftoc) = &p.kind else {
        panic!("the quadrotor is a CFTOC")
    };
    let (OracleResult::Optimal { z, cost, .. }, Some(sequence)) = solve_pwa_at(&p, state).unwrap()
    else {
        panic!("the oracle finds an optimum at {state:?}")
    };
    assert_eq!(sequence, expected_sequence);

    let qp = tessera::condense::condense(cftoc, &sequence);
    let t = DVector::from_column_slice(state);
    let dense = qp.solve_dense_at(&t).unwrap();
    assert_eq!(dense.status, QpStatus::Optimal);
    let nz = qp.h.nrows();
    let (oracle_cost, oracle_violation) = simulate(cftoc, &sequence, state, &z[..nz]);
    let (dense_cost, dense_violation) = simulate(cftoc, &sequence, state, dense.x.as_slice());
    // The oracle's reported cost is that of its trajectory, and the condensed objective agrees.
    assert!(
        (oracle_cost - cost).abs() <= 1e-10 * cost,
        "{oracle_cost} vs {cost}"
    );
    let condensed = qp.objective(&dense.x, &t);
    assert!((dense_cost - condensed).abs() <= 1e-10 * condensed);
    Comparison {
        oracle_cost,
        dense_cost,
        oracle_violation,
        dense_violation,
    }
}

/// Cost and largest constraint violation of the input sequence `u` from θ = (x(0), w).
fn simulate(c: &Cftoc, sequence: &[usize], theta: &[f64], u: &[f64]) -> (f64, f64) {
    let (nx, nu) = (c.nx(), c.nu());
    let mut x = DVector::from_column_slice(&theta[..nx]);
    let w = DVector::from_column_slice(&theta[nx..]);
    let con = &c.constraints;
    let (mut cost, mut worst) = (0.0, 0.0_f64);
    let mut exceed = |v: DVector<f64>| worst = v.iter().fold(worst, |m, x| m.max(*x));
    for (k, &m) in sequence.iter().enumerate() {
        let uk = DVector::from_column_slice(&u[k * nu..(k + 1) * nu]);
        cost += x.dot(&(&c.cost.q * &x)) + uk.dot(&(&c.cost.r * &uk));
        if let Some(g) = &c.modes[m].guard {
            exceed(&g.hx * &x + &g.hu * &uk - &g.k);
        }
        exceed(&con.hx * &x + &con.hu * &uk - &con.k);
        exceed(&uk - &con.u_max);
        exceed(&con.u_min - &uk);
        let s = &c.modes[m].system;
        x = &s.a * &x + &s.b * &uk + &s.c + c.e_matrix(m) * &w;
        exceed(&x - &con.x_max);
        exceed(&con.x_min - &x);
    }
    if con.terminal == tessera::problem::TerminalConstraint::Origin {
        exceed(x.abs());
    }
    (cost + x.dot(&(&c.cost.p * &x)), worst)
}
