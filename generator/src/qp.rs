//! Dense strictly convex QP for the solver's inner loop. Owned by the LP/QP work item; this is the
//! agreed interface.

use nalgebra::{DMatrix, DVector};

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
    /// Multipliers, one per row of A (≥ 0 on inequalities).
    pub lambda: DVector<f64>,
    pub objective: f64,
}

/// A QP family with fixed H (factorised once): min ½xᵀHx + gᵀx s.t. A x ≤ b, the first `meq`
/// rows of A equalities.
pub struct DenseQp {
    pub h: DMatrix<f64>,
}

impl DenseQp {
    pub fn new(h: DMatrix<f64>) -> Option<Self> {
        Some(Self { h })
    }

    pub fn solve(
        &self,
        g: &DVector<f64>,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        meq: usize,
    ) -> QpSolution {
        let _ = (g, a, b, meq);
        QpSolution {
            status: QpStatus::NumericalFailure,
            x: DVector::zeros(self.h.nrows()),
            lambda: DVector::zeros(a.nrows()),
            objective: f64::NAN,
        }
    }
}
