//! Small dense linear-algebra helpers: DARE, zero-order-hold discretisation, symmetry and
//! definiteness checks, condition numbers.
//!
//! Every function here checks its input (square, finite) and returns an error or a NaN instead of
//! panicking; nalgebra's iterative eigen-solvers are always called with an iteration limit.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// A linear-algebra routine could not produce a result; the message says why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct LinalgError(pub String);

/// Relative symmetry tolerance used by validation: |M_ij − M_ji| ≤ SYMMETRY_TOL · max(1, max|M|).
pub const SYMMETRY_TOL: f64 = 1e-9;

/// Relative tolerance of the definiteness checks: a matrix is positive semidefinite when its
/// smallest eigenvalue is ≥ −DEFINITENESS_TOL · max(1, |λ|max), positive definite when it is
/// > DEFINITENESS_TOL · max(1, |λ|max).
pub const DEFINITENESS_TOL: f64 = 1e-12;

/// Relative residual accepted for a DARE solution: ‖residual‖_F ≤ DARE_RESIDUAL_TOL · max(1, ‖P‖_F).
pub const DARE_RESIDUAL_TOL: f64 = 1e-8;

const EIGEN_MAX_ITER: usize = 10_000;

fn all_finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

/// True if `m` is square and |m_ij − m_ji| ≤ tol · max(1, max|m|) for all i, j.
pub fn is_symmetric(m: &DMatrix<f64>, tol: f64) -> bool {
    if !m.is_square() || !all_finite(m) {
        return false;
    }
    let scale = m.amax().max(1.0);
    let n = m.nrows();
    for i in 0..n {
        for j in (i + 1)..n {
            if (m[(i, j)] - m[(j, i)]).abs() > tol * scale {
                return false;
            }
        }
    }
    true
}

/// Eigenvalues of the symmetric part ½(M + Mᵀ), ascending. `None` if `m` is not square, has a
/// non-finite entry, or the iteration did not converge.
pub fn symmetric_eigenvalues(m: &DMatrix<f64>) -> Option<DVector<f64>> {
    if !m.is_square() || !all_finite(m) {
        return None;
    }
    if m.nrows() == 0 {
        return Some(DVector::zeros(0));
    }
    let s = (m + m.transpose()) * 0.5;
    let eig = SymmetricEigen::try_new(s, f64::EPSILON, EIGEN_MAX_ITER)?;
    let mut v: Vec<f64> = eig.eigenvalues.iter().copied().collect();
    v.sort_by(|a, b| a.total_cmp(b));
    Some(DVector::from_vec(v))
}

/// Smallest eigenvalue of the symmetric part of `m`. +∞ for a 0×0 matrix (vacuously definite),
/// NaN if `m` is not square, not finite, or the eigen-iteration failed.
pub fn symmetric_eigen_min(m: &DMatrix<f64>) -> f64 {
    match symmetric_eigenvalues(m) {
        Some(v) if v.is_empty() => f64::INFINITY,
        Some(v) => v[0],
        None => f64::NAN,
    }
}

/// Largest eigenvalue of the symmetric part of `m` (−∞ for 0×0, NaN on bad input).
pub fn symmetric_eigen_max(m: &DMatrix<f64>) -> f64 {
    match symmetric_eigenvalues(m) {
        Some(v) if v.is_empty() => f64::NEG_INFINITY,
        Some(v) => v[v.len() - 1],
        None => f64::NAN,
    }
}

/// Condition number λmax/λmin of a symmetric positive definite matrix. +∞ if the smallest
/// eigenvalue is ≤ 0, NaN on bad input, 1 for a 0×0 matrix.
pub fn condition_number_spd(m: &DMatrix<f64>) -> f64 {
    match symmetric_eigenvalues(m) {
        Some(v) if v.is_empty() => 1.0,
        Some(v) => {
            let (lo, hi) = (v[0], v[v.len() - 1]);
            if lo <= 0.0 {
                f64::INFINITY
            } else {
                hi / lo
            }
        }
        None => f64::NAN,
    }
}

/// Matrix exponential by scaling and squaring with the degree-13 Padé approximant
/// (Higham, "The scaling and squaring method for the matrix exponential revisited", 2005).
pub fn expm(a: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    if !a.is_square() {
        return Err(LinalgError(format!(
            "expm needs a square matrix, found {}×{}",
            a.nrows(),
            a.ncols()
        )));
    }
    if !all_finite(a) {
        return Err(LinalgError("expm needs finite entries".into()));
    }
    let n = a.nrows();
    if n == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    const B: [f64; 14] = [
        64764752532480000.0,
        32382376266240000.0,
        7771770303897600.0,
        1187353796428800.0,
        129060195264000.0,
        10559470521600.0,
        670442572800.0,
        33522128640.0,
        1323241920.0,
        40840800.0,
        960960.0,
        16380.0,
        182.0,
        1.0,
    ];
    const THETA13: f64 = 5.371920351148152;
    // 1-norm: maximum absolute column sum.
    let norm1 = (0..n)
        .map(|j| a.column(j).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    let s = if norm1 > THETA13 {
        (norm1 / THETA13).log2().ceil().max(0.0) as i32
    } else {
        0
    };
    if s > 1000 {
        return Err(LinalgError(format!(
            "expm: the matrix norm {norm1:e} is too large for a finite exponential"
        )));
    }
    let a = a * 2f64.powi(-s);
    let id = DMatrix::<f64>::identity(n, n);
    let a2 = &a * &a;
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let u_inner = &a6 * (&a6 * B[13] + &a4 * B[11] + &a2 * B[9])
        + &a6 * B[7]
        + &a4 * B[5]
        + &a2 * B[3]
        + &id * B[1];
    let u = &a * u_inner;
    let v = &a6 * (&a6 * B[12] + &a4 * B[10] + &a2 * B[8])
        + &a6 * B[6]
        + &a4 * B[4]
        + &a2 * B[2]
        + &id * B[0];
    let p = &v + &u;
    let q = &v - &u;
    let mut r = q
        .lu()
        .solve(&p)
        .ok_or_else(|| LinalgError("expm: singular Padé denominator".into()))?;
    for _ in 0..s {
        r = &r * &r;
    }
    if !all_finite(&r) {
        return Err(LinalgError("expm: the exponential overflowed".into()));
    }
    Ok(r)
}

/// (Ad, Bd, cd) of a discretised affine system.
pub type Discrete = (DMatrix<f64>, DMatrix<f64>, DVector<f64>);

/// Zero-order-hold discretisation of ẋ = A x + B u + c with sampling time `ts`, through one
/// augmented exponential expm([[A, B, c], [0, 0, 0]]·ts) = [[Ad, Bd, cd], [0, I, 0]].
pub fn discretize_zoh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DVector<f64>,
    ts: f64,
) -> Result<Discrete, LinalgError> {
    let nx = a.nrows();
    let nu = b.ncols();
    if !a.is_square() || b.nrows() != nx || c.len() != nx {
        return Err(LinalgError(format!(
            "zero-order hold: A is {}×{}, B is {}×{}, c has {} entries; expected nx×nx, nx×nu, nx",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            c.len()
        )));
    }
    if !(ts.is_finite() && ts > 0.0) {
        return Err(LinalgError(format!(
            "zero-order hold: sampling time must be finite and > 0, found {ts}"
        )));
    }
    let dim = nx + nu + 1;
    let mut m = DMatrix::<f64>::zeros(dim, dim);
    m.view_mut((0, 0), (nx, nx)).copy_from(a);
    m.view_mut((0, nx), (nx, nu)).copy_from(b);
    m.view_mut((0, nx + nu), (nx, 1)).copy_from(c);
    let e = expm(&(m * ts))?;
    let ad = e.view((0, 0), (nx, nx)).into_owned();
    let bd = e.view((0, nx), (nx, nu)).into_owned();
    let cd = DVector::from_iterator(nx, e.view((0, nx + nu), (nx, 1)).iter().copied());
    Ok((ad, bd, cd))
}

fn symmetrize(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

/// Residual AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q of the discrete algebraic Riccati equation.
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let s = r + b.transpose() * p * b;
    let bpa = b.transpose() * p * a;
    let k = s.lu().solve(&bpa)?;
    Some(a.transpose() * p * a - p - bpa.transpose() * k + q)
}

/// Spectral radius of a square matrix (via a Schur decomposition with an iteration limit).
pub fn spectral_radius(m: &DMatrix<f64>) -> Option<f64> {
    if !m.is_square() || !all_finite(m) {
        return None;
    }
    if m.nrows() == 0 {
        return Some(0.0);
    }
    let schur = nalgebra::linalg::Schur::try_new(m.clone(), f64::EPSILON, EIGEN_MAX_ITER)?;
    let ev = schur.complex_eigenvalues();
    Some(ev.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// K = (R + BᵀPB)⁻¹BᵀPA.
fn gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let s = r + b.transpose() * p * b;
    let k = s.lu().solve(&(b.transpose() * p * a))?;
    all_finite(&k).then_some(k)
}

/// Structured doubling algorithm for the DARE with G = BR⁻¹Bᵀ, H₀ = Q; `None` if it diverges
/// or does not converge.
fn sda(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let (mut ak, mut gk, mut hk) = (a.clone(), g.clone(), symmetrize(q));
    for _ in 0..200 {
        let lu = (&id + &gk * &hk).lu();
        let w_a = lu.solve(&ak)?;
        let w_g = lu.solve(&gk)?;
        let a_next = &ak * &w_a;
        let g_next = symmetrize(&(&gk + &ak * w_g * ak.transpose()));
        let h_next = symmetrize(&(&hk + ak.transpose() * &hk * &w_a));
        if !all_finite(&a_next) || !all_finite(&g_next) || !all_finite(&h_next) {
            return None;
        }
        let change = (&h_next - &hk).norm();
        let scale = h_next.norm().max(1.0);
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if change <= 1e-14 * scale {
            return Some(hk);
        }
    }
    None
}

/// Solves the Stein equation X = AᵀXA + M for a stable A by Smith doubling
/// (X ← X + AₖᵀXAₖ, Aₖ ← Aₖ²); `None` if it does not converge.
pub fn stein(a: &DMatrix<f64>, m: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let mut x = m.clone();
    let mut ak = a.clone();
    for _ in 0..100 {
        let add = ak.transpose() * &x * &ak;
        x += &add;
        ak = &ak * &ak;
        if !all_finite(&x) {
            return None;
        }
        if add.norm() <= 1e-16 * x.norm().max(1e-300) {
            return Some(symmetrize(&x));
        }
    }
    None
}

/// The stabilising solution P of the discrete algebraic Riccati equation
/// AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q = 0 (Q ⪰ 0, R ≻ 0), by the structured doubling
/// algorithm (Chu, Fan, Lin, Wang 2004), followed by a residual, symmetry, definiteness and
/// closed-loop stability check. Errors say why no stabilising solution was found.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let n = a.nrows();
    let m = b.ncols();
    if !a.is_square()
        || b.nrows() != n
        || q.shape() != (n, n)
        || r.shape() != (m, m)
        || ![a, b, q, r].iter().all(|x| all_finite(x))
    {
        return Err(LinalgError(format!(
            "DARE: inconsistent or non-finite data (A {}×{}, B {}×{}, Q {}×{}, R {}×{})",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols(),
            q.nrows(),
            q.ncols(),
            r.nrows(),
            r.ncols()
        )));
    }
    let no_solution = |why: &str| {
        LinalgError(format!(
            "DARE has no stabilising solution ({why}): check that (A, B) is stabilisable and \
             that (Q, A) has no unobservable mode on the unit circle, or give the terminal cost \
             explicitly (cost.P, or terminal_cost = \"Q\")"
        ))
    };
    let rchol = r
        .clone()
        .cholesky()
        .ok_or_else(|| LinalgError("DARE: R must be positive definite".into()))?;
    let g = symmetrize(&(b * rchol.solve(&b.transpose())));
    let stabilising = |p: &DMatrix<f64>| -> Option<(DMatrix<f64>, f64)> {
        let k = gain(a, b, r, p)?;
        let rho = spectral_radius(&(a - b * &k))?;
        (rho < 1.0 - 1e-10).then_some((k, rho))
    };
    // 1. Doubling with the given Q. It converges to the stabilising solution when (Q, A) is
    //    detectable; otherwise it may find a non-stabilising one, which the gain check catches.
    let mut start = sda(a, &g, q).and_then(|p| stabilising(&p).map(|(k, _)| (p, k)));
    // 2. Otherwise: doubling with Q + δI (detectable by construction) gives a stabilising gain
    //    whenever (A, B) is stabilisable; Newton–Kleinman (Hewer) steps with the true Q follow.
    if start.is_none() {
        let delta = 1e-6 * q.norm().max(1.0);
        let qd = q + DMatrix::<f64>::identity(n, n) * delta;
        start = sda(a, &g, &qd).and_then(|p| stabilising(&p).map(|(k, _)| (p, k)));
    }
    let Some((mut p, mut k)) = start else {
        return Err(no_solution(
            "no stabilising feedback found: the doubling iteration diverged or its gain leaves \
             an unstable closed loop",
        ));
    };
    // Newton–Kleinman refinement: P = (A − BK)ᵀP(A − BK) + Q + KᵀRK, K = (R + BᵀPB)⁻¹BᵀPA.
    for _ in 0..60 {
        let acl = a - b * &k;
        let rhs = symmetrize(&(q + k.transpose() * r * &k));
        let Some(next) = stein(&acl, &rhs) else { break };
        let change = (&next - &p).norm();
        let scale = next.norm().max(1.0);
        let Some((k_next, _)) = stabilising(&next) else {
            break;
        };
        p = next;
        k = k_next;
        if change <= 1e-15 * scale {
            break;
        }
    }
    let res = dare_residual(a, b, q, r, &p).ok_or_else(|| no_solution("R + BᵀPB is singular"))?;
    let pn = p.norm().max(1.0);
    if res.norm() > DARE_RESIDUAL_TOL * pn {
        return Err(no_solution(&format!(
            "residual {:e} relative to ‖P‖ = {:e}",
            res.norm(),
            pn
        )));
    }
    let lmin = symmetric_eigen_min(&p);
    if lmin.is_nan() || lmin < -1e-9 * pn {
        return Err(no_solution(&format!(
            "solution not positive semidefinite, smallest eigenvalue {lmin:e}"
        )));
    }
    if stabilising(&p).is_none() {
        return Err(no_solution("the closed loop A − BK is not stable"));
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: &[&[f64]]) -> DMatrix<f64> {
        let r = rows.len();
        let c = if r == 0 { 0 } else { rows[0].len() };
        DMatrix::from_fn(r, c, |i, j| rows[i][j])
    }

    #[test]
    fn expm_of_diagonal_and_nilpotent() {
        let d = m(&[&[1.0, 0.0], &[0.0, -2.0]]);
        let e = expm(&d).unwrap();
        assert!((e[(0, 0)] - 1f64.exp()).abs() < 1e-14);
        assert!((e[(1, 1)] - (-2f64).exp()).abs() < 1e-15);
        let nil = m(&[&[0.0, 3.0], &[0.0, 0.0]]);
        let e = expm(&nil).unwrap();
        assert!((e - m(&[&[1.0, 3.0], &[0.0, 1.0]])).norm() < 1e-14);
    }

    #[test]
    fn expm_large_norm_uses_squaring() {
        // Rotation generator: expm([[0, w], [-w, 0]]) = [[cos w, sin w], [-sin w, cos w]].
        let w = 40.0;
        let e = expm(&m(&[&[0.0, w], &[-w, 0.0]])).unwrap();
        let expect = m(&[&[w.cos(), w.sin()], &[-w.sin(), w.cos()]]);
        assert!((e - expect).norm() < 1e-11);
        let e = expm(&m(&[&[-30.0]])).unwrap();
        assert!((e[(0, 0)] - (-30f64).exp()).abs() < 1e-25);
    }

    #[test]
    fn expm_rejects_bad_input() {
        assert!(expm(&DMatrix::zeros(2, 3)).is_err());
        assert!(expm(&m(&[&[f64::NAN]])).is_err());
        assert!(expm(&m(&[&[1e308, 1e308], &[1e308, 1e308]])).is_err());
    }

    #[test]
    fn zoh_quadrotor_check_values() {
        // Hover mode of docs/quadrotor-model.md, inputs [δU2, δU3, δU4].
        let mut a = DMatrix::zeros(6, 6);
        a[(0, 1)] = 1.0;
        a[(2, 3)] = 1.0;
        a[(4, 5)] = 1.0;
        let mut b = DMatrix::zeros(6, 3);
        b[(1, 0)] = 0.21 / 5e-3;
        b[(3, 1)] = 0.21 / 5e-3;
        b[(5, 2)] = 1.0 / 8.9e-3;
        let c = DVector::zeros(6);
        let (ad, bd, cd) = discretize_zoh(&a, &b, &c, 0.5).unwrap();
        assert!((ad[(0, 1)] - 0.5).abs() < 1e-14 && (ad[(0, 0)] - 1.0).abs() < 1e-14);
        assert!((bd[(0, 0)] - 5.25).abs() < 1e-12 && (bd[(1, 0)] - 21.0).abs() < 1e-12);
        assert!((bd[(4, 2)] - 14.0449).abs() < 1e-4 && (bd[(5, 2)] - 56.1798).abs() < 1e-4);
        assert!(cd.norm() == 0.0);
        let (_, bd, _) = discretize_zoh(&a, &b, &c, 0.1).unwrap();
        assert!((bd[(0, 0)] - 0.21).abs() < 1e-13 && (bd[(1, 0)] - 4.2).abs() < 1e-13);
        assert!((bd[(4, 2)] - 0.561798).abs() < 1e-6 && (bd[(5, 2)] - 11.235955).abs() < 1e-6);
        assert!(discretize_zoh(&a, &b, &c, 0.0).is_err());
        assert!(discretize_zoh(&a, &b, &DVector::zeros(5), 0.1).is_err());
    }

    #[test]
    fn zoh_affine_term_matches_integral() {
        // ẋ = -x + 1 → x(ts) = e^{-ts} x0 + (1 - e^{-ts}).
        let (ad, _bd, cd) = discretize_zoh(
            &m(&[&[-1.0]]),
            &DMatrix::zeros(1, 0),
            &DVector::from_vec(vec![1.0]),
            0.3,
        )
        .unwrap();
        assert!((ad[(0, 0)] - (-0.3f64).exp()).abs() < 1e-15);
        assert!((cd[0] - (1.0 - (-0.3f64).exp())).abs() < 1e-15);
    }

    #[test]
    fn dare_double_integrator() {
        let a = m(&[&[1.0, 1.0], &[0.0, 1.0]]);
        let b = m(&[&[0.0], &[1.0]]);
        let q = DMatrix::identity(2, 2);
        let r = m(&[&[1.0]]);
        let p = dare(&a, &b, &q, &r).unwrap();
        let res = dare_residual(&a, &b, &q, &r, &p).unwrap();
        assert!(res.norm() < 1e-10, "residual {}", res.norm());
        assert!(is_symmetric(&p, 1e-12));
        assert!(symmetric_eigen_min(&p) > 0.0);
        // Reference values (verified by the residual above).
        assert!((p[(0, 0)] - 2.947122966707).abs() < 1e-9, "{p}");
        assert!((p[(0, 1)] - 2.369205407092).abs() < 1e-9, "{p}");
        assert!((p[(1, 1)] - 4.613134260996).abs() < 1e-9, "{p}");
    }

    #[test]
    fn dare_scalar_closed_form() {
        // a=2, b=1, q=1, r=1: p² − 4p − 1 = 0 → p = 2 + √5.
        let p = dare(&m(&[&[2.0]]), &m(&[&[1.0]]), &m(&[&[1.0]]), &m(&[&[1.0]])).unwrap();
        assert!((p[(0, 0)] - (2.0 + 5f64.sqrt())).abs() < 1e-12);
        // q = 0 with an unstable a still has a stabilising solution: p = a² − 1 = 3.
        let p = dare(&m(&[&[2.0]]), &m(&[&[1.0]]), &m(&[&[0.0]]), &m(&[&[1.0]])).unwrap();
        assert!((p[(0, 0)] - 3.0).abs() < 1e-10, "{p}");
    }

    #[test]
    fn dare_not_stabilisable() {
        let e = dare(&m(&[&[2.0]]), &m(&[&[0.0]]), &m(&[&[1.0]]), &m(&[&[1.0]])).unwrap_err();
        assert!(e.0.contains("stabilis"), "{e}");
        let a = m(&[&[1.0, 0.0], &[0.0, 1.5]]);
        let b = m(&[&[1.0], &[0.0]]);
        assert!(dare(&a, &b, &DMatrix::identity(2, 2), &m(&[&[1.0]])).is_err());
        // Unobservable mode on the unit circle (a = 1, q = 0): the stabilising solution exists
        // only as a limit, so either an error or a P with a tiny residual is acceptable.
        if let Ok(p) = dare(&m(&[&[1.0]]), &m(&[&[1.0]]), &m(&[&[0.0]]), &m(&[&[1.0]])) {
            let res = dare_residual(
                &m(&[&[1.0]]),
                &m(&[&[1.0]]),
                &m(&[&[0.0]]),
                &m(&[&[1.0]]),
                &p,
            );
            assert!(res.unwrap().norm() < 1e-8);
        }
    }

    #[test]
    fn symmetric_helpers() {
        let s = m(&[&[2.0, 1.0], &[1.0, 2.0]]);
        assert!(is_symmetric(&s, SYMMETRY_TOL));
        assert!(!is_symmetric(&m(&[&[1.0, 2.0], &[0.0, 1.0]]), SYMMETRY_TOL));
        assert!(!is_symmetric(&DMatrix::zeros(2, 3), SYMMETRY_TOL));
        assert!((symmetric_eigen_min(&s) - 1.0).abs() < 1e-14);
        assert!((symmetric_eigen_max(&s) - 3.0).abs() < 1e-14);
        assert!((condition_number_spd(&s) - 3.0).abs() < 1e-13);
        assert_eq!(
            condition_number_spd(&m(&[&[1.0, 0.0], &[0.0, -1.0]])),
            f64::INFINITY
        );
        assert!(symmetric_eigen_min(&m(&[&[f64::NAN]])).is_nan());
        assert!(symmetric_eigen_min(&DMatrix::zeros(0, 0)).is_infinite());
        assert!((spectral_radius(&m(&[&[0.0, 1.0], &[-0.25, 0.0]])).unwrap() - 0.5).abs() < 1e-14);
    }
}
