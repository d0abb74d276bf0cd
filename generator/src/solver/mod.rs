//! The mpQP solver: every full-dimensional critical region of the feasible parameter set.
//!
//! [`solve`] prepares the problem (`prepare`: scaling, equality elimination, row clean-up),
//! explores it by facet covering (`explore`), and maps every region back to the original
//! coordinates with its optimiser z(θ) and value function. The algorithm and why it leaves no
//! holes are described in `docs/algorithms.md`.

mod explore;
pub mod piece;
pub mod prepare;
pub mod region;

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::artifact::Conditioning;
use crate::mpqp::MpQp;
use crate::polytope::{normalise_row, NormalisedRow, Polytope};

pub use explore::{Counters, FacetWork};

/// Every tolerance the solver uses. Lengths are in the unit-scaled parameter space (the domain
/// box mapped to [−1, 1]ᵖ), so they mean the same for every problem.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerances {
    /// A constraint row whose w-part is this small relative to its original norm is a constraint
    /// on θ alone.
    pub zero_row: f64,
    /// Unit rows closer than this are the same row.
    pub same_row: f64,
    /// Relative singular-value threshold for the rank of the equality rows.
    pub rank: f64,
    /// Constant rows 0 ≤ b hold when b ≥ −feasibility.
    pub feasibility: f64,
    /// Relative singular-value threshold for linear independence of active rows (LICQ).
    pub licq: f64,
    /// A constraint is active at a QP solution when its slack is below this.
    pub active: f64,
    /// Multipliers above −multiplier count as non-negative in the KKT test.
    pub multiplier: f64,
    /// Relative residual of the stationarity condition in the KKT test.
    pub stationarity: f64,
    /// A region whose Chebyshev radius is below this is lower-dimensional and dropped.
    pub min_radius: f64,
    /// A row whose facet has in-plane radius below this is redundant.
    pub facet_radius: f64,
    /// A point violating a region's rows by at most this is inside the region.
    pub contain: f64,
    /// A region touches a facet piece when the piece's centre violates its rows by at most this;
    /// also the outward step that confirms an infeasible verdict before a facet counts as boundary.
    pub touch: f64,
    /// Uncovered facet pieces with in-plane radius below this are not explored (counted as
    /// slivers in the statistics).
    pub sliver: f64,
    /// First outward step across a facet.
    pub step: f64,
    /// Smallest outward step before stepping from another point of the facet piece.
    pub step_min: f64,
    /// Candidate active sets tried at one degenerate point before giving up.
    pub max_candidates: usize,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            zero_row: 1e-10,
            same_row: 1e-10,
            rank: 1e-10,
            feasibility: 1e-9,
            licq: 1e-9,
            active: 1e-8,
            multiplier: 1e-9,
            stationarity: 1e-8,
            min_radius: 1e-7,
            facet_radius: 1e-9,
            contain: 1e-9,
            touch: 1e-7,
            sliver: 1e-7,
            step: 1e-5,
            step_min: 1e-9,
            max_candidates: 20_000,
        }
    }
}

impl Tolerances {
    /// By name, for the artifact.
    pub fn as_map(&self) -> BTreeMap<String, f64> {
        let mut m = BTreeMap::new();
        for (k, v) in [
            ("zero_row", self.zero_row),
            ("same_row", self.same_row),
            ("rank", self.rank),
            ("feasibility", self.feasibility),
            ("licq", self.licq),
            ("active", self.active),
            ("multiplier", self.multiplier),
            ("stationarity", self.stationarity),
            ("min_radius", self.min_radius),
            ("facet_radius", self.facet_radius),
            ("contain", self.contain),
            ("touch", self.touch),
            ("sliver", self.sliver),
            ("step", self.step),
            ("step_min", self.step_min),
            ("max_candidates", self.max_candidates as f64),
        ] {
            m.insert(k.to_string(), v);
        }
        m
    }
}

#[derive(Clone, Debug, Default)]
pub struct SolverOptions {
    pub tolerances: Tolerances,
    pub time_limit_seconds: Option<f64>,
    pub region_limit: Option<usize>,
    pub progress: bool,
    /// Each region's rows and facet points from its active set alone, without the points of
    /// the facets that neighbours found before it hold (which save LPs): then the exploration's
    /// work and counters are the same however it is split ([`solve_piece`]). Set for linear
    /// problems, which may be run in shards; a PWA problem's mpQPs are each solved whole.
    pub independent_regions: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum SolverError {
    #[error("invalid mpQP: {0}")]
    Input(String),
    #[error("infeasible: {0}")]
    Infeasible(String),
    #[error("limit: {0}")]
    Limit(String),
    #[error("numerical failure: {0}")]
    Numerical(String),
}

/// One region in original coordinates.
#[derive(Clone, Debug)]
pub struct SolvedRegion {
    /// Unit rows a_i·θ ≤ b_i.
    pub a: DMatrix<f64>,
    pub b: DVector<f64>,
    pub center: DVector<f64>,
    pub radius: f64,
    /// z(θ) = z_gain θ + z_offset.
    pub z_gain: DMatrix<f64>,
    pub z_offset: DVector<f64>,
    /// J(θ) = θᵀ Qv θ + qvᵀθ + cv.
    pub value_quadratic: DMatrix<f64>,
    pub value_linear: DVector<f64>,
    pub value_constant: f64,
    /// Original row indices active on the region (equalities included).
    pub active_set: Vec<usize>,
}

#[derive(Clone, Debug)]
pub struct Solution {
    pub regions: Vec<SolvedRegion>,
    pub counters: Counters,
    pub conditioning: Conditioning,
    pub tolerances: Tolerances,
}

/// A run that takes longer than this shows progress on stderr, from then on.
pub const PROGRESS_AFTER: std::time::Duration = std::time::Duration::from_secs(1);

/// When stderr is not a terminal, a plain progress line this often (after the first).
pub const PROGRESS_LINE_EVERY: std::time::Duration = std::time::Duration::from_secs(5);

/// Progress on stderr once a run has taken [`PROGRESS_AFTER`]: a spinner on a terminal, plain
/// lines every [`PROGRESS_LINE_EVERY`] otherwise (a log, CI). A thread of its own draws it, so
/// it appears on time even while one long step (the first region's facets of a large problem)
/// reports nothing; it shows the last [`Progress::message`], or the regions and facets counted
/// with [`Progress::update`] and [`Progress::facet`], with the elapsed time and the rate.
pub struct Progress {
    shared: Option<std::sync::Arc<ProgressShared>>,
    ticker: std::sync::Mutex<Option<std::thread::JoinHandle<()>>>,
}

#[derive(Default)]
struct ProgressShared {
    message: std::sync::Mutex<Option<String>>,
    regions: std::sync::atomic::AtomicUsize,
    facets: std::sync::atomic::AtomicUsize,
    done: std::sync::Mutex<bool>,
    wake: std::sync::Condvar,
}

impl ProgressShared {
    fn line(&self, elapsed: f64) -> String {
        use std::sync::atomic::Ordering::Relaxed;
        if let Some(m) = self.message.lock().ok().and_then(|m| m.clone()) {
            return m;
        }
        let facets = self.facets.load(Relaxed);
        format!(
            "{} regions, {facets} facets explored ({:.0} facets/s)",
            self.regions.load(Relaxed),
            facets as f64 / elapsed.max(1e-9)
        )
    }

    /// Waits `d` or until finished; true when finished.
    fn wait(&self, d: std::time::Duration) -> bool {
        let Ok(done) = self.done.lock() else {
            return true;
        };
        match self.wake.wait_timeout_while(done, d, |done| !*done) {
            Ok((done, _)) => *done,
            Err(_) => true,
        }
    }
}

impl Progress {
    pub fn new(enabled: bool) -> Self {
        use std::io::IsTerminal;
        let shared = enabled.then(|| std::sync::Arc::new(ProgressShared::default()));
        let ticker = shared.clone().and_then(|shared| {
            let start = std::time::Instant::now();
            let terminal = std::io::stderr().is_terminal();
            std::thread::Builder::new()
                .name("tessera-progress".into())
                .spawn(move || {
                    if shared.wait(PROGRESS_AFTER) {
                        return;
                    }
                    if terminal {
                        let bar = indicatif::ProgressBar::new_spinner();
                        bar.set_style(
                            indicatif::ProgressStyle::with_template("{spinner} {elapsed} {msg}")
                                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
                        );
                        loop {
                            bar.set_message(shared.line(start.elapsed().as_secs_f64()));
                            bar.tick();
                            if shared.wait(std::time::Duration::from_millis(100)) {
                                break;
                            }
                        }
                        bar.finish_and_clear();
                    } else {
                        loop {
                            let t = start.elapsed().as_secs_f64();
                            eprintln!("progress: {t:.0} s: {}", shared.line(t));
                            if shared.wait(PROGRESS_LINE_EVERY) {
                                break;
                            }
                        }
                    }
                })
                .ok()
        });
        Self {
            shared,
            ticker: std::sync::Mutex::new(ticker),
        }
    }

    /// The regions known so far.
    pub fn update(&self, regions: usize) {
        if let Some(s) = &self.shared {
            s.regions
                .store(regions, std::sync::atomic::Ordering::Relaxed);
        }
    }

    /// One more facet explored.
    pub fn facet(&self) {
        if let Some(s) = &self.shared {
            s.facets.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
    }

    /// Shows `text()` (built only when progress is enabled) instead of the counters.
    pub fn message(&self, text: impl FnOnce() -> String) {
        if let Some(s) = &self.shared {
            if let Ok(mut m) = s.message.lock() {
                *m = Some(text());
            }
        }
    }

    /// Back to the counters after a [`Progress::message`].
    pub fn clear_message(&self) {
        if let Some(s) = &self.shared {
            if let Ok(mut m) = s.message.lock() {
                *m = None;
            }
        }
    }

    /// Stops the display (and clears the spinner); also on drop, so an error ends it too.
    pub fn finish(&self) {
        if let Some(s) = &self.shared {
            if let Ok(mut done) = s.done.lock() {
                *done = true;
            }
            s.wake.notify_all();
        }
        if let Some(t) = self.ticker.lock().ok().and_then(|mut t| t.take()) {
            let _ = t.join();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

/// Solves the mpQP: all full-dimensional critical regions, in canonical order (by active set).
pub fn solve(qp: &MpQp, options: &SolverOptions) -> Result<Solution, SolverError> {
    let tol = &options.tolerances;
    let prep = prepare::prepare(qp, tol)?;
    let explorer = explore::Explorer::new(&prep, tol, options.independent_regions);
    let progress = Progress::new(options.progress);
    let result = explorer.run(options, &progress);
    progress.finish();
    let (regions, mut counters) = result?;
    // One LP per region (its Chebyshev ball in θ): in parallel, collected in order; each region
    // of the explorer is dropped once mapped, so its memory is reused rather than held.
    let mapped: Vec<(SolvedRegion, usize)> = regions
        .into_par_iter()
        .map(|r| to_original(qp, &prep, &r, &explorer.original_rows(&r.active), tol))
        .collect::<Result<_, _>>()?;
    let mut out = Vec::with_capacity(mapped.len());
    for (solved, lps) in mapped {
        counters.lps += lps;
        out.push(solved);
    }
    canonical_order(&mut out);
    Ok(Solution {
        regions: out,
        counters,
        conditioning: prep.conditioning.clone(),
        tolerances: tol.clone(),
    })
}

/// The canonical order of a solution's regions: by the size of the active set, then the set.
pub fn canonical_order(regions: &mut [SolvedRegion]) {
    regions.sort_by(|x, y| {
        x.active_set
            .len()
            .cmp(&y.active_set.len())
            .then_with(|| x.active_set.cmp(&y.active_set))
    });
}

/// One shard's part of an mpQP's solution ([`solve_piece`]).
#[derive(Clone, Debug)]
pub struct PieceSolution {
    /// The regions the shard covered, in original coordinates, each with the work of
    /// finishing its active set and mapping it back, and the work of covering each of its
    /// rows (row by row of the explorer's region, [`FacetWork::Skipped`] outside the slab).
    pub regions: Vec<(SolvedRegion, Counters, Vec<FacetWork>)>,
    /// Active sets (original rows) of the regions met beyond the covered ones' facets but
    /// outside the slab: another shard must cover each.
    pub uncovered: Vec<Vec<usize>>,
    /// Other active sets finished while covering (original rows): their LPs, and whether
    /// lower-dimensional.
    pub finished: Vec<(Vec<usize>, usize, bool)>,
    /// The work of finding the first region of the whole feasible set (the same in every shard).
    pub initial: Counters,
    pub conditioning: Conditioning,
}

/// Shard `index` of `count` of the mpQP: the regions that meet slab `index` of its feasible
/// set ([`piece::slabs`]), found as a single run with `independent_regions` finds them, with
/// their work attributed so that the shards' union is the single run's [`Solution`]
/// (`crate::shard`).
pub fn solve_piece(
    qp: &MpQp,
    options: &SolverOptions,
    index: usize,
    count: usize,
) -> Result<PieceSolution, SolverError> {
    if !options.independent_regions {
        return Err(SolverError::Input(
            "a sharded exploration needs independent_regions (set by tessera::synth)".into(),
        ));
    }
    if index >= count {
        return Err(SolverError::Input(format!(
            "shard {index} of {count}: expected 0 ≤ K < N"
        )));
    }
    let tol = &options.tolerances;
    let prep = prepare::prepare(qp, tol)?;
    let explorer = explore::Explorer::new(&prep, tol, true);
    let progress = Progress::new(options.progress);
    let result = explorer.explore(options, &progress, Some((index, count)));
    progress.finish();
    let explored = result?;
    let finish_lps: std::collections::HashMap<&[usize], usize> = explored
        .finished
        .iter()
        .map(|f| (f.active.as_slice(), f.lps))
        .collect();
    let mut uncovered = Vec::new();
    let mut mine = Vec::new();
    for (r, c) in explored.regions.iter().zip(&explored.covered) {
        match c {
            Some(facets) => {
                let work = Counters {
                    lps: finish_lps.get(r.active.as_slice()).copied().unwrap_or(0),
                    ..Counters::default()
                };
                mine.push((r, work, facets.clone()));
            }
            None => uncovered.push(explorer.original_rows(&r.active)),
        }
    }
    let regions = mine
        .into_par_iter()
        .map(|(r, mut work, facets)| {
            let (solved, lps) = to_original(qp, &prep, r, &explorer.original_rows(&r.active), tol)?;
            work.lps += lps;
            Ok((solved, work, facets))
        })
        .collect::<Result<Vec<_>, SolverError>>()?;
    let covered: std::collections::HashSet<&[usize]> = explored
        .regions
        .iter()
        .zip(&explored.covered)
        .filter(|(_, c)| c.is_some())
        .map(|(r, _)| r.active.as_slice())
        .collect();
    let finished = explored
        .finished
        .iter()
        .filter(|f| f.counted && !covered.contains(f.active.as_slice()))
        .map(|f| {
            (
                explorer.original_rows(&f.active),
                f.lps,
                f.lower_dimensional,
            )
        })
        .collect();
    Ok(PieceSolution {
        regions,
        uncovered,
        finished,
        initial: explored.initial,
        conditioning: prep.conditioning.clone(),
    })
}

/// Maps a region from (θ̃, w) back to (θ, z) and computes its value function.
fn to_original(
    qp: &MpQp,
    prep: &prepare::Prepared,
    r: &region::CriticalRegion,
    active_set: &[usize],
    tol: &Tolerances,
) -> Result<(SolvedRegion, usize), SolverError> {
    let p = prep.p;
    let sinv = DVector::from_fn(p, |i, _| 1.0 / prep.theta_scale[i]);
    let c = &prep.theta_center;
    // z = z_offset + z_theta θ̃ + z_w (K θ̃ + k).
    let zt_gain = &prep.z_theta + &prep.z_w * &r.w_gain;
    let zt_offset = &prep.z_offset + &prep.z_w * &r.w_offset;
    // θ̃ = S⁻¹(θ − c).
    let z_gain = DMatrix::from_fn(qp.n(), p, |i, j| zt_gain[(i, j)] * sinv[j]);
    let z_offset = &zt_offset - &z_gain * c;
    // Rows g·θ̃ ≤ h  ⇒  (g S⁻¹)·θ ≤ h + g S⁻¹ c.
    let mut poly = Polytope::new(p);
    for i in 0..r.poly.rows() {
        let g: Vec<f64> = (0..p).map(|j| r.poly.row(i)[j] * sinv[j]).collect();
        let h = r.poly.b[i] + g.iter().zip(c.iter()).map(|(x, y)| x * y).sum::<f64>();
        match normalise_row(&g, h, tol.feasibility) {
            NormalisedRow::Row(g, h) => poly.push(&g, h),
            _ => {
                return Err(SolverError::Numerical(
                    "a region row vanished when mapped back to θ".into(),
                ))
            }
        }
    }
    // The same scale on every axis maps the region's Chebyshev ball in θ̃ onto one in θ (a ball
    // of the same rows, scaled): no LP. Otherwise the ball is recomputed in θ.
    let scale = prep.theta_scale[0];
    let (center, radius, lps) = if prep.theta_scale.iter().all(|&s| s == scale) {
        let center: Vec<f64> = r
            .center
            .iter()
            .zip(c.iter())
            .map(|(v, ci)| ci + scale * v)
            .collect();
        (center, scale * r.radius, 0)
    } else {
        let (center, radius) = poly.chebyshev(None, None).ok_or_else(|| {
            SolverError::Numerical("a region's Chebyshev LP failed in original coordinates".into())
        })?;
        (center, radius, 1)
    };
    // J(θ) with z = Zθ + z0.
    let (h, f, ft) = (&qp.h, &qp.f, &qp.f_theta);
    let ftz = ft.transpose() * &z_gain;
    let quad =
        z_gain.transpose() * h * &z_gain * 0.5 + (&ftz + ftz.transpose()) * 0.5 + &qp.y * 0.5;
    let quad = (&quad + quad.transpose()) * 0.5;
    let lin = z_gain.transpose() * (h * &z_offset + f) + ft.transpose() * &z_offset + &qp.c;
    let constant = 0.5 * z_offset.dot(&(h * &z_offset)) + f.dot(&z_offset) + qp.c0;
    let a = DMatrix::from_fn(poly.rows(), p, |i, j| poly.row(i)[j]);
    Ok((
        SolvedRegion {
            a,
            b: DVector::from_vec(poly.b.clone()),
            center: DVector::from_vec(center),
            radius,
            z_gain,
            z_offset,
            value_quadratic: quad,
            value_linear: lin,
            value_constant: constant,
            active_set: active_set.to_vec(),
        },
        lps,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// min ½z² + θz s.t. −1 ≤ z ≤ 1 (optionally with extra rows), θ ∈ [−2, 2].
    fn one_d(extra: &[(f64, f64, f64)]) -> MpQp {
        let mut rows = vec![(1.0, 1.0, 0.0), (-1.0, 1.0, 0.0)];
        rows.extend_from_slice(extra);
        let m = rows.len();
        MpQp {
            h: DMatrix::from_element(1, 1, 1.0),
            f: DVector::zeros(1),
            f_theta: DMatrix::from_element(1, 1, 1.0),
            a: DMatrix::from_fn(m, 1, |i, _| rows[i].0),
            b: DVector::from_fn(m, |i, _| rows[i].1),
            b_theta: DMatrix::from_fn(m, 1, |i, _| rows[i].2),
            equalities: vec![],
            theta_min: DVector::from_element(1, -2.0),
            theta_max: DVector::from_element(1, 2.0),
            y: DMatrix::zeros(1, 1),
            c: DVector::zeros(1),
            c0: 0.0,
        }
    }

    fn law_at(sol: &Solution, theta: f64) -> Vec<f64> {
        let r = sol
            .regions
            .iter()
            .find(|r| (0..r.a.nrows()).all(|i| r.a[(i, 0)] * theta <= r.b[i] + 1e-9))
            .expect("a region contains θ");
        (&r.z_gain * DVector::from_element(1, theta) + &r.z_offset)
            .iter()
            .copied()
            .collect()
    }

    #[test]
    fn saturated_one_dimensional_law() {
        let sol = solve(&one_d(&[]), &SolverOptions::default()).unwrap();
        assert_eq!(sol.regions.len(), 3);
        for (theta, z) in [(-1.5, 1.0), (-0.3, 0.3), (0.7, -0.7), (1.9, -1.0)] {
            let got = law_at(&sol, theta)[0];
            assert!((got - z).abs() < 1e-9, "z({theta}) = {got}, expected {z}");
        }
        // Value function: ½z² + θz = −½θ² in the middle.
        let mid = sol
            .regions
            .iter()
            .find(|r| r.active_set.is_empty())
            .unwrap();
        assert!((mid.value_quadratic[(0, 0)] + 0.5).abs() < 1e-9);
    }

    #[test]
    fn duplicate_and_weakly_redundant_rows_do_not_change_the_partition() {
        // z ≤ 1 twice, and z ≤ 1 + 0·θ written with a scaled row 2z ≤ 2.
        let sol = solve(
            &one_d(&[(1.0, 1.0, 0.0), (2.0, 2.0, 0.0)]),
            &SolverOptions::default(),
        )
        .unwrap();
        assert_eq!(sol.regions.len(), 3);
        assert!(sol
            .conditioning
            .actions
            .iter()
            .any(|a| a.contains("merged")));
    }

    #[test]
    fn infeasible_problem_is_an_error_not_a_panic() {
        // z ≤ −3 and z ≥ −1: empty for every θ.
        let err = solve(&one_d(&[(1.0, -3.0, 0.0)]), &SolverOptions::default()).unwrap_err();
        assert!(matches!(err, SolverError::Infeasible(_)), "{err}");
    }

    #[test]
    fn equalities_are_eliminated() {
        // Two variables with z1 = z2 (an equality row); reduces to the one-dimensional problem
        // min z1² + 2θ z1 (scaled), |z1| ≤ 1.
        let qp = MpQp {
            h: DMatrix::identity(2, 2),
            f: DVector::zeros(2),
            f_theta: DMatrix::from_element(2, 1, 1.0),
            a: DMatrix::from_row_slice(3, 2, &[1.0, 0.0, -1.0, 0.0, 1.0, -1.0]),
            b: DVector::from_vec(vec![1.0, 1.0, 0.0]),
            b_theta: DMatrix::zeros(3, 1),
            equalities: vec![2],
            theta_min: DVector::from_element(1, -2.0),
            theta_max: DVector::from_element(1, 2.0),
            y: DMatrix::zeros(1, 1),
            c: DVector::zeros(1),
            c0: 0.0,
        };
        let sol = solve(&qp, &SolverOptions::default()).unwrap();
        assert_eq!(sol.regions.len(), 3);
        let z = law_at(&sol, 0.5);
        assert!(
            (z[0] + 0.5).abs() < 1e-9 && (z[1] + 0.5).abs() < 1e-9,
            "{z:?}"
        );
        assert!(sol.regions.iter().all(|r| r.active_set.contains(&2)));
    }

    #[test]
    fn independent_regions_change_the_work_not_the_regions() {
        let qp = crate::random_mpqp::random_mpqp(2, 3, 6, 16);
        let solve_with = |independent_regions| {
            let opts = SolverOptions {
                independent_regions,
                ..Default::default()
            };
            solve(&qp, &opts).unwrap()
        };
        let (shared, independent) = (solve_with(false), solve_with(true));
        assert!(shared.regions.len() > 20, "{}", shared.regions.len());
        assert_eq!(shared.regions.len(), independent.regions.len());
        for (x, y) in shared.regions.iter().zip(&independent.regions) {
            assert_eq!(x.active_set, y.active_set);
            assert_eq!((&x.a, &x.b), (&y.a, &y.b), "{:?}", x.active_set);
            assert_eq!((&x.z_gain, &x.z_offset), (&y.z_gain, &y.z_offset));
        }
        assert_eq!(shared.counters.facets, independent.counters.facets);
    }

    #[test]
    fn the_pieces_together_hold_every_region() {
        // One shard per piece of [−2, 2]: every piece holds regions, none holds all three.
        let opts = SolverOptions {
            independent_regions: true,
            ..Default::default()
        };
        let whole = solve(&one_d(&[]), &opts).unwrap();
        for n in [2, 3, 5] {
            let mut union = std::collections::BTreeSet::new();
            for k in 0..n {
                let piece = solve_piece(&one_d(&[]), &opts, k, n).unwrap();
                assert!(!piece.regions.is_empty(), "{k}/{n}");
                union.extend(piece.regions.iter().map(|(r, _, _)| r.active_set.clone()));
            }
            let all: std::collections::BTreeSet<_> =
                whole.regions.iter().map(|r| r.active_set.clone()).collect();
            assert_eq!(union, all, "N = {n}");
        }
        // Without independent regions a shard would not do the single run's work: refused.
        let err = solve_piece(&one_d(&[]), &SolverOptions::default(), 0, 2).unwrap_err();
        assert!(err.to_string().contains("independent_regions"), "{err}");
    }

    #[test]
    fn limits_are_errors_with_the_option_named() {
        let opts = SolverOptions {
            region_limit: Some(1),
            ..Default::default()
        };
        let err = solve(&one_d(&[]), &opts).unwrap_err();
        assert!(err.to_string().contains("--region-limit"), "{err}");
    }
}
