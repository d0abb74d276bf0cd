//! Dense linear programming for the solver's inner loop (Chebyshev balls, redundancy, feasibility).
//!
//! # Problem
//! maximise cᵀx subject to a·x ≤ b, `a` m×n row-major, the first `meq` rows equalities, x free.
//!
//! # Algorithm
//! A dense *active-set (vertex) simplex* working directly on the inequality form, which is the
//! dual simplex method applied to the standard-form dual `min bᵀy, Aᵀy = c, y ≥ 0`:
//!
//! * Rows are normalised to unit 2-norm internally (zero rows are checked `0 ≤ b_i` and dropped,
//!   rows with `b_i = +∞` are dropped).
//! * A *basis* is n slots; each slot holds either a constraint row (tight at the current point)
//!   or a *pseudo row* `e_k` that just pins the free coordinate `x_k` at its current value. The
//!   explicit inverse of the n×n basis matrix is kept (its columns are the edge directions) with
//!   rank-one (product-form) updates and a fresh Gauss–Jordan refactorisation every
//!   [`LP_REFACTOR_EVERY`] pivots and before an optimal verdict — except in a sequence of
//!   objectives ([`maximize_each`]), where a certificate on the updated inverse may stand in
//!   for it: the point recomputed from it lies on its basis rows and the multipliers
//!   reproduce the objective, both to [`LP_CERTIFY_TOL`].
//! * The current point is always (primal) feasible. Pricing computes the multipliers
//!   `u = B⁻ᵀ c`; a pseudo slot with `u ≠ 0` or an inequality slot with `u < 0` gives an improving
//!   edge (pseudo slots first, then steepest edge `u_p/‖d_p‖`). A Harris two-pass ratio test with
//!   tolerance [`LP_FEAS_TOL`] picks, among the nearly-blocking rows, the one with the largest
//!   pivot (> [`LP_PIVOT_TOL`]·‖d‖). No blocking row ⇒ unbounded ray.
//! * Anti-cycling: after [`LP_BLAND_AFTER`] consecutive degenerate pivots the method switches to
//!   Bland's rule (smallest index leaves / enters) for the rest of the phase.
//! * Phase 1 (only if x = 0 is infeasible) solves `max −s` s.t. `a_i x − w_i s ≤ b_i`,
//!   `±(a_e x − b_e) − w_e s ≤ 0`, `s ≥ 0` from `(0, s₀)` (w_i = 1 + |b_i|, see [`LP_FEAS_TOL`]), which is feasible by construction; it stops as
//!   soon as the row `s ≥ 0` enters the basis and hands the remaining n tight rows to phase 2
//!   as its starting basis. `s* > LP_FEAS_TOL` ⇒ infeasible.
//! * Equality rows are pivoted into the basis at the start of phase 2 (a degenerate exchange) and
//!   never leave; an equality row that is a combination of basic equalities is redundant.
//! * A sequence of objectives over the same rows ([`maximize_each`]) runs phase 2 again from
//!   the basis the previous objective ended with (feasible, certified or freshly factorised).
//!
//! If the dense path cannot certify its answer (iteration limit, singular basis, failed final
//! check) it falls back to clarabel; [`fallback_count`] counts those calls (process-wide).

use std::sync::atomic::{AtomicUsize, Ordering};

/// Outcome of an LP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LpStatus {
    Optimal,
    Infeasible,
    Unbounded,
    /// The dense path and the clarabel fallback both failed to certify an answer.
    NumericalFailure,
    /// [`maximize_until`] only: a feasible point whose objective exceeds the caller's target,
    /// where phase 2 stopped (not an optimum).
    Reached,
}

#[derive(Clone, Debug)]
pub struct LpSolution {
    pub status: LpStatus,
    /// Optimal point (length n) when `status == Optimal`; a feasible point when `Unbounded` or
    /// `Reached`; empty otherwise.
    pub x: Vec<f64>,
    /// cᵀx when `Optimal`, +∞ when `Unbounded`, −∞ when `Infeasible`, NaN on failure.
    pub objective: f64,
}

/// Primal feasibility tolerance, in units of distance (rows are normalised), per row multiplied
/// by `w_i = 1 + |b_i|/‖a_i‖` (never by the largest |b|: one far-away bound must not loosen the
/// rows near the origin). Also the Harris ratio-test window, and the phase-1 infeasibility
/// threshold on the weighted violation `max_i viol_i / w_i`.
pub const LP_FEAS_TOL: f64 = 1e-9;
/// Dual (optimality) tolerance on the multipliers of the normalised rows, relative to ‖c‖₂.
pub const LP_DUAL_TOL: f64 = 1e-10;
/// Minimum pivot |a_j·d| relative to ‖d‖∞ in the ratio test (rows are unit norm).
pub const LP_PIVOT_TOL: f64 = 1e-9;
/// A row with ‖a_i‖₂ ≤ LP_ZERO_ROW_TOL · maxₖ‖a_k‖₂ is treated as the zero row.
pub const LP_ZERO_ROW_TOL: f64 = 1e-12;
/// Smallest acceptable pivot in the Gauss–Jordan refactorisation of the (unit-row) basis.
pub const LP_SINGULAR_TOL: f64 = 1e-12;
/// Equality row whose coefficients on non-equality basis slots are all below this is redundant.
pub const LP_EQ_DEP_TOL: f64 = 1e-9;
/// Smallest pivot (relative to unit rows) for which an equality row enters the basis by a
/// rank-one update of the inverse instead of a refactorisation.
pub const LP_EQ_UPDATE_PIVOT: f64 = 1e-3;
/// Consecutive degenerate pivots before switching to Bland's rule.
pub const LP_BLAND_AFTER: usize = 30;
/// Pivots between fresh refactorisations of the basis inverse.
pub const LP_REFACTOR_EVERY: usize = 25;
/// Residuals that certify an optimal basis on an updated inverse ([`Core::certified`]):
/// |a_i·x − b_i| ≤ LP_CERTIFY_TOL·(1 + |b_i|) on every basic row (rows are unit norm) and
/// ‖Bᵀu − c‖∞ ≤ LP_CERTIFY_TOL·‖c‖∞. A few rank-one updates of a well-conditioned basis leave
/// residuals near 1e-15; above this the inverse is refactorised before the verdict (as it was
/// before every verdict, at the price of most of a warm-started LP).
pub const LP_CERTIFY_TOL: f64 = 1e-12;

static FALLBACKS: AtomicUsize = AtomicUsize::new(0);

/// Number of LP (and QP, see `qp`) calls that fell back to clarabel since process start.
pub fn fallback_count() -> usize {
    FALLBACKS.load(Ordering::Relaxed)
}

thread_local! {
    static LOCAL_FALLBACKS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// Like [`fallback_count`] but only for calls made on the current thread.
pub fn thread_fallback_count() -> usize {
    LOCAL_FALLBACKS.with(|c| c.get())
}

pub(crate) fn note_fallback() {
    FALLBACKS.fetch_add(1, Ordering::Relaxed);
    LOCAL_FALLBACKS.with(|c| c.set(c.get() + 1));
}

/// maximise cᵀx subject to a·x ≤ b, where `a` is m×n row-major and the first `meq` rows are
/// equalities. x is free.
pub fn maximize(c: &[f64], a: &[f64], b: &[f64], meq: usize) -> LpSolution {
    maximize_from(c, a, b, meq, None)
}

/// As [`maximize`], starting phase 2 from `start` when it is feasible (to [`LP_FEAS_TOL`]), which
/// skips phase 1; an infeasible or unusable `start` is ignored (phase 1 from x = 0 as usual).
/// The answer does not depend on `start` beyond the LP's tolerances.
pub fn maximize_from(
    c: &[f64],
    a: &[f64],
    b: &[f64],
    meq: usize,
    start: Option<&[f64]>,
) -> LpSolution {
    // One workspace per thread: the solver's inner loop runs thousands of small LPs, and
    // growing fresh buffers each time cost as much as the pivots.
    WORKSPACE.with(|ws| match ws.try_borrow_mut() {
        Ok(mut ws) => ws.solve_reporting(c, a, b, meq, start).0,
        Err(_) => LpWorkspace::new().solve_reporting(c, a, b, meq, start).0,
    })
}

/// maximise each `objectives[k]ᵀx` subject to a·x ≤ b (no equalities), in order. The rows are
/// normalised once and each LP starts from the previous one's final basis (a vertex, when it
/// was optimal), which is a few pivots from the next optimum when the objectives are close (the
/// bounding box of a region: +e₁ … +e_p, then −e₁ … −e_p); the first LP starts from `start` as
/// in [`maximize_from`]. Each answer is that of [`maximize_from`] up to the LP's tolerances.
pub fn maximize_each(
    objectives: &[&[f64]],
    a: &[f64],
    b: &[f64],
    start: Option<&[f64]>,
) -> Vec<LpSolution> {
    WORKSPACE.with(|ws| match ws.try_borrow_mut() {
        Ok(mut ws) => ws.solve_each(objectives, a, b, start),
        Err(_) => LpWorkspace::new().solve_each(objectives, a, b, start),
    })
}

/// As [`maximize_from`], but phase 2 may stop at the first point whose objective exceeds
/// `target` (status [`LpStatus::Reached`], a feasible point); an optimum at or below it is
/// returned as by [`maximize_from`]. For a question that any good enough point answers
/// (does a facet have in-plane room?), the pivots after that point are saved.
pub fn maximize_until(
    c: &[f64],
    a: &[f64],
    b: &[f64],
    meq: usize,
    start: Option<&[f64]>,
    target: f64,
) -> LpSolution {
    let solve = |ws: &mut LpWorkspace| {
        ws.target = Some(target);
        let sol = ws.solve_reporting(c, a, b, meq, start).0;
        ws.target = None;
        sol
    };
    WORKSPACE.with(|ws| match ws.try_borrow_mut() {
        Ok(mut ws) => solve(&mut ws),
        Err(_) => solve(&mut LpWorkspace::new()),
    })
}

thread_local! {
    static WORKSPACE: std::cell::RefCell<LpWorkspace> = std::cell::RefCell::new(LpWorkspace::new());
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CoreStatus {
    Optimal,
    Unbounded,
    /// The stop row entered the basis.
    Stopped,
    /// The objective exceeded [`Core::target`].
    Reached,
    Failed,
}

/// Problem seen by the core: rows are unit-norm (phase 2) or near-unit (phase 1).
struct Prob<'a> {
    n: usize,
    m: usize,
    a: &'a [f64],
    b: &'a [f64],
    eq: &'a [bool],
    c: &'a [f64],
    /// Per-row primal feasibility tolerance (see [`LP_FEAS_TOL`]).
    ftol: &'a [f64],
    dtol: f64,
}

impl<'a> Prob<'a> {
    /// Phase 2 over the normalised rows, with the dual tolerance relative to ‖c‖₂.
    fn phase2(a: &'a [f64], b: &'a [f64], eq: &'a [bool], ftol: &'a [f64], c: &'a [f64]) -> Self {
        let dtol = LP_DUAL_TOL * dot(c, c).sqrt().max(f64::MIN_POSITIVE);
        Prob {
            n: c.len(),
            m: b.len(),
            a,
            b,
            eq,
            c,
            ftol,
            dtol,
        }
    }
}

/// Dense simplex state and scratch; reused between calls by [`LpWorkspace`].
#[derive(Default, Clone, Debug)]
struct Core {
    x: Vec<f64>,
    /// `basis[p] < m`: row; otherwise pseudo row `e_{basis[p] - m}`.
    basis: Vec<usize>,
    in_basis: Vec<bool>,
    /// Column p (contiguous, `binv[p*n..]`) is d_p = B⁻¹e_p.
    binv: Vec<f64>,
    scratch: Vec<f64>,
    slack: Vec<f64>,
    alpha: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
    d: Vec<f64>,
    xtmp: Vec<f64>,
    /// Slots whose edge improves the objective only by rounding noise (see [`Core::run`]).
    skip: Vec<bool>,
    iterations: usize,
    /// Whether an optimal verdict may rest on [`Core::certified`] instead of a fresh
    /// factorisation: only in sequences of support LPs ([`maximize_each`]), whose values the
    /// solver compares with margins far above rounding. A single LP (a Chebyshev ball, whose
    /// centre and radius are the artifact's and decide facets at `facet_radius`) is always
    /// refactorised before its verdict, so its answer does not move with the certificate.
    certify: bool,
    /// Phase 2 stops at the first pivot whose point has an objective above this.
    target: Option<f64>,
}

/// Dot product with four independent accumulators (short vectors: latency-bound otherwise).
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut s = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        s[0] += x[0] * y[0];
        s[1] += x[1] * y[1];
        s[2] += x[2] * y[2];
        s[3] += x[3] * y[3];
    }
    let mut t = (s[0] + s[2]) + (s[1] + s[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        t += x * y;
    }
    t
}

/// In-place Gauss–Jordan inverse of the n×n row-major `m` (using `inv` as output). Returns false
/// if a pivot falls below `tol`. Row operations on slices (no index arithmetic, no bounds
/// checks in the inner loops: this runs before every LP verdict).
pub(crate) fn invert(n: usize, m: &mut [f64], inv: &mut [f64], tol: f64) -> bool {
    inv.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    for col in 0..n {
        let mut piv = col;
        let mut best = m[col * n + col].abs();
        for r in col + 1..n {
            let v = m[r * n + col].abs();
            if v > best {
                best = v;
                piv = r;
            }
        }
        if !(best > tol) {
            return false;
        }
        if piv != col {
            swap_rows(m, n, piv, col);
            swap_rows(inv, n, piv, col);
        }
        let p = 1.0 / m[col * n + col];
        m[col * n..(col + 1) * n].iter_mut().for_each(|v| *v *= p);
        inv[col * n..(col + 1) * n].iter_mut().for_each(|v| *v *= p);
        let (m_before, m_rest) = m.split_at_mut(col * n);
        let (m_pivot, m_after) = m_rest.split_at_mut(n);
        let (i_before, i_rest) = inv.split_at_mut(col * n);
        let (i_pivot, i_after) = i_rest.split_at_mut(n);
        let m_rows = m_before
            .chunks_exact_mut(n)
            .chain(m_after.chunks_exact_mut(n));
        let i_rows = i_before
            .chunks_exact_mut(n)
            .chain(i_after.chunks_exact_mut(n));
        for (m_row, i_row) in m_rows.zip(i_rows) {
            let f = m_row[col];
            if f != 0.0 {
                axpy_neg(m_row, f, m_pivot);
                axpy_neg(i_row, f, i_pivot);
            }
        }
    }
    true
}

/// Swaps rows `a` and `b` (a ≠ b) of the row-major matrix with `n` columns.
fn swap_rows(m: &mut [f64], n: usize, a: usize, b: usize) {
    let (lo, hi) = (a.min(b), a.max(b));
    let (first, second) = m.split_at_mut(hi * n);
    first[lo * n..(lo + 1) * n].swap_with_slice(&mut second[..n]);
}

/// x ← x − f·y, entry by entry.
fn axpy_neg(x: &mut [f64], f: f64, y: &[f64]) {
    for (x, y) in x.iter_mut().zip(y) {
        *x -= f * y;
    }
}

impl Core {
    fn setup(&mut self, n: usize, m: usize) {
        self.x.clear();
        self.x.resize(n, 0.0);
        self.basis.clear();
        self.basis.extend((0..n).map(|k| m + k));
        self.in_basis.clear();
        self.in_basis.resize(m, false);
        self.binv.resize(n * n, 0.0);
        self.scratch.resize(n * n, 0.0);
        self.slack.resize(m, 0.0);
        self.alpha.resize(m, 0.0);
        self.u.resize(n, 0.0);
        self.w.resize(n, 0.0);
        self.d.resize(n, 0.0);
        self.xtmp.resize(n, 0.0);
    }

    /// Fresh inverse of the basis, x recomputed from it, slacks recomputed.
    fn refactor(&mut self, p: &Prob) -> bool {
        let (n, m) = (p.n, p.m);
        if self
            .basis
            .iter()
            .enumerate()
            .all(|(slot, &bi)| bi == m + slot)
        {
            // The all-pseudo start basis (phase 1, or a warm start): B = I.
            self.binv.iter_mut().for_each(|v| *v = 0.0);
            for k in 0..n {
                self.binv[k * n + k] = 1.0;
            }
            return self.recompute_point(p);
        }
        // scratch = Bᵀ row-major, so its inverse row-major is (B⁻¹)ᵀ, i.e. binv's layout.
        for (slot, &bi) in self.basis.iter().enumerate() {
            if bi < m {
                let row = &p.a[bi * n..bi * n + n];
                for (k, &v) in row.iter().enumerate() {
                    self.scratch[k * n + slot] = v;
                }
            } else {
                for k in 0..n {
                    self.scratch[k * n + slot] = if k == bi - m { 1.0 } else { 0.0 };
                }
            }
        }
        if !invert(n, &mut self.scratch, &mut self.binv, LP_SINGULAR_TOL) {
            return false;
        }
        self.recompute_point(p)
    }

    /// x = B⁻¹ b_B from the current inverse (pseudo slots keep their coordinate), and the
    /// slacks at x.
    fn recompute_point(&mut self, p: &Prob) -> bool {
        let (n, m) = (p.n, p.m);
        self.xtmp.iter_mut().for_each(|v| *v = 0.0);
        for (&bi, col) in self.basis.iter().zip(self.binv.chunks_exact(n)) {
            let r = if bi < m { p.b[bi] } else { self.x[bi - m] };
            for (x, c) in self.xtmp.iter_mut().zip(col) {
                *x += r * c;
            }
        }
        std::mem::swap(&mut self.x, &mut self.xtmp);
        if !self.x.iter().all(|v| v.is_finite()) {
            return false;
        }
        for j in 0..m {
            self.slack[j] = p.b[j] - dot(&p.a[j * n..j * n + n], &self.x);
        }
        true
    }

    /// Runs simplex iterations from the current (feasible) basis.
    /// The caller must have called [`Core::refactor`] on the current basis.
    fn run(&mut self, p: &Prob, stop_row: Option<usize>, max_iter: usize) -> CoreStatus {
        let (n, m) = (p.n, p.m);
        let mut fresh = true;
        let mut since = 0usize;
        let mut degen = 0usize;
        let mut bland = false;
        self.skip.clear();
        self.skip.resize(n, false);
        loop {
            if self.iterations >= max_iter {
                return CoreStatus::Failed;
            }
            if since >= LP_REFACTOR_EVERY && !fresh {
                if !self.refactor(p) {
                    return CoreStatus::Failed;
                }
                fresh = true;
                since = 0;
            }
            // Pricing.
            let mut choice: Option<usize> = None;
            let mut best = 0.0f64;
            let mut best_pseudo = false;
            for slot in 0..n {
                let col = &self.binv[slot * n..slot * n + n];
                let u = dot(p.c, col);
                self.u[slot] = u;
                let bi = self.basis[slot];
                let pseudo = bi >= m;
                let eligible = !self.skip[slot]
                    && if pseudo {
                        u.abs() > p.dtol
                    } else {
                        !p.eq[bi] && u < -p.dtol
                    };
                if !eligible {
                    continue;
                }
                if bland {
                    let idx = |s: usize| {
                        let b = self.basis[s];
                        if b >= m {
                            b - m
                        } else {
                            n + b
                        }
                    };
                    if choice.is_none_or(|c| idx(slot) < idx(c)) {
                        choice = Some(slot);
                    }
                    continue;
                }
                let score = u.abs() / dot(col, col).sqrt();
                let better = match choice {
                    None => true,
                    Some(_) => (pseudo && !best_pseudo) || (pseudo == best_pseudo && score > best),
                };
                if better {
                    choice = Some(slot);
                    best = score;
                    best_pseudo = pseudo;
                }
            }
            let Some(slot) = choice else {
                if fresh || (self.certify && self.certified(p)) {
                    return CoreStatus::Optimal;
                }
                if !self.refactor(p) {
                    return CoreStatus::Failed;
                }
                fresh = true;
                since = 0;
                continue;
            };
            let leaving = self.basis[slot];
            let sigma = if leaving >= m {
                self.u[slot].signum()
            } else {
                -1.0
            };
            let mut dn = 0.0f64;
            for (d, b) in self.d.iter_mut().zip(&self.binv[slot * n..(slot + 1) * n]) {
                *d = sigma * b;
                dn = dn.max(d.abs());
            }
            // Ratio test, pass 1 (Harris bound).
            let ptol = LP_PIVOT_TOL * dn;
            let mut tmax = f64::INFINITY;
            let mut any = false;
            // Zipped slices, not indices: this loop is most of an LP's time.
            let rows = p.a[..m * n].chunks_exact(n).zip(&p.eq[..m]);
            let state = self.in_basis[..m]
                .iter()
                .zip(&self.slack[..m])
                .zip(&p.ftol[..m]);
            for (((row, &eq), ((&basic, &slack), &ftol)), alpha) in
                rows.zip(state).zip(&mut self.alpha[..m])
            {
                if basic || eq {
                    *alpha = 0.0;
                    continue;
                }
                let al = dot(row, &self.d);
                *alpha = al;
                // Rows with a pivot below ptol may not enter, but they still bound the step:
                // on the long edges of thin polytopes t·al would otherwise exceed the
                // feasibility tolerance.
                if al > 0.0 {
                    let t = (slack + ftol) / al;
                    if t < tmax {
                        tmax = t;
                    }
                    any |= al > ptol;
                }
            }
            if !any {
                // An edge that gains |u| while moving ‖d‖ ≥ |u|/LP_PIVOT_TOL is dual-degenerate
                // noise, not a ray (in phase 1 it cannot be one: the stop row blocks any real
                // descent of s). Price again without it; if nothing else improves, the basis
                // is optimal to the pivot tolerance.
                if self.u[slot].abs() <= ptol {
                    self.skip[slot] = true;
                    continue;
                }
                if fresh {
                    return CoreStatus::Unbounded;
                }
                if !self.refactor(p) {
                    return CoreStatus::Failed;
                }
                fresh = true;
                since = 0;
                continue;
            }
            let tmax = tmax.max(0.0);
            // Pass 2: largest pivot (or smallest index under Bland) within the Harris bound,
            // among the rows with a pivot above ptol; a smaller pivot only if no such row
            // blocks within the bound (the final check and the fallback guard that case).
            let mut enter = usize::MAX;
            let mut best_al = 0.0;
            let mut tiny = usize::MAX;
            let mut best_tiny = 0.0;
            for (j, (&al, &slack)) in self.alpha[..m].iter().zip(&self.slack[..m]).enumerate() {
                if al <= 0.0 || slack > tmax * al {
                    continue;
                }
                if al <= ptol {
                    if al > best_tiny {
                        best_tiny = al;
                        tiny = j;
                    }
                    continue;
                }
                if Some(j) == stop_row {
                    enter = j;
                    break;
                }
                if bland {
                    if enter == usize::MAX {
                        enter = j;
                    }
                } else if al > best_al {
                    best_al = al;
                    enter = j;
                }
            }
            if enter == usize::MAX {
                enter = tiny;
            }
            if enter == usize::MAX {
                return CoreStatus::Failed;
            }
            let t = (self.slack[enter] / self.alpha[enter]).max(0.0);
            if !t.is_finite() {
                return CoreStatus::Failed;
            }
            // Move.
            for (x, d) in self.x.iter_mut().zip(&self.d) {
                *x += t * d;
            }
            if t != 0.0 {
                for (s, al) in self.slack[..m].iter_mut().zip(&self.alpha[..m]) {
                    *s -= t * al;
                }
            }
            if leaving < m {
                self.slack[leaving] = t;
                self.in_basis[leaving] = false;
            }
            self.slack[enter] = 0.0;
            self.in_basis[enter] = true;
            self.basis[slot] = enter;
            self.update_inverse(n, slot, &p.a[enter * n..enter * n + n]);
            self.skip.iter_mut().for_each(|v| *v = false);
            self.iterations += 1;
            since += 1;
            fresh = false;
            if t * dn <= LP_FEAS_TOL {
                degen += 1;
                if degen > LP_BLAND_AFTER {
                    bland = true;
                }
            } else {
                degen = 0;
            }
            if Some(enter) == stop_row {
                return CoreStatus::Stopped;
            }
            if self.target.is_some_and(|t| dot(p.c, &self.x) > t) {
                return CoreStatus::Reached;
            }
        }
    }

    /// Whether the current basis is optimal to the accuracy of its (updated) inverse: with x
    /// recomputed from it (and the slacks at x), every basic row holds as an equality and the
    /// multipliers `u` of the last pricing satisfy Bᵀu = c, both to [`LP_CERTIFY_TOL`]. Pricing
    /// found no improving slot, so then the KKT conditions hold at x.
    fn certified(&mut self, p: &Prob) -> bool {
        let (n, m) = (p.n, p.m);
        // recompute_point leaves the previous x in xtmp: a pseudo slot pins its coordinate.
        if !self.recompute_point(p) {
            return false;
        }
        let primal = self.basis.iter().all(|&bi| {
            let (value, target) = if bi < m {
                (dot(&p.a[bi * n..bi * n + n], &self.x), p.b[bi])
            } else {
                (self.x[bi - m], self.xtmp[bi - m])
            };
            (value - target).abs() <= LP_CERTIFY_TOL * (1.0 + target.abs())
        });
        if !primal {
            return false;
        }
        // Bᵀu − c, in w.
        self.w.iter_mut().zip(p.c).for_each(|(r, c)| *r = -c);
        for (&bi, &u) in self.basis.iter().zip(&self.u) {
            if bi < m {
                axpy_neg(&mut self.w, -u, &p.a[bi * n..bi * n + n]);
            } else {
                self.w[bi - m] += u;
            }
        }
        let cmax = p.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        self.w.iter().all(|r| r.abs() <= LP_CERTIFY_TOL * cmax)
    }

    /// Replaces the row in `slot` by `row` in the explicit inverse (rank-one update).
    fn update_inverse(&mut self, n: usize, slot: usize, row: &[f64]) {
        for (w, col) in self.w.iter_mut().zip(self.binv.chunks_exact(n)) {
            *w = dot(row, col);
        }
        let inv = 1.0 / self.w[slot];
        self.binv[slot * n..(slot + 1) * n]
            .iter_mut()
            .for_each(|v| *v *= inv);
        let (before, rest) = self.binv.split_at_mut(slot * n);
        let (pivot, after) = rest.split_at_mut(n);
        let w_before = &self.w[..slot];
        let w_after = &self.w[slot + 1..n];
        let cols = before.chunks_exact_mut(n).chain(after.chunks_exact_mut(n));
        for (col, &f) in cols.zip(w_before.iter().chain(w_after)) {
            if f != 0.0 {
                axpy_neg(col, f, pivot);
            }
        }
    }
}

/// Reusable buffers for [`maximize`]; use one per thread to avoid per-call allocation.
#[derive(Default, Clone, Debug)]
pub struct LpWorkspace {
    core: Core,
    an: Vec<f64>,
    bn: Vec<f64>,
    eq: Vec<bool>,
    rows: Vec<usize>,
    /// ‖a_i‖₂ of the caller's rows.
    norms: Vec<f64>,
    /// Row weights 1 + |b_i| and per-row tolerances (phase 2, phase 1).
    weight: Vec<f64>,
    ftol: Vec<f64>,
    ftol1: Vec<f64>,
    a1: Vec<f64>,
    b1: Vec<f64>,
    eq1: Vec<bool>,
    map1: Vec<usize>,
    c1: Vec<f64>,
    p1_iters: usize,
    /// See [`maximize_until`]; `None` otherwise.
    target: Option<f64>,
}

impl LpWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// Simplex pivots of the last dense solve: (phase 1, total). Diagnostics only.
    pub fn last_iterations(&self) -> (usize, usize) {
        (self.p1_iters, self.core.iterations)
    }

    /// Same as [`maximize`], reusing this workspace's buffers.
    pub fn maximize(&mut self, c: &[f64], a: &[f64], b: &[f64], meq: usize) -> LpSolution {
        self.solve_reporting(c, a, b, meq, None).0
    }

    /// The LP from `start` (see [`maximize_from`]), and whether the dense path gave the answer
    /// (not clarabel, not a rejected input).
    fn solve_reporting(
        &mut self,
        c: &[f64],
        a: &[f64],
        b: &[f64],
        meq: usize,
        start: Option<&[f64]>,
    ) -> (LpSolution, bool) {
        let n = c.len();
        let m = b.len();
        let fail = LpSolution {
            status: LpStatus::NumericalFailure,
            x: Vec::new(),
            objective: f64::NAN,
        };
        if a.len() != m * n || meq > m {
            return (fail, false);
        }
        if !c.iter().chain(a.iter()).all(|v| v.is_finite()) || b.iter().any(|v| v.is_nan()) {
            return (fail, false);
        }
        match self.dense(c, a, b, meq, start) {
            Some(sol) => (sol, true),
            None => {
                note_fallback();
                let sol = clarabel_lp(c, &self.an, &self.bn, &self.eq, n);
                let sol = if sol.status == LpStatus::Optimal {
                    let objective = dot(c, &sol.x);
                    LpSolution { objective, ..sol }
                } else {
                    sol
                };
                (sol, false)
            }
        }
    }

    /// See [`maximize_each`].
    fn solve_each(
        &mut self,
        objectives: &[&[f64]],
        a: &[f64],
        b: &[f64],
        start: Option<&[f64]>,
    ) -> Vec<LpSolution> {
        let mut out = Vec::with_capacity(objectives.len());
        // Whether the core holds a basis of these rows that the next objective may start from.
        let mut warm = false;
        self.core.certify = true;
        for &c in objectives {
            let resolved =
                if warm && c.len() == self.core.x.len() && c.iter().all(|v| v.is_finite()) {
                    self.resolve(c)
                } else {
                    None
                };
            let sol = match resolved {
                Some(sol) => sol,
                None => {
                    let (sol, dense) = self.solve_reporting(c, a, b, 0, start);
                    // The core holds a usable basis only after a dense answer with a point.
                    warm = dense && matches!(sol.status, LpStatus::Optimal | LpStatus::Unbounded);
                    sol
                }
            };
            out.push(sol);
        }
        self.core.certify = false;
        out
    }

    /// Phase 2 for a new objective over the rows of the last dense solve, from the basis it
    /// ended with (feasible, and certified or freshly factorised: `Core::run` returns a
    /// verdict only then).
    /// `None` when it cannot certify an answer (the caller solves afresh).
    fn resolve(&mut self, c: &[f64]) -> Option<LpSolution> {
        let (n, mr) = (c.len(), self.bn.len());
        let p2 = Prob::phase2(&self.an, &self.bn, &self.eq, &self.ftol, c);
        self.core.iterations = 0;
        self.p1_iters = 0;
        let st = self.core.run(&p2, None, 100 + 10 * (mr + n));
        self.verdict(st, c)
    }

    /// The answer of a phase 2 that ended in `st`, with the final feasibility check of an
    /// optimal point; `None` when it cannot be certified.
    fn verdict(&self, st: CoreStatus, c: &[f64]) -> Option<LpSolution> {
        match st {
            CoreStatus::Failed | CoreStatus::Stopped => None,
            CoreStatus::Reached => self.feasible_at_x().then(|| LpSolution {
                status: LpStatus::Reached,
                objective: dot(c, &self.core.x),
                x: self.core.x.clone(),
            }),
            CoreStatus::Unbounded => Some(LpSolution {
                status: LpStatus::Unbounded,
                x: self.core.x.clone(),
                objective: f64::INFINITY,
            }),
            CoreStatus::Optimal => {
                // Final check on the certified (or freshly refactorised) point.
                if !self.feasible_at_x() {
                    return None;
                }
                let x = self.core.x.clone();
                Some(LpSolution {
                    status: LpStatus::Optimal,
                    objective: dot(c, &x),
                    x,
                })
            }
        }
    }

    /// Whether the core's slacks satisfy every row to ten times its tolerance.
    fn feasible_at_x(&self) -> bool {
        (0..self.bn.len()).all(|j| {
            let s = self.core.slack[j];
            if self.eq[j] {
                s.abs() <= 10.0 * self.ftol[j]
            } else {
                s >= -10.0 * self.ftol[j]
            }
        })
    }

    /// Dense path. `None` means "could not certify": the caller falls back. On `None` the
    /// normalised problem is left in `an`, `bn`, `eq`.
    fn dense(
        &mut self,
        c: &[f64],
        a: &[f64],
        b: &[f64],
        meq: usize,
        start: Option<&[f64]>,
    ) -> Option<LpSolution> {
        let n = c.len();
        let m = b.len();
        let infeasible = LpSolution {
            status: LpStatus::Infeasible,
            x: Vec::new(),
            objective: f64::NEG_INFINITY,
        };
        // Normalise rows, drop zero rows and +∞ right-hand sides.
        self.norms.clear();
        self.norms.extend(
            a.chunks_exact(n.max(1))
                .take(m)
                .map(|row| dot(row, row).sqrt()),
        );
        let maxnorm = self.norms.iter().copied().fold(0.0, f64::max);
        self.an.clear();
        self.bn.clear();
        self.eq.clear();
        self.rows.clear();
        let mut zero_rows: Vec<(f64, bool)> = Vec::new();
        for i in 0..m {
            let row = &a[i * n..i * n + n];
            // (n = 0: nothing to chunk, every norm is 0)
            let nrm = self.norms.get(i).copied().unwrap_or(0.0);
            let is_eq = i < meq;
            if b[i] == f64::INFINITY && !is_eq {
                continue;
            }
            if !b[i].is_finite() {
                // −∞ (or +∞ on an equality) can never be met.
                return Some(infeasible);
            }
            if nrm <= LP_ZERO_ROW_TOL * maxnorm || nrm == 0.0 {
                zero_rows.push((b[i], is_eq));
                continue;
            }
            self.an.extend(row.iter().map(|v| v / nrm));
            self.bn.push(b[i] / nrm);
            self.eq.push(is_eq);
            self.rows.push(i);
        }
        let mr = self.bn.len();
        // Per row: a far-away bound (rotor speeds at 1e7 after scaling) must not loosen the
        // tolerance of the rows near the origin.
        self.weight.clear();
        self.weight.extend(self.bn.iter().map(|v| 1.0 + v.abs()));
        self.ftol.clear();
        self.ftol
            .extend(self.weight.iter().map(|w| LP_FEAS_TOL * w));
        for &(bi, is_eq) in &zero_rows {
            let ztol = LP_FEAS_TOL * (1.0 + bi.abs());
            let bad = if is_eq { bi.abs() > ztol } else { bi < -ztol };
            if bad {
                return Some(infeasible);
            }
        }
        let max_iter = 100 + 10 * (mr + n);

        // Phase 1 if x = 0 is infeasible; s measures violation relative to each row's weight.
        let viol0 = (0..mr)
            .map(|i| {
                let v = if self.eq[i] {
                    self.bn[i].abs()
                } else {
                    (-self.bn[i]).max(0.0)
                };
                v / self.weight[i]
            })
            .fold(0.0, f64::max);
        // A caller's feasible start replaces phase 1 (pseudo basis at that point).
        let warm = start.filter(|s| {
            s.len() == n
                && s.iter().all(|v| v.is_finite())
                && (0..mr).all(|i| {
                    let v = dot(&self.an[i * n..i * n + n], s) - self.bn[i];
                    let v = if self.eq[i] { v.abs() } else { v.max(0.0) };
                    v <= LP_FEAS_TOL * self.weight[i]
                })
        });
        self.core.iterations = 0;
        self.p1_iters = 0;
        let mut start_basis: Option<Vec<usize>> = None;
        let mut x0 = vec![0.0; n];
        if let Some(s) = warm {
            x0.copy_from_slice(s);
        } else if viol0 > LP_FEAS_TOL {
            let n1 = n + 1;
            self.a1.clear();
            self.b1.clear();
            self.map1.clear();
            self.ftol1.clear();
            for i in 0..mr {
                let row = &self.an[i * n..i * n + n];
                let w = self.weight[i];
                self.a1.extend_from_slice(row);
                self.a1.push(-w);
                self.b1.push(self.bn[i]);
                self.map1.push(i);
                self.ftol1.push(self.ftol[i]);
                if self.eq[i] {
                    self.a1.extend(row.iter().map(|v| -v));
                    self.a1.push(-w);
                    self.b1.push(-self.bn[i]);
                    self.map1.push(i);
                    self.ftol1.push(self.ftol[i]);
                }
            }
            let srow = self.b1.len();
            self.a1.extend(std::iter::repeat_n(0.0, n));
            self.a1.push(-1.0);
            self.b1.push(0.0);
            self.ftol1.push(LP_FEAS_TOL);
            let m1 = self.b1.len();
            self.eq1.clear();
            self.eq1.resize(m1, false);
            self.c1.clear();
            self.c1.resize(n1, 0.0);
            self.c1[n] = -1.0;
            let p1 = Prob {
                n: n1,
                m: m1,
                a: &self.a1,
                b: &self.b1,
                eq: &self.eq1,
                c: &self.c1,
                ftol: &self.ftol1,
                dtol: LP_DUAL_TOL,
            };
            self.core.setup(n1, m1);
            self.core.x[n] = viol0;
            if !self.core.refactor(&p1) {
                return None;
            }
            let st = self.core.run(&p1, Some(srow), max_iter);
            match st {
                // (No target in phase 1: Reached cannot occur.)
                CoreStatus::Failed | CoreStatus::Unbounded | CoreStatus::Reached => return None,
                CoreStatus::Optimal => {
                    if self.core.x[n] > LP_FEAS_TOL {
                        return Some(infeasible);
                    }
                }
                CoreStatus::Stopped => {
                    let mut bs = Vec::with_capacity(n);
                    for &bi in &self.core.basis {
                        if bi == srow {
                            continue;
                        }
                        if bi < m1 {
                            bs.push(self.map1[bi]);
                        } else if bi - m1 < n {
                            bs.push(mr + (bi - m1));
                        } else {
                            // The s pseudo row cannot coexist with the s ≥ 0 row.
                            return None;
                        }
                    }
                    // An equality appearing twice (both signs) would make B singular.
                    start_basis = Some(bs);
                }
            }
            x0.copy_from_slice(&self.core.x[..n]);
            self.p1_iters = self.core.iterations;
        }

        // Phase 2.
        let p2 = Prob::phase2(&self.an, &self.bn, &self.eq, &self.ftol, c);
        self.core.setup(n, mr);
        self.core.x.copy_from_slice(&x0);
        if let Some(bs) = start_basis {
            for (slot, &bi) in bs.iter().enumerate() {
                self.core.basis[slot] = bi;
                if bi < mr {
                    if self.core.in_basis[bi] {
                        return None;
                    }
                    self.core.in_basis[bi] = true;
                }
            }
        }
        if !self.core.refactor(&p2) {
            return None;
        }
        // Pivot equality rows into the basis.
        for e in 0..mr {
            if !self.eq[e] || self.core.in_basis[e] {
                continue;
            }
            let row = &self.an[e * n..e * n + n];
            let mut best = 0.0;
            let mut bslot = usize::MAX;
            for slot in 0..n {
                let bi = self.core.basis[slot];
                if bi < mr && self.eq[bi] {
                    continue;
                }
                let w = dot(row, &self.core.binv[slot * n..slot * n + n]).abs();
                if w > best {
                    best = w;
                    bslot = slot;
                }
            }
            if best <= LP_EQ_DEP_TOL {
                // Redundant (a combination of basic equalities); must be consistent.
                if self.core.slack[e].abs() > 10.0 * self.ftol[e] {
                    return Some(infeasible);
                }
                continue;
            }
            let old = self.core.basis[bslot];
            if old < mr {
                self.core.in_basis[old] = false;
            }
            self.core.basis[bslot] = e;
            self.core.in_basis[e] = true;
            // A well-conditioned exchange is a rank-one update; the final verdict is taken on
            // a fresh factorisation anyway (see `Core::run`).
            let ok = if best >= LP_EQ_UPDATE_PIVOT {
                self.core.update_inverse(n, bslot, row);
                self.core.recompute_point(&p2)
            } else {
                self.core.refactor(&p2)
            };
            if !ok {
                return None;
            }
        }
        // Equality insertion may move x slightly; it must stay feasible.
        if (0..mr).any(|j| self.core.slack[j] < -10.0 * self.ftol[j]) {
            return None;
        }
        self.core.target = self.target;
        let st = self.core.run(&p2, None, max_iter);
        self.core.target = None;
        self.verdict(st, c)
    }
}

/// clarabel on the normalised rows (`eq` flags mark equalities; they must come first).
fn clarabel_lp(c: &[f64], a: &[f64], b: &[f64], eq: &[bool], n: usize) -> LpSolution {
    let q: Vec<f64> = c.iter().map(|v| -v).collect();
    let meq = eq.iter().filter(|&&e| e).count();
    match clarabel_solve(n, None, &q, a, b, meq) {
        Some((status, x, _z)) => match status {
            ClarabelOutcome::Solved => LpSolution {
                status: LpStatus::Optimal,
                objective: dot(c, &x),
                x,
            },
            ClarabelOutcome::PrimalInfeasible => LpSolution {
                status: LpStatus::Infeasible,
                x: Vec::new(),
                objective: f64::NEG_INFINITY,
            },
            ClarabelOutcome::DualInfeasible => LpSolution {
                status: LpStatus::Unbounded,
                x: Vec::new(),
                objective: f64::INFINITY,
            },
            ClarabelOutcome::Failed => LpSolution {
                status: LpStatus::NumericalFailure,
                x: Vec::new(),
                objective: f64::NAN,
            },
        },
        None => LpSolution {
            status: LpStatus::NumericalFailure,
            x: Vec::new(),
            objective: f64::NAN,
        },
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum ClarabelOutcome {
    Solved,
    PrimalInfeasible,
    DualInfeasible,
    Failed,
}

/// min ½xᵀPx + qᵀx s.t. a x ≤ b (a m×n row-major, first `meq` rows equalities) with clarabel.
/// `p` is the dense n×n column-major P (only its upper triangle is read), `None` for an LP.
/// Returns (outcome, x, z) with z the multipliers (Px + q + aᵀz = 0).
pub(crate) fn clarabel_solve(
    n: usize,
    p: Option<&[f64]>,
    q: &[f64],
    a: &[f64],
    b: &[f64],
    meq: usize,
) -> Option<(ClarabelOutcome, Vec<f64>, Vec<f64>)> {
    clarabel_solve_tol(n, p, q, a, b, meq, None)
}

pub(crate) fn clarabel_solve_tol(
    n: usize,
    p: Option<&[f64]>,
    q: &[f64],
    a: &[f64],
    b: &[f64],
    meq: usize,
    tol: Option<f64>,
) -> Option<(ClarabelOutcome, Vec<f64>, Vec<f64>)> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };
    let m = b.len();
    // P upper triangle, CSC.
    let pm = match p {
        Some(p) => {
            let mut colptr = vec![0usize];
            let mut rowval = Vec::new();
            let mut nzval = Vec::new();
            for j in 0..n {
                for i in 0..=j {
                    let v = p[j * n + i];
                    if v != 0.0 {
                        rowval.push(i);
                        nzval.push(v);
                    }
                }
                colptr.push(rowval.len());
            }
            CscMatrix::new(n, n, colptr, rowval, nzval)
        }
        None => CscMatrix::zeros((n, n)),
    };
    let mut colptr = vec![0usize];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..n {
        for i in 0..m {
            let v = a[i * n + j];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    let am = CscMatrix::new(m, n, colptr, rowval, nzval);
    let mut cones = Vec::new();
    if meq > 0 {
        cones.push(SupportedConeT::ZeroConeT(meq));
    }
    if m > meq {
        cones.push(SupportedConeT::NonnegativeConeT(m - meq));
    }
    let mut builder = DefaultSettingsBuilder::default();
    builder.verbose(false).max_iter(200);
    if let Some(t) = tol {
        builder
            .tol_gap_abs(t)
            .tol_gap_rel(t)
            .tol_feas(t)
            .tol_ktratio(t.max(1e-12));
    }
    let settings = builder.build().ok()?;
    let mut solver = DefaultSolver::new(&pm, q, &am, b, &cones, settings).ok()?;
    solver.solve();
    let sol = &solver.solution;
    let out = match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => ClarabelOutcome::Solved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            ClarabelOutcome::PrimalInfeasible
        }
        SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
            ClarabelOutcome::DualInfeasible
        }
        _ => ClarabelOutcome::Failed,
    };
    if out == ClarabelOutcome::Solved && !sol.x.iter().all(|v| v.is_finite()) {
        return Some((ClarabelOutcome::Failed, Vec::new(), Vec::new()));
    }
    Some((out, sol.x.clone(), sol.z.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Reference: clarabel with tight tolerances on the raw data.
    fn reference(c: &[f64], a: &[f64], b: &[f64], meq: usize) -> (ClarabelOutcome, Vec<f64>) {
        let q: Vec<f64> = c.iter().map(|v| -v).collect();
        let (st, x, _) = clarabel_solve_tol(c.len(), None, &q, a, b, meq, Some(1e-11)).unwrap();
        (st, x)
    }

    fn max_violation(a: &[f64], b: &[f64], meq: usize, x: &[f64]) -> f64 {
        let n = x.len();
        (0..b.len())
            .map(|i| {
                let r = dot(&a[i * n..i * n + n], x) - b[i];
                if i < meq {
                    r.abs()
                } else {
                    r.max(0.0)
                }
            })
            .fold(0.0, f64::max)
    }

    fn random_row(rng: &mut SplitMix64, n: usize) -> Vec<f64> {
        (0..n).map(|_| rng.normal()).collect()
    }

    /// Random LP with an interior point, a box |x_k| ≤ 10 and random extra rows.
    fn random_box_lp(
        rng: &mut SplitMix64,
        n: usize,
        m: usize,
        meq: usize,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (c, a, b, _) = random_box_lp_with_point(rng, n, m, meq);
        (c, a, b)
    }

    /// As [`random_box_lp`], also returning the point that satisfies every row (the
    /// inequalities strictly).
    fn random_box_lp_with_point(
        rng: &mut SplitMix64,
        n: usize,
        m: usize,
        meq: usize,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let xc: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let mut a = Vec::new();
        let mut b = Vec::new();
        for _ in 0..meq {
            let r = random_row(rng, n);
            b.push(dot(&r, &xc));
            a.extend(r);
        }
        for _ in 0..m {
            let scale = 10f64.powf(rng.range(-2.0, 2.0)); // unnormalised rows
            let r: Vec<f64> = random_row(rng, n).iter().map(|v| v * scale).collect();
            b.push(dot(&r, &xc) + scale * rng.range(0.1, 3.0));
            a.extend(r);
        }
        for k in 0..n {
            for s in [1.0, -1.0] {
                let mut r = vec![0.0; n];
                r[k] = s;
                b.push(10.0);
                a.extend(r);
            }
        }
        let c = random_row(rng, n);
        (c, a, b, xc)
    }

    /// The certificate that spares the refactorisation before a verdict: it holds on the final
    /// basis of a solve and fails once the inverse (the point recomputed from it) or the
    /// multipliers are off by 1e-6.
    #[test]
    fn certificate_holds_on_an_optimal_basis_and_fails_on_a_perturbed_one() {
        let mut rng = SplitMix64::new(23);
        for trial in 0..20 {
            let (c, a, b) = random_box_lp(&mut rng, 2 + trial % 5, 12, 0);
            let mut ws = LpWorkspace::new();
            assert_eq!(ws.maximize(&c, &a, &b, 0).status, LpStatus::Optimal);
            let LpWorkspace {
                core,
                an,
                bn,
                eq,
                ftol,
                ..
            } = &mut ws;
            let p = Prob::phase2(an, bn, eq, ftol, &c);
            assert!(core.certified(&p), "trial {trial}");
            let mut perturbed = core.clone();
            perturbed.binv[0] += 1e-6;
            assert!(!perturbed.certified(&p), "trial {trial}: inverse");
            let mut perturbed = core.clone();
            perturbed.u[0] += 1e-6;
            assert!(!perturbed.certified(&p), "trial {trial}: multipliers");
        }
    }

    /// A feasible start skips phase 1 and gives the same optimum; an infeasible one is ignored.
    #[test]
    fn warm_start_skips_phase_one_and_agrees() {
        let mut rng = SplitMix64::new(11);
        let before = thread_fallback_count();
        let mut ws = LpWorkspace::new();
        for it in 0..300 {
            let n = 2 + rng.below(8);
            let meq = it % 3;
            let m = 5 + rng.below(60);
            let (c, a, b, xc) = random_box_lp_with_point(&mut rng, n, m, meq);
            let cold = maximize(&c, &a, &b, meq);
            let warm = ws.solve_reporting(&c, &a, &b, meq, Some(&xc)).0;
            assert_eq!(
                ws.last_iterations().0,
                0,
                "phase 1 ran from a feasible start"
            );
            assert_eq!(warm.status, LpStatus::Optimal);
            let scale = 1.0 + cold.objective.abs();
            assert!(
                (warm.objective - cold.objective).abs() <= 1e-8 * scale,
                "warm {} vs cold {}",
                warm.objective,
                cold.objective
            );
            // A start outside the box: ignored, same answer.
            let outside: Vec<f64> = xc.iter().map(|v| v + 100.0).collect();
            let ignored = ws.solve_reporting(&c, &a, &b, meq, Some(&outside)).0;
            assert!((ignored.objective - cold.objective).abs() <= 1e-8 * scale);
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    fn check_against_reference(c: &[f64], a: &[f64], b: &[f64], meq: usize, check_x: bool) {
        let sol = maximize(c, a, b, meq);
        let (rst, rx) = reference(c, a, b, meq);
        assert_eq!(rst, ClarabelOutcome::Solved, "reference failed");
        assert_eq!(sol.status, LpStatus::Optimal, "dense status");
        let robj = dot(c, &rx);
        let scale = 1.0 + robj.abs();
        assert!(
            (sol.objective - robj).abs() <= 1e-8 * scale,
            "objective {} vs {}",
            sol.objective,
            robj
        );
        assert!(
            max_violation(a, b, meq, &sol.x)
                <= 1e-8 * (1.0 + b.iter().fold(0.0f64, |s, v| s.max(v.abs())))
        );
        if check_x {
            let xs = 1.0 + rx.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            for (u, v) in sol.x.iter().zip(&rx) {
                assert!((u - v).abs() <= 1e-6 * xs, "x {:?} vs {:?}", sol.x, rx);
            }
        }
    }

    #[test]
    fn random_feasible_box_lps_match_clarabel() {
        let mut rng = SplitMix64::new(1);
        let before = thread_fallback_count();
        for _ in 0..300 {
            let n = 2 + rng.below(11);
            let m = 5 + rng.below(200);
            let (c, a, b) = random_box_lp(&mut rng, n, m, 0);
            check_against_reference(&c, &a, &b, 0, true);
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    #[test]
    fn equality_rows_match_clarabel() {
        let mut rng = SplitMix64::new(2);
        let before = thread_fallback_count();
        for it in 0..200 {
            let n = 3 + rng.below(10);
            let meq = 1 + it % 2;
            let m = 5 + rng.below(100);
            let (c, a, b) = random_box_lp(&mut rng, n, m, meq);
            check_against_reference(&c, &a, &b, meq, true);
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    /// Many rows through the optimal vertex, duplicates and scaled duplicates, a few parallel
    /// rows; c is a strictly positive combination of n independent tight rows so x* is unique.
    #[test]
    fn degenerate_vertices_and_duplicates() {
        let mut rng = SplitMix64::new(3);
        let before = thread_fallback_count();
        for it in 0..300 {
            let n = 2 + rng.below(12);
            let xs: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
            let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
            let ntight = n + rng.below(3 * n + 5);
            for _ in 0..ntight {
                let r = random_row(&mut rng, n);
                let bi = dot(&r, &xs);
                rows.push((r, bi));
            }
            let mut c = vec![0.0; n];
            for (r, _) in rows.iter().take(n) {
                let mu = rng.range(0.1, 1.0);
                for k in 0..n {
                    c[k] += mu * r[k];
                }
            }
            // Other tight rows must not cut off the optimum direction: they are tight at x*
            // anyway, so x* stays feasible; optimality holds since c is in the cone of the first n.
            let ndup = rng.below(ntight + 1);
            for _ in 0..ndup {
                let k = rng.below(rows.len());
                let s = if it % 3 == 0 {
                    1.0
                } else {
                    rng.range(0.01, 100.0)
                };
                let (r, bi) = rows[k].clone();
                rows.push((r.iter().map(|v| v * s).collect(), bi * s));
            }
            for _ in 0..rng.below(50) {
                let r = random_row(&mut rng, n);
                let bi = dot(&r, &xs) + rng.range(0.0, 2.0);
                rows.push((r, bi));
            }
            // Shuffle.
            for i in (1..rows.len()).rev() {
                let j = rng.below(i + 1);
                rows.swap(i, j);
            }
            let mut a = Vec::new();
            let mut b = Vec::new();
            for (r, bi) in rows {
                a.extend(r);
                b.push(bi);
            }
            let sol = maximize(&c, &a, &b, 0);
            assert_eq!(sol.status, LpStatus::Optimal, "it {it}");
            let obj = dot(&c, &xs);
            assert!(
                (sol.objective - obj).abs() <= 1e-9 * (1.0 + obj.abs()),
                "it {it}: {} vs {obj}",
                sol.objective
            );
            for k in 0..n {
                assert!(
                    (sol.x[k] - xs[k]).abs() <= 1e-7 * (1.0 + xs[k].abs()),
                    "it {it}: x {:?} vs {:?}",
                    sol.x,
                    xs
                );
            }
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    /// Degenerate LPs from the box generator with duplicated rows and rows through the
    /// reference optimum; compared by objective only (x may be non-unique).
    #[test]
    fn degenerate_random_against_clarabel() {
        let mut rng = SplitMix64::new(4);
        let before = thread_fallback_count();
        for _ in 0..200 {
            let n = 2 + rng.below(8);
            let m = 5 + rng.below(60);
            let (c, mut a, mut b) = random_box_lp(&mut rng, n, m, 0);
            let (_, rx) = reference(&c, &a, &b, 0);
            // Rows through the optimum and duplicates.
            let extra = rng.below(3 * n);
            for _ in 0..extra {
                let r = random_row(&mut rng, n);
                // Keep the optimum optimal: row must not exclude it; it passes through it.
                let bi = dot(&r, &rx);
                // Only add if it does not cut the box centre off (keeps problem nondegenerate in size).
                a.extend(&r);
                b.push(bi);
            }
            let mm = b.len();
            for _ in 0..rng.below(mm) {
                let k = rng.below(mm);
                let row: Vec<f64> = a[k * n..k * n + n].to_vec();
                a.extend(row);
                b.push(b[k]);
            }
            check_against_reference(&c, &a, &b, 0, false);
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
    }

    #[test]
    fn infeasible_lps() {
        let mut rng = SplitMix64::new(5);
        let before = thread_fallback_count();
        for it in 0..200 {
            let n = 2 + rng.below(10);
            let m = 5 + rng.below(80);
            let (c, mut a, mut b) = random_box_lp(&mut rng, n, m, 0);
            // A contradicting pair: r·x ≤ β and −r·x ≤ −β − gap.
            let r = random_row(&mut rng, n);
            let beta = rng.range(-5.0, 5.0);
            let gap = if it % 2 == 0 {
                rng.range(1e-4, 1.0)
            } else {
                rng.range(1.0, 50.0)
            };
            a.extend(&r);
            b.push(beta);
            a.extend(r.iter().map(|v| -v * 3.0));
            b.push(-(beta + gap) * 3.0);
            let sol = maximize(&c, &a, &b, 0);
            assert_eq!(sol.status, LpStatus::Infeasible, "it {it}");
            let (rst, _) = reference(&c, &a, &b, 0);
            assert_eq!(rst, ClarabelOutcome::PrimalInfeasible);
        }
        // Infeasible through an equality row outside the box.
        for _ in 0..50 {
            let n = 2 + rng.below(6);
            let (c, a0, b0) = random_box_lp(&mut rng, n, 10, 0);
            let mut a = vec![1.0; n];
            a.extend(a0);
            let mut b = vec![11.0 * n as f64];
            b.extend(b0);
            assert_eq!(maximize(&c, &a, &b, 1).status, LpStatus::Infeasible);
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
        // Zero rows.
        assert_eq!(
            maximize(&[1.0, 0.0], &[0.0, 0.0, 1.0, 0.0], &[-1.0, 1.0], 0).status,
            LpStatus::Infeasible
        );
        let s = maximize(&[1.0, 0.0], &[0.0, 0.0, 1.0, 0.0], &[0.0, 1.0], 0);
        assert_eq!(s.status, LpStatus::Optimal);
        assert!((s.objective - 1.0).abs() < 1e-12);
    }

    #[test]
    fn unbounded_lps() {
        let mut rng = SplitMix64::new(6);
        let before = thread_fallback_count();
        for it in 0..200 {
            let n = 2 + rng.below(10);
            let m = 3 + rng.below(100);
            let ray = random_row(&mut rng, n);
            let rr = dot(&ray, &ray);
            let x0: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
            let mut a = Vec::new();
            let mut b = Vec::new();
            for _ in 0..m {
                let mut r = random_row(&mut rng, n);
                let p = dot(&r, &ray);
                if p > 0.0 {
                    // reflect so r·ray ≤ 0
                    for k in 0..n {
                        r[k] -= 2.0 * p / rr * ray[k];
                    }
                }
                b.push(dot(&r, &x0) + rng.range(0.0, 1.0));
                a.extend(r);
            }
            let c: Vec<f64> = ray.iter().map(|v| v + 0.1 * rng.normal()).collect();
            if dot(&c, &ray) <= 0.1 {
                continue;
            }
            let sol = maximize(&c, &a, &b, 0);
            assert_eq!(sol.status, LpStatus::Unbounded, "it {it}");
            assert!(max_violation(&a, &b, 0, &sol.x) < 1e-8);
        }
        assert_eq!(thread_fallback_count() - before, 0, "fallbacks");
        // No rows at all.
        assert_eq!(
            maximize(&[1.0, 2.0], &[], &[], 0).status,
            LpStatus::Unbounded
        );
        assert_eq!(maximize(&[0.0, 0.0], &[], &[], 0).status, LpStatus::Optimal);
    }

    /// Lineality: c orthogonal to a direction no row constrains → finite optimum without a vertex.
    #[test]
    fn free_directions_and_chebyshev() {
        // max x0 s.t. x0 ≤ 1, x1 free.
        let s = maximize(&[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0], &[1.0], 0);
        assert_eq!(s.status, LpStatus::Optimal);
        assert!((s.objective - 1.0).abs() < 1e-12);
        // Chebyshev ball of random polytopes vs clarabel.
        let mut rng = SplitMix64::new(7);
        for _ in 0..200 {
            let n = 2 + rng.below(10);
            let m = 5 + rng.below(100);
            let (_, a0, b0) = random_box_lp(&mut rng, n, m, 0);
            let mm = b0.len();
            let mut a = Vec::new();
            for i in 0..mm {
                let row = &a0[i * n..i * n + n];
                a.extend_from_slice(row);
                a.push(dot(row, row).sqrt());
            }
            let mut c = vec![0.0; n + 1];
            c[n] = 1.0;
            check_against_reference(&c, &a, &b0, 0, false);
        }
    }

    #[test]
    fn bad_input_is_a_status() {
        assert_eq!(
            maximize(&[1.0], &[f64::NAN], &[1.0], 0).status,
            LpStatus::NumericalFailure
        );
        assert_eq!(
            maximize(&[1.0], &[1.0, 2.0], &[1.0], 0).status,
            LpStatus::NumericalFailure
        );
        let s = maximize(&[1.0], &[1.0, 1.0], &[f64::INFINITY, 2.0], 0);
        assert_eq!(s.status, LpStatus::Optimal);
        assert!((s.x[0] - 2.0).abs() < 1e-12);
    }

    /// The bounding-box sequence gives each LP's own answer: on random bounded polytopes the
    /// 2n supports agree with independent solves, a direction in which the set is unbounded
    /// says so (and the next LP still starts well), and an empty set is infeasible throughout.
    #[test]
    fn each_objective_in_sequence_matches_an_independent_solve() {
        let mut rng = SplitMix64::new(17);
        for trial in 0..40 {
            let n = 2 + trial % 5;
            let m = 3 * n + trial % 7;
            let mut a = Vec::new();
            let mut b = Vec::new();
            for _ in 0..m {
                a.extend(random_row(&mut rng, n));
                b.push(0.5 + rng.uniform());
            }
            // The box |x_k| <= 3 keeps it bounded; x = 0 is strictly inside.
            for k in 0..n {
                for sign in [1.0, -1.0] {
                    let mut row = vec![0.0; n];
                    row[k] = sign;
                    a.extend(row);
                    b.push(3.0);
                }
            }
            let dirs: Vec<Vec<f64>> = [1.0, -1.0]
                .iter()
                .flat_map(|&s| {
                    (0..n).map(move |k| {
                        let mut e = vec![0.0; n];
                        e[k] = s;
                        e
                    })
                })
                .chain((0..3).map(|_| random_row(&mut rng, n)))
                .collect();
            let objectives: Vec<&[f64]> = dirs.iter().map(|d| d.as_slice()).collect();
            let start = vec![0.0; n];
            let each = maximize_each(&objectives, &a, &b, Some(&start));
            assert_eq!(each.len(), objectives.len());
            for (c, sol) in objectives.iter().zip(&each) {
                let alone = maximize_from(c, &a, &b, 0, Some(&start));
                assert_eq!(sol.status, LpStatus::Optimal, "trial {trial}");
                assert!(
                    (sol.objective - alone.objective).abs() <= 1e-9 * (1.0 + alone.objective.abs()),
                    "trial {trial}: {} in sequence, {} alone",
                    sol.objective,
                    alone.objective
                );
                assert!(max_violation(&a, &b, 0, &sol.x) <= 1e-8, "trial {trial}");
            }
        }
        // x ≥ 0, x₁ ≤ 1, unbounded in x₂: +e₁ optimal, +e₂ a ray, then −e₁, −e₂ optimal again.
        let a = [-1.0, 0.0, 0.0, -1.0, 1.0, 0.0];
        let b = [0.0, 0.0, 1.0];
        let dirs: [&[f64]; 4] = [&[1.0, 0.0], &[0.0, 1.0], &[-1.0, 0.0], &[0.0, -1.0]];
        let each = maximize_each(&dirs, &a, &b, None);
        let status: Vec<LpStatus> = each.iter().map(|s| s.status).collect();
        use LpStatus::*;
        assert_eq!(status, [Optimal, Unbounded, Optimal, Optimal]);
        assert!((each[0].objective - 1.0).abs() < 1e-12);
        assert!(each[2].objective.abs() < 1e-12 && each[3].objective.abs() < 1e-12);
        // x ≤ −1 and x ≥ 1: empty.
        let each = maximize_each(&[&[1.0], &[-1.0]], &[1.0, -1.0], &[-1.0, -1.0], None);
        assert!(each.iter().all(|s| s.status == Infeasible));
    }
}
