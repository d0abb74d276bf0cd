//! Dense linear programming for the solver's inner loop (Chebyshev balls, redundancy, feasibility).
//! Owned by the LP/QP work item; this is the agreed interface.

/// Outcome of an LP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LpStatus {
    Optimal,
    Infeasible,
    Unbounded,
    /// The dense path and the clarabel fallback both failed to certify an answer.
    NumericalFailure,
}

#[derive(Clone, Debug)]
pub struct LpSolution {
    pub status: LpStatus,
    /// Optimal point (length n) when `status == Optimal`.
    pub x: Vec<f64>,
    pub objective: f64,
}

/// maximise cᵀx subject to a·x ≤ b, where `a` is m×n row-major and the first `meq` rows are
/// equalities. x is free.
pub fn maximize(c: &[f64], a: &[f64], b: &[f64], meq: usize) -> LpSolution {
    let _ = (c, a, b, meq);
    LpSolution {
        status: LpStatus::NumericalFailure,
        x: Vec::new(),
        objective: f64::NAN,
    }
}
