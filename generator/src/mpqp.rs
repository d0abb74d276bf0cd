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
}
