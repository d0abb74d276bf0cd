//! The online oracle: solves the CFTOC (or raw mpQP) at one parameter with clarabel, straight from
//! the validated problem, independent of condensing and of the artifact.
//!
//! A CFTOC is posed in sparse (non-condensed) form over v = (u(0), …, u(N−1), x(1), …, x(N)):
//!
//! ```text
//! min  Σ_{k<N} x(k)ᵀQx(k) + u(k)ᵀRu(k) + x(N)ᵀPx(N)            (x(0) = θ, no ½)
//! s.t. x(k+1) = A x(k) + B u(k) + c                 k = 0..N−1   (equalities)
//!      u_min ≤ u(k) ≤ u_max                          k = 0..N−1
//!      x_min ≤ x(k) ≤ x_max                          k = 1..N
//!      Hx x(k) + Hu u(k) ≤ k                         k = 0..N−1
//!      x(N) = 0                                      if the terminal constraint is `Origin`
//! ```
//!
//! Infinite bounds are simply left out. Nothing here uses `crate::condense`: the oracle is the
//! reference the condensed mpQP and the explicit solution are differentially tested against.
//!
//! Internally every problem (CFTOC or raw mpQP) becomes a [`ParametricQp`]: rows
//! `a·v ≤ rhs + bθ·θ` (some equalities) and a cost `½vᵀHv + (q + Qθ·θ)ᵀv`, the θ-only part of the
//! cost being added back afterwards so that [`OracleResult::Optimal::cost`] is the true cost.
//!
//! Answers are certified before they are returned: clarabel's point is polished to an exact
//! active-set solution (`polish`); if that fails, the same sparse QP is solved densely by the
//! Goldfarb–Idnani method of [`crate::qp`] (`dense_answer`, a different algorithm on the
//! non-condensed form, so still independent of the mpQP solver); only if that gives no verdict
//! either is clarabel's point kept, and then only when it is feasible to `POLISH_FEASIBILITY`
//! (else the phase-1 LP decides feasibility). This matters next to the boundary of the feasible
//! set of ill-conditioned problems (the paper's five-input quadrotor, cond ≈ 5e8), where an
//! interior-point "solution" can be infeasible by 1e-7 and 1e-6 cheaper than the true optimum.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, SupportedConeT,
    ZeroConeT,
};
use nalgebra::{DMatrix, DVector};

use crate::mpqp::MpQp;
use crate::problem::{Cftoc, Problem, ProblemKind, TerminalConstraint};

/// Absolute and relative duality-gap tolerance of the oracle's clarabel solves
/// (`tol_gap_abs`, `tol_gap_rel`); clarabel's default is 1e-8.
pub const ORACLE_TOL_GAP: f64 = 1e-10;
/// Primal and dual feasibility tolerance (`tol_feas`) of the oracle's clarabel solves.
pub const ORACLE_TOL_FEAS: f64 = 1e-10;
/// Infeasibility-certificate tolerances (`tol_infeas_abs`, `tol_infeas_rel`).
pub const ORACLE_TOL_INFEAS: f64 = 1e-10;
/// Iteration limit of one oracle solve.
pub const ORACLE_MAX_ITER: u32 = 500;
/// When the tight solve does not converge (`AlmostSolved`, `InsufficientProgress`, …) it is
/// repeated once at this looser gap/feasibility tolerance (clarabel's default); if that does not
/// give a clean answer either, the oracle reports [`OracleError::Numerical`].
pub const ORACLE_FALLBACK_TOL: f64 = 1e-8;
/// Feasibility and multiplier-sign tolerance (relative) that a polished active-set solution must
/// meet to replace clarabel's interior-point solution (see `ParametricQp::polish`).
pub const POLISH_FEASIBILITY: f64 = 1e-9;
/// Active-set corrections tried by the polishing step before keeping clarabel's point.
pub const POLISH_ITERATIONS: usize = 8;
/// Steps of iterative refinement of the polishing step's KKT solve (residual recomputed in
/// f64, the same LU factors reused).
pub const KKT_REFINEMENT_STEPS: usize = 2;
/// When the QP solve fails, the phase-1 LP decides: the state is infeasible when the smallest
/// achievable relative violation of the inequalities exceeds this.
pub const PHASE1_INFEASIBILITY: f64 = 1e-9;
/// A parameter is inside the domain box when every entry is within
/// `DOMAIN_TOLERANCE · max(1, largest |domain bound|)` of the box: the same rule (and value) as
/// [`crate::evaluate::CONTAINMENT_TOLERANCE`], so the oracle and the evaluator agree on the box.
pub const DOMAIN_TOLERANCE: f64 = crate::evaluate::CONTAINMENT_TOLERANCE;

#[derive(Clone, Debug, PartialEq)]
pub enum OracleResult {
    Optimal {
        /// The first input u(0) for a CFTOC; the whole optimiser z for a raw mpQP.
        u0: Vec<f64>,
        /// All decision variables: (u(0..N−1), x(1..N)) for a CFTOC, z for a raw mpQP.
        z: Vec<f64>,
        /// The true optimal cost at θ, θ-only terms included (for a CFTOC: J with x(0)ᵀQx(0)).
        cost: f64,
    },
    /// No input sequence satisfies the constraints at θ.
    Infeasible,
    /// θ lies outside the problem's domain box.
    OutsideDomain,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OracleError {
    #[error("parameter θ has {found} entries, the problem has {expected} (one per {what}); pass exactly {expected} numbers")]
    Dimension {
        expected: usize,
        found: usize,
        what: &'static str,
    },
    #[error("parameter θ[{index}] is {value}: every entry must be a finite number")]
    NonFinite { index: usize, value: f64 },
    #[error("oracle: clarabel could not solve the QP at θ = {theta:?} (status {status}, also at the fallback tolerance {ORACLE_FALLBACK_TOL:e}); the problem may be badly scaled — rescale states/inputs or check the constraints")]
    Numerical { theta: Vec<f64>, status: String },
    #[error("oracle: clarabel rejected the problem data: {0}")]
    Setup(String),
    #[error("oracle: {0}")]
    Unsupported(String),
    #[error("the feasible parameter set is empty: no θ in the domain admits a feasible input sequence (check the constraints, the horizon and the terminal constraint)")]
    EmptyFeasibleSet,
}

/// Solves the problem at θ (PWA problems: over all mode sequences, see [`PwaOracle`]).
pub fn solve_at(problem: &Problem, theta: &[f64]) -> Result<OracleResult, OracleError> {
    Online::from_problem(problem)?.solve_at(theta)
}

/// The PWA optimum at θ and the mode sequence that attains it (`None` when not optimal).
pub fn solve_pwa_at(
    problem: &Problem,
    theta: &[f64],
) -> Result<(OracleResult, Option<Vec<usize>>), OracleError> {
    match &problem.kind {
        ProblemKind::Cftoc(c) => PwaOracle::new(c)?.solve_at_shifted(theta, 0.0),
        ProblemKind::MpQp(_) => Err(OracleError::Unsupported(
            "a raw mpQP has no modes; use `solve_at`".into(),
        )),
    }
}

/// The bounding box of the feasible parameter set {θ in the domain : the QP at θ is feasible},
/// from 2·nθ LPs over (variables, θ) solved with clarabel. Entries are clamped to the domain.
/// PWA problems: the bounding box of the union over the mode sequences.
pub fn feasible_box(problem: &Problem) -> Result<(Vec<f64>, Vec<f64>), OracleError> {
    Online::from_problem(problem)?.feasible_box()
}

/// Most prefixes (Σ_k M^k, k = 1..N) the PWA oracle builds; more is reported as unsupported.
pub const PWA_MAX_PREFIXES: usize = 200_000;

/// A prefix whose lower bound exceeds the cost of the best complete mode sequence by more than
/// `PWA_BOUND_MARGIN · max(1, |best|)` is pruned ([`PwaOracle`]). Costs are certified optima to
/// about 1e-12 relative (`polish`), so a margin this wide prunes only prefixes whose every
/// completion is truly costlier, and still far below the 1e-6 value-gap tolerance of
/// `tessera verify`: a near-tie is always solved, never guessed.
pub const PWA_BOUND_MARGIN: f64 = 1e-6;

/// The PWA online oracle: at θ, mode sequences are enumerated depth-first, branch and bound.
/// A prefix σ_0..σ_k (k < N−1) is a QP of its own: the rows of the first k+1 steps (dynamics,
/// bounds and the guards of σ_0..σ_k, in the sparse form of the module docs) and the cost of
/// those steps with x(k+1) weighted by Q instead of P. Every term the full cost adds to that
/// (u(k+1)ᵀRu(k+1), later stages, x(N)ᵀPx(N)) is ≥ 0 and every row of the prefix is a row of
/// its completions, so the prefix's optimum is a lower bound on the cost of every sequence that
/// extends it. A prefix is abandoned when
/// - it is infeasible at θ: first the rows that involve no variable (at step 0, x(0) = θ, so a
///   guard with Hu = 0 is a condition on θ), then, for prefixes of 2 or more steps, the phase-1
///   LP (relative violation above [`PHASE1_INFEASIBILITY`]; asked only when the prefix QP
///   finds no certified optimum, so the verdict is the phase-1 LP's as before the bounds);
/// - or its bound exceeds the best complete sequence found so far by more than
///   [`PWA_BOUND_MARGIN`] (relative): none of its completions can be optimal.
///
/// The children of a prefix are visited in the order of their bounds, so that a good
/// incumbent comes early. Every complete surviving sequence is a sparse QP solved with
/// clarabel; the lowest cost wins (ties: the first sequence in lexicographic order, as without
/// pruning). A complete sequence whose QP clarabel cannot solve (degenerate, ill-conditioned:
/// `AlmostSolved`) does not stop the search: it is set aside with the weak-duality bound of
/// clarabel's dual iterate ([`ParametricQp::dual_bound`]), and at the end it is harmless if
/// that bound exceeds the optimum by more than [`PWA_BOUND_MARGIN`]; otherwise the state is
/// reported as [`OracleError::Numerical`]. Built from the validated problem only (no
/// `condense`, no `pwa`).
#[derive(Clone, Debug)]
pub struct PwaOracle {
    modes: usize,
    horizon: usize,
    /// The sparse QP of every prefix, indexed by the prefix in base M (per length).
    prefixes: Vec<Vec<ParametricQp>>,
}

impl PwaOracle {
    pub fn new(c: &Cftoc) -> Result<Self, OracleError> {
        let (m, n) = (c.modes.len(), c.horizon);
        if m == 0 || n == 0 {
            return Err(OracleError::Unsupported(
                "the PWA oracle needs at least one mode and a horizon ≥ 1".into(),
            ));
        }
        let mut total = 0usize;
        for len in 1..=n {
            total = total.saturating_add(m.saturating_pow(u32::try_from(len).unwrap_or(u32::MAX)));
        }
        if total > PWA_MAX_PREFIXES {
            return Err(OracleError::Unsupported(format!(
                "{m} modes and horizon {n} give {total} mode-sequence prefixes; the PWA oracle builds at most {PWA_MAX_PREFIXES}"
            )));
        }
        let mut prefixes = Vec::with_capacity(n);
        for len in 1..=n {
            let count = m.pow(len as u32);
            let level: Vec<ParametricQp> = (0..count)
                .map(|code| {
                    let seq = decode(code, m, len);
                    let mut qp = ParametricQp::from_cftoc_sequence(c, &seq);
                    qp.add_measured_parameters(c, &seq);
                    qp
                })
                .collect();
            prefixes.push(level);
        }
        Ok(Self {
            modes: m,
            horizon: n,
            prefixes,
        })
    }

    fn full(&self) -> &[ParametricQp] {
        &self.prefixes[self.horizon - 1]
    }

    pub fn p(&self) -> usize {
        self.full()[0].p
    }

    pub fn nout(&self) -> usize {
        self.full()[0].nout
    }

    /// As [`ParametricQp::solve_at_shifted`], minimised over the mode sequences; also returns
    /// the winning sequence.
    pub fn solve_at_shifted(
        &self,
        theta: &[f64],
        shift: f64,
    ) -> Result<(OracleResult, Option<Vec<usize>>), OracleError> {
        let first = &self.full()[0];
        first.check_theta(theta)?;
        if !first.in_domain(theta) {
            return Ok((OracleResult::OutsideDomain, None));
        }
        let mut best = None;
        let mut unsolved = Vec::new();
        self.extend(theta, shift, 0, 0, &mut best, &mut unsolved)?;
        // A sequence clarabel could not solve is harmless when its lower bound is dearer than
        // the optimum found by more than the pruning margin; otherwise θ stays unchecked.
        for (lower_bound, error) in unsolved {
            match (&best, lower_bound) {
                (Some(b), Some(lb)) if lb > b.cost + PWA_BOUND_MARGIN * b.cost.abs().max(1.0) => {}
                _ => return Err(error),
            }
        }
        Ok(match best {
            Some(b) => (b.result, Some(decode(b.code, self.modes, self.horizon))),
            None => (OracleResult::Infeasible, None),
        })
    }

    /// Branch and bound below the prefix of length `len` with base-M code `code` (len 0: the
    /// root): children that are complete sequences are solved, the others bounded, sorted by
    /// bound and extended while their bound can still beat `best`.
    fn extend(
        &self,
        theta: &[f64],
        shift: f64,
        len: usize,
        code: usize,
        best: &mut Option<Incumbent>,
        unsolved: &mut Vec<(Option<f64>, OracleError)>,
    ) -> Result<(), OracleError> {
        let child_len = len + 1;
        let children = (0..self.modes).map(|m| code * self.modes + m);
        let level = &self.prefixes[child_len - 1];
        if child_len == self.horizon {
            for child in children {
                match level[child].attempt_at(theta, shift)? {
                    Attempt::Answer(r @ OracleResult::Optimal { cost, .. }) => {
                        // Ties: the lexicographically first sequence, whatever the visiting order.
                        if best
                            .as_ref()
                            .is_none_or(|b| cost < b.cost || (cost == b.cost && child < b.code))
                        {
                            *best = Some(Incumbent {
                                result: r,
                                cost,
                                code: child,
                            });
                        }
                    }
                    Attempt::Answer(_) => {}
                    Attempt::Unsolved { error, lower_bound } => unsolved.push((lower_bound, error)),
                }
            }
            return Ok(());
        }
        let mut open = Vec::with_capacity(self.modes);
        for child in children {
            if let Some(bound) = level[child].prefix_bound(theta, shift, child_len >= 2)? {
                open.push((bound, child));
            }
        }
        open.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (bound, child) in open {
            if best
                .as_ref()
                .is_some_and(|b| bound > b.cost + PWA_BOUND_MARGIN * b.cost.abs().max(1.0))
            {
                // Sorted by bound: every later child is pruned as well.
                break;
            }
            self.extend(theta, shift, child_len, child, best, unsolved)?;
        }
        Ok(())
    }

    /// Bounding box of the union of the sequences' feasible parameter sets.
    pub fn feasible_box(&self) -> Result<(Vec<f64>, Vec<f64>), OracleError> {
        let mut out: Option<(Vec<f64>, Vec<f64>)> = None;
        for qp in self.full() {
            match qp.feasible_box() {
                Ok((lo, hi)) => {
                    out = Some(match out {
                        None => (lo, hi),
                        Some((l, h)) => (
                            l.iter().zip(&lo).map(|(a, b)| a.min(*b)).collect(),
                            h.iter().zip(&hi).map(|(a, b)| a.max(*b)).collect(),
                        ),
                    });
                }
                Err(OracleError::EmptyFeasibleSet) => {}
                Err(e) => return Err(e),
            }
        }
        out.ok_or(OracleError::EmptyFeasibleSet)
    }
}

/// The best complete mode sequence found so far by [`PwaOracle::extend`].
struct Incumbent {
    result: OracleResult,
    cost: f64,
    code: usize,
}

/// The prefix of length `len` whose base-`m` code is `code` (step 0 most significant).
fn decode(mut code: usize, m: usize, len: usize) -> Vec<usize> {
    let mut s = vec![0; len];
    for k in (0..len).rev() {
        s[k] = code % m;
        code /= m;
    }
    s
}

/// The oracle of a problem: one sparse QP, or the PWA enumeration.
#[derive(Clone, Debug)]
pub(crate) enum Online {
    // Boxed: a ParametricQp is 272 bytes, the PWA variant 40.
    Qp(Box<ParametricQp>),
    Pwa(PwaOracle),
}

impl Online {
    pub fn from_problem(problem: &Problem) -> Result<Self, OracleError> {
        match &problem.kind {
            ProblemKind::Cftoc(c) if c.modes.len() > 1 => Ok(Self::Pwa(PwaOracle::new(c)?)),
            _ => Ok(Self::Qp(Box::new(ParametricQp::from_problem(problem)?))),
        }
    }

    pub fn p(&self) -> usize {
        match self {
            Self::Qp(q) => q.p,
            Self::Pwa(w) => w.p(),
        }
    }

    pub fn nout(&self) -> usize {
        match self {
            Self::Qp(q) => q.nout,
            Self::Pwa(w) => w.nout(),
        }
    }

    pub fn solve_at(&self, theta: &[f64]) -> Result<OracleResult, OracleError> {
        self.solve_at_shifted(theta, 0.0)
    }

    pub fn solve_at_shifted(&self, theta: &[f64], shift: f64) -> Result<OracleResult, OracleError> {
        match self {
            Self::Qp(q) => q.solve_at_shifted(theta, shift),
            Self::Pwa(w) => w.solve_at_shifted(theta, shift).map(|(r, _)| r),
        }
    }

    /// The optimum at θ and the mode sequence that attains it (empty for a single QP; `None`
    /// when there is no optimum).
    pub fn solve_with_sequence(
        &self,
        theta: &[f64],
    ) -> Result<(OracleResult, Option<Vec<usize>>), OracleError> {
        match self {
            Self::Qp(q) => q.solve_at_shifted(theta, 0.0).map(|r| {
                let sequence = matches!(r, OracleResult::Optimal { .. }).then(Vec::new);
                (r, sequence)
            }),
            Self::Pwa(w) => w.solve_at_shifted(theta, 0.0),
        }
    }

    pub fn feasible_box(&self) -> Result<(Vec<f64>, Vec<f64>), OracleError> {
        match self {
            Self::Qp(q) => q.feasible_box(),
            Self::Pwa(w) => w.feasible_box(),
        }
    }
}

/// One constraint row `a·v ≤ rhs + bθ·θ` (or `=`), `a` sparse.
#[derive(Clone, Debug)]
pub(crate) struct Row {
    pub a: Vec<(usize, f64)>,
    pub rhs: f64,
    /// Dense, length p (empty means zero).
    pub b_theta: Vec<f64>,
    pub equality: bool,
}

/// The problem in the oracle's sparse parametric form (see the module docs).
#[derive(Clone, Debug)]
pub(crate) struct ParametricQp {
    pub n: usize,
    pub p: usize,
    /// Upper-triangular entries (i ≤ j) of the Hessian H of ½vᵀHv.
    pub hessian: Vec<(usize, usize, f64)>,
    pub q: Vec<f64>,
    /// n×p, the linear cost's θ part (zero for a CFTOC).
    pub q_theta: DMatrix<f64>,
    pub rows: Vec<Row>,
    pub theta_min: Vec<f64>,
    pub theta_max: Vec<f64>,
    /// Length of the `u0` output: nu for a CFTOC, n for a raw mpQP.
    pub nout: usize,
    /// θ-only cost: θᵀWθ + wᵀθ + w0 (W = Q for a CFTOC, ½Y for a raw mpQP).
    pub theta_quad: DMatrix<f64>,
    pub theta_lin: Vec<f64>,
    pub theta_const: f64,
    /// For messages: what one entry of θ is.
    pub theta_what: &'static str,
}

/// Statuses from one clarabel run, simplified.
enum Outcome {
    /// Primal x, slacks s and duals z (rows in clarabel order: equalities, then inequalities).
    Solved {
        x: Vec<f64>,
        s: Vec<f64>,
        z: Vec<f64>,
    },
    Infeasible,
    /// No clean answer at either tolerance: the last status, and the dual iterate z of each
    /// attempt (for [`ParametricQp::dual_bound`]).
    Trouble {
        status: SolverStatus,
        duals: Vec<Vec<f64>>,
    },
}

/// Rows at one θ with their right-hand sides ([`ParametricQp::rows_at`]).
type RowsAt<'a> = Vec<(&'a Row, f64)>;

/// One QP solve as the PWA search sees it: an answer, or none but a lower bound on the optimum.
enum Attempt {
    Answer(OracleResult),
    Unsolved {
        error: OracleError,
        /// The best weak-duality bound from clarabel's dual iterates ([`ParametricQp::dual_bound`]),
        /// `None` where the Hessian is singular.
        lower_bound: Option<f64>,
    },
}

impl ParametricQp {
    pub fn from_problem(problem: &Problem) -> Result<Self, OracleError> {
        match &problem.kind {
            ProblemKind::Cftoc(c) => {
                let mut pqp = Self::from_cftoc(c)?;
                pqp.add_measured_parameters(c, &vec![0; c.horizon]);
                Ok(pqp)
            }
            ProblemKind::MpQp(m) => Ok(Self::from_mpqp(m)),
        }
    }

    fn from_cftoc(c: &Cftoc) -> Result<Self, OracleError> {
        if c.modes.len() != 1 {
            return Err(OracleError::Unsupported(format!(
                "the problem has {} dynamics modes; use the PWA oracle (`PwaOracle`, or `solve_at`, which dispatches)",
                c.modes.len()
            )));
        }
        Ok(Self::from_cftoc_sequence(c, &vec![0; c.horizon]))
    }

    /// The sparse QP of the first `sequence.len()` steps of `c` along the mode `sequence`
    /// (mode σ_k's dynamics and guard rows at step k; out-of-range modes fall back to mode 0).
    /// The terminal constraint is included only when the sequence covers the whole horizon.
    pub(crate) fn from_cftoc_sequence(c: &Cftoc, sequence: &[usize]) -> Self {
        let mode = |k: usize| {
            let m = sequence.get(k).copied().unwrap_or(0);
            &c.modes[if m < c.modes.len() { m } else { 0 }]
        };
        let sys0 = &c.modes[0].system;
        let (nx, nu, n_h) = (sys0.nx(), sys0.nu(), sequence.len());
        let cons = &c.constraints;
        let nv = n_h * (nu + nx);
        let ui = |k: usize, i: usize| k * nu + i;
        // x(k) for k = 1..N
        let xi = |k: usize, i: usize| n_h * nu + (k - 1) * nx + i;
        let mut hessian = Vec::new();
        let mut push_block = |m: &DMatrix<f64>, col: &dyn Fn(usize) -> usize| {
            for i in 0..m.nrows() {
                for j in i..m.ncols() {
                    // ½vᵀHv = vᵀMv  ⇒  H = 2M (symmetrised).
                    let v = m[(i, j)] + m[(j, i)];
                    if v != 0.0 {
                        hessian.push((col(i), col(j), v));
                    }
                }
            }
        };
        for k in 0..n_h {
            push_block(&c.cost.r, &|i| ui(k, i));
        }
        for k in 1..n_h {
            push_block(&c.cost.q, &|i| xi(k, i));
        }
        if n_h > 0 {
            // A prefix (n_h < N) ends in a stage, weighted by Q, so that its optimum is a lower
            // bound on every completion's cost (PwaOracle); the whole horizon ends in P.
            let last = if n_h == c.horizon {
                &c.cost.p
            } else {
                &c.cost.q
            };
            push_block(last, &|i| xi(n_h, i));
        }
        let mut rows = Vec::new();
        // Dynamics: x(k+1) − A x(k) − B u(k) = c  (for k = 0: x(1) − B u(0) = c + A θ).
        for k in 0..n_h {
            let sys = &mode(k).system;
            for i in 0..nx {
                let mut a = vec![(xi(k + 1, i), 1.0)];
                for j in 0..nu {
                    if sys.b[(i, j)] != 0.0 {
                        a.push((ui(k, j), -sys.b[(i, j)]));
                    }
                }
                let mut b_theta = Vec::new();
                if k == 0 {
                    b_theta = (0..nx).map(|j| sys.a[(i, j)]).collect();
                } else {
                    for j in 0..nx {
                        if sys.a[(i, j)] != 0.0 {
                            a.push((xi(k, j), -sys.a[(i, j)]));
                        }
                    }
                }
                rows.push(Row {
                    a,
                    rhs: sys.c[i],
                    b_theta,
                    equality: true,
                });
            }
        }
        if cons.terminal == TerminalConstraint::Origin && n_h > 0 && n_h == c.horizon {
            for i in 0..nx {
                rows.push(Row {
                    a: vec![(xi(n_h, i), 1.0)],
                    rhs: 0.0,
                    b_theta: Vec::new(),
                    equality: true,
                });
            }
        }
        let bound = |col: usize, lo: f64, hi: f64, rows: &mut Vec<Row>| {
            if hi < f64::INFINITY {
                rows.push(Row {
                    a: vec![(col, 1.0)],
                    rhs: hi,
                    b_theta: Vec::new(),
                    equality: false,
                });
            }
            if lo > f64::NEG_INFINITY {
                rows.push(Row {
                    a: vec![(col, -1.0)],
                    rhs: -lo,
                    b_theta: Vec::new(),
                    equality: false,
                });
            }
        };
        for k in 0..n_h {
            for i in 0..nu {
                bound(ui(k, i), cons.u_min[i], cons.u_max[i], &mut rows);
            }
        }
        for k in 1..=n_h {
            for i in 0..nx {
                bound(xi(k, i), cons.x_min[i], cons.x_max[i], &mut rows);
            }
        }
        // General rows, then the guard of the mode used at step k: Hx x(k) + Hu u(k) ≤ k.
        let general = |hx: &DMatrix<f64>,
                       hu: &DMatrix<f64>,
                       kk: &nalgebra::DVector<f64>,
                       k: usize,
                       rows: &mut Vec<Row>| {
            for r in 0..kk.len() {
                if kk[r] == f64::INFINITY {
                    continue;
                }
                let mut a: Vec<(usize, f64)> = (0..nu)
                    .filter(|&j| hu[(r, j)] != 0.0)
                    .map(|j| (ui(k, j), hu[(r, j)]))
                    .collect();
                let mut b_theta = Vec::new();
                if k == 0 {
                    b_theta = (0..nx).map(|j| -hx[(r, j)]).collect();
                } else {
                    a.extend(
                        (0..nx)
                            .filter(|&j| hx[(r, j)] != 0.0)
                            .map(|j| (xi(k, j), hx[(r, j)])),
                    );
                }
                rows.push(Row {
                    a,
                    rhs: kk[r],
                    b_theta,
                    equality: false,
                });
            }
        };
        for k in 0..n_h {
            general(&cons.hx, &cons.hu, &cons.k, k, &mut rows);
            if let Some(g) = &mode(k).guard {
                general(&g.hx, &g.hu, &g.k, k, &mut rows);
            }
        }
        Self {
            n: nv,
            p: nx,
            hessian,
            q: vec![0.0; nv],
            q_theta: DMatrix::zeros(nv, nx),
            rows,
            theta_min: c.domain.min.iter().copied().collect(),
            theta_max: c.domain.max.iter().copied().collect(),
            nout: nu,
            theta_quad: c.cost.q.clone(),
            theta_lin: vec![0.0; nx],
            theta_const: 0.0,
            theta_what: "state of x(0)",
        }
    }

    /// Measured parameters (θ = [x(0); w]): adds E_σk·w to the right-hand side of the dynamics
    /// equality rows x(k+1) − A x(k) − B u(k) = c (the first n_h·nx rows, as `from_cftoc` and
    /// `from_cftoc_sequence` build them, with n_h = `sequence.len()` steps, at most the horizon:
    /// `sequence` gives the mode per step, so a prefix QP passes its prefix) and extends θ, its
    /// box and the θ-only cost (x(0)ᵀQx(0) does not involve w). A no-op without parameters.
    pub(crate) fn add_measured_parameters(&mut self, c: &Cftoc, sequence: &[usize]) {
        let (nx, nw) = (c.nx(), c.nw());
        if nw == 0 {
            return;
        }
        let np = nx + nw;
        for (k, &mode) in sequence.iter().enumerate().take(c.horizon) {
            let e = c.e_matrix(mode);
            for i in 0..nx {
                let Some(row) = self.rows.get_mut(k * nx + i) else {
                    return;
                };
                row.b_theta.resize(np, 0.0);
                for j in 0..nw {
                    row.b_theta[nx + j] = e[(i, j)];
                }
            }
        }
        self.p = np;
        self.q_theta = DMatrix::zeros(self.n, np);
        self.theta_min = c.theta_min().iter().copied().collect();
        self.theta_max = c.theta_max().iter().copied().collect();
        let mut tq = DMatrix::zeros(np, np);
        tq.view_mut((0, 0), (nx, nx)).copy_from(&c.cost.q);
        self.theta_quad = tq;
        self.theta_lin = vec![0.0; np];
        self.theta_what = "entry of θ = [x(0); measured parameters]";
    }

    fn from_mpqp(m: &MpQp) -> Self {
        let (n, p) = (m.n(), m.p());
        let mut hessian = Vec::new();
        for i in 0..n {
            for j in i..n {
                let v = 0.5 * (m.h[(i, j)] + m.h[(j, i)]);
                if v != 0.0 {
                    hessian.push((i, j, v));
                }
            }
        }
        let rows = (0..m.m())
            .filter(|&r| m.is_equality(r) || m.b[r] != f64::INFINITY)
            .map(|r| Row {
                a: (0..n)
                    .filter(|&j| m.a[(r, j)] != 0.0)
                    .map(|j| (j, m.a[(r, j)]))
                    .collect(),
                rhs: m.b[r],
                b_theta: (0..p).map(|j| m.b_theta[(r, j)]).collect(),
                equality: m.is_equality(r),
            })
            .collect();
        Self {
            n,
            p,
            hessian,
            q: m.f.iter().copied().collect(),
            q_theta: m.f_theta.clone(),
            rows,
            theta_min: m.theta_min.iter().copied().collect(),
            theta_max: m.theta_max.iter().copied().collect(),
            nout: n,
            theta_quad: &m.y * 0.5,
            theta_lin: m.c.iter().copied().collect(),
            theta_const: m.c0,
            theta_what: "parameter",
        }
    }

    fn domain_tolerance(&self) -> f64 {
        DOMAIN_TOLERANCE
            * self
                .theta_min
                .iter()
                .chain(&self.theta_max)
                .fold(1.0_f64, |m, v| m.max(v.abs()))
    }

    /// Right-hand side of row `r` at θ.
    fn rhs_at(&self, row: &Row, theta: &[f64]) -> f64 {
        row.rhs
            + row
                .b_theta
                .iter()
                .zip(theta)
                .map(|(b, t)| b * t)
                .sum::<f64>()
    }

    fn check_theta(&self, theta: &[f64]) -> Result<(), OracleError> {
        if theta.len() != self.p {
            return Err(OracleError::Dimension {
                expected: self.p,
                found: theta.len(),
                what: self.theta_what,
            });
        }
        if let Some((index, &value)) = theta.iter().enumerate().find(|(_, t)| !t.is_finite()) {
            return Err(OracleError::NonFinite { index, value });
        }
        Ok(())
    }

    /// θ within the domain box, to [`DOMAIN_TOLERANCE`] scaled as documented there.
    fn in_domain(&self, theta: &[f64]) -> bool {
        let tol = self.domain_tolerance();
        theta
            .iter()
            .zip(self.theta_min.iter().zip(&self.theta_max))
            .all(|(t, (lo, hi))| *t >= lo - tol && *t <= hi + tol)
    }

    /// Solves at θ with every inequality row's right-hand side moved by
    /// `shift · max(1, |rhs_i(θ)|)`: shift < 0 tightens, shift > 0 relaxes. Equalities are kept.
    pub fn solve_at_shifted(&self, theta: &[f64], shift: f64) -> Result<OracleResult, OracleError> {
        match self.attempt_at(theta, shift)? {
            Attempt::Answer(r) => Ok(r),
            Attempt::Unsolved { error, .. } => Err(error),
        }
    }

    /// [`Self::solve_at_shifted`], but where clarabel gives no certified answer, the error comes
    /// with a lower bound on the optimum, so that the PWA search can still rule the sequence out.
    fn attempt_at(&self, theta: &[f64], shift: f64) -> Result<Attempt, OracleError> {
        self.check_theta(theta)?;
        if !self.in_domain(theta) {
            return Ok(Attempt::Answer(OracleResult::OutsideDomain));
        }
        let theta_v = DVector::from_column_slice(theta);
        let q: Vec<f64> = (DVector::from_column_slice(&self.q) + &self.q_theta * &theta_v)
            .iter()
            .copied()
            .collect();
        let Some((eq, ineq)) = self.rows_at(theta, shift) else {
            return Ok(Attempt::Answer(OracleResult::Infeasible));
        };
        let (ti, tj, tv) = split_triplets(&self.hessian);
        let p_mat = CscMatrix::new_from_triplets(self.n, self.n, ti, tj, tv);
        let (a_mat, b, cones) = assemble(self.n, &eq, &ineq, None);
        let v = match solve_clarabel(&p_mat, &q, &a_mat, &b, &cones)? {
            Outcome::Solved { x, s, z } => {
                let rows: Vec<(&Row, f64)> = eq.iter().chain(&ineq).copied().collect();
                let polished = match self.polish(&q, &rows, eq.len(), &s, &z) {
                    Some(v) => Some(v),
                    None => self.dense_answer(&q, &rows, eq.len()),
                };
                match polished {
                    Some(v) if v.is_empty() => {
                        return Ok(Attempt::Answer(OracleResult::Infeasible))
                    }
                    Some(v) => v,
                    // Without a certified answer, clarabel's point is trusted only if it is
                    // feasible to the polishing tolerance; otherwise (typically right outside
                    // the feasible set of an ill-conditioned problem, where the interior-point
                    // method "solves" within its own looser residuals) the phase-1 LP decides.
                    None if relative_violation(&rows, &x) <= POLISH_FEASIBILITY => x,
                    None => match self.phase1(&eq, &ineq)? {
                        Some(t) if t > PHASE1_INFEASIBILITY => {
                            return Ok(Attempt::Answer(OracleResult::Infeasible))
                        }
                        _ => x,
                    },
                }
            }
            Outcome::Infeasible => return Ok(Attempt::Answer(OracleResult::Infeasible)),
            Outcome::Trouble { status, duals } => {
                let rows: Vec<(&Row, f64)> = eq.iter().chain(&ineq).copied().collect();
                match self.dense_answer(&q, &rows, eq.len()) {
                    Some(v) if v.is_empty() => {
                        return Ok(Attempt::Answer(OracleResult::Infeasible))
                    }
                    Some(v) => {
                        let cost = self.cost(&v, &q, theta);
                        return Ok(Attempt::Answer(OracleResult::Optimal {
                            u0: v[..self.nout].to_vec(),
                            z: v,
                            cost,
                        }));
                    }
                    None => {}
                }
                // Interior-point methods struggle right next to infeasibility: decide
                // feasibility with the phase-1 LP before giving up.
                return Ok(match self.phase1(&eq, &ineq)? {
                    Some(t) if t > PHASE1_INFEASIBILITY => Attempt::Answer(OracleResult::Infeasible),
                    found => Attempt::Unsolved {
                        error: OracleError::Numerical {
                            theta: theta.to_vec(),
                            status: format!(
                                "{status:?}; the phase-1 LP gives the smallest constraint violation {}",
                                found.map_or("(unsolved)".to_string(), |t| format!("{t:e}"))
                            ),
                        },
                        lower_bound: self.dual_bound(&q, theta, &rows, eq.len(), &duals),
                    },
                });
            }
        };
        let cost = self.cost(&v, &q, theta);
        Ok(Attempt::Answer(OracleResult::Optimal {
            u0: v[..self.nout].to_vec(),
            z: v,
            cost,
        }))
    }

    /// The rows at θ, inequalities shifted as in [`Self::solve_at_shifted`], split into
    /// equalities and inequalities (each with its right-hand side). Rows with no variables are
    /// conditions on θ alone and are decided here: `None` when one fails (or a right-hand side
    /// is NaN or −∞), i.e. the QP is infeasible at θ.
    fn rows_at(&self, theta: &[f64], shift: f64) -> Option<(RowsAt<'_>, RowsAt<'_>)> {
        let mut eq = Vec::new();
        let mut ineq = Vec::new();
        for row in &self.rows {
            let mut rhs = self.rhs_at(row, theta);
            if !row.equality {
                rhs += shift * rhs.abs().max(1.0);
            }
            if rhs.is_nan() || rhs == f64::NEG_INFINITY {
                return None;
            }
            if row.a.iter().all(|(_, v)| *v == 0.0) {
                let ok = if row.equality { rhs == 0.0 } else { rhs >= 0.0 };
                if !ok {
                    return None;
                }
                continue;
            }
            if row.equality {
                eq.push((row, rhs));
            } else {
                ineq.push((row, rhs));
            }
        }
        Some((eq, ineq))
    }

    /// Is the QP feasible at θ (rows shifted as in [`Self::solve_at_shifted`])? Rows without
    /// variables are decided directly; with `use_lp`, the rest by the phase-1 LP (infeasible
    /// when its relative violation exceeds [`PHASE1_INFEASIBILITY`]; an unsolved LP counts as
    /// feasible, so nothing is pruned on doubt).
    pub(crate) fn feasible_at_shifted(
        &self,
        theta: &[f64],
        shift: f64,
        use_lp: bool,
    ) -> Result<bool, OracleError> {
        let Some((eq, ineq)) = self.rows_at(theta, shift) else {
            return Ok(false);
        };
        if !use_lp {
            return Ok(true);
        }
        Ok(match self.phase1(&eq, &ineq)? {
            Some(t) => t <= PHASE1_INFEASIBILITY,
            None => true,
        })
    }

    /// A prefix of a PWA mode sequence at θ ([`PwaOracle`]): `None` when it is infeasible,
    /// else a lower bound on its completions' costs — its own optimum; without one, the
    /// weak-duality bound of clarabel's dual iterate ([`Self::dual_bound`]); without that, −∞
    /// when the feasibility test of [`Self::feasible_at_shifted`] does not rule it out (nothing
    /// is pruned on doubt).
    fn prefix_bound(
        &self,
        theta: &[f64],
        shift: f64,
        use_lp: bool,
    ) -> Result<Option<f64>, OracleError> {
        if use_lp {
            match self.attempt_at(theta, shift) {
                Ok(Attempt::Answer(OracleResult::Optimal { cost, .. })) => return Ok(Some(cost)),
                Ok(Attempt::Unsolved {
                    lower_bound: Some(bound),
                    ..
                }) => return Ok(Some(bound)),
                _ => {}
            }
        }
        Ok(self
            .feasible_at_shifted(theta, shift, use_lp)?
            .then_some(f64::NEG_INFINITY))
    }

    /// Active-set polishing. An interior-point solution is only about √tol accurate where a
    /// constraint is weakly active (zero multiplier), which is exactly where the facets of the
    /// critical regions lie. So: guess the active set from clarabel's slacks and duals
    /// (inequality i active when s_i < z_i), solve that equality-constrained QP's KKT system
    /// exactly, and accept the result only if it is a certified optimum: every inequality holds to
    /// `POLISH_FEASIBILITY · max(1, |rhs_i|)` and every active inequality's multiplier is
    /// ≥ −`POLISH_FEASIBILITY · max(1, ‖λ‖∞)`. Otherwise `None` (the clarabel point is kept).
    fn polish(
        &self,
        q: &[f64],
        rows: &[(&Row, f64)],
        meq: usize,
        s: &[f64],
        z: &[f64],
    ) -> Option<Vec<f64>> {
        let mut active: Vec<bool> = (0..rows.len()).map(|i| i < meq || s[i] < z[i]).collect();
        // A few primal-dual active-set corrections when the first guess is off (both s_i and
        // z_i tiny right next to a facet): drop the most negative multiplier, or add the most
        // violated row, and try again.
        for _ in 0..POLISH_ITERATIONS {
            match self.polish_once(q, rows, meq, &active)? {
                Ok(v) => return Some(v),
                Err(row) => active[row] = !active[row],
            }
        }
        None
    }

    /// One KKT solve on the active set: `Ok(v)` if certified optimal, `Err(row)` with the row
    /// to toggle, `None` if the KKT system cannot be solved.
    fn polish_once(
        &self,
        q: &[f64],
        rows: &[(&Row, f64)],
        meq: usize,
        active_mask: &[bool],
    ) -> Option<Result<Vec<f64>, usize>> {
        let n = self.n;
        let active: Vec<usize> = (0..rows.len()).filter(|&i| active_mask[i]).collect();
        let na = active.len();
        let mut kkt = DMatrix::<f64>::zeros(n + na, n + na);
        for &(i, j, h) in &self.hessian {
            kkt[(i, j)] += h;
            if i != j {
                kkt[(j, i)] += h;
            }
        }
        let mut rhs = DVector::<f64>::zeros(n + na);
        for i in 0..n {
            rhs[i] = -q[i];
        }
        for (k, &r) in active.iter().enumerate() {
            for &(j, v) in &rows[r].0.a {
                kkt[(n + k, j)] += v;
                kkt[(j, n + k)] += v;
            }
            rhs[n + k] = rows[r].1;
        }
        let lu = kkt.clone().lu();
        let sol = lu
            .solve(&rhs)
            .map(|mut x| {
                // Iterative refinement: at cond(H) ≈ 5e8 one LU solve leaves residuals of
                // 1e-9 in the terminal equality, which a multiplier of 5e6 turns into a cost
                // 1e-6 (relative) below the true optimum (docs/pwa.md).
                for _ in 0..KKT_REFINEMENT_STEPS {
                    match lu.solve(&(&rhs - &kkt * &x)) {
                        Some(dx) if dx.iter().all(|v| v.is_finite()) => x += dx,
                        _ => break,
                    }
                }
                x
            })
            .filter(|x| {
                let res = &kkt * x - &rhs;
                res.amax() <= 1e-9 * rhs.amax().max(1.0) && x.iter().all(|v| v.is_finite())
            });
        let sol = match sol {
            Some(x) => x,
            None => kkt.svd(true, true).solve(&rhs, 1e-12).ok()?,
        };
        let v: Vec<f64> = sol.iter().take(n).copied().collect();
        let lambda_scale = sol.rows(n, na).amax().max(1.0);
        let mut worst_dual: Option<(usize, f64)> = None;
        for (k, &r) in active.iter().enumerate() {
            let l = sol[n + k];
            if r >= meq
                && l < -POLISH_FEASIBILITY * lambda_scale
                && worst_dual.is_none_or(|(_, w)| l < w)
            {
                worst_dual = Some((r, l));
            }
        }
        if let Some((r, _)) = worst_dual {
            return Some(Err(r));
        }
        let mut worst_primal: Option<(usize, f64)> = None;
        for (r, (row, b)) in rows.iter().enumerate() {
            let lhs: f64 = row.a.iter().map(|&(j, a)| a * v[j]).sum();
            if !lhs.is_finite() {
                return None;
            }
            let viol = if row.equality {
                (lhs - b).abs()
            } else {
                lhs - b
            } / b.abs().max(1.0);
            if viol > POLISH_FEASIBILITY && worst_primal.is_none_or(|(_, w)| viol > w) {
                if row.equality {
                    return None;
                }
                worst_primal = Some((r, viol));
            }
        }
        Some(match worst_primal {
            Some((r, _)) => Err(r),
            None => Ok(v),
        })
    }

    /// Second opinion where clarabel's answer cannot be certified (ill-conditioned problems next
    /// to the boundary of the feasible set): the same sparse QP, densified, through the
    /// Goldfarb–Idnani solver of [`crate::qp`]. `Some(v)` is a certified optimum (feasible to
    /// `POLISH_FEASIBILITY`), `Some(vec![])` a certified infeasibility (G–I's Farkas check), `None`
    /// no verdict.
    fn dense_answer(&self, q: &[f64], rows: &[(&Row, f64)], meq: usize) -> Option<Vec<f64>> {
        let n = self.n;
        let h = self.dense_hessian();
        let solver = crate::qp::DenseQp::new(h)?;
        let mut a = DMatrix::<f64>::zeros(rows.len(), n);
        let mut b = DVector::<f64>::zeros(rows.len());
        for (r, (row, rhs)) in rows.iter().enumerate() {
            for &(j, v) in &row.a {
                a[(r, j)] += v;
            }
            b[r] = *rhs;
        }
        let sol = solver.solve(&DVector::from_column_slice(q), &a, &b, meq);
        match sol.status {
            crate::qp::QpStatus::Optimal => {
                let v: Vec<f64> = sol.x.iter().copied().collect();
                (relative_violation(rows, &v) <= POLISH_FEASIBILITY).then_some(v)
            }
            crate::qp::QpStatus::Infeasible => Some(Vec::new()),
            crate::qp::QpStatus::NumericalFailure => None,
        }
    }

    /// Weak duality. For any multipliers y (free on the equalities, clamped to ≥ 0 on the
    /// inequalities), min_v ½vᵀHv + qᵀv + yᵀ(Av − b) = −½wᵀH⁻¹w − bᵀy with w = q + Aᵀy is a lower
    /// bound on the QP's optimum, whether y is optimal or not: so clarabel's dual iterate bounds
    /// the cost of a QP it could not solve. `None` when H is not positive definite (then the
    /// minimum over v is −∞ for some y) or no y is finite and of the right length. The θ-only
    /// cost terms are added, as in [`Self::cost`]. Several iterates (one per clarabel attempt)
    /// share one factorisation; the best bound is returned.
    fn dual_bound(
        &self,
        q: &[f64],
        theta: &[f64],
        rows: &[(&Row, f64)],
        meq: usize,
        duals: &[Vec<f64>],
    ) -> Option<f64> {
        let h = self.dense_hessian();
        let chol = h.clone().cholesky()?;
        let theta_cost = self.theta_cost(theta);
        let bound_at = |y: &[f64]| {
            let mut w = DVector::from_column_slice(q);
            let mut by = 0.0;
            for (r, ((row, rhs), &yr)) in rows.iter().zip(y).enumerate() {
                let yr = if r < meq { yr } else { yr.max(0.0) };
                for &(j, a) in &row.a {
                    w[j] += a * yr;
                }
                by += rhs * yr;
            }
            // v = −H⁻¹w with one step of refinement, and the Lagrangian evaluated at v: it
            // exceeds its minimum over v by ½(v − v*)ᵀH(v − v*), second order in the solve's error.
            let mut v = -chol.solve(&w);
            let residual = &h * &v + &w;
            v -= chol.solve(&residual);
            let bound = 0.5 * v.dot(&(&h * &v)) + w.dot(&v) - by + theta_cost;
            bound.is_finite().then_some(bound)
        };
        duals
            .iter()
            .filter(|y| y.len() == rows.len() && y.iter().all(|v| v.is_finite()))
            .filter_map(|y| bound_at(y))
            .reduce(f64::max)
    }

    /// Phase-1 LP: min t s.t. the equalities, a_i·v ≤ rhs_i + t·max(1, |rhs_i|), t ≥ −1. Returns
    /// t*, the smallest relative violation of the inequalities (> 0 ⇔ infeasible), or `None` when
    /// clarabel cannot solve it; `Some(∞)` when the equalities alone are inconsistent.
    fn phase1(&self, eq: &[(&Row, f64)], ineq: &[(&Row, f64)]) -> Result<Option<f64>, OracleError> {
        let n = self.n;
        let (mut ti, mut tj, mut tv, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for (r, (row, rhs)) in eq.iter().chain(ineq).enumerate() {
            for &(j, v) in &row.a {
                ti.push(r);
                tj.push(j);
                tv.push(v);
            }
            if r >= eq.len() {
                ti.push(r);
                tj.push(n);
                tv.push(-rhs.abs().max(1.0));
            }
            b.push(*rhs);
        }
        let m = eq.len() + ineq.len();
        ti.push(m);
        tj.push(n);
        tv.push(-1.0);
        b.push(1.0);
        let a = CscMatrix::new_from_triplets(m + 1, n + 1, ti, tj, tv);
        let mut cones = Vec::new();
        if !eq.is_empty() {
            cones.push(ZeroConeT(eq.len()));
        }
        cones.push(NonnegativeConeT(ineq.len() + 1));
        let p0 = CscMatrix::new_from_triplets(n + 1, n + 1, vec![], vec![], vec![]);
        let mut c = vec![0.0; n + 1];
        c[n] = 1.0;
        Ok(match solve_clarabel(&p0, &c, &a, &b, &cones)? {
            Outcome::Solved { x, .. } => Some(x[n]),
            Outcome::Infeasible => Some(f64::INFINITY),
            Outcome::Trouble { .. } => None,
        })
    }

    /// H as a dense symmetric matrix.
    fn dense_hessian(&self) -> DMatrix<f64> {
        let mut h = DMatrix::<f64>::zeros(self.n, self.n);
        for &(i, j, v) in &self.hessian {
            h[(i, j)] += v;
            if i != j {
                h[(j, i)] += v;
            }
        }
        h
    }

    /// The θ-only cost terms θᵀWθ + wᵀθ + w0.
    fn theta_cost(&self, theta: &[f64]) -> f64 {
        let t = DVector::from_column_slice(theta);
        let tq = t.dot(&(&self.theta_quad * &t));
        let tl: f64 = self.theta_lin.iter().zip(theta).map(|(a, b)| a * b).sum();
        tq + tl + self.theta_const
    }

    /// True cost at (v, θ): ½vᵀHv + qᵀv (q already contains Qθ·θ) + θ-only terms.
    fn cost(&self, v: &[f64], q: &[f64], theta: &[f64]) -> f64 {
        let mut quad = 0.0;
        for &(i, j, h) in &self.hessian {
            let term = h * v[i] * v[j];
            quad += if i == j { 0.5 * term } else { term };
        }
        let lin: f64 = q.iter().zip(v).map(|(a, b)| a * b).sum();
        quad + lin + self.theta_cost(theta)
    }

    pub fn feasible_box(&self) -> Result<(Vec<f64>, Vec<f64>), OracleError> {
        let (n, p) = (self.n, self.p);
        // Variables (v, θ); rows a·v − bθ·θ ≤ rhs, plus the domain box on θ.
        let mut eq = Vec::new();
        let mut ineq = Vec::new();
        for row in &self.rows {
            if row.equality {
                eq.push((row, row.rhs));
            } else {
                ineq.push((row, row.rhs));
            }
        }
        let box_rows: Vec<Row> = (0..p)
            .flat_map(|i| {
                [
                    Row {
                        a: vec![(n + i, 1.0)],
                        rhs: self.theta_max[i],
                        b_theta: Vec::new(),
                        equality: false,
                    },
                    Row {
                        a: vec![(n + i, -1.0)],
                        rhs: -self.theta_min[i],
                        b_theta: Vec::new(),
                        equality: false,
                    },
                ]
            })
            .collect();
        ineq.extend(box_rows.iter().map(|r| (r, r.rhs)));
        let (a_mat, b, cones) = assemble(n + p, &eq, &ineq, Some(n));
        let p_zero = CscMatrix::new_from_triplets(n + p, n + p, vec![], vec![], vec![]);
        let mut lo = self.theta_min.clone();
        let mut hi = self.theta_max.clone();
        for i in 0..p {
            for (sign, out) in [(1.0, &mut lo), (-1.0, &mut hi)] {
                let mut c = vec![0.0; n + p];
                c[n + i] = sign; // minimise θ_i (sign +1) or −θ_i (sign −1)
                match solve_clarabel(&p_zero, &c, &a_mat, &b, &cones)? {
                    Outcome::Solved { x, .. } => {
                        out[i] = x[n + i].clamp(self.theta_min[i], self.theta_max[i]);
                    }
                    Outcome::Infeasible => return Err(OracleError::EmptyFeasibleSet),
                    Outcome::Trouble { status, .. } => {
                        return Err(OracleError::Numerical {
                            theta: Vec::new(),
                            status: format!("{status:?} in the feasible-box LP for θ[{i}]"),
                        })
                    }
                }
            }
        }
        for i in 0..p {
            if lo[i] > hi[i] {
                let mid = 0.5 * (lo[i] + hi[i]);
                lo[i] = mid;
                hi[i] = mid;
            }
        }
        Ok((lo, hi))
    }
}

fn split_triplets(t: &[(usize, usize, f64)]) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let mut i = Vec::with_capacity(t.len());
    let mut j = Vec::with_capacity(t.len());
    let mut v = Vec::with_capacity(t.len());
    for &(a, b, c) in t {
        i.push(a);
        j.push(b);
        v.push(c);
    }
    (i, j, v)
}

/// Largest violation of the rows at v, each relative to max(1, |rhs|) (equalities both ways).
fn relative_violation(rows: &[(&Row, f64)], v: &[f64]) -> f64 {
    rows.iter()
        .map(|(row, b)| {
            let lhs: f64 = row.a.iter().map(|&(j, a)| a * v[j]).sum();
            let d = if row.equality {
                (lhs - b).abs()
            } else {
                lhs - b
            };
            d / b.abs().max(1.0)
        })
        .fold(0.0, f64::max)
}

/// Clarabel's A, b and cones: equalities first (zero cone), then inequalities (non-negative
/// cone). With `theta_columns = Some(n)`, θ is a variable too, at columns n.., and each row
/// `a·v ≤ rhs + bθ·θ` becomes `a·v − bθ·θ ≤ rhs` (the feasible-box LP).
fn assemble(
    ncols: usize,
    eq: &[(&Row, f64)],
    ineq: &[(&Row, f64)],
    theta_columns: Option<usize>,
) -> (CscMatrix<f64>, Vec<f64>, Vec<SupportedConeT<f64>>) {
    let (mut ti, mut tj, mut tv, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (r, (row, rhs)) in eq.iter().chain(ineq).enumerate() {
        for &(j, v) in &row.a {
            ti.push(r);
            tj.push(j);
            tv.push(v);
        }
        if let Some(n) = theta_columns {
            for (j, &v) in row.b_theta.iter().enumerate() {
                if v != 0.0 {
                    ti.push(r);
                    tj.push(n + j);
                    tv.push(-v);
                }
            }
        }
        b.push(*rhs);
    }
    let m = eq.len() + ineq.len();
    let mut cones = Vec::new();
    if !eq.is_empty() {
        cones.push(ZeroConeT(eq.len()));
    }
    if !ineq.is_empty() {
        cones.push(NonnegativeConeT(ineq.len()));
    }
    (CscMatrix::new_from_triplets(m, ncols, ti, tj, tv), b, cones)
}

fn settings(tol: f64) -> DefaultSettings<f64> {
    DefaultSettings {
        verbose: false,
        max_iter: ORACLE_MAX_ITER,
        tol_gap_abs: tol,
        tol_gap_rel: tol,
        tol_feas: tol.max(ORACLE_TOL_FEAS),
        tol_infeas_abs: tol.max(ORACLE_TOL_INFEAS),
        tol_infeas_rel: tol.max(ORACLE_TOL_INFEAS),
        equilibrate_enable: true,
        presolve_enable: false,
        ..DefaultSettings::default()
    }
}

fn solve_clarabel(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
) -> Result<Outcome, OracleError> {
    let mut last = SolverStatus::Unsolved;
    let mut duals = Vec::new();
    for tol in [ORACLE_TOL_GAP, ORACLE_FALLBACK_TOL] {
        let mut solver = DefaultSolver::new(p, q, a, b, cones, settings(tol))
            .map_err(|e| OracleError::Setup(format!("{e:?}")))?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved => {
                let sol = &solver.solution;
                return Ok(Outcome::Solved {
                    x: sol.x.clone(),
                    s: sol.s.clone(),
                    z: sol.z.clone(),
                });
            }
            SolverStatus::PrimalInfeasible => return Ok(Outcome::Infeasible),
            s => {
                last = s;
                duals.push(solver.solution.z.clone());
            }
        }
    }
    if last == SolverStatus::AlmostPrimalInfeasible {
        return Ok(Outcome::Infeasible);
    }
    Ok(Outcome::Trouble {
        status: last,
        duals,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::problem::{AffineSystem, Constraints, Cost, Domain, Mode, ProblemSpec};

    /// min ½z² + θz s.t. −1 ≤ z ≤ 1, θ ∈ [−2, 2]: z = clamp(−θ, −1, 1).
    pub(crate) fn tiny_mpqp_problem() -> Problem {
        let m = MpQp {
            h: DMatrix::from_element(1, 1, 1.0),
            f: DVector::zeros(1),
            f_theta: DMatrix::from_element(1, 1, 1.0),
            a: DMatrix::from_row_slice(2, 1, &[1.0, -1.0]),
            b: DVector::from_column_slice(&[1.0, 1.0]),
            b_theta: DMatrix::zeros(2, 1),
            equalities: vec![],
            theta_min: DVector::from_element(1, -2.0),
            theta_max: DVector::from_element(1, 2.0),
            y: DMatrix::zeros(1, 1),
            c: DVector::zeros(1),
            c0: 0.0,
        };
        Problem {
            name: "tiny".into(),
            kind: ProblemKind::MpQp(m),
            spec: ProblemSpec::default(),
        }
    }

    /// Scalar CFTOC x⁺ = x + u, N = 1, |u| ≤ 1, Q = R = P = 1, domain [−3, 3], optional x(1) = 0.
    pub(crate) fn scalar_cftoc(terminal: TerminalConstraint) -> Problem {
        let one = |v: f64| DMatrix::from_element(1, 1, v);
        let c = Cftoc {
            horizon: 1,
            modes: vec![Mode {
                system: AffineSystem {
                    a: one(1.0),
                    b: one(1.0),
                    c: DVector::zeros(1),
                },
                guard: None,
            }],
            cost: Cost {
                q: one(1.0),
                r: one(1.0),
                p: one(1.0),
            },
            constraints: Constraints {
                x_min: DVector::from_element(1, f64::NEG_INFINITY),
                x_max: DVector::from_element(1, f64::INFINITY),
                u_min: DVector::from_element(1, -1.0),
                u_max: DVector::from_element(1, 1.0),
                hx: DMatrix::zeros(0, 1),
                hu: DMatrix::zeros(0, 1),
                k: DVector::zeros(0),
                terminal,
            },
            domain: Domain {
                min: DVector::from_element(1, -3.0),
                max: DVector::from_element(1, 3.0),
            },
            parameters: Vec::new(),
        };
        Problem {
            name: "scalar".into(),
            kind: ProblemKind::Cftoc(c),
            spec: ProblemSpec::default(),
        }
    }

    fn optimal(r: OracleResult) -> (Vec<f64>, f64) {
        match r {
            OracleResult::Optimal { u0, cost, .. } => (u0, cost),
            other => panic!("expected optimal, got {other:?}"),
        }
    }

    #[test]
    fn tiny_mpqp_matches_closed_form() {
        let p = tiny_mpqp_problem();
        for &t in &[-2.0, -1.5, -1.0, -0.3, 0.0, 0.7, 1.0, 1.9, 2.0] {
            let (u, cost) = optimal(solve_at(&p, &[t]).unwrap());
            let z: f64 = (-t).clamp(-1.0, 1.0);
            assert!((u[0] - z).abs() < 1e-8, "θ={t}: {} vs {z}", u[0]);
            assert!((cost - (0.5 * z * z + t * z)).abs() < 1e-8);
        }
        assert_eq!(solve_at(&p, &[2.5]).unwrap(), OracleResult::OutsideDomain);
        assert!(matches!(
            solve_at(&p, &[0.0, 1.0]),
            Err(OracleError::Dimension {
                expected: 1,
                found: 2,
                ..
            })
        ));
        assert!(matches!(
            solve_at(&p, &[f64::NAN]),
            Err(OracleError::NonFinite { index: 0, .. })
        ));
        let (lo, hi) = feasible_box(&p).unwrap();
        assert!((lo[0] + 2.0).abs() < 1e-7 && (hi[0] - 2.0).abs() < 1e-7);
    }

    /// Weak duality holds for any multipliers, also wrong-signed ones (clamped) and free ones
    /// on the equalities, and the bound is tight at the optimal multipliers.
    #[test]
    fn dual_bound_is_below_the_optimum_and_tight_at_the_optimal_duals() {
        let mut rng = crate::rng::SplitMix64::new(7);
        for (problem, theta) in [
            (tiny_mpqp_problem(), vec![1.5]),
            (scalar_cftoc(TerminalConstraint::None), vec![1.2]),
            (scalar_cftoc(TerminalConstraint::Origin), vec![0.7]),
        ] {
            let qp = ParametricQp::from_problem(&problem).unwrap();
            let (_, _, cost) = match qp.solve_at_shifted(&theta, 0.0).unwrap() {
                OracleResult::Optimal { u0, z, cost } => (u0, z, cost),
                other => panic!("{other:?}"),
            };
            let q: Vec<f64> = (DVector::from_column_slice(&qp.q)
                + &qp.q_theta * DVector::from_column_slice(&theta))
            .iter()
            .copied()
            .collect();
            let (eq, ineq) = qp.rows_at(&theta, 0.0).unwrap();
            let rows: Vec<(&Row, f64)> = eq.iter().chain(&ineq).copied().collect();
            let mut best = f64::NEG_INFINITY;
            for _ in 0..2000 {
                let y: Vec<f64> = (0..rows.len()).map(|_| rng.range(-3.0, 3.0)).collect();
                let bound = qp
                    .dual_bound(&q, &theta, &rows, eq.len(), std::slice::from_ref(&y))
                    .unwrap();
                assert!(
                    bound <= cost + 1e-12 * cost.abs().max(1.0),
                    "{bound} > {cost} at {y:?}"
                );
                best = best.max(bound);
            }
            // Clarabel's duals at the optimum give the optimum itself.
            let (ti, tj, tv) = split_triplets(&qp.hessian);
            let p_mat = CscMatrix::new_from_triplets(qp.n, qp.n, ti, tj, tv);
            let (a_mat, b, cones) = assemble(qp.n, &eq, &ineq, None);
            let Outcome::Solved { z, .. } = solve_clarabel(&p_mat, &q, &a_mat, &b, &cones).unwrap()
            else {
                panic!("clarabel solves the small QPs")
            };
            let tight = qp.dual_bound(&q, &theta, &rows, eq.len(), &[z]).unwrap();
            assert!(
                (tight - cost).abs() <= 1e-7 * cost.abs().max(1.0),
                "{tight} vs {cost}"
            );
            assert!(best <= tight + 1e-7 * cost.abs().max(1.0));
        }
    }

    #[test]
    fn scalar_cftoc_closed_form() {
        // J = x0² + u² + (x0 + u)²; unconstrained u = −x0/2, clamped to [−1, 1].
        let p = scalar_cftoc(TerminalConstraint::None);
        for &x0 in &[-3.0, -2.5, -1.0, 0.0, 0.4, 2.0, 3.0] {
            let (u, cost) = optimal(solve_at(&p, &[x0]).unwrap());
            let us = (-x0 / 2.0_f64).clamp(-1.0, 1.0);
            let j = x0 * x0 + us * us + (x0 + us) * (x0 + us);
            assert!((u[0] - us).abs() < 1e-7, "x0={x0}: {u:?} vs {us}");
            assert!(
                (cost - j).abs() < 1e-7 * j.max(1.0),
                "x0={x0}: {cost} vs {j}"
            );
        }
        // With x(1) = 0, u = −x0 is needed: feasible iff |x0| ≤ 1.
        let p = scalar_cftoc(TerminalConstraint::Origin);
        let (u, cost) = optimal(solve_at(&p, &[0.5]).unwrap());
        assert!((u[0] + 0.5).abs() < 1e-7 && (cost - 0.5).abs() < 1e-7);
        assert_eq!(solve_at(&p, &[1.5]).unwrap(), OracleResult::Infeasible);
        let (lo, hi) = feasible_box(&p).unwrap();
        assert!(
            (lo[0] + 1.0).abs() < 1e-6 && (hi[0] - 1.0).abs() < 1e-6,
            "{lo:?} {hi:?}"
        );
    }

    /// Double integrator, N = 5, |u| ≤ 1, |x| ≤ 5, x(N) = 0: a thin feasible set with
    /// degenerate (terminal equality + bounds) points; the oracle must answer everywhere.
    #[test]
    fn double_integrator_terminal_origin_is_robust() {
        let mut p = scalar_cftoc(TerminalConstraint::Origin);
        if let ProblemKind::Cftoc(c) = &mut p.kind {
            c.horizon = 5;
            c.modes[0].system = AffineSystem {
                a: DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]),
                b: DMatrix::from_row_slice(2, 1, &[0.5, 1.0]),
                c: DVector::zeros(2),
            };
            c.cost.q = DMatrix::identity(2, 2);
            c.cost.p = DMatrix::identity(2, 2);
            c.constraints.x_min = DVector::from_element(2, -5.0);
            c.constraints.x_max = DVector::from_element(2, 5.0);
            c.constraints.hx = DMatrix::zeros(0, 2);
            c.domain.min = DVector::from_element(2, -5.0);
            c.domain.max = DVector::from_element(2, 5.0);
        }
        let (lo, hi) = feasible_box(&p).unwrap();
        assert!(hi[0] < 5.0 && hi[1] < 5.0 && lo[0] > -5.0, "{lo:?} {hi:?}");
        let mut rng = crate::rng::SplitMix64::new(3);
        let mut feasible = 0;
        for _ in 0..300 {
            let t = [rng.range(lo[0], hi[0]), rng.range(lo[1], hi[1])];
            match solve_at(&p, &t).unwrap() {
                OracleResult::Optimal { z, u0, .. } => {
                    feasible += 1;
                    // x(N) is the last two variables; the inputs stay within their bounds.
                    assert!(z[z.len() - 2].abs() < 1e-9 && z[z.len() - 1].abs() < 1e-9);
                    assert!(u0[0].abs() <= 1.0 + 1e-9);
                }
                OracleResult::Infeasible => {}
                OracleResult::OutsideDomain => panic!("inside the box"),
            }
        }
        assert!(feasible > 30, "{feasible}");
    }

    /// The classic two-mode PWA benchmark at N = 4 (16 sequences), terminal weight P = `scale`·Q
    /// (with 30, a prefix weighted by P would not be a lower bound).
    fn two_mode_n4(scale: f64) -> Cftoc {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../problems/pwa_two_mode_n4.toml");
        let p = crate::problem::load(&path).unwrap();
        let ProblemKind::Cftoc(mut c) = p.kind else {
            panic!("a CFTOC");
        };
        c.cost.p = &c.cost.q * scale;
        c
    }

    /// Every sequence's QP, the lowest cost (ties: the first sequence): the oracle without
    /// branch and bound.
    fn exhaustive(o: &PwaOracle, theta: &[f64]) -> Option<(f64, usize, Vec<f64>)> {
        let mut best: Option<(f64, usize, Vec<f64>)> = None;
        for (code, qp) in o.full().iter().enumerate() {
            if let OracleResult::Optimal { cost, u0, .. } = qp.solve_at_shifted(theta, 0.0).unwrap()
            {
                if best.as_ref().is_none_or(|b| cost < b.0) {
                    best = Some((cost, code, u0));
                }
            }
        }
        best
    }

    #[test]
    fn pwa_prefix_optimum_bounds_every_completion() {
        let (mut checked, mut would_prune) = (0, 0);
        for (scale, seed) in [(1.0, 11), (30.0, 13)] {
            let o = PwaOracle::new(&two_mode_n4(scale)).unwrap();
            let mut rng = crate::rng::SplitMix64::new(seed);
            for _ in 0..80 {
                let theta = [rng.range(-10.0, 10.0), rng.range(-10.0, 10.0)];
                let full: Vec<Option<f64>> = o
                    .full()
                    .iter()
                    .map(|qp| match qp.solve_at_shifted(&theta, 0.0).unwrap() {
                        OracleResult::Optimal { cost, .. } => Some(cost),
                        _ => None,
                    })
                    .collect();
                let best = full.iter().flatten().copied().fold(f64::INFINITY, f64::min);
                for len in 2..o.horizon {
                    let span = o.modes.pow((o.horizon - len) as u32);
                    for (code, qp) in o.prefixes[len - 1].iter().enumerate() {
                        let Some(bound) = qp.prefix_bound(&theta, 0.0, true).unwrap() else {
                            // An infeasible prefix has no feasible completion either.
                            assert!(full[code * span..(code + 1) * span]
                                .iter()
                                .all(Option::is_none));
                            continue;
                        };
                        for cost in full[code * span..(code + 1) * span].iter().flatten() {
                            assert!(
                                bound <= cost * (1.0 + 1e-9),
                                "{theta:?} {len} {code}: {bound} > {cost}"
                            );
                            checked += 1;
                        }
                        would_prune += usize::from(bound > best * (1.0 + PWA_BOUND_MARGIN));
                    }
                }
            }
        }
        // Some prefixes can be pruned, else the bound would not be tested where it matters.
        assert!(checked > 400 && would_prune > 10, "{checked} {would_prune}");
    }

    #[test]
    fn pwa_branch_and_bound_matches_exhaustive_enumeration() {
        let mut optimal = 0;
        for (scale, seed) in [(1.0, 12), (30.0, 14)] {
            let o = PwaOracle::new(&two_mode_n4(scale)).unwrap();
            let mut rng = crate::rng::SplitMix64::new(seed);
            for _ in 0..100 {
                let theta = [rng.range(-10.0, 10.0), rng.range(-10.0, 10.0)];
                let (r, sequence) = o.solve_at_shifted(&theta, 0.0).unwrap();
                match (r, exhaustive(&o, &theta)) {
                    (OracleResult::Optimal { cost, u0, .. }, Some((best, code, best_u0))) => {
                        optimal += 1;
                        assert_eq!(cost, best, "{theta:?}");
                        assert_eq!(u0, best_u0, "{theta:?}");
                        assert_eq!(sequence, Some(decode(code, o.modes, o.horizon)));
                    }
                    (OracleResult::Infeasible, None) => assert_eq!(sequence, None),
                    (r, e) => panic!("{theta:?}: {r:?} vs exhaustive {e:?}"),
                }
            }
        }
        assert!(optimal > 100, "{optimal}");
    }
}
