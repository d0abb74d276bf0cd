//! Random mpQPs for benchmarks and tests (H = MMᵀ + εI, feasible by construction, fixed seeds).
//!
//! Construction, with every entry drawn from [`SplitMix64`] so that a seed gives the same problem
//! on every machine:
//!
//! - `H = M Mᵀ + ε I` with `M` an n×n matrix of standard normals and `ε = 0.1` (so `H ≻ 0` with
//!   smallest eigenvalue at least ε);
//! - `f` (n) and `F` (n×p), `A` (m×n) and `B` (m×p) standard normal;
//! - a witness `z0 = 0.1·N(0, I)` and, for each row, a slack `s_i ∈ [0.1, 1)`, with
//!   `b_i = A_i z0 + Σ_j |B_ij| + s_i`. For θ in the box `[−1, 1]^p`, `b_i + B_i θ ≥ b_i − Σ_j
//!   |B_ij| = A_i z0 + s_i > A_i z0`, so `z0` is strictly feasible for every θ in the box: the
//!   feasible parameter set is the whole box.
//! - θ box `[−1, 1]^p`, no equalities, `Y = 0`, `c = 0`, `c0 = 0`.

use nalgebra::{DMatrix, DVector};

use crate::mpqp::MpQp;
use crate::rng::SplitMix64;

/// Regularisation added to `M Mᵀ`.
pub const HESSIAN_SHIFT: f64 = 0.1;

/// A random mpQP with `ntheta` parameters, `n` decision variables and `m` inequality rows,
/// feasible for every θ in `[−1, 1]^ntheta` (see the module documentation).
pub fn random_mpqp(seed: u64, ntheta: usize, n: usize, m: usize) -> MpQp {
    random_mpqp_with_witness(seed, ntheta, n, m).0
}

/// [`random_mpqp`] together with the point `z0` that is strictly feasible for every θ in the box.
pub fn random_mpqp_with_witness(
    seed: u64,
    ntheta: usize,
    n: usize,
    m: usize,
) -> (MpQp, DVector<f64>) {
    let mut rng = SplitMix64::new(seed);
    let mut normal = |rows: usize, cols: usize| DMatrix::from_fn(rows, cols, |_, _| rng.normal());
    let mroot = normal(n, n);
    let mut h = &mroot * mroot.transpose() + DMatrix::identity(n, n) * HESSIAN_SHIFT;
    // Exactly symmetric (the product is, up to rounding in the two triangles).
    for i in 0..n {
        for j in 0..i {
            let s = 0.5 * (h[(i, j)] + h[(j, i)]);
            h[(i, j)] = s;
            h[(j, i)] = s;
        }
    }
    let f = normal(n, 1).column(0).into_owned();
    let f_theta = normal(n, ntheta);
    let a = normal(m, n);
    let b_theta = normal(m, ntheta);
    let z0 = normal(n, 1).column(0).into_owned() * 0.1;
    let az0 = &a * &z0;
    let b = DVector::from_fn(m, |i, _| {
        let worst: f64 = b_theta.row(i).iter().map(|x| x.abs()).sum();
        az0[i] + worst + rng.range(0.1, 1.0)
    });
    let mpqp = MpQp {
        h,
        f,
        f_theta,
        a,
        b,
        b_theta,
        equalities: Vec::new(),
        theta_min: DVector::from_element(ntheta, -1.0),
        theta_max: DVector::from_element(ntheta, 1.0),
        y: DMatrix::zeros(ntheta, ntheta),
        c: DVector::zeros(ntheta),
        c0: 0.0,
    };
    (mpqp, z0)
}

/// The benchmark's name for a random problem: `random_p{ntheta}_n{n}_m{m}_s{seed}`.
pub fn random_name(seed: u64, ntheta: usize, n: usize, m: usize) -> String {
    format!("random_p{ntheta}_n{n}_m{m}_s{seed}")
}

/// A raw mpQP as JSON, the exchange format of the peer benchmarks (`bench/peers/ppopt_run.py`):
/// keys `kind = "mpqp"`, `name`, `H`, `f`, `F`, `A`, `b`, `B`, `theta_min`, `theta_max`,
/// `equalities`; matrices as arrays of rows. The θ-only terms `Y`, `c`, `c0` are written too
/// (they do not change the optimiser, only the value function).
pub fn to_raw_json(name: &str, mpqp: &MpQp) -> serde_json::Value {
    let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
        (0..m.nrows())
            .map(|i| m.row(i).iter().copied().collect())
            .collect()
    };
    let vec = |v: &DVector<f64>| -> Vec<f64> { v.iter().copied().collect() };
    serde_json::json!({
        "kind": "mpqp",
        "name": name,
        "H": rows(&mpqp.h),
        "f": vec(&mpqp.f),
        "F": rows(&mpqp.f_theta),
        "A": rows(&mpqp.a),
        "b": vec(&mpqp.b),
        "B": rows(&mpqp.b_theta),
        "equalities": mpqp.equalities,
        "theta_min": vec(&mpqp.theta_min),
        "theta_max": vec(&mpqp.theta_max),
        "Y": rows(&mpqp.y),
        "c": vec(&mpqp.c),
        "c0": mpqp.c0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dimensions() {
        let (p, n, m) = (4, 7, 20);
        let q = random_mpqp(3, p, n, m);
        assert_eq!((q.n(), q.m(), q.p()), (n, m, p));
        assert_eq!(q.h.shape(), (n, n));
        assert_eq!(q.f.len(), n);
        assert_eq!(q.f_theta.shape(), (n, p));
        assert_eq!(q.a.shape(), (m, n));
        assert_eq!(q.b.len(), m);
        assert_eq!(q.b_theta.shape(), (m, p));
        assert!(q.equalities.is_empty());
        assert!(q.theta_min.iter().all(|&x| x == -1.0));
        assert!(q.theta_max.iter().all(|&x| x == 1.0));
        assert_eq!(q.y, DMatrix::zeros(p, p));
        assert_eq!(q.c, DVector::zeros(p));
        assert_eq!(q.c0, 0.0);
    }

    #[test]
    fn deterministic_and_seed_dependent() {
        assert_eq!(random_mpqp(11, 3, 5, 9), random_mpqp(11, 3, 5, 9));
        assert_ne!(random_mpqp(11, 3, 5, 9), random_mpqp(12, 3, 5, 9));
    }

    #[test]
    fn hessian_is_symmetric_positive_definite() {
        for (seed, n) in [(1, 1), (2, 5), (3, 15), (4, 30)] {
            let q = random_mpqp(seed, 2, n, 4);
            assert_eq!(q.h, q.h.transpose());
            let eig = q.h.clone().symmetric_eigen();
            let min = eig.eigenvalues.min();
            assert!(
                min >= HESSIAN_SHIFT * (1.0 - 1e-8),
                "seed {seed}: λ_min {min}"
            );
            assert!(q.h.clone().cholesky().is_some());
        }
    }

    #[test]
    fn witness_is_strictly_feasible_on_the_whole_box() {
        for (seed, p, n, m) in [(1, 4, 5, 20), (2, 6, 15, 40), (3, 8, 30, 60)] {
            let (q, z0) = random_mpqp_with_witness(seed, p, n, m);
            let az0 = &q.a * &z0;
            // Exact: the minimum of b_i + B_i θ over the box is b_i − Σ|B_ij|.
            for i in 0..m {
                let worst = q.b[i] - q.b_theta.row(i).iter().map(|x| x.abs()).sum::<f64>();
                assert!(
                    worst - az0[i] >= 0.1 - 1e-12,
                    "row {i}: slack {}",
                    worst - az0[i]
                );
            }
            // And at sampled parameters, corners included.
            let mut rng = SplitMix64::new(seed + 100);
            for k in 0..200 {
                let theta = DVector::from_fn(p, |_, _| {
                    if k % 4 == 0 {
                        if rng.uniform() < 0.5 {
                            -1.0
                        } else {
                            1.0
                        }
                    } else {
                        rng.range(-1.0, 1.0)
                    }
                });
                let rhs = &q.b + &q.b_theta * &theta;
                assert!((0..m).all(|i| az0[i] < rhs[i]), "θ = {theta}");
            }
        }
    }

    #[test]
    fn json_has_the_exchange_keys() {
        let q = random_mpqp(5, 2, 3, 4);
        let v = to_raw_json("r", &q);
        for key in [
            "kind",
            "name",
            "H",
            "f",
            "F",
            "A",
            "b",
            "B",
            "equalities",
            "theta_min",
            "theta_max",
        ] {
            assert!(v.get(key).is_some(), "missing {key}");
        }
        assert_eq!(v["kind"], "mpqp");
        assert_eq!(v["A"].as_array().unwrap().len(), 4);
        assert_eq!(v["A"][0].as_array().unwrap().len(), 3);
        assert_eq!(v["F"].as_array().unwrap().len(), 3);
        assert_eq!(v["F"][0].as_array().unwrap().len(), 2);
        assert_eq!(v["H"][1][2], serde_json::json!(q.h[(1, 2)]));
    }
}
