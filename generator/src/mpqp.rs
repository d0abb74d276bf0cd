//! The multi-parametric quadratic program, the form every problem is reduced to:
//!
//! ```text
//! min_z ½ zᵀHz + (f + Fθ)ᵀz + ½ θᵀYθ + cᵀθ + c0
//! s.t.  A z ≤ b + B θ      (rows listed in `equalities` hold with equality)
//!       θ_min ≤ θ ≤ θ_max
//! ```
//!
//! The θ-only terms (Y, c, c0) do not change the optimiser but make the value function the true
//! cost, which PWA synthesis compares across mode sequences.

use nalgebra::{DMatrix, DVector};

use crate::qp::{DenseQp, QpSolution};

#[derive(Clone, Debug, PartialEq)]
pub struct MpQp {
    /// Hessian, n×n, symmetric positive definite.
    pub h: DMatrix<f64>,
    /// Linear cost, n.
    pub f: DVector<f64>,
    /// Parametric linear cost F, n×p.
    pub f_theta: DMatrix<f64>,
    /// Constraint matrix, m×n.
    pub a: DMatrix<f64>,
    /// Constraint right-hand side, m.
    pub b: DVector<f64>,
    /// Parametric right-hand side B, m×p.
    pub b_theta: DMatrix<f64>,
    /// Indices of rows of `a` that are equalities, ascending.
    pub equalities: Vec<usize>,
    /// Parameter box, p each; entries are finite.
    pub theta_min: DVector<f64>,
    pub theta_max: DVector<f64>,
    /// θ-only cost ½θᵀYθ + cᵀθ + c0 (zero for a raw mpQP unless given).
    pub y: DMatrix<f64>,
    pub c: DVector<f64>,
    pub c0: f64,
}

impl MpQp {
    pub fn n(&self) -> usize {
        self.h.nrows()
    }
    pub fn m(&self) -> usize {
        self.a.nrows()
    }
    pub fn p(&self) -> usize {
        self.theta_min.len()
    }
    pub fn is_equality(&self, row: usize) -> bool {
        self.equalities.binary_search(&row).is_ok()
    }
    /// Total cost at (z, θ).
    pub fn objective(&self, z: &DVector<f64>, theta: &DVector<f64>) -> f64 {
        0.5 * z.dot(&(&self.h * z))
            + (&self.f + &self.f_theta * theta).dot(z)
            + 0.5 * theta.dot(&(&self.y * theta))
            + self.c.dot(theta)
            + self.c0
    }

    /// The QP at one θ solved densely (Goldfarb–Idnani, clarabel as its fallback), independent
    /// of the region solver: z, and the multipliers in this problem's row order. None if H is
    /// not positive definite or θ has the wrong length.
    pub fn solve_dense_at(&self, theta: &DVector<f64>) -> Option<QpSolution> {
        if theta.len() != self.p() {
            return None;
        }
        // DenseQp takes its equality rows first.
        let order: Vec<usize> = self
            .equalities
            .iter()
            .copied()
            .chain((0..self.m()).filter(|i| !self.is_equality(*i)))
            .collect();
        let rhs = &self.b + &self.b_theta * theta;
        let a = DMatrix::from_fn(order.len(), self.n(), |i, j| self.a[(order[i], j)]);
        let b = DVector::from_fn(order.len(), |i, _| rhs[order[i]]);
        let g = &self.f + &self.f_theta * theta;
        let mut solution = DenseQp::new(self.h.clone())?.solve(&g, &a, &b, self.equalities.len());
        let mut lambda = DVector::zeros(self.m());
        for (i, &row) in order.iter().enumerate() {
            lambda[row] = solution.lambda[i];
        }
        solution.lambda = lambda;
        Some(solution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::QpStatus;

    /// min ½|z|² − z₀ − z₁ s.t. z₀ ≤ 0.25 + θ, z₀ + z₁ = 1 (row 1, after an inequality),
    /// z₁ ≤ 2. At θ = 0 the bound is active: z = (0.25, 0.75).
    #[test]
    fn dense_solve_returns_multipliers_in_row_order() {
        let qp = MpQp {
            h: DMatrix::identity(2, 2),
            f: DVector::from_vec(vec![-1.0, -1.0]),
            f_theta: DMatrix::zeros(2, 1),
            a: DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 1.0, 0.0, 1.0]),
            b: DVector::from_vec(vec![0.25, 1.0, 2.0]),
            b_theta: DMatrix::from_row_slice(3, 1, &[1.0, 0.0, 0.0]),
            equalities: vec![1],
            theta_min: DVector::from_vec(vec![-1.0]),
            theta_max: DVector::from_vec(vec![1.0]),
            y: DMatrix::zeros(1, 1),
            c: DVector::zeros(1),
            c0: 0.0,
        };
        let theta = DVector::from_vec(vec![0.0]);
        let s = qp.solve_dense_at(&theta).unwrap();
        assert_eq!(s.status, QpStatus::Optimal);
        assert!((s.x[0] - 0.25).abs() < 1e-12 && (s.x[1] - 0.75).abs() < 1e-12);
        // Stationarity in the original row order: z + f + Aᵀλ = 0.
        let residual = &s.x + &qp.f + qp.a.transpose() * &s.lambda;
        assert!(residual.norm() < 1e-12, "{residual}");
        assert!(s.lambda[0] > 0.1 && s.lambda[2] == 0.0);
        assert!(qp.solve_dense_at(&DVector::zeros(2)).is_none());
    }
}
