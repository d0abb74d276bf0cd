//! Dense strictly convex QP for the solver's inner loop.
//!
//! min ½xᵀHx + gᵀx s.t. A x ≤ b, the first `meq` rows of A equalities.
//!
//! # Algorithm
//! Goldfarb–Idnani dual active-set method (Math. Prog. 27, 1983) in the numerically stable
//! `J = L⁻ᵀQ`, `Jᵀ N_A = [R; 0]` form (as in quadprog / QuadProg++), written from scratch:
//!
//! * `H = LLᵀ` is factorised once in [`DenseQp::new`]; each solve starts from the unconstrained
//!   minimiser `x = −H⁻¹g` with `J = L⁻ᵀ`.
//! * Rows are normalised to unit 2-norm internally; zero rows are checked (`0 ≤ b_i`) and dropped.
//! * Equalities are added first (dependent consistent ones are skipped, dependent inconsistent
//!   ones ⇒ infeasible). Then the most violated inequality (violation > [`QP_FEAS_TOL`]) is added
//!   by primal/dual steps; an active inequality whose multiplier would go negative is dropped
//!   (partial step). A constraint whose normal is (to [`QP_DEP_TOL`], in the H⁻¹ metric) in the span
//!   of the active normals gets a pure dual step — this is how duplicate and linearly dependent
//!   active rows are handled: the active set never holds more than n independent rows.
//! * Infeasibility is declared only with a verified Farkas certificate built from the dual step
//!   direction; optimality only after re-checking primal feasibility and the stationarity residual
//!   (`Hx + g + Aᵀλ = 0`, tolerance [`QP_KKT_TOL`]).
//! * Anything the dense path cannot certify (iteration limit, failed checks) goes to clarabel,
//!   counted by [`crate::lp::fallback_count`].

use nalgebra::{DMatrix, DVector};

use crate::lp::{clarabel_solve, dot, note_fallback, ClarabelOutcome};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    Optimal,
    Infeasible,
    NumericalFailure,
}

#[derive(Clone, Debug)]
pub struct QpSolution {
    pub status: QpStatus,
    /// Optimiser (length n).
    pub x: DVector<f64>,
    /// Multipliers, one per row of A (≥ 0 on inequalities), Hx + g + Aᵀλ = 0.
    pub lambda: DVector<f64>,
    pub objective: f64,
}

/// Primal feasibility tolerance on normalised rows (a distance), per row times `1 + |b_i|/‖a_i‖`.
/// Per row, not relative to the largest right-hand side: a far-away bound (the rotor-speed rows
/// of the paper's quadrotor reach 1e7 after scaling) must not loosen the rows that are active.
pub const QP_FEAS_TOL: f64 = 1e-9;
/// A candidate row is linearly dependent on the active rows when the part of `Jᵀn` outside the
/// active span is below `QP_DEP_TOL · ‖Jᵀn‖` (a sine of an angle in the H⁻¹ metric).
pub const QP_DEP_TOL: f64 = 1e-10;
/// Relative tolerance on the final stationarity residual and on the Farkas certificate.
pub const QP_KKT_TOL: f64 = 1e-7;
/// A row with ‖a_i‖₂ ≤ QP_ZERO_ROW_TOL · maxₖ‖a_k‖₂ is treated as the zero row.
pub const QP_ZERO_ROW_TOL: f64 = 1e-12;
/// Symmetry tolerance for H in [`DenseQp::new`], relative to max |H_ij|.
pub const QP_SYM_TOL: f64 = 1e-10;

/// A QP family with fixed H (factorised once): min ½xᵀHx + gᵀx s.t. A x ≤ b, the first `meq`
/// rows of A equalities.
pub struct DenseQp {
    pub h: DMatrix<f64>,
    /// L⁻ᵀ, n×n column-major.
    j0: Vec<f64>,
}

enum Dense {
    Done(QpSolution),
    Fallback,
}

impl DenseQp {
    /// None if H is not square, not symmetric, not finite or not positive definite.
    pub fn new(h: DMatrix<f64>) -> Option<Self> {
        let n = h.nrows();
        if h.ncols() != n || !h.iter().all(|v| v.is_finite()) {
            return None;
        }
        let hmax = h.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for i in 0..n {
            for j in 0..i {
                if (h[(i, j)] - h[(j, i)]).abs() > QP_SYM_TOL * hmax {
                    return None;
                }
            }
        }
        let hs = (&h + h.transpose()) * 0.5;
        let chol = nalgebra::Cholesky::new(hs)?;
        let l = chol.l();
        let linv = l.solve_lower_triangular(&DMatrix::identity(n, n))?;
        let jm = linv.transpose();
        if !jm.iter().all(|v| v.is_finite()) {
            return None;
        }
        // nalgebra is column-major: as_slice is exactly our layout.
        let j0 = jm.as_slice().to_vec();
        Some(Self { h, j0 })
    }

    pub fn solve(
        &self,
        g: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        meq: usize,
    ) -> QpSolution {
        let n = self.h.nrows();
        let m = a.nrows();
        let fail = QpSolution {
            status: QpStatus::NumericalFailure,
            x: DVector::zeros(n),
            lambda: DVector::zeros(m),
            objective: f64::NAN,
        };
        if g.len() != n || b.len() != m || (m > 0 && a.ncols() != n) || meq > m {
            return fail;
        }
        if !g.iter().chain(a.iter()).all(|v| v.is_finite()) || b.iter().any(|v| v.is_nan()) {
            return fail;
        }
        match self.dense(g, a, b, meq) {
            Dense::Done(s) => s,
            Dense::Fallback => {
                note_fallback();
                self.fallback(g, a, b, meq)
            }
        }
    }

    fn objective(&self, g: &DVector<f64>, x: &DVector<f64>) -> f64 {
        0.5 * x.dot(&(&self.h * x)) + g.dot(x)
    }

    fn fallback(
        &self,
        g: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        meq: usize,
    ) -> QpSolution {
        let n = self.h.nrows();
        let m = a.nrows();
        // Rows with b = +∞ are dropped for clarabel.
        let keep: Vec<usize> = (0..m)
            .filter(|&i| i < meq || b[i] != f64::INFINITY)
            .collect();
        let mut ar = Vec::with_capacity(keep.len() * n);
        for &i in &keep {
            for k in 0..n {
                ar.push(a[(i, k)]);
            }
        }
        let br: Vec<f64> = keep.iter().map(|&i| b[i]).collect();
        let res = clarabel_solve(n, Some(self.h.as_slice()), g.as_slice(), &ar, &br, meq);
        match res {
            Some((ClarabelOutcome::Solved, x, z)) => {
                let x = DVector::from_vec(x);
                let mut lambda = DVector::zeros(m);
                for (k, &i) in keep.iter().enumerate() {
                    lambda[i] = if i < meq { z[k] } else { z[k].max(0.0) };
                }
                let objective = self.objective(g, &x);
                QpSolution {
                    status: QpStatus::Optimal,
                    x,
                    lambda,
                    objective,
                }
            }
            Some((ClarabelOutcome::PrimalInfeasible, _, _)) => QpSolution {
                status: QpStatus::Infeasible,
                x: DVector::zeros(n),
                lambda: DVector::zeros(m),
                objective: f64::INFINITY,
            },
            _ => QpSolution {
                status: QpStatus::NumericalFailure,
                x: DVector::zeros(n),
                lambda: DVector::zeros(m),
                objective: f64::NAN,
            },
        }
    }

    fn dense(&self, g: &DVector<f64>, a: &DMatrix<f64>, b: &DVector<f64>, meq: usize) -> Dense {
        let n = self.h.nrows();
        let m = a.nrows();
        let infeasible = || {
            Dense::Done(QpSolution {
                status: QpStatus::Infeasible,
                x: DVector::zeros(n),
                lambda: DVector::zeros(m),
                objective: f64::INFINITY,
            })
        };
        // Normalised rows, row-major.
        let mut an = vec![0.0; m * n];
        let mut bn = vec![0.0; m];
        let mut scale = vec![0.0; m];
        let mut live = vec![true; m];
        let mut maxnorm = 0.0f64;
        for i in 0..m {
            let nrm = (0..n).map(|k| a[(i, k)] * a[(i, k)]).sum::<f64>().sqrt();
            scale[i] = nrm;
            maxnorm = maxnorm.max(nrm);
        }
        for i in 0..m {
            let is_eq = i < meq;
            if b[i] == f64::INFINITY && !is_eq {
                live[i] = false;
                continue;
            }
            if !b[i].is_finite() {
                return infeasible();
            }
            if scale[i] <= QP_ZERO_ROW_TOL * maxnorm || scale[i] == 0.0 {
                live[i] = false;
                continue;
            }
            for k in 0..n {
                an[i * n + k] = a[(i, k)] / scale[i];
            }
            bn[i] = b[i] / scale[i];
        }
        let ftol = |i: usize| QP_FEAS_TOL * (1.0 + bn[i].abs());
        for i in 0..m {
            if scale[i] <= QP_ZERO_ROW_TOL * maxnorm || scale[i] == 0.0 {
                let bad = if i < meq {
                    b[i].abs() > QP_FEAS_TOL
                } else {
                    b[i] < -QP_FEAS_TOL
                };
                if bad {
                    return infeasible();
                }
            }
        }

        let mut gi = GoldfarbIdnani::new(n, m, &self.j0, g.as_slice());
        let max_iter = 100 + 10 * (m + n);
        // Equalities.
        for e in 0..meq {
            if !live[e] {
                continue;
            }
            let row = &an[e * n..e * n + n];
            let s = bn[e] - dot(row, &gi.x);
            gi.compute_step(row);
            if gi.dependent() {
                if s.abs() > 10.0 * ftol(e) {
                    // a_e is a combination of earlier equalities with inconsistent right side.
                    if gi.certify_infeasible(&an, &bn, e, meq) {
                        return infeasible();
                    }
                    return Dense::Fallback;
                }
                continue;
            }
            let t = -s / gi.z_dot_n();
            gi.take_step(t, row);
            gi.add(e);
        }
        // Inequalities.
        let mut iter = 0usize;
        loop {
            iter += 1;
            if iter > max_iter {
                return Dense::Fallback;
            }
            // Most violated inactive inequality.
            let mut p = usize::MAX;
            let mut worst = 0.0;
            for i in meq..m {
                if !live[i] || gi.is_active[i] {
                    continue;
                }
                let s = bn[i] - dot(&an[i * n..i * n + n], &gi.x);
                if s < -ftol(i) && s < worst {
                    worst = s;
                    p = i;
                }
            }
            if p == usize::MAX {
                break;
            }
            gi.up = 0.0;
            // Steps for constraint p until it is added.
            loop {
                iter += 1;
                if iter > max_iter {
                    return Dense::Fallback;
                }
                let row = &an[p * n..p * n + n];
                let s = bn[p] - dot(row, &gi.x);
                gi.compute_step(row);
                // Dual blocking among active inequalities.
                let mut t1 = f64::INFINITY;
                let mut l = usize::MAX;
                for k in 0..gi.q {
                    if gi.act[k] < meq {
                        continue;
                    }
                    if gi.r[k] > 0.0 {
                        let t = gi.u[k] / gi.r[k];
                        if t < t1 {
                            t1 = t;
                            l = k;
                        }
                    }
                }
                let dep = gi.dependent();
                let t2 = if dep {
                    f64::INFINITY
                } else {
                    -s / gi.z_dot_n()
                };
                if !t1.is_finite() && !t2.is_finite() {
                    if gi.certify_infeasible(&an, &bn, p, meq) {
                        return infeasible();
                    }
                    return Dense::Fallback;
                }
                if t2 <= t1 {
                    // Full step: p becomes active.
                    let row = &an[p * n..p * n + n];
                    gi.take_step(t2, row);
                    gi.add(p);
                    break;
                }
                // Partial step (primal+dual, or dual only) then drop the blocking constraint.
                if dep {
                    gi.dual_step(t1);
                } else {
                    let row = &an[p * n..p * n + n];
                    gi.take_step(t1, row);
                }
                gi.u[l] = 0.0;
                gi.drop(l);
            }
        }
        // Verify.
        let x = DVector::from_column_slice(&gi.x);
        if !gi.x.iter().all(|v| v.is_finite()) {
            return Dense::Fallback;
        }
        for i in 0..m {
            if !live[i] {
                continue;
            }
            let s = bn[i] - dot(&an[i * n..i * n + n], &gi.x);
            let bad = if i < meq {
                s.abs() > 10.0 * ftol(i)
            } else {
                s < -10.0 * ftol(i)
            };
            if bad {
                return Dense::Fallback;
            }
        }
        let mut lambda = DVector::zeros(m);
        for k in 0..gi.q {
            let i = gi.act[k];
            let u = if i < meq { gi.u[k] } else { gi.u[k].max(0.0) };
            lambda[i] = u / scale[i];
        }
        let hx = &self.h * &x;
        let mut res = &hx + g;
        let mut rscale = 1.0 + g.amax() + hx.amax();
        for k in 0..gi.q {
            let i = gi.act[k];
            let li = lambda[i];
            for j in 0..n {
                res[j] += li * a[(i, j)];
            }
            rscale += (li * scale[i]).abs();
        }
        if !(res.amax() <= QP_KKT_TOL * rscale) {
            return Dense::Fallback;
        }
        let objective = self.objective(g, &x);
        Dense::Done(QpSolution {
            status: QpStatus::Optimal,
            x,
            lambda,
            objective,
        })
    }
}

/// Goldfarb–Idnani state. Constraints are `a_i x ≤ b_i`; in G–I's `nᵀx ≥ β` form `n_i = −a_i`.
struct GoldfarbIdnani {
    n: usize,
    x: Vec<f64>,
    /// J, n×n column-major (column c at `j[c*n..]`).
    j: Vec<f64>,
    /// R, upper triangular, column-major n×n.
    rm: Vec<f64>,
    /// Active constraint indices in R-column order.
    act: Vec<usize>,
    /// Their multipliers.
    u: Vec<f64>,
    /// Multiplier of the constraint being added.
    up: f64,
    is_active: Vec<bool>,
    q: usize,
    d: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    dnorm: f64,
    d2norm: f64,
}

impl GoldfarbIdnani {
    fn new(n: usize, m: usize, j0: &[f64], g: &[f64]) -> Self {
        let j = j0.to_vec();
        // x = −J Jᵀ g.
        let jtg: Vec<f64> = (0..n).map(|c| dot(&j[c * n..c * n + n], g)).collect();
        let mut x = vec![0.0; n];
        for c in 0..n {
            for k in 0..n {
                x[k] -= j[c * n + k] * jtg[c];
            }
        }
        Self {
            n,
            x,
            j,
            rm: vec![0.0; n * n],
            act: Vec::with_capacity(n),
            u: Vec::with_capacity(n),
            up: 0.0,
            is_active: vec![false; m],
            q: 0,
            d: vec![0.0; n],
            z: vec![0.0; n],
            r: vec![0.0; n],
            dnorm: 0.0,
            d2norm: 0.0,
        }
    }

    /// d = Jᵀn (n = −row), z = J₂d₂ (primal direction), r = R⁻¹d₁ (dual direction).
    fn compute_step(&mut self, row: &[f64]) {
        let n = self.n;
        for c in 0..n {
            self.d[c] = -dot(&self.j[c * n..c * n + n], row);
        }
        self.dnorm = dot(&self.d, &self.d).sqrt();
        self.d2norm = dot(&self.d[self.q..], &self.d[self.q..]).sqrt();
        self.z.iter_mut().for_each(|v| *v = 0.0);
        for c in self.q..n {
            let dc = self.d[c];
            for k in 0..n {
                self.z[k] += self.j[c * n + k] * dc;
            }
        }
        for i in (0..self.q).rev() {
            let mut s = self.d[i];
            for k in i + 1..self.q {
                s -= self.rm[k * n + i] * self.r[k];
            }
            self.r[i] = s / self.rm[i * n + i];
        }
    }

    fn dependent(&self) -> bool {
        !(self.d2norm > QP_DEP_TOL * self.dnorm)
    }

    /// zᵀn = ‖d₂‖².
    fn z_dot_n(&self) -> f64 {
        self.d2norm * self.d2norm
    }

    /// x += t z, u −= t r, up += t.
    fn take_step(&mut self, t: f64, _row: &[f64]) {
        for k in 0..self.n {
            self.x[k] += t * self.z[k];
        }
        self.dual_step(t);
    }

    fn dual_step(&mut self, t: f64) {
        for k in 0..self.q {
            self.u[k] -= t * self.r[k];
        }
        self.up += t;
    }

    /// Adds the constraint whose d was last computed (Givens rotations on J, new column of R).
    fn add(&mut self, i: usize) {
        let n = self.n;
        let q = self.q;
        for jc in (q + 1..n).rev() {
            let (cc, ss) = (self.d[jc - 1], self.d[jc]);
            let h = (cc * cc + ss * ss).sqrt();
            if h == 0.0 {
                continue;
            }
            let (c, s) = (cc / h, ss / h);
            self.d[jc - 1] = h;
            self.d[jc] = 0.0;
            for k in 0..n {
                let t1 = self.j[(jc - 1) * n + k];
                let t2 = self.j[jc * n + k];
                self.j[(jc - 1) * n + k] = c * t1 + s * t2;
                self.j[jc * n + k] = s * t1 - c * t2;
            }
        }
        for k in 0..=q {
            self.rm[q * n + k] = self.d[k];
        }
        self.is_active[i] = true;
        self.act.push(i);
        self.u.push(self.up);
        self.up = 0.0;
        self.q += 1;
    }

    /// Drops the active constraint at position l and restores R to triangular form.
    fn drop(&mut self, l: usize) {
        let n = self.n;
        let i = self.act.remove(l);
        self.u.remove(l);
        self.is_active[i] = false;
        self.q -= 1;
        let q = self.q;
        // Shift columns of R left.
        for c in l..q {
            for k in 0..=c + 1 {
                self.rm[c * n + k] = self.rm[(c + 1) * n + k];
            }
        }
        for k in 0..n {
            self.rm[q * n + k] = 0.0;
        }
        // R is now upper Hessenberg from column l: rotate rows (c, c+1).
        for c in l..q {
            let (a, bb) = (self.rm[c * n + c], self.rm[c * n + c + 1]);
            let h = (a * a + bb * bb).sqrt();
            if h == 0.0 {
                continue;
            }
            let (cs, sn) = (a / h, bb / h);
            self.rm[c * n + c] = h;
            self.rm[c * n + c + 1] = 0.0;
            for k in c + 1..q {
                let t1 = self.rm[k * n + c];
                let t2 = self.rm[k * n + c + 1];
                self.rm[k * n + c] = cs * t1 + sn * t2;
                self.rm[k * n + c + 1] = sn * t1 - cs * t2;
            }
            for k in 0..n {
                let t1 = self.j[c * n + k];
                let t2 = self.j[(c + 1) * n + k];
                self.j[c * n + k] = cs * t1 + sn * t2;
                self.j[(c + 1) * n + k] = sn * t1 - cs * t2;
            }
        }
    }

    /// Farkas check for the last computed step of row p: y_p = 1, y_k = −r_k on the active set
    /// gives Σ y_i a_i ≈ 0 with y ≥ 0 on inequalities and bᵀy < 0.
    fn certify_infeasible(&self, an: &[f64], bn: &[f64], p: usize, meq: usize) -> bool {
        let n = self.n;
        let mut res: Vec<f64> = an[p * n..p * n + n].to_vec();
        let mut by = bn[p];
        // The certificate's bᵀy must be negative beyond the rounding of its own terms.
        let mut bscale = bn[p].abs();
        let mut ysum = 1.0;
        for k in 0..self.q {
            let i = self.act[k];
            // r was computed for n_p = −a_p against n_i = −a_i: a_p = Σ r_k a_k.
            let y = -self.r[k];
            if i >= meq && y < -QP_KKT_TOL * (1.0 + ysum) {
                return false;
            }
            for c in 0..n {
                res[c] += y * an[i * n + c];
            }
            by += y * bn[i];
            bscale += (y * bn[i]).abs();
            ysum += y.abs();
        }
        if p < meq {
            // Only equalities are active in the equality phase: y may be negated.
            by = -by.abs();
        }
        let rmax = res.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        rmax <= QP_KKT_TOL * ysum && by < -QP_FEAS_TOL * (1.0 + bscale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lp::{clarabel_solve_tol, thread_fallback_count};
    use crate::rng::SplitMix64;

    fn random_spd(rng: &mut SplitMix64, n: usize, log10_cond: f64) -> DMatrix<f64> {
        // Q diag(λ) Qᵀ with a random orthogonal Q (QR of a Gaussian matrix).
        let gm = DMatrix::from_fn(n, n, |_, _| rng.normal());
        let q = gm.qr().q();
        let lam = DVector::from_fn(n, |i, _| {
            let t = if n > 1 {
                i as f64 / (n - 1) as f64
            } else {
                0.0
            };
            10f64.powf(log10_cond * t) * rng.range(0.5, 1.5)
        });
        let h = &q * DMatrix::from_diagonal(&lam) * q.transpose();
        (&h + h.transpose()) * 0.5
    }

    struct Case {
        h: DMatrix<f64>,
        g: DVector<f64>,
        a: DMatrix<f64>,
        b: DVector<f64>,
        meq: usize,
    }

    fn random_case(rng: &mut SplitMix64, n: usize, m: usize, meq: usize, log10_cond: f64) -> Case {
        let h = random_spd(rng, n, log10_cond);
        let g = DVector::from_fn(n, |_, _| 10.0 * rng.normal());
        let xc = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
        let a = DMatrix::from_fn(m, n, |_, _| rng.normal());
        let mut b = DVector::zeros(m);
        for i in 0..m {
            let v = a.row(i).transpose().dot(&xc);
            b[i] = if i < meq { v } else { v + rng.range(0.0, 2.0) };
        }
        Case { h, g, a, b, meq }
    }

    fn reference(c: &Case) -> (ClarabelOutcome, DVector<f64>) {
        let n = c.h.nrows();
        let m = c.a.nrows();
        let mut ar = Vec::new();
        for i in 0..m {
            for k in 0..n {
                ar.push(c.a[(i, k)]);
            }
        }
        // Tight tolerances first; clarabel sometimes stalls there, then its defaults.
        for tol in [Some(1e-11), Some(1e-9), None] {
            let (st, x, _) = clarabel_solve_tol(
                n,
                Some(c.h.as_slice()),
                c.g.as_slice(),
                &ar,
                c.b.as_slice(),
                c.meq,
                tol,
            )
            .unwrap();
            if st != ClarabelOutcome::Failed {
                return (st, DVector::from_vec(x));
            }
        }
        (ClarabelOutcome::Failed, DVector::zeros(n))
    }

    /// KKT check of our own answer (independent of clarabel).
    fn check_kkt(c: &Case, s: &QpSolution, tol: f64) {
        let n = c.h.nrows();
        let m = c.a.nrows();
        assert_eq!(s.x.len(), n);
        assert_eq!(s.lambda.len(), m);
        let res = &c.h * &s.x + &c.g + c.a.transpose() * &s.lambda;
        let scale = 1.0 + c.g.amax() + (&c.h * &s.x).amax() + s.lambda.amax() * c.a.amax();
        assert!(
            res.amax() <= tol * scale,
            "stationarity {} (scale {scale})",
            res.amax()
        );
        let bs = 1.0 + c.b.amax();
        for i in 0..m {
            let ri = c.a.row(i).transpose().dot(&s.x) - c.b[i];
            let an = c.a.row(i).norm();
            if i < c.meq {
                assert!(ri.abs() <= 1e-8 * bs * an.max(1.0), "eq {i} residual {ri}");
            } else {
                assert!(ri <= 1e-8 * bs * an.max(1.0), "row {i} violated by {ri}");
                assert!(s.lambda[i] >= 0.0, "negative multiplier");
                // Complementarity.
                assert!(
                    (s.lambda[i] * ri).abs() <= tol * scale * bs,
                    "complementarity {i}"
                );
            }
        }
        let obj = 0.5 * s.x.dot(&(&c.h * &s.x)) + c.g.dot(&s.x);
        assert!((obj - s.objective).abs() <= 1e-12 * (1.0 + obj.abs()));
    }

    fn compare(c: &Case, kkt_tol: f64, obj_tol: f64, x_tol: f64) {
        let qp = DenseQp::new(c.h.clone()).expect("spd");
        let s = qp.solve(&c.g, &c.a, &c.b, c.meq);
        let (rst, rx) = reference(c);
        assert_eq!(rst, ClarabelOutcome::Solved);
        assert_eq!(s.status, QpStatus::Optimal);
        check_kkt(c, &s, kkt_tol);
        let robj = 0.5 * rx.dot(&(&c.h * &rx)) + c.g.dot(&rx);
        assert!(
            (s.objective - robj).abs() <= obj_tol * (1.0 + robj.abs()),
            "objective {} vs {robj}",
            s.objective
        );
        let xs = 1.0 + rx.amax();
        assert!((&s.x - &rx).amax() <= x_tol * xs, "x {} vs {}", s.x, rx);
    }

    #[test]
    fn random_qps_match_clarabel() {
        let mut rng = SplitMix64::new(11);
        let before = thread_fallback_count();
        for it in 0..300 {
            let n = 1 + rng.below(30);
            let m = rng.below(200);
            let meq = if it % 4 == 0 {
                rng.below(n.min(3) + 1).min(m)
            } else {
                0
            };
            let lc = rng.range(0.0, 4.0);
            let c = random_case(&mut rng, n, m, meq, lc);
            compare(&c, 1e-9, 1e-8, 1e-6);
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    #[test]
    fn ill_conditioned_qps() {
        let mut rng = SplitMix64::new(12);
        let before = thread_fallback_count();
        for _ in 0..150 {
            let n = 2 + rng.below(20);
            let m = 1 + rng.below(100);
            let c = random_case(&mut rng, n, m, 0, 8.0);
            let qp = DenseQp::new(c.h.clone()).expect("spd");
            let s = qp.solve(&c.g, &c.a, &c.b, 0);
            assert_eq!(s.status, QpStatus::Optimal);
            check_kkt(&c, &s, 1e-7);
            let (rst, rx) = reference(&c);
            if rst == ClarabelOutcome::Solved {
                let robj = 0.5 * rx.dot(&(&c.h * &rx)) + c.g.dot(&rx);
                // Ours is KKT-certified; the IPM is at best as accurate.
                assert!(
                    s.objective <= robj + 1e-6 * (1.0 + robj.abs()),
                    "{} vs {robj}",
                    s.objective
                );
            }
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    /// Duplicate rows, scaled duplicates, and more rows tight at the optimum than variables.
    #[test]
    fn degenerate_qps() {
        let mut rng = SplitMix64::new(13);
        let before = thread_fallback_count();
        for it in 0..300 {
            let n = 2 + rng.below(12);
            let lc = rng.range(0.0, 3.0);
            let h = random_spd(&mut rng, n, lc);
            // Choose x* and rows tight there; g = −Hx* − Aᵀμ with μ > 0 on the first k rows.
            let xs = DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0));
            let ntight = 1 + rng.below(2 * n + 3);
            let mut rows: Vec<(DVector<f64>, f64)> = Vec::new();
            for _ in 0..ntight {
                let r = DVector::from_fn(n, |_, _| rng.normal());
                let bi = r.dot(&xs);
                rows.push((r, bi));
            }
            let mut g = -(&h * &xs);
            for (r, _) in rows.iter().take(ntight.min(n)) {
                g -= r * rng.range(0.1, 2.0);
            }
            let ndup = rng.below(ntight + 2);
            for _ in 0..ndup {
                let k = rng.below(rows.len());
                let sc = if it % 2 == 0 {
                    1.0
                } else {
                    rng.range(0.01, 100.0)
                };
                let (r, bi) = rows[k].clone();
                rows.push((r * sc, bi * sc));
            }
            for _ in 0..rng.below(40) {
                let r = DVector::from_fn(n, |_, _| rng.normal());
                let bi = r.dot(&xs) + rng.range(0.0, 1.0);
                rows.push((r, bi));
            }
            for i in (1..rows.len()).rev() {
                let j = rng.below(i + 1);
                rows.swap(i, j);
            }
            let m = rows.len();
            let a = DMatrix::from_fn(m, n, |i, k| rows[i].0[k]);
            let b = DVector::from_fn(m, |i, _| rows[i].1);
            let c = Case { h, g, a, b, meq: 0 };
            let qp = DenseQp::new(c.h.clone()).unwrap();
            let s = qp.solve(&c.g, &c.a, &c.b, 0);
            assert_eq!(s.status, QpStatus::Optimal, "it {it}");
            check_kkt(&c, &s, 1e-9);
            // x* is optimal by construction and strictly convex ⇒ unique.
            assert!(
                (&s.x - &xs).amax() <= 1e-8 * (1.0 + xs.amax()),
                "it {it}: {} vs {}",
                s.x,
                xs
            );
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    #[test]
    fn infeasible_qps() {
        let mut rng = SplitMix64::new(14);
        let before = thread_fallback_count();
        for it in 0..300 {
            let n = 1 + rng.below(20);
            let m = rng.below(80);
            let meq = if it % 3 == 0 { 1.min(m) } else { 0 };
            let lc = rng.range(0.0, 6.0);
            let mut c = random_case(&mut rng, n, m, meq, lc);
            // Append a contradicting pair r·x ≤ β, −s·r·x ≤ −s(β + gap); or, every third case,
            // an equality-inconsistent pair placed before the other rows.
            let r = DVector::from_fn(n, |_, _| rng.normal());
            let beta = rng.range(-3.0, 3.0);
            let gap = 10f64.powf(rng.range(-4.0, 1.0));
            let sc = rng.range(0.1, 10.0);
            let mut a = DMatrix::zeros(m + 2, n);
            let mut b = DVector::zeros(m + 2);
            let off = if it % 3 == 1 { 2 } else { 0 };
            let eqpair = it % 3 == 1;
            for i in 0..m {
                a.set_row(i + off, &c.a.row(i));
                b[i + off] = c.b[i];
            }
            let (p1, p2) = if eqpair { (0, 1) } else { (m, m + 1) };
            a.set_row(p1, &r.transpose());
            b[p1] = beta;
            a.set_row(p2, &(-&r * sc).transpose());
            b[p2] = -sc * (beta + gap);
            c.a = a;
            c.b = b;
            if eqpair {
                c.meq = 2;
            } else if c.meq > 0 {
                // keep the first random equality first
            }
            let qp = DenseQp::new(c.h.clone()).unwrap();
            let s = qp.solve(&c.g, &c.a, &c.b, c.meq);
            assert_eq!(s.status, QpStatus::Infeasible, "it {it}");
            let (rst, _) = reference(&c);
            assert_eq!(rst, ClarabelOutcome::PrimalInfeasible, "it {it}");
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
        // Zero row with negative right-hand side.
        let qp = DenseQp::new(DMatrix::identity(2, 2)).unwrap();
        let s = qp.solve(
            &DVector::from_vec(vec![1.0, 1.0]),
            &DMatrix::from_row_slice(1, 2, &[0.0, 0.0]),
            &DVector::from_vec(vec![-1.0]),
            0,
        );
        assert_eq!(s.status, QpStatus::Infeasible);
    }

    #[test]
    fn new_rejects_non_spd_and_bad_input() {
        assert!(DenseQp::new(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0])).is_none());
        assert!(DenseQp::new(DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0])).is_none());
        assert!(DenseQp::new(DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0])).is_none());
        assert!(DenseQp::new(DMatrix::zeros(2, 3)).is_none());
        let qp = DenseQp::new(DMatrix::identity(2, 2)).unwrap();
        let s = qp.solve(
            &DVector::from_vec(vec![f64::NAN, 1.0]),
            &DMatrix::zeros(0, 2),
            &DVector::zeros(0),
            0,
        );
        assert_eq!(s.status, QpStatus::NumericalFailure);
        // Unconstrained and a simple active constraint with a known answer.
        let s = qp.solve(
            &DVector::from_vec(vec![-2.0, 0.0]),
            &DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 0.0]),
            &DVector::from_vec(vec![1.0, 1.0]),
            0,
        );
        assert_eq!(s.status, QpStatus::Optimal);
        assert!((s.x[0] - 1.0).abs() < 1e-14 && s.x[1].abs() < 1e-14);
        assert!((s.lambda[0] + s.lambda[1] - 1.0).abs() < 1e-12);
        assert!((s.objective + 1.5).abs() < 1e-12);
    }

    /// QP_FEAS_TOL is per row: a far-away bound with a huge right-hand side (the paper
    /// quadrotor's rotor-speed rows reach 1e7 after scaling) must not loosen the active row.
    /// With a tolerance relative to max |b_i| (1e-2 here) the 1e-3 violation below was accepted.
    #[test]
    fn feasibility_tolerance_is_per_row() {
        let qp = DenseQp::new(DMatrix::identity(2, 2)).unwrap();
        let s = qp.solve(
            &DVector::from_vec(vec![-(1.0 + 1e-3), 0.0]),
            &DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]),
            &DVector::from_vec(vec![1.0, 1e7]),
            0,
        );
        assert_eq!(s.status, QpStatus::Optimal);
        assert!(s.x[0] <= 1.0 + QP_FEAS_TOL, "x1 = {}", s.x[0]);
        assert!((s.lambda[0] - 1e-3).abs() < 1e-12);
    }
}
