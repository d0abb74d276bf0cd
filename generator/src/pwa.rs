//! Exact explicit synthesis for piecewise-affine CFTOC with quadratic cost (`docs/pwa.md`).
//!
//! 1. **Enumeration with prefix pruning.** Mode sequences σ = (σ_0, …, σ_{N−1}) are enumerated
//!    level by level (breadth-first, lexicographic order within a level). A prefix σ_0..σ_k is
//!    kept iff one LP over (u(0..k), θ) finds a point satisfying the rows of steps 0..k: the
//!    condensed mpQP of the *truncated* horizon k+1 along the prefix (`condense::condense` on a
//!    copy of the problem with horizon k+1; input bounds, general rows, the guard rows of σ_j and
//!    the state bounds on x(j+1), j ≤ k; the terminal equality only at k+1 = N), plus the domain
//!    box. An infeasible proper prefix removes its whole subtree (M^(N−k−1) complete sequences).
//! 2. **One mpQP per complete feasible sequence**, condensed along σ (guards included) and solved
//!    by [`solver::solve`], in parallel over sequences (rayon), results collected in sequence
//!    order, so the output does not depend on the number of threads.
//! 3. **Dominance pruning.** All regions of all sequences, in canonical order (sequence, then the
//!    solver's order). Region R is removed when a region R′ of another sequence that is still
//!    kept is proven to contain R and to have J_R′ ≤ J_R on all of R (see [`dominates`]). The
//!    greedy pass in canonical order keeps the invariant "the union of the kept regions and the
//!    pointwise minimum of their values are those of all regions", so nothing optimal is lost.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::artifact::{Conditioning, PwaReport};
use crate::condense::condense;
use crate::lp::{self, LpStatus};
use crate::mpqp::MpQp;
use crate::problem::{Cftoc, TerminalConstraint};
use crate::solver::{self, Counters, SolvedRegion, SolverError, SolverOptions};

/// R ⊆ R′ is accepted when every row of R′ holds on R to within this times the domain scale
/// max(1, largest |domain bound|) (a tenth of the evaluator's containment tolerance).
pub const CONTAIN_TOLERANCE: f64 = 1e-10;
/// J_R′ ≤ J_R on R is accepted to within this times max(1, |J_R(centre of R)|).
pub const VALUE_TOLERANCE: f64 = 1e-9;
/// Cutting-plane (Kelley) iterations of the value test before giving up (= not removed).
pub const KELLEY_ITERATIONS: usize = 8;

/// The dominance test, as recorded in the artifact.
pub const DOMINANCE_TEST: &str = "R (sequence s) removed if a kept region R' of another sequence contains it (one LP per row of R' not implied by R's bounding box) and d = J_R - J_R' >= -tol on R, proven by an LP lower bound: with mu = min(0, lambda_min(D)) (D the Hessian of d), d - mu*|theta - c|^2 is convex, its tangent planes (Kelley cutting planes, <= 8 LPs) bound it from below, and mu*|theta - c|^2 >= mu*rho^2 (rho: radius of R's bounding box about its centre c); cheap filter first: bounding boxes, R' contains c, J_R'(c) <= J_R(c)";

/// One region of one mode sequence.
#[derive(Clone, Debug)]
pub struct PwaRegion {
    pub sequence: Vec<usize>,
    pub region: SolvedRegion,
}

/// Everything the PWA synthesis found.
#[derive(Clone, Debug)]
pub struct PwaSolution {
    /// Kept regions, canonical order (sequence, then the solver's order).
    pub regions: Vec<PwaRegion>,
    pub report: PwaReport,
    /// Solver counters summed over the sequences.
    pub counters: Counters,
    /// Conditioning of the worst-conditioned sequence.
    pub conditioning: Conditioning,
}

/// Result of the enumeration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Enumeration {
    /// Complete sequences whose N-step LP is feasible, lexicographic order.
    pub complete: Vec<Vec<usize>>,
    /// Complete sequences removed with an infeasible proper prefix.
    pub pruned: usize,
    /// Complete sequences whose own LP is infeasible.
    pub infeasible: usize,
    /// LPs solved.
    pub lps: usize,
}

/// The problem cut to the first `len` steps (no terminal constraint unless `len` is the horizon).
pub fn truncated(c: &Cftoc, len: usize) -> Cftoc {
    let mut t = c.clone();
    if len < c.horizon {
        t.horizon = len;
        t.constraints.terminal = TerminalConstraint::None;
    }
    t
}

/// True unless the rows of steps 0..prefix.len()−1 along `prefix` are infeasible for every θ in
/// the domain (decided by one LP; an LP that cannot decide keeps the prefix).
pub fn prefix_feasible(c: &Cftoc, prefix: &[usize]) -> bool {
    if prefix.is_empty() || prefix.len() > c.horizon || prefix.iter().any(|&m| m >= c.modes.len()) {
        return prefix.is_empty();
    }
    mpqp_feasible(&condense(&truncated(c, prefix.len()), prefix))
}

/// One LP over (z, θ): A z − Bθ θ ≤ b (equalities first), θ in the box.
fn mpqp_feasible(qp: &MpQp) -> bool {
    let (n, p) = (qp.n(), qp.p());
    let nv = n + p;
    let mut a = Vec::with_capacity((qp.m() + 2 * p) * nv);
    let mut b = Vec::with_capacity(qp.m() + 2 * p);
    let order = qp
        .equalities
        .iter()
        .copied()
        .chain((0..qp.m()).filter(|&i| !qp.is_equality(i)));
    for i in order {
        a.extend((0..n).map(|j| qp.a[(i, j)]));
        a.extend((0..p).map(|j| -qp.b_theta[(i, j)]));
        b.push(qp.b[i]);
    }
    push_box(&mut a, &mut b, n, &qp.theta_min, &qp.theta_max);
    let mut c = vec![0.0; nv];
    if p > 0 {
        c[n] = 1.0;
    }
    lp::maximize(&c, &a, &b, qp.equalities.len()).status != LpStatus::Infeasible
}

/// Box rows on the variables at columns offset.. (row-major, total width offset + lo.len()).
fn push_box(
    a: &mut Vec<f64>,
    b: &mut Vec<f64>,
    offset: usize,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
) {
    let p = lo.len();
    for i in 0..p {
        for (sign, rhs) in [(1.0, hi[i]), (-1.0, -lo[i])] {
            let mut row = vec![0.0; offset + p];
            row[offset + i] = sign;
            a.extend(row);
            b.push(rhs);
        }
    }
}

/// Enumerates mode sequences with prefix pruning (level by level, each level's LPs in parallel).
pub fn enumerate_sequences(c: &Cftoc) -> Enumeration {
    let (m, n) = (c.modes.len(), c.horizon);
    let mut out = Enumeration::default();
    let mut level: Vec<Vec<usize>> = vec![Vec::new()];
    for len in 1..=n {
        let children: Vec<Vec<usize>> = level
            .iter()
            .flat_map(|p| {
                (0..m).map(move |mode| {
                    let mut s = p.clone();
                    s.push(mode);
                    s
                })
            })
            .collect();
        let ok: Vec<bool> = children.par_iter().map(|s| prefix_feasible(c, s)).collect();
        out.lps += children.len();
        let below = m.saturating_pow(u32::try_from(n - len).unwrap_or(u32::MAX));
        level = Vec::with_capacity(children.len());
        for (s, ok) in children.into_iter().zip(ok) {
            if ok {
                level.push(s);
            } else if len < n {
                out.pruned = out.pruned.saturating_add(below);
            } else {
                out.infeasible += 1;
            }
        }
    }
    out.complete = level;
    out
}

pub(crate) fn with_sequence(e: SolverError, s: &[usize]) -> SolverError {
    let tag = |m: String| format!("mode sequence {s:?}: {m}");
    match e {
        SolverError::Input(m) => SolverError::Input(tag(m)),
        SolverError::Infeasible(m) => SolverError::Infeasible(tag(m)),
        SolverError::Limit(m) => SolverError::Limit(tag(m)),
        SolverError::Numerical(m) => SolverError::Numerical(tag(m)),
    }
}

/// The explicit solution of a PWA CFTOC: every region of every feasible mode sequence, minus
/// the regions proven never optimal. `options.region_limit` bounds the total before pruning;
/// `options.time_limit_seconds` applies to each sequence's mpQP.
pub fn solve_pwa(c: &Cftoc, options: &SolverOptions) -> Result<PwaSolution, SolverError> {
    check_pwa(c)?;
    let en = enumerate_sequences(c);
    let results = solve_sequences(c, options, &en.complete);
    assemble(c, options, &en, results)
}

/// A PWA problem needs modes and a horizon.
pub fn check_pwa(c: &Cftoc) -> Result<(), SolverError> {
    if c.modes.is_empty() || c.horizon == 0 {
        return Err(SolverError::Input(
            "a PWA problem needs at least one mode and a horizon ≥ 1".into(),
        ));
    }
    Ok(())
}

/// Each sequence's mpQP, solved independently (in parallel): the part of the synthesis that
/// shards split ([`crate::shard`]).
pub fn solve_sequences(
    c: &Cftoc,
    options: &SolverOptions,
    sequences: &[Vec<usize>],
) -> Vec<Result<solver::Solution, SolverError>> {
    let opts = SolverOptions {
        progress: false,
        ..options.clone()
    };
    sequences
        .par_iter()
        .map(|s| solver::solve(&condense(c, s), &opts))
        .collect()
}

/// The solution from every enumerated sequence's result, in `en.complete`'s order: the
/// counts, the region limit, and the cross-sequence dominance pruning. A result other than
/// infeasible that failed stops it with that sequence named.
pub fn assemble(
    c: &Cftoc,
    options: &SolverOptions,
    en: &Enumeration,
    results: impl IntoIterator<Item = Result<solver::Solution, SolverError>>,
) -> Result<PwaSolution, SolverError> {
    let mut report = PwaReport {
        modes: c.modes.len(),
        horizon: c.horizon,
        sequences_total: c
            .modes
            .len()
            .saturating_pow(u32::try_from(c.horizon).unwrap_or(u32::MAX)),
        sequences_pruned: en.pruned,
        sequences_infeasible: en.infeasible,
        prefix_lps: en.lps,
        dominance_test: DOMINANCE_TEST.to_string(),
        ..PwaReport::default()
    };
    let mut counters = Counters::default();
    let mut conditioning: Option<(Conditioning, Vec<usize>)> = None;
    let mut all = Vec::new();
    for (s, r) in en.complete.iter().zip(results) {
        let sol = match r {
            Ok(sol) => sol,
            Err(SolverError::Infeasible(_)) => {
                report.sequences_infeasible += 1;
                continue;
            }
            Err(e) => return Err(with_sequence(e, s)),
        };
        if sol.regions.is_empty() {
            report.sequences_infeasible += 1;
            continue;
        }
        report.sequences_feasible += 1;
        counters.add(&sol.counters);
        let worse = conditioning.as_ref().is_none_or(|(w, _)| {
            sol.conditioning.hessian_condition_before > w.hessian_condition_before
        });
        if worse {
            conditioning = Some((sol.conditioning.clone(), s.clone()));
        }
        all.extend(sol.regions.into_iter().map(|region| PwaRegion {
            sequence: s.clone(),
            region,
        }));
        if let Some(limit) = options.region_limit {
            if all.len() > limit {
                return Err(SolverError::Limit(format!(
                    "more than {limit} regions over the mode sequences up to {s:?}"
                )));
            }
        }
    }
    if all.is_empty() {
        return Err(SolverError::Infeasible(format!(
            "no mode sequence is feasible for any state of the domain ({} of {} sequences pruned by prefix, {} infeasible): check the guards (a state with no mode is infeasible), the bounds and the domain",
            report.sequences_pruned, report.sequences_total, report.sequences_infeasible
        )));
    }
    report.regions_before_pruning = all.len();
    // The parameter box is θ = [x(0); w]: the domain and the measured parameters' ranges.
    let (tmin, tmax) = (c.theta_min(), c.theta_max());
    let scale = tmin
        .iter()
        .chain(tmax.iter())
        .fold(1.0_f64, |m, v| m.max(v.abs()));
    let (keep, stats) = prune_dominated(&all, &tmin, &tmax, scale);
    report.dominance_candidates = stats.candidates;
    report.dominance_lps = stats.lps;
    let regions: Vec<PwaRegion> = all
        .into_iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(r, _)| r)
        .collect();
    report.regions_after_pruning = regions.len();
    report.regions_dominated = report.regions_before_pruning - regions.len();
    let conditioning = match conditioning {
        Some((mut cond, s)) => {
            cond.actions.insert(
                0,
                format!(
                    "PWA: worst-conditioned of {} sequences is {s:?}; its report follows",
                    report.sequences_feasible
                ),
            );
            cond
        }
        None => Conditioning::default(),
    };
    Ok(PwaSolution {
        regions,
        report,
        counters,
        conditioning,
    })
}

/// Counters of the dominance pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DominanceStats {
    pub candidates: usize,
    pub lps: usize,
}

/// A region prepared for the dominance tests.
struct Prepared {
    /// Row-major rows of the region followed by the domain box (p columns).
    rows: Vec<f64>,
    rhs: Vec<f64>,
    nrows: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    center: Vec<f64>,
    q: DMatrix<f64>,
    l: DVector<f64>,
    c0: f64,
}

impl Prepared {
    fn new(r: &SolvedRegion, dmin: &DVector<f64>, dmax: &DVector<f64>) -> (Self, usize) {
        let p = dmin.len();
        let mut rows = Vec::new();
        let mut rhs = Vec::new();
        for i in 0..r.a.nrows() {
            rows.extend((0..p).map(|j| r.a[(i, j)]));
            rhs.push(r.b[i]);
        }
        let nrows = rhs.len();
        push_box(&mut rows, &mut rhs, 0, dmin, dmax);
        let mut lo: Vec<f64> = dmin.iter().copied().collect();
        let mut hi: Vec<f64> = dmax.iter().copied().collect();
        let mut lps = 0;
        for i in 0..p {
            for sign in [1.0, -1.0] {
                let mut c = vec![0.0; p];
                c[i] = sign;
                lps += 1;
                let sol = lp::maximize(&c, &rows, &rhs, 0);
                if sol.status == LpStatus::Optimal {
                    // Widen by a hair so the box is a safe outer bound.
                    let v = sol.x[i] + sign * 1e-12 * (1.0 + sol.x[i].abs());
                    if sign > 0.0 {
                        hi[i] = hi[i].min(v);
                    } else {
                        lo[i] = lo[i].max(v);
                    }
                }
            }
        }
        let q = (&r.value_quadratic + r.value_quadratic.transpose()) * 0.5;
        (
            Self {
                rows,
                rhs,
                nrows,
                lo,
                hi,
                center: r.center.iter().copied().collect(),
                q,
                l: r.value_linear.clone(),
                c0: r.value_constant,
            },
            lps,
        )
    }

    fn value(&self, t: &[f64]) -> f64 {
        let tv = DVector::from_column_slice(t);
        tv.dot(&(&self.q * &tv)) + self.l.dot(&tv) + self.c0
    }

    fn violation(&self, t: &[f64]) -> f64 {
        let p = t.len();
        (0..self.nrows)
            .map(|i| dot(&self.rows[i * p..(i + 1) * p], t) - self.rhs[i])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Marks the regions to keep (see the module docs). Cheap filter on all pairs of regions of
/// different sequences (bounding boxes, then containment of R's centre and the values there), so
/// LPs are spent only on plausible pairs; the first proven dominator of each region is found in
/// parallel, the greedy removal pass is sequential in canonical order.
pub fn prune_dominated(
    regions: &[PwaRegion],
    dmin: &DVector<f64>,
    dmax: &DVector<f64>,
    scale: f64,
) -> (Vec<bool>, DominanceStats) {
    let n = regions.len();
    let tol_c = CONTAIN_TOLERANCE * scale;
    let prepared: Vec<(Prepared, usize)> = regions
        .par_iter()
        .map(|r| Prepared::new(&r.region, dmin, dmax))
        .collect();
    let mut stats = DominanceStats {
        lps: prepared.iter().map(|(_, l)| l).sum(),
        ..DominanceStats::default()
    };
    let prep: Vec<&Prepared> = prepared.iter().map(|(p, _)| p).collect();
    // Candidates R' for each R, most promising (lowest value at R's centre) first.
    //
    // R' can contain R only if its bounding box contains R's in every dimension. The boxes are
    // kept flat, and per dimension the regions are sorted by their lower and by their upper
    // bound, so each R scans only the regions that pass its most selective single bound (a
    // prefix or a suffix found by binary search) instead of all n: the same candidate set as
    // the plain all-pairs filter, found in far fewer than n² box tests when n is large.
    let p = dmin.len();
    let lo: Vec<f64> = prep.iter().flat_map(|q| q.lo.iter().copied()).collect();
    let hi: Vec<f64> = prep.iter().flat_map(|q| q.hi.iter().copied()).collect();
    let mut ids = std::collections::BTreeMap::new();
    let seq_id: Vec<usize> = regions
        .iter()
        .map(|r| {
            let next = ids.len();
            *ids.entry(r.sequence.as_slice()).or_insert(next)
        })
        .collect();
    let sorted_by = |bound: &[f64], d: usize| -> (Vec<usize>, Vec<f64>) {
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| {
            bound[a * p + d]
                .total_cmp(&bound[b * p + d])
                .then(a.cmp(&b))
        });
        let vals = idx.iter().map(|&o| bound[o * p + d]).collect();
        (idx, vals)
    };
    let by_lo: Vec<(Vec<usize>, Vec<f64>)> = (0..p).map(|d| sorted_by(&lo, d)).collect();
    let by_hi: Vec<(Vec<usize>, Vec<f64>)> = (0..p).map(|d| sorted_by(&hi, d)).collect();
    let candidates: Vec<Vec<usize>> = (0..n)
        .into_par_iter()
        .map(|r| {
            let pr = prep[r];
            let jr = pr.value(&pr.center);
            let tol_v = VALUE_TOLERANCE * jr.abs().max(1.0);
            let (rlo, rhi) = (&lo[r * p..(r + 1) * p], &hi[r * p..(r + 1) * p]);
            // The most selective bound: R' needs lo'[d] ≤ lo[d] + tol (a prefix of by_lo[d])
            // and hi'[d] ≥ hi[d] − tol (a suffix of by_hi[d]).
            let mut scan: &[usize] = &[];
            let mut best = usize::MAX;
            for d in 0..p {
                let k = by_lo[d].1.partition_point(|&v| v <= rlo[d] + tol_c);
                if k < best {
                    best = k;
                    scan = &by_lo[d].0[..k];
                }
                let s = by_hi[d].1.partition_point(|&v| v < rhi[d] - tol_c);
                if n - s < best {
                    best = n - s;
                    scan = &by_hi[d].0[s..];
                }
            }
            let mut list: Vec<(f64, usize)> = scan
                .iter()
                .copied()
                .filter(|&o| o != r && seq_id[o] != seq_id[r])
                .filter(|&o| {
                    let (olo, ohi) = (&lo[o * p..(o + 1) * p], &hi[o * p..(o + 1) * p]);
                    (0..p).all(|i| olo[i] <= rlo[i] + tol_c && ohi[i] >= rhi[i] - tol_c)
                })
                .filter(|&o| prep[o].violation(&pr.center) <= tol_c)
                .filter_map(|o| {
                    let v = prep[o].value(&pr.center);
                    (v <= jr + tol_v).then_some((v, o))
                })
                .collect();
            list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            list.into_iter().map(|(_, o)| o).collect()
        })
        .collect();
    stats.candidates = candidates.iter().map(Vec::len).sum();
    // First proven dominator of each region (and how far down its list that was).
    let first: Vec<(Option<usize>, usize, usize)> = (0..n)
        .into_par_iter()
        .map(|r| {
            let mut lps = 0;
            for (k, &o) in candidates[r].iter().enumerate() {
                let (ok, l) = dominates(prep[o], prep[r], tol_c);
                lps += l;
                if ok {
                    return (Some(o), k, lps);
                }
            }
            (None, candidates[r].len(), lps)
        })
        .collect();
    stats.lps += first.iter().map(|f| f.2).sum::<usize>();
    let mut keep = vec![true; n];
    for r in 0..n {
        let Some(o) = first[r].0 else { continue };
        if keep[o] {
            keep[r] = false;
            continue;
        }
        // The first dominator was removed meanwhile: try the later candidates that are kept.
        for &o2 in &candidates[r][first[r].1 + 1..] {
            if !keep[o2] {
                continue;
            }
            let (ok, l) = dominates(prep[o2], prep[r], tol_c);
            stats.lps += l;
            if ok {
                keep[r] = false;
                break;
            }
        }
    }
    (keep, stats)
}

/// Exact sufficient test that `big` (R′) dominates `small` (R): R ⊆ R′ and J_R′ ≤ J_R on R.
/// Returns (proven, LPs used). Never claims dominance it has not proven (to the tolerances).
fn dominates(big: &Prepared, small: &Prepared, tol_c: f64) -> (bool, usize) {
    let p = small.lo.len();
    let mut lps = 0;
    // Containment: every row of R′ holds on R.
    for i in 0..big.nrows {
        let a = &big.rows[i * p..(i + 1) * p];
        let box_max: f64 = (0..p)
            .map(|j| (a[j] * small.lo[j]).max(a[j] * small.hi[j]))
            .sum();
        if box_max <= big.rhs[i] + tol_c {
            continue;
        }
        lps += 1;
        let sol = lp::maximize(a, &small.rows, &small.rhs, 0);
        if sol.status != LpStatus::Optimal || sol.objective > big.rhs[i] + tol_c {
            return (false, lps);
        }
    }
    // Value: d = J_R − J_R′ ≥ −tol on R.
    let d = &small.q - &big.q;
    let e = &small.l - &big.l;
    let f = small.c0 - big.c0;
    let tol_v = VALUE_TOLERANCE * small.value(&small.center).abs().max(1.0);
    let dmax = d.amax();
    let lambda = crate::linalg::symmetric_eigen_min(&d);
    if !lambda.is_finite() {
        return (false, lps);
    }
    let mu = lambda.min(0.0) - 1e-12 * dmax;
    let c = DVector::from_column_slice(&small.center);
    let g = &d - DMatrix::<f64>::identity(p, p) * mu;
    let h = &e + &c * (2.0 * mu);
    let k0 = f - mu * c.dot(&c);
    let rho2: f64 = (0..p)
        .map(|i| {
            (small.lo[i] - c[i])
                .powi(2)
                .max((small.hi[i] - c[i]).powi(2))
        })
        .sum();
    let gval = |t: &DVector<f64>| t.dot(&(&g * t)) + h.dot(t) + k0;
    let dval = |t: &DVector<f64>| t.dot(&(&d * t)) + e.dot(t) + f;
    if dval(&c) < -tol_v {
        return (false, lps);
    }
    // Kelley: min t s.t. t ≥ g(θi) + ∇g(θi)ᵀ(θ − θi), θ ∈ R. Variables (θ, t); maximise −t.
    let nv = p + 1;
    let mut rows = Vec::with_capacity((small.rhs.len() + KELLEY_ITERATIONS) * nv);
    for i in 0..small.rhs.len() {
        rows.extend_from_slice(&small.rows[i * p..(i + 1) * p]);
        rows.push(0.0);
    }
    let mut rhs = small.rhs.clone();
    let mut cuts: Vec<DVector<f64>> = Vec::new();
    let mut point = c.clone();
    let mut objective = vec![0.0; nv];
    objective[p] = -1.0;
    for _ in 0..KELLEY_ITERATIONS {
        if cuts
            .iter()
            .any(|q| (q - &point).amax() <= 1e-12 * scale_of(&point))
        {
            return (false, lps);
        }
        // ∇gᵀθ − t ≤ ∇gᵀθi − g(θi)
        let grad = &g * &point * 2.0 + &h;
        rows.extend(grad.iter().copied());
        rows.push(-1.0);
        rhs.push(grad.dot(&point) - gval(&point));
        cuts.push(point.clone());
        lps += 1;
        let sol = lp::maximize(&objective, &rows, &rhs, 0);
        if sol.status != LpStatus::Optimal {
            return (false, lps);
        }
        let lower = sol.x[p] + mu * rho2;
        if lower >= -tol_v {
            return (true, lps);
        }
        point = DVector::from_column_slice(&sol.x[..p]);
        if dval(&point) < -tol_v {
            return (false, lps);
        }
    }
    (false, lps)
}

fn scale_of(v: &DVector<f64>) -> f64 {
    v.amax().max(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{parse_toml, ProblemKind};

    fn two_mode(n: usize) -> Cftoc {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../problems/pwa_two_mode_n3.toml"
        ))
        .unwrap()
        .replace("horizon = 3", &format!("horizon = {n}"));
        match parse_toml(&text).unwrap().kind {
            ProblemKind::Cftoc(c) => c,
            ProblemKind::MpQp(_) => panic!("not a CFTOC"),
        }
    }

    #[test]
    fn enumeration_counts_add_up() {
        let c = two_mode(3);
        let en = enumerate_sequences(&c);
        assert_eq!(en.pruned + en.infeasible + en.complete.len(), 8);
        // Every sequence is feasible somewhere (x1 can have either sign at every step).
        assert_eq!(en.complete.len(), 8);
        assert!(en.complete.windows(2).all(|w| w[0] < w[1]));
    }

    #[test]
    fn gap_between_guards_prunes_subtrees() {
        // Mode 1 only where x1 ≥ 20: outside |x| ≤ 10 (state bounds and domain), so a prefix
        // through mode 1 is infeasible: [1] prunes 4, [0, 1] prunes 2, [0, 0, 1] is infeasible.
        let mut c = two_mode(3);
        if let Some(g) = c.modes[1].guard.as_mut() {
            g.hx[(0, 0)] = -1.0;
            g.k[0] = -20.0;
        }
        let en = enumerate_sequences(&c);
        assert_eq!(en.complete, vec![vec![0, 0, 0]]);
        assert_eq!(en.pruned, 6);
        assert_eq!(en.infeasible, 1);
        assert_eq!(en.lps, 2 + 2 + 2);
    }

    #[test]
    fn bad_prefixes_do_not_panic() {
        let c = two_mode(2);
        assert!(!prefix_feasible(&c, &[5]));
        assert!(!prefix_feasible(&c, &[0, 0, 0]));
        assert!(prefix_feasible(&c, &[]));
    }

    #[test]
    fn solve_two_mode_n2_is_deterministic_and_prunes_soundly() {
        let c = two_mode(2);
        let opts = SolverOptions::default();
        let a = solve_pwa(&c, &opts).unwrap();
        let b = solve_pwa(&c, &opts).unwrap();
        assert_eq!(a.report, b.report);
        assert_eq!(a.regions.len(), b.regions.len());
        let r = &a.report;
        assert_eq!(r.sequences_total, 4);
        assert_eq!(
            r.sequences_pruned + r.sequences_infeasible + r.sequences_feasible,
            4
        );
        assert_eq!(
            r.regions_after_pruning + r.regions_dominated,
            r.regions_before_pruning
        );
        // Canonical order: by sequence.
        assert!(a.regions.windows(2).all(|w| w[0].sequence <= w[1].sequence));
    }

    fn prepared_box(lo: f64, hi: f64, q: f64, l: f64, c0: f64) -> Prepared {
        let r = SolvedRegion {
            a: DMatrix::from_row_slice(2, 1, &[1.0, -1.0]),
            b: DVector::from_vec(vec![hi, -lo]),
            center: DVector::from_vec(vec![0.5 * (lo + hi)]),
            radius: 0.5 * (hi - lo),
            z_gain: DMatrix::zeros(1, 1),
            z_offset: DVector::zeros(1),
            value_quadratic: DMatrix::from_element(1, 1, q),
            value_linear: DVector::from_element(1, l),
            value_constant: c0,
            active_set: vec![],
        };
        Prepared::new(
            &r,
            &DVector::from_element(1, -10.0),
            &DVector::from_element(1, 10.0),
        )
        .0
    }

    #[test]
    fn dominance_test_is_exact_on_simple_cases() {
        let small = prepared_box(0.0, 1.0, 1.0, 0.0, 1.0); // θ² + 1 on [0, 1]
        let big_affine = prepared_box(-1.0, 2.0, 1.0, 0.0, 0.5); // θ² + 0.5 on [−1, 2]
        assert!(dominates(&big_affine, &small, 1e-9).0);
        let big_worse = prepared_box(-1.0, 2.0, 1.0, 0.0, 1.5);
        assert!(!dominates(&big_worse, &small, 1e-9).0);
        // d = θ² + 1 − (0.5 θ² + θ) = 0.5θ² − θ + 1 ≥ 0.5 > 0: convex difference, proven.
        let big_convex = prepared_box(-1.0, 2.0, 0.5, 1.0, 0.0);
        assert!(dominates(&big_convex, &small, 1e-9).0);
        // d = θ² + 1 − (3θ²) = 1 − 2θ² < 0 at θ = 1: not dominated.
        let big_concave = prepared_box(-1.0, 2.0, 3.0, 0.0, 0.0);
        assert!(!dominates(&big_concave, &small, 1e-9).0);
        // Not contained.
        let narrow = prepared_box(0.2, 2.0, 0.0, 0.0, 0.0);
        assert!(!dominates(&narrow, &small, 1e-9).0);
    }
}
