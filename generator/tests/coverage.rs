//! Completeness of the mpQP solver's partition where thin critical regions lie between explored
//! regions and the boundary of the feasible set (docs/algorithms.md, "Why no holes").
//!
//! Sequence [3, 4, 2, 2] of the paper-literal M = 5 quadrotor (`problems/quadrotor_m5_paper_ts05.toml`)
//! is one mpQP whose feasible set is a few 1e-3 wide near the mode guards. An outward step of
//! `Tolerances::step` (1e-5) across a facet there can jump over a critical region 7e-6 thick
//! into the infeasible part of the parameter space; before the explorer confirmed such a
//! verdict with a short step it took the facet for boundary and missed 35 regions of this
//! sequence, among them the one that is optimal at `STATE` (the value gap `tessera verify`
//! reported on the M = 5).

use std::path::PathBuf;

use nalgebra::DVector;
use tessera::problem::{self, ProblemKind};
use tessera::qp::{DenseQp, QpStatus};
use tessera::solver::{prepare::prepare, solve, SolvedRegion, Tolerances};
use tessera::verify::DEFAULT_BOUNDARY_TOLERANCE;

/// Where `tessera verify` found the M = 5's value gap (optimal sequence [3, 4, 2, 2]).
const STATE: [f64; 6] = [
    0.05887820255361603,
    0.08816774141019598,
    0.08051482388045744,
    0.05645315805786466,
    0.03898579765431756,
    0.06874256193152152,
];
/// Random points tried around each region's Chebyshev centre, out to `SPREAD` radii per axis.
const POINTS_PER_REGION: usize = 400;
const SPREAD: f64 = 5.0;

fn violation(r: &SolvedRegion, theta: &[f64]) -> f64 {
    let t = DVector::from_column_slice(theta);
    (0..r.b.len())
        .map(|k| (r.a.row(k) * &t)[0] - r.b[k])
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn thin_regions_next_to_the_boundary_are_found() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../problems/quadrotor_m5_paper_ts05.toml");
    let p = problem::load(&path).unwrap();
    let ProblemKind::Cftoc(cftoc) = &p.kind else {
        panic!("the quadrotor is a CFTOC")
    };
    let qp = tessera::condense::condense(cftoc, &[3, 4, 2, 2]);
    let solution = solve(&qp, &Default::default()).unwrap();
    let regions = &solution.regions;

    // The state where the M = 5 had its gap is covered.
    assert!(
        regions.iter().any(|r| violation(r, &STATE) <= 1e-9),
        "no region of sequence [3, 4, 2, 2] contains {STATE:?} ({} regions)",
        regions.len()
    );

    // No feasible point near any region is farther than verify's crack tolerance from every
    // region. Feasibility from the dense QP in the solver's scaled coordinates.
    let tol = Tolerances::default();
    let prep = prepare(&qp, &tol).unwrap();
    let dense = DenseQp::new(prep.h.clone()).unwrap();
    let scale = qp
        .theta_min
        .iter()
        .chain(qp.theta_max.iter())
        .fold(1.0f64, |m, v| m.max(v.abs()));
    let crack = DEFAULT_BOUNDARY_TOLERANCE * scale;
    let mut rng = 0x5eed_cafe_u64;
    let mut uniform = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut feasible, mut holes) = (0usize, Vec::new());
    for r in regions {
        for _ in 0..POINTS_PER_REGION {
            let reach = SPREAD * r.radius * uniform();
            let theta: Vec<f64> = (0..qp.p())
                .map(|i| r.center[i] + reach * (2.0 * uniform() - 1.0))
                .collect();
            let scaled: Vec<f64> = (0..qp.p())
                .map(|i| (theta[i] - prep.theta_center[i]) / prep.theta_scale[i])
                .collect();
            if prep.theta_set.violation(&scaled) > 0.0 {
                continue;
            }
            let t = DVector::from_column_slice(&scaled);
            let rhs = &prep.b + &prep.b_theta * &t;
            let qp_at = dense.solve(&(&prep.f + &prep.f_theta * &t), &prep.a, &rhs, 0);
            if qp_at.status != QpStatus::Optimal {
                continue;
            }
            let slack = &rhs - &prep.a * &qp_at.x;
            if slack.iter().any(|s| *s < -tol.feasibility) {
                continue;
            }
            feasible += 1;
            if regions.iter().all(|q| violation(q, &theta) > crack) {
                holes.push(theta);
            }
        }
    }
    assert!(feasible > 10_000, "only {feasible} feasible sample points");
    assert!(
        holes.is_empty(),
        "{} of {feasible} feasible points lie in no region (first: {:?})",
        holes.len(),
        holes.first()
    );
}
