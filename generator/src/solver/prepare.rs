//! Bringing an mpQP into the form the explorer works in, and back:
//!
//! 1. θ is scaled to the unit box, θ = centre + scale∘θ̃, so every tolerance is relative to the
//!    domain.
//! 2. Equality rows are eliminated through an SVD, z = z_p(θ) + N y, so the explorer sees a pure
//!    inequality mpQP and the terminal constraint x(N) = 0 cannot cause primal degeneracy.
//! 3. The reduced Hessian is Jacobi-scaled, y = D w with D = diag(H_ii)^(−½): this is what turns the
//!    paper's condition number ≈ 5e8 into something the tolerances can live with.
//! 4. Rows are unit-normalised in w; rows that no longer involve w become constraints on θ̃ alone;
//!    duplicate rows and rows dominated by a parallel twin are merged.

use nalgebra::{DMatrix, DVector};

use crate::artifact::Conditioning;
use crate::mpqp::MpQp;
use crate::polytope::{normalise_row, NormalisedRow, Polytope};

use super::{SolverError, Tolerances};

/// The scaled, inequality-only problem
/// min ½wᵀHw + (f + Fθ̃)ᵀw s.t. A w ≤ b + Bθ̃, θ̃ ∈ `theta_set`, with H unit-diagonal.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub p: usize,
    pub nw: usize,
    pub h: DMatrix<f64>,
    /// Lower Cholesky factor of `h`.
    pub l: DMatrix<f64>,
    pub f: DVector<f64>,
    pub f_theta: DMatrix<f64>,
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub b_theta: DMatrix<f64>,
    /// For each row of `a`: the original mpQP row(s) it stands for (first is the representative).
    pub row_origin: Vec<Vec<usize>>,
    /// θ̃-only constraints: the unit box (first 2p rows) and rows that lost their w-part.
    pub theta_set: Polytope,
    /// θ = theta_center + theta_scale ∘ θ̃.
    pub theta_center: DVector<f64>,
    pub theta_scale: DVector<f64>,
    /// z = z_offset + z_theta θ̃ + z_w w.
    pub z_offset: DVector<f64>,
    pub z_theta: DMatrix<f64>,
    pub z_w: DMatrix<f64>,
    /// Original equality rows (always active).
    pub equalities: Vec<usize>,
    pub conditioning: Conditioning,
}

impl Prepared {
    pub fn m(&self) -> usize {
        self.a.nrows()
    }
}

pub fn prepare(qp: &MpQp, tol: &Tolerances) -> Result<Prepared, SolverError> {
    let n = qp.n();
    let p = qp.p();
    let mut actions = Vec::new();

    // 1. θ scaling.
    let theta_center = (&qp.theta_min + &qp.theta_max) * 0.5;
    let theta_scale = (&qp.theta_max - &qp.theta_min) * 0.5;
    for i in 0..p {
        if !(theta_scale[i] > 0.0) || !theta_scale[i].is_finite() {
            return Err(SolverError::Input(format!(
                "theta_min[{i}] = {:?} and theta_max[{i}] = {:?} leave no room: the domain must have positive and finite width in every parameter (remove the parameter, widen its bounds, or bring them within ±1e150)",
                qp.theta_min[i], qp.theta_max[i]
            )));
        }
    }
    let s = DMatrix::from_diagonal(&theta_scale);
    // Substituting θ = c + Sθ̃.
    let f = &qp.f + &qp.f_theta * &theta_center;
    let f_theta = &qp.f_theta * &s;
    let b = &qp.b + &qp.b_theta * &theta_center;
    let b_theta = &qp.b_theta * &s;
    actions.push("parameters scaled to the unit box".to_string());

    // 2. Equality elimination.
    let eq: Vec<usize> = qp.equalities.clone();
    let ineq: Vec<usize> = (0..qp.m()).filter(|i| !qp.is_equality(*i)).collect();
    let (z_offset, z_theta, null) = if eq.is_empty() {
        (
            DVector::zeros(n),
            DMatrix::zeros(n, p),
            DMatrix::identity(n, n),
        )
    } else {
        eliminate_equalities(qp, &eq, &b, &b_theta, tol, &mut actions)?
    };
    let nred = null.ncols();

    let h_full = &qp.h;
    let hy = null.transpose() * h_full * &null;
    let fy = null.transpose() * (h_full * &z_offset + &f);
    let fy_theta = null.transpose() * (h_full * &z_theta + &f_theta);
    let cond_before = condition_spd(&qp.h);

    // 3. Jacobi scaling.
    let mut d = DVector::zeros(nred);
    for i in 0..nred {
        let hii = hy[(i, i)];
        if !(hii > 0.0) {
            return Err(SolverError::Input(format!(
                "the Hessian restricted to the equality constraints' null space is not positive definite (diagonal entry {i} is {hii:e}); check H (or Q, R) and the equalities"
            )));
        }
        d[i] = 1.0 / hii.sqrt();
    }
    let dm = DMatrix::from_diagonal(&d);
    let h = &dm * &hy * &dm;
    let h = (&h + h.transpose()) * 0.5;
    let fw = &dm * fy;
    let fw_theta = &dm * fy_theta;
    let z_w = &null * &dm;
    let cond_after = condition_spd(&h);
    if nred > 0 {
        actions.push(format!(
            "Jacobi scaling of the {nred}×{nred} Hessian: condition number {cond_before:.3e} → {cond_after:.3e}"
        ));
    }
    let l = match h.clone().cholesky() {
        Some(c) => c.l(),
        None if nred == 0 => DMatrix::zeros(0, 0),
        None => {
            return Err(SolverError::Input(format!(
                "the Hessian is not positive definite after scaling (condition number {cond_after:.3e}); the cost must be strictly convex in the free inputs (check R > 0 or H > 0)"
            )))
        }
    };

    // 4. Rows.
    let mut theta_set = Polytope::from_box(&vec![-1.0; p], &vec![1.0; p]);
    let mut rows_a: Vec<Vec<f64>> = Vec::new();
    let mut rows_b: Vec<f64> = Vec::new();
    let mut rows_bt: Vec<Vec<f64>> = Vec::new();
    let mut origin: Vec<Vec<usize>> = Vec::new();
    let mut parameter_rows = 0;
    let mut merged = 0;
    for &i in &ineq {
        // A z ≤ b + Bθ̃ with z = z_offset + z_theta θ̃ + z_w w.
        let ai = qp.a.row(i);
        let aw: Vec<f64> = (ai * &z_w).iter().copied().collect();
        let bi = b[i] - (ai * &z_offset)[0];
        let bti: Vec<f64> = (b_theta.row(i) - ai * &z_theta).iter().copied().collect();
        let orig_norm = ai.norm();
        let w_norm = aw.iter().map(|v| v * v).sum::<f64>().sqrt();
        if nred == 0 || w_norm <= tol.zero_row * orig_norm.max(1e-300) * d.max() {
            // 0 ≤ bi + Bθ̃  ⇔  −B θ̃ ≤ bi.
            let g: Vec<f64> = bti.iter().map(|v| -v).collect();
            match normalise_row(&g, bi, tol.feasibility) {
                NormalisedRow::Row(g, h) => {
                    if theta_set.find_row(&g, h).is_none() {
                        theta_set.push(&g, h);
                    }
                    parameter_rows += 1;
                }
                NormalisedRow::AlwaysTrue => {}
                NormalisedRow::Empty => {
                    return Err(SolverError::Infeasible(format!(
                        "constraint row {i} reads 0 ≤ {bi:e} for every parameter: the problem is infeasible everywhere"
                    )))
                }
            }
            continue;
        }
        let g: Vec<f64> = aw.iter().map(|v| v / w_norm).collect();
        let hb = bi / w_norm;
        let gt: Vec<f64> = bti.iter().map(|v| v / w_norm).collect();
        // A parallel twin with the same θ-dependence: keep the tighter offset.
        let twin = (0..rows_a.len()).find(|&k| {
            rows_a[k]
                .iter()
                .zip(&g)
                .all(|(x, y)| (x - y).abs() <= tol.same_row)
                && rows_bt[k]
                    .iter()
                    .zip(&gt)
                    .all(|(x, y)| (x - y).abs() <= tol.same_row)
        });
        match twin {
            Some(k) => {
                merged += 1;
                if hb < rows_b[k] - tol.same_row {
                    rows_b[k] = hb;
                    origin[k].insert(0, i);
                } else {
                    origin[k].push(i);
                }
            }
            None => {
                rows_a.push(g);
                rows_b.push(hb);
                rows_bt.push(gt);
                origin.push(vec![i]);
            }
        }
    }
    if parameter_rows > 0 {
        actions.push(format!(
            "{parameter_rows} rows constrain θ alone and were moved to the parameter set"
        ));
    }
    if merged > 0 {
        actions.push(format!(
            "{merged} duplicate or parallel-dominated rows merged"
        ));
    }
    let m = rows_a.len();
    let a = DMatrix::from_fn(m, nred, |r, c| rows_a[r][c]);
    let bv = DVector::from_vec(rows_b);
    let bt = DMatrix::from_fn(m, p, |r, c| rows_bt[r][c]);

    Ok(Prepared {
        p,
        nw: nred,
        h,
        l,
        f: fw,
        f_theta: fw_theta,
        a,
        b: bv,
        b_theta: bt,
        row_origin: origin,
        theta_set,
        theta_center,
        theta_scale,
        z_offset,
        z_theta,
        z_w,
        equalities: eq,
        conditioning: Conditioning {
            hessian_condition_before: cond_before,
            hessian_condition_after: cond_after,
            actions,
        },
    })
}

/// (z_p, Z, N) of [`eliminate_equalities`].
type Elimination = (DVector<f64>, DMatrix<f64>, DMatrix<f64>);

/// z = z_p + Z θ̃ + N y solves the equality rows for every θ̃; N spans their null space.
fn eliminate_equalities(
    qp: &MpQp,
    eq: &[usize],
    b: &DVector<f64>,
    b_theta: &DMatrix<f64>,
    tol: &Tolerances,
    actions: &mut Vec<String>,
) -> Result<Elimination, SolverError> {
    let n = qp.n();
    let p = qp.p();
    let ne = eq.len();
    let rows = n.max(ne);
    // Pad to a tall square-or-more matrix so that the SVD returns the full right basis.
    let mut ae = DMatrix::zeros(rows, n);
    let mut rhs = DMatrix::zeros(rows, 1 + p);
    for (k, &i) in eq.iter().enumerate() {
        ae.row_mut(k).copy_from(&qp.a.row(i));
        rhs[(k, 0)] = b[i];
        for j in 0..p {
            rhs[(k, 1 + j)] = b_theta[(i, j)];
        }
    }
    let svd = ae.clone().svd(true, true);
    let (u, vt) = (svd.u.expect("u requested"), svd.v_t.expect("v requested"));
    let sv = &svd.singular_values;
    let smax = sv.max();
    // nalgebra returns singular values unsorted in general: order them.
    let mut order: Vec<usize> = (0..sv.len()).collect();
    order.sort_by(|&x, &y| sv[y].total_cmp(&sv[x]));
    let rank = order
        .iter()
        .filter(|&&k| sv[k] > tol.rank * smax.max(1e-300))
        .count();
    if rank == 0 {
        return Err(SolverError::Input("the equality rows are all zero".into()));
    }
    if rank < ne {
        // Dependent rows are fine only if their right-hand sides are dependent too.
        let ur = DMatrix::from_fn(rows, rank, |r, c| u[(r, order[c])]);
        let resid = &rhs - &ur * (ur.transpose() * &rhs);
        let worst = resid.abs().max();
        if worst > tol.rank.sqrt() * (1.0 + rhs.abs().max()) {
            return Err(SolverError::Input(format!(
                "the {ne} equality rows have rank {rank} and inconsistent right-hand sides (residual {worst:e}): they would confine θ to a lower-dimensional set; remove the redundant equalities"
            )));
        }
        actions.push(format!(
            "{} linearly dependent equality rows dropped",
            ne - rank
        ));
    }
    let mut z_offset = DVector::zeros(n);
    let mut z_theta = DMatrix::zeros(n, p);
    for &k in order.iter().take(rank) {
        let v = vt.row(k).transpose();
        let coeff = u.column(k).transpose() * &rhs / sv[k];
        z_offset += &v * coeff[0];
        for j in 0..p {
            z_theta.column_mut(j).axpy(coeff[1 + j], &v, 1.0);
        }
    }
    let null = DMatrix::from_fn(n, n - rank, |r, c| vt[(order[rank + c], r)]);
    actions.push(format!(
        "{ne} equality rows eliminated (rank {rank}): {n} → {} free variables",
        n - rank
    ));
    Ok((z_offset, z_theta, null))
}

/// Ratio of extreme eigenvalues of a symmetric positive semidefinite matrix (∞ if singular).
pub fn condition_spd(m: &DMatrix<f64>) -> f64 {
    if m.nrows() == 0 {
        return 1.0;
    }
    let sym = (m + m.transpose()) * 0.5;
    let e = sym.symmetric_eigenvalues();
    let (lo, hi) = (e.min(), e.max());
    if lo <= 0.0 {
        f64::INFINITY
    } else {
        hi / lo
    }
}
