//! The PWA oracle's optimum is exactly feasible where the problem is badly conditioned.
//!
//! At `STATE` of the measured-wind M = 5 quadrotor (`problems/quadrotor_m5_paper_ts05_wind.toml`)
//! `tessera verify` once reported a value gap of 1.19e-6: the oracle's polished point violated
//! the terminal equality x(N) = 0 by 1.7e-9 (one LU solve of the KKT system at cond(H) ≈ 5e8),
//! and that row's multiplier of 5e6 made it 5.4e-3 cheaper than the true optimum, which the
//! explicit law had. The polishing step now refines its KKT solve (`KKT_REFINEMENT_STEPS`).

use std::path::PathBuf;

use nalgebra::DVector;
use tessera::oracle::{solve_pwa_at, OracleResult};
use tessera::problem::{self, ProblemKind};
use tessera::qp::QpStatus;

/// Where verify found the gap; all three rates just above the guard at 0.01, no wind.
const STATE: [f64; 8] = [
    -0.008661084344602617,
    0.010000379510501605,
    0.02244848758015048,
    0.010000230217284014,
    0.002499869211000017,
    0.010000222752732801,
    -1.0167904844110825e-07,
    9.147975126848207e-08,
];

#[test]
fn pwa_optimum_is_feasible_and_matches_a_dense_solve_of_its_sequence() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../problems/quadrotor_m5_paper_ts05_wind.toml");
    let p = problem::load(&path).unwrap();
    let ProblemKind::Cftoc(cftoc) = &p.kind else {
        panic!("the quadrotor is a CFTOC")
    };
    let (OracleResult::Optimal { z, cost, .. }, Some(sequence)) = solve_pwa_at(&p, &STATE).unwrap()
    else {
        panic!("the oracle finds an optimum at {STATE:?}")
    };
    assert_eq!(sequence, vec![1, 2, 1, 0]);

    // The same sequence, condensed (z = the inputs), solved by Goldfarb–Idnani.
    let qp = tessera::condense::condense(cftoc, &sequence);
    let t = DVector::from_column_slice(&STATE);
    let dense = qp.solve_dense_at(&t).unwrap();
    assert_eq!(dense.status, QpStatus::Optimal);
    let value = |u: &DVector<f64>| qp.objective(u, &t);

    // The oracle's inputs satisfy the condensed rows (x(N) = 0 among them) to rounding.
    let u = DVector::from_column_slice(&z[..qp.h.nrows()]);
    let residual = &qp.a * &u - (&qp.b + &qp.b_theta * &t);
    for (i, r) in residual.iter().enumerate() {
        let violation = if qp.is_equality(i) { r.abs() } else { *r };
        assert!(violation <= 1e-12, "row {i} violated by {violation:e}");
    }
    let relative = (cost - value(&dense.x)) / value(&dense.x);
    assert!(
        relative.abs() <= 1e-10,
        "oracle {cost} vs dense {}: {relative:e} relative",
        value(&dense.x)
    );
    assert!((value(&u) - cost).abs() <= 1e-10 * cost);
}
