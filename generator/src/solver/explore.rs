//! Exploration of the feasible parameter set by facet covering.
//!
//! Every facet of every region found is either shown to lie on the boundary of the feasible
//! parameter set (the QP just beyond it is infeasible, or it is a row of Θ) or is covered, piece
//! by piece, by regions on its other side: the region containing a point just beyond an
//! uncovered piece is found, subtracted from the piece within the facet's hyperplane, and the
//! remainder is explored again. The loop ends only when no piece with in-plane radius above
//! [`Tolerances::sliver`] is left, so the union of the regions has no boundary inside the
//! feasible set: no holes, up to that tolerance (the number of slivers is reported).
//!
//! The region containing a point is found in the cheap way first (the one-constraint neighbour
//! rule: add the row of a primal facet, drop the row of a dual facet), and otherwise from the QP
//! at that point and a search over the linearly independent subsets of its active constraints
//! that satisfy the KKT conditions there (degenerate points).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use nalgebra::DVector;
use rayon::prelude::*;

use crate::polytope::{dot, Polytope};
use crate::qp::{DenseQp, QpStatus};

use super::piece::{lifted_rows, slabs, Slab, PIECE_MEET_RADIUS};
use super::prepare::Prepared;
use super::region::{
    candidate, facet_centre, finish, one_constraint_neighbour, CriticalRegion, FacetPoint, Kkt,
    RowKind, Work,
};
use super::{Progress, SolverError, SolverOptions, Tolerances};

/// A facet is covered by a handful of pieces in practice; this bound turns a numerical loop
/// into an error instead of a hang.
pub const MAX_PIECES_PER_FACET: usize = 10_000;

/// Counters, summed over the run (deterministic: they do not depend on thread timing).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    pub facets: usize,
    pub qps: usize,
    pub lps: usize,
    pub lower_dimensional: usize,
    pub degenerate: usize,
    pub slivers: usize,
    /// Facet pieces left uncovered because every region beyond them is thinner than
    /// [`Tolerances::min_radius`] (or the point beyond is degenerate among such regions).
    pub thin_pieces: usize,
}

impl Counters {
    pub fn add(&mut self, o: &Counters) {
        self.facets += o.facets;
        self.qps += o.qps;
        self.lps += o.lps;
        self.lower_dimensional += o.lower_dimensional;
        self.degenerate += o.degenerate;
        self.slivers += o.slivers;
        self.thin_pieces += o.thin_pieces;
    }
}

/// What covering one row of a region did.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum FacetWork {
    /// A row of Θ: the boundary, never crossed.
    Theta,
    /// A facet outside the piece being explored: left to the shard whose piece it meets.
    Skipped,
    /// Covered, with the work it took.
    Covered(Counters),
}

pub struct Explorer<'a> {
    prep: &'a Prepared,
    kkt: Kkt,
    qp: Option<DenseQp>,
    tol: &'a Tolerances,
    /// Every active set whose candidate region was finished (LPs run), shared by all tasks of
    /// all waves: a region is finished once however many facets lead to it. The result of
    /// [`finish`] depends on the active set alone, so sharing does not make the outcome depend
    /// on thread timing; its LP work is counted per entry at the end of [`Explorer::run`].
    finished: Mutex<HashMap<Vec<usize>, Finished>>,
    /// Whether a region's rows and facet points depend on its active set alone, not also on
    /// the neighbours found before it (the wave's snapshot): then covering a region does the
    /// same work in whatever run covers it, which a sharded exploration needs
    /// ([`SolverOptions::independent_regions`]).
    independent: bool,
}

/// One entry of [`Explorer::finished`].
#[derive(Clone)]
struct Finished {
    /// `None`: lower-dimensional (thinner than `min_radius`).
    region: Option<Arc<CriticalRegion>>,
    lps: usize,
    /// Met while finding the first region or covering a region's facets (not only while
    /// seeding a piece): work a single run does too.
    counted: bool,
}

/// What an exploration found, with its work attributed to what caused it, so that a sharded
/// run's work can be summed as the single run's (see [`Explorer::explore`]).
pub struct Explored {
    /// In discovery order (the caller sorts them canonically).
    pub regions: Vec<Arc<CriticalRegion>>,
    /// Per region, row by row: the work of covering its facets; `None` for a region that a
    /// piece's exploration met beyond a facet but did not cover (it lies outside the piece).
    pub covered: Vec<Option<Vec<FacetWork>>>,
    /// The work of finding the first region of the whole feasible set.
    pub initial: Counters,
    /// Every active set whose candidate region was finished.
    pub finished: Vec<FinishedSet>,
}

/// An active set whose candidate region was finished.
pub struct FinishedSet {
    pub active: Vec<usize>,
    pub lps: usize,
    pub lower_dimensional: bool,
    /// [`Finished::counted`]: met while finding the first region or covering a region.
    pub counted: bool,
}

impl Explored {
    /// The counters of the whole run: every region covered, every finished set counted.
    pub fn total(&self) -> Counters {
        let mut counters = self.initial;
        for work in self.covered.iter().flatten().flatten() {
            if let FacetWork::Covered(c) = work {
                counters.add(c);
            }
        }
        for f in self.finished.iter().filter(|f| f.counted) {
            counters.lps += f.lps;
            counters.lower_dimensional += usize::from(f.lower_dimensional);
        }
        counters
    }
}

/// Regions known at the start of a wave (read-only, no lock needed).
struct Cache<'k> {
    index: &'k HashMap<Vec<usize>, usize>,
    known: &'k [Arc<CriticalRegion>],
    /// Whether the finished sets met through this cache are [`Finished::counted`].
    counted: bool,
}

impl<'k> Cache<'k> {
    fn empty(index: &'k HashMap<Vec<usize>, usize>, counted: bool) -> Self {
        Self {
            index,
            known: &[],
            counted,
        }
    }

    /// The point of the facet across a row of `kind` of the region of `active` that its
    /// one-constraint neighbour holds, if the neighbour is known: on the facet's hyperplane the
    /// two regions have the same rows (docs/algorithms.md, "Facet covering"), so it is a point
    /// of this region's facet too.
    fn shared_facet_point(&self, active: &[usize], kind: RowKind) -> Option<Vec<f64>> {
        let (neighbour, reverse) = one_constraint_neighbour(active, kind)?;
        let region = self.known.get(*self.index.get(&neighbour)?)?;
        let row = region.kinds.iter().position(|k| *k == reverse)?;
        Some(region.facets[row].point.clone())
    }
}

/// What the region search found at one point.
enum Located {
    Region(Arc<CriticalRegion>),
    Infeasible,
    /// Only regions thinner than `min_radius` contain the point.
    Unresolved,
    /// The QP at the point failed numerically.
    Failed(String),
}

/// What lies beyond a facet piece.
enum Beyond {
    /// The region met there, and what is left of the piece after subtracting it.
    Neighbour(Arc<CriticalRegion>, Vec<Piece>),
    /// Nothing to cover: the piece lies on the boundary of the feasible set, or is a sliver.
    Nothing,
    /// Every origin and step met only regions thinner than `min_radius`.
    Thin,
}

/// A part of one facet not yet known to be covered: the facet's region rows (minus the facet
/// row) plus `extra` rows, inside the facet hyperplane.
struct Piece {
    extra: Vec<(Vec<f64>, f64)>,
    center: Vec<f64>,
    radius: f64,
    /// Active sets of the regions already subtracted on the way to this piece: the piece lies
    /// outside them, so meeting one again means the LPs disagree within their tolerances.
    subtracted: Vec<Vec<usize>>,
}

impl<'a> Explorer<'a> {
    pub fn new(prep: &'a Prepared, tol: &'a Tolerances, independent: bool) -> Self {
        let qp = if prep.nw > 0 {
            DenseQp::new(prep.h.clone())
        } else {
            None
        };
        Self {
            prep,
            kkt: Kkt::new(prep),
            qp,
            tol,
            finished: Mutex::new(HashMap::new()),
            independent,
        }
    }

    /// All regions, in discovery order (the caller sorts them canonically), and the counters.
    pub fn run(
        &self,
        options: &SolverOptions,
        progress: &Progress,
    ) -> Result<(Vec<Arc<CriticalRegion>>, Counters), SolverError> {
        let explored = self.explore(options, progress, None)?;
        let counters = explored.total();
        Ok((explored.regions, counters))
    }

    /// Explores the whole feasible set (`shard` `None`) or, for shard (K, N), the regions that
    /// meet slab K of N ([`slabs`], cut across the first region): from the region at the centre
    /// of the slab, crossing the facets that meet the slab, of the regions that meet it. The
    /// first region of the whole set is found either way, for its work and the cut.
    ///
    /// With [`Explorer::independent`], covering a region does the same work in every run that
    /// covers it, and finishing an active set the same LPs: so the work of a single run is the
    /// first region's, plus each region's covering, plus each finished set met while covering,
    /// each once, however the regions were dealt out ([`Explored`]).
    pub fn explore(
        &self,
        options: &SolverOptions,
        progress: &Progress,
        shard: Option<(usize, usize)>,
    ) -> Result<Explored, SolverError> {
        let start = Instant::now();
        let mut initial = Counters::default();
        // The first region of a large problem can take minutes (an LP per constraint row).
        progress.message(|| {
            format!(
                "first region: classifying its {} constraint rows (one LP each)",
                self.prep.m()
            )
        });
        let first = self.initial_region(&mut initial)?;
        let slab = match shard {
            None => None,
            Some((index, count)) => {
                let slab = slabs(self.prep, count, &first)
                    .and_then(|s| s.into_iter().nth(index))
                    .ok_or_else(|| {
                        SolverError::Numerical(
                            "an LP for the extent of the feasible parameter set failed".into(),
                        )
                    })?;
                Some(slab)
            }
        };
        let piece = slab.as_ref();
        let seed = match piece {
            None => Some(first),
            Some(slab) => self.seed_region(slab)?,
        };
        progress.clear_message();
        let mut regions: Vec<Arc<CriticalRegion>> = seed.into_iter().collect();
        let mut covered: Vec<Option<Vec<FacetWork>>> = vec![None; regions.len()];
        let mut index: HashMap<Vec<usize>, usize> = HashMap::new();
        if let Some(r) = regions.first() {
            index.insert(r.active.clone(), 0);
        }
        let mut wave: Vec<usize> = (0..regions.len()).collect();
        while !wave.is_empty() {
            let snapshot: &HashMap<Vec<usize>, usize> = &index;
            let known: &[Arc<CriticalRegion>] = &regions;
            type Covered = Result<(Vec<Arc<CriticalRegion>>, Vec<FacetWork>), SolverError>;
            let results: Vec<Covered> = wave
                .par_iter()
                .map(|&r| {
                    let region = &known[r];
                    self.cover_facets(region, snapshot, known, options, start, progress, piece)
                })
                .collect();
            let mut next = Vec::new();
            for (&r, result) in wave.iter().zip(results) {
                let (found, c) = result?;
                covered[r] = Some(c);
                for region in found {
                    if !index.contains_key(&region.active) {
                        index.insert(region.active.clone(), regions.len());
                        if piece.is_none_or(|slab| slab.meets(&region)) {
                            next.push(regions.len());
                        }
                        regions.push(region);
                        covered.push(None);
                    }
                }
            }
            progress.update(regions.len());
            check_region_limit(options, regions.len())?;
            wave = next;
        }
        // Emptied here: the entries are needed during the run only, and the regions they share
        // are freed one by one as the caller maps them back (memory, not time: 259 665 regions
        // on the largest random benchmark).
        let finished = std::mem::take(&mut *self.finished.lock().expect("no task panics"));
        let finished = finished
            .into_iter()
            .map(|(active, e)| FinishedSet {
                active,
                lps: e.lps,
                lower_dimensional: e.region.is_none(),
                counted: e.counted,
            })
            .collect();
        Ok(Explored {
            regions,
            covered,
            initial,
            finished,
        })
    }

    fn check_time(&self, options: &SolverOptions, start: Instant) -> Result<(), SolverError> {
        if let Some(limit) = options.time_limit_seconds {
            if start.elapsed().as_secs_f64() > limit {
                return Err(SolverError::Limit(format!(
                    "time limit of {limit} s reached; raise it with --time-limit"
                )));
            }
        }
        Ok(())
    }

    /// The region containing an interior point of the feasible set (its Chebyshev centre in the
    /// lifted (w, θ̃) space), perturbed deterministically if that point is degenerate.
    fn initial_region(&self, counters: &mut Counters) -> Result<Arc<CriticalRegion>, SolverError> {
        let prep = self.prep;
        let (nw, p) = (prep.nw, prep.p);
        let nv = nw + p + 1;
        let (a, b) = lifted_rows(prep, &[]);
        let mut cap = vec![0.0; nv];
        cap[nv - 1] = 1.0;
        counters.lps += 1;
        let sol = crate::lp::maximize(&cap, &a, &b, 0);
        let theta0 = match sol.status {
            crate::lp::LpStatus::Optimal if sol.x[nv - 1] > self.tol.min_radius => sol.x[nw..nw + p].to_vec(),
            crate::lp::LpStatus::Optimal => {
                return Err(SolverError::Infeasible(format!(
                    "the feasible parameter set has no interior (largest inscribed ball radius {:.3e} in the unit-scaled domain): the constraints pin some parameter down; check the domain and the constraints",
                    sol.x[nv - 1]
                )))
            }
            crate::lp::LpStatus::Infeasible => {
                return Err(SolverError::Infeasible(
                    "no parameter in the domain admits a feasible input: the problem is infeasible (check the bounds, the terminal constraint and the domain)".into(),
                ))
            }
            s => return Err(SolverError::Numerical(format!("the LP for an interior starting point failed ({s:?})"))),
        };
        let margin = sol.x[nv - 1];
        if let Some(r) = self.region_near(&theta0, margin, counters, true) {
            return Ok(r);
        }
        // Every point tried lies in regions thinner than min_radius only: to the solver's
        // accuracy the parameter set has no full-dimensional region here (a PWA sequence whose
        // feasible set is a sliver counts as infeasible, docs/pwa.md).
        Err(SolverError::Infeasible(format!(
            "no full-dimensional critical region around the centre of the feasible parameter set (inscribed radius {margin:.1e} in the unit-scaled domain; every region met is thinner than min_radius {:.0e})",
            self.tol.min_radius
        )))
    }

    /// The region at the centre of the feasible set's part in `slab`, where a shard starts;
    /// `None` when that part holds no ball of [`PIECE_MEET_RADIUS`] or only regions thinner
    /// than `min_radius` around a centre closer than that to its boundary (then every region
    /// meeting the slab lies mostly in a neighbouring one, see [`PIECE_MEET_RADIUS`]). Its work
    /// is not counted: a single run does not do it.
    fn seed_region(&self, slab: &Slab) -> Result<Option<Arc<CriticalRegion>>, SolverError> {
        let prep = self.prep;
        let (nw, p) = (prep.nw, prep.p);
        let nv = nw + p + 1;
        let (a, b) = lifted_rows(prep, &slab.rows(p));
        let mut cap = vec![0.0; nv];
        cap[nv - 1] = 1.0;
        let sol = crate::lp::maximize(&cap, &a, &b, 0);
        let margin = match sol.status {
            crate::lp::LpStatus::Optimal => sol.x[nv - 1],
            crate::lp::LpStatus::Infeasible => return Ok(None),
            s => {
                return Err(SolverError::Numerical(format!(
                    "the LP for the centre of the shard's slab {slab:?} failed ({s:?})"
                )))
            }
        };
        if margin <= PIECE_MEET_RADIUS {
            return Ok(None);
        }
        let theta0 = sol.x[nw..nw + p].to_vec();
        match self.region_near(&theta0, margin, &mut Counters::default(), false) {
            Some(r) => Ok(Some(r)),
            None if margin < self.tol.min_radius => Ok(None),
            None => Err(SolverError::Numerical(format!(
                "no full-dimensional critical region around the centre of the shard's slab {slab:?} (inscribed radius {margin:.1e}); run fewer shards"
            ))),
        }
    }

    /// The region containing `theta0`, or a point within half of `margin` of it (twenty
    /// deterministic tries) when only thinner regions contain it.
    fn region_near(
        &self,
        theta0: &[f64],
        margin: f64,
        counters: &mut Counters,
        counted: bool,
    ) -> Option<Arc<CriticalRegion>> {
        let p = theta0.len();
        let mut rng = crate::rng::SplitMix64::new(0x7e55e7a);
        for attempt in 0..20 {
            let mut t = theta0.to_vec();
            if attempt > 0 {
                for v in &mut t {
                    *v += 0.5 * margin * rng.range(-1.0, 1.0) / (p as f64).sqrt();
                }
            }
            let mut c = Counters::default();
            let index = HashMap::new();
            let mut cache = Cache::empty(&index, counted);
            let found = self.locate(&t, None, &mut c, &mut cache);
            counters.add(&c);
            if let Located::Region(r) = found {
                return Some(r);
            }
        }
        None
    }

    /// The region containing θ̃ (`hint`: active sets to try before solving the QP).
    fn locate(
        &self,
        theta: &[f64],
        hint: Option<&[Vec<usize>]>,
        counters: &mut Counters,
        cache: &mut Cache,
    ) -> Located {
        let tol = self.tol;
        let prep = self.prep;
        if let Some(hints) = hint {
            for active in hints {
                if let Some(region) = self.region_containing(active, theta, -tol.contain, cache) {
                    return Located::Region(region);
                }
            }
        }
        // Outside Θ (the domain and the constraints on θ alone) no input is feasible.
        if prep.theta_set.violation(theta) > tol.contain {
            return Located::Infeasible;
        }
        let Some(qp) = &self.qp else {
            // No free variables: a single region, the parameter set itself.
            return match self.region_containing(&[], theta, tol.contain, cache) {
                Some(r) => Located::Region(r),
                None => Located::Infeasible,
            };
        };
        let th = DVector::from_column_slice(theta);
        let g = &prep.f + &prep.f_theta * &th;
        let rhs = &prep.b + &prep.b_theta * &th;
        counters.qps += 1;
        let sol = qp.solve(&g, &prep.a, &rhs, 0);
        match sol.status {
            QpStatus::Optimal => {}
            QpStatus::Infeasible => return Located::Infeasible,
            QpStatus::NumericalFailure => {
                return Located::Failed(format!("the QP at θ̃ = {theta:?} failed numerically"))
            }
        }
        let slack = &rhs - &prep.a * &sol.x;
        let weakly: Vec<usize> = (0..prep.m()).filter(|&i| slack[i] <= tol.active).collect();
        // Stationarity residual H w + g, to be matched by −A_Sᵀλ_S with λ_S ≥ 0.
        let grad = &prep.h * &sol.x + &g;
        let mut tried = 0usize;
        let max_size = weakly.len().min(prep.nw);
        for size in (0..=max_size).rev() {
            let mut found = None;
            let mut degenerate_here = false;
            for_each_subset(&weakly, size, &mut |subset| {
                if found.is_some() || tried >= tol.max_candidates {
                    return;
                }
                tried += 1;
                if !kkt_holds(prep, subset, &grad, tol) {
                    return;
                }
                if let Some(r) = self.region_containing(subset, theta, tol.contain, cache) {
                    found = Some(r);
                } else {
                    degenerate_here = true;
                }
            });
            if degenerate_here || size < weakly.len() {
                counters.degenerate += usize::from(found.is_some() && size < weakly.len());
            }
            if let Some(r) = found {
                return Located::Region(r);
            }
        }
        Located::Unresolved
    }

    /// CR_S if it is full-dimensional and θ̃ violates none of its rows by more than `slack`.
    fn region_containing(
        &self,
        active: &[usize],
        theta: &[f64],
        slack: f64,
        cache: &mut Cache,
    ) -> Option<Arc<CriticalRegion>> {
        let mut sorted = active.to_vec();
        sorted.sort_unstable();
        if let Some(&i) = cache.index.get(&sorted) {
            let r = &cache.known[i];
            return (r.poly.violation(theta) <= slack).then(|| r.clone());
        }
        let known = {
            let mut finished = self.finished.lock().expect("no task panics");
            finished.get_mut(&sorted).map(|entry| {
                entry.counted |= cache.counted;
                entry.region.clone()
            })
        };
        if let Some(region) = known {
            return region.filter(|r| r.poly.violation(theta) <= slack);
        }
        let cand = candidate(self.prep, &self.kkt, &sorted, self.tol)?;
        if cand.poly.violation(theta) > slack {
            return None;
        }
        let mut work = Work::default();
        // Only regions of the wave's snapshot are consulted, so the result depends on the active
        // set and the wave alone, not on thread timing.
        let shared = |kind: RowKind| {
            (!self.independent)
                .then(|| cache.shared_facet_point(&sorted, kind))
                .flatten()
        };
        let region = finish(cand, self.tol, &mut work, &shared).map(Arc::new);
        let entry = Finished {
            region: region.clone(),
            lps: work.lps,
            counted: cache.counted,
        };
        // Two tasks may finish the same set at once: the result is the same, and whether it
        // counts is kept if either counted it.
        let mut finished = self.finished.lock().expect("no task panics");
        let slot = finished.entry(sorted).or_insert(entry);
        slot.counted |= cache.counted;
        region
    }

    /// Covers every facet of `region` (that meets `piece`, if given); returns the regions met
    /// on the other sides and the work row by row.
    #[allow(clippy::too_many_arguments)]
    fn cover_facets(
        &self,
        region: &CriticalRegion,
        index: &HashMap<Vec<usize>, usize>,
        known: &[Arc<CriticalRegion>],
        options: &SolverOptions,
        start: Instant,
        progress: &Progress,
        piece: Option<&Slab>,
    ) -> Result<(Vec<Arc<CriticalRegion>>, Vec<FacetWork>), SolverError> {
        let tol = self.tol;
        let mut work = Vec::with_capacity(region.kinds.len());
        let mut found: Vec<Arc<CriticalRegion>> = Vec::new();
        let mut cache = Cache {
            index,
            known,
            counted: true,
        };
        for (j, kind) in region.kinds.iter().enumerate() {
            if *kind == RowKind::Theta {
                work.push(FacetWork::Theta);
                continue;
            }
            if piece.is_some_and(|slab| !slab.meets_facet(region, j)) {
                work.push(FacetWork::Skipped);
                continue;
            }
            let mut counters = Counters::default();
            'facet: {
                self.check_time(options, start)?;
                // Within the wave, not only after it: the first region of a large problem alone
                // can have facets for minutes. The known regions and this task's new ones are
                // distinct and all end up in the result, so this never stops a run early.
                check_region_limit(options, known.len() + found.len())?;
                progress.facet();
                counters.facets += 1;
                let Some((hint, _)) = one_constraint_neighbour(&region.active, *kind) else {
                    unreachable!("rows of Θ are skipped above")
                };
                let facet = &region.facets[j];
                if !facet.centred {
                    match self.probe_witness(region, j, facet, &hint, &mut counters, &mut cache) {
                        Some(Beyond::Neighbour(neighbour, _)) => {
                            note_found(&mut found, index, neighbour);
                            break 'facet;
                        }
                        Some(_) => break 'facet,
                        None => {}
                    }
                }
                // The facet's centre, from which the pieces are covered (for a witness that was not
                // enough, computed now: the LP `finish` skipped).
                let (fc, fr) = if facet.centred {
                    (facet.point.clone(), facet.radius)
                } else {
                    counters.lps += 1;
                    facet_centre(&region.poly, j, &region.center, tol)
                        .unwrap_or_else(|| (facet.point.clone(), facet.radius))
                };
                let mut pieces = vec![Piece {
                    extra: Vec::new(),
                    center: fc,
                    radius: fr,
                    subtracted: Vec::new(),
                }];
                // Regions already met across this facet: subtracted without a new search.
                let mut met: Vec<Arc<CriticalRegion>> = Vec::new();
                let mut iterations = 0usize;
                while let Some(piece) = pieces.pop() {
                    iterations += 1;
                    if iterations > MAX_PIECES_PER_FACET {
                        return Err(SolverError::Numerical(format!(
                        "covering a facet of the region with active set {:?} took more than {MAX_PIECES_PER_FACET} pieces; the LPs disagree with each other",
                        self.original_rows(&region.active)
                    )));
                    }
                    if piece.radius < tol.sliver {
                        counters.slivers += 1;
                        continue;
                    }
                    let (neighbour, rest) = match self.step_across(
                        region,
                        j,
                        &piece,
                        &hint,
                        &met,
                        &mut counters,
                        &mut cache,
                    )? {
                        Beyond::Neighbour(r, rest) => (r, rest),
                        Beyond::Nothing => continue,
                        // The piece lies against a lower-dimensional sliver of regions: counted
                        // and reported (`thin_pieces_skipped` in the artifact's statistics);
                        // `tessera verify` measures whether anything is missing behind it.
                        Beyond::Thin => {
                            counters.thin_pieces += 1;
                            continue;
                        }
                    };
                    pieces.extend(rest);
                    if !met.iter().any(|r| r.active == neighbour.active) {
                        met.push(neighbour.clone());
                    }
                    note_found(&mut found, index, neighbour);
                }
            }
            work.push(FacetWork::Covered(counters));
        }
        Ok((found, work))
    }

    /// Steps across facet `j` of `region` from its witness, a point of the facet with room
    /// for the first step, as [`Explorer::step_across`] does from the centre: the
    /// one-constraint neighbour containing the point beyond covers the whole facet (it is
    /// returned), and a point beyond that is infeasible at `touch` too puts the facet on the
    /// boundary of the feasible set (`Nothing`). `None` when neither holds: the caller
    /// computes the centre and covers the facet piece by piece.
    fn probe_witness(
        &self,
        region: &CriticalRegion,
        j: usize,
        facet: &FacetPoint,
        hint: &Vec<usize>,
        counters: &mut Counters,
        cache: &mut Cache,
    ) -> Option<Beyond> {
        let tol = self.tol;
        let normal = region.poly.row(j);
        let mut step = tol.step.min(0.5 * facet.radius);
        loop {
            let point = beyond(&facet.point, normal, step);
            match self.locate(&point, Some(std::slice::from_ref(hint)), counters, cache) {
                Located::Region(r)
                    if r.active == *hint && r.poly.violation(&facet.point) <= tol.touch =>
                {
                    return Some(Beyond::Neighbour(r, Vec::new()));
                }
                Located::Infeasible if step > tol.touch => step = tol.touch,
                Located::Infeasible => return Some(Beyond::Nothing),
                _ => return None,
            }
        }
    }

    /// What lies beyond a facet piece (see [`Beyond`]). Steps out from the piece's centre first, then from other interior points of the piece
    /// ([`step_origin`]) when the centre sits on a lower-dimensional junction of the regions
    /// beyond; at each origin the step shrinks tenfold down to `step_min`.
    #[allow(clippy::too_many_arguments)]
    fn step_across(
        &self,
        region: &CriticalRegion,
        j: usize,
        piece: &Piece,
        hint: &[usize],
        met: &[Arc<CriticalRegion>],
        counters: &mut Counters,
        cache: &mut Cache,
    ) -> Result<Beyond, SolverError> {
        let tol = self.tol;
        let normal = region.poly.row(j);
        let mut hints: Vec<Vec<usize>> = vec![hint.to_vec()];
        hints.extend(met.iter().map(|r| r.active.clone()));
        let mut k = 0;
        'origins: while let Some((origin, reach)) = step_origin(piece, normal, k) {
            k += 1;
            let mut step = tol.step.min(0.5 * reach);
            while step >= tol.step_min {
                let used = step;
                let point = beyond(&origin, normal, step);
                step *= 0.1;
                let located = match met
                    .iter()
                    .find(|r| r.poly.violation(&point) <= -tol.contain)
                {
                    Some(r) => Located::Region(r.clone()),
                    None => self.locate(&point, Some(&hints), counters, cache),
                };
                let r = match located {
                    // A long step may jump over a region thinner than itself that lies
                    // between the piece and the boundary of the feasible set (seen on the
                    // paper's M = 5): confirm with a step of `touch` before concluding.
                    Located::Infeasible if used > tol.touch => {
                        step = tol.touch;
                        continue;
                    }
                    // An interior point of the piece on the boundary of the feasible set: by
                    // convexity the whole piece is.
                    Located::Infeasible => return Ok(Beyond::Nothing),
                    // Only lower-dimensional regions contain this point: next origin.
                    Located::Unresolved => continue 'origins,
                    Located::Failed(msg) => {
                        return Err(SolverError::Numerical(format!(
                            "{msg}, beyond a facet of the region with active set {:?}",
                            self.original_rows(&region.active)
                        )))
                    }
                    Located::Region(r) => r,
                };
                // Met again by a piece it was subtracted from: the LPs disagree within their
                // tolerances; another origin may meet a different region.
                if piece.subtracted.contains(&r.active) {
                    continue 'origins;
                }
                // The region must touch the piece where we stepped from (else the step jumped
                // over a thinner region) and overlap it in more than a sliver (else it meets
                // the facet only in a lower-dimensional set at the origin): smaller step.
                if r.poly.violation(&origin) > tol.touch {
                    continue;
                }
                // The one-constraint neighbour covers the whole facet: on the facet's
                // hyperplane its KKT solution (unique, by the LICQ every region satisfies)
                // equals this region's, so each of its rows holds wherever this region's do
                // (docs/algorithms.md, "Facet covering"). Nothing is left to subtract.
                if r.active == hint {
                    return Ok(Beyond::Neighbour(r, Vec::new()));
                }
                let (rest, lps, progress) = self.subtract(region, j, piece, &r);
                counters.lps += lps;
                if progress {
                    return Ok(Beyond::Neighbour(r, rest));
                }
                // A piece whose recomputed in-plane radius is a sliver has nothing to cover: its
                // recorded radius came from a less accurate LP (clarabel fallback).
                counters.lps += 1;
                if self.piece_radius(region, j, piece) < tol.sliver {
                    counters.slivers += 1;
                    return Ok(Beyond::Nothing);
                }
            }
        }
        Ok(Beyond::Thin)
    }

    /// piece \ neighbour within the facet hyperplane of row `j` of `region`, as disjoint pieces.
    /// `progress` is false when the neighbour does not overlap the piece in positive in-plane
    /// radius (nothing was removed).
    fn subtract(
        &self,
        region: &CriticalRegion,
        j: usize,
        piece: &Piece,
        neighbour: &CriticalRegion,
    ) -> (Vec<Piece>, usize, bool) {
        let tol = self.tol;
        let normal = region.poly.row(j);
        let offset = region.poly.b[j];
        // The piece as a polytope: region rows except j, plus its extra rows.
        let base = piece_polytope(region, j, piece);
        let plane = Some((normal, offset));
        let mut lps = 0;
        let mut rest = Vec::new();
        let mut inside: Vec<(Vec<f64>, f64)> = Vec::new();
        for r in 0..neighbour.poly.rows() {
            let g = neighbour.poly.row(r);
            let h = neighbour.poly.b[r];
            let along = dot(g, normal);
            if (along.abs() - 1.0).abs() <= tol.same_row.sqrt() {
                continue; // parallel to the facet: constant on it
            }
            if base.find_row(g, h).is_some() {
                continue; // the piece already lies inside this half-space
            }
            lps += 1;
            let max = base.support(g, plane, Some(&piece.center));
            match max {
                Some(v) if v <= h + tol.contain => continue,
                None => return (Vec::new(), lps, true),
                _ => {}
            }
            // Piece part outside row r but inside the earlier cutting rows.
            let neg: Vec<f64> = g.iter().map(|v| -v).collect();
            let mut extra: Vec<(&[f64], f64)> =
                inside.iter().map(|(g, h)| (g.as_slice(), *h)).collect();
            extra.push((neg.as_slice(), -h));
            lps += 1;
            if let Some((c, rad)) = base.chebyshev_with(plane, None, &extra, Some(&piece.center)) {
                if rad > 0.0 {
                    let mut ex = piece.extra.clone();
                    ex.extend(inside.iter().cloned());
                    ex.push((neg, -h));
                    let mut subtracted = piece.subtracted.clone();
                    subtracted.push(neighbour.active.clone());
                    rest.push(Piece {
                        extra: ex,
                        center: c,
                        radius: rad,
                        subtracted,
                    });
                }
            }
            inside.push((g.to_vec(), h));
        }
        // Progress: the intersection piece ∩ neighbour must have in-plane radius above the
        // sliver tolerance (or a tenth of a small piece's). A neighbour that meets the piece
        // only in a thinner set removes nothing that counts and, on the thin regions of
        // degenerate PWA sequences, would fragment the facet into thousands of pieces.
        let progress = if inside.is_empty() {
            true
        } else {
            let extra: Vec<(&[f64], f64)> =
                inside.iter().map(|(g, h)| (g.as_slice(), *h)).collect();
            lps += 1;
            let needed = tol.sliver.min(0.1 * piece.radius);
            matches!(base.chebyshev_with(plane, None, &extra, Some(&piece.center)), Some((_, rad)) if rad > needed)
        };
        (rest, lps, progress)
    }

    /// In-plane Chebyshev radius of a piece, recomputed from its rows (0 if empty).
    fn piece_radius(&self, region: &CriticalRegion, j: usize, piece: &Piece) -> f64 {
        let plane = Some((region.poly.row(j), region.poly.b[j]));
        piece_polytope(region, j, piece)
            .chebyshev_with(plane, None, &[], Some(&piece.center))
            .map_or(0.0, |(_, r)| r)
    }

    /// Original mpQP row numbers of prepared rows (representatives), for messages and artifacts.
    pub fn original_rows(&self, active: &[usize]) -> Vec<usize> {
        let mut v: Vec<usize> = self.prep.equalities.clone();
        v.extend(active.iter().map(|&i| self.prep.row_origin[i][0]));
        v.sort_unstable();
        v
    }
}

/// Whether λ ≥ 0 on S solves A_Sᵀλ = −(Hw + g) (the KKT point w of the QP also solves the
/// equality-constrained problem of S).
fn kkt_holds(prep: &Prepared, subset: &[usize], grad: &DVector<f64>, tol: &Tolerances) -> bool {
    if subset.is_empty() {
        return grad.norm() <= tol.stationarity * (1.0 + grad.norm());
    }
    let a_s = nalgebra::DMatrix::from_fn(prep.nw, subset.len(), |r, c| prep.a[(subset[c], r)]);
    let rhs = -grad;
    let svd = a_s.clone().svd(true, true);
    let lam = match svd.solve(&rhs, 1e-12) {
        Ok(l) => l,
        Err(_) => return false,
    };
    let resid = (&a_s * &lam - &rhs).norm();
    resid <= tol.stationarity * (1.0 + rhs.norm()) && lam.iter().all(|&l| l >= -tol.multiplier)
}

/// The point `step` beyond `origin` along the facet's outward unit `normal`.
fn beyond(origin: &[f64], normal: &[f64], step: f64) -> Vec<f64> {
    origin
        .iter()
        .zip(normal)
        .map(|(c, n)| c + step * n)
        .collect()
}

/// Adds a region met beyond a facet to `found` unless it is known already.
/// The error once more than `options.region_limit` regions are known.
fn check_region_limit(options: &SolverOptions, regions: usize) -> Result<(), SolverError> {
    match options.region_limit {
        Some(limit) if regions > limit => Err(SolverError::Limit(format!(
            "region limit {limit} reached ({regions} regions found so far); raise it with --region-limit"
        ))),
        _ => Ok(()),
    }
}

fn note_found(
    found: &mut Vec<Arc<CriticalRegion>>,
    index: &HashMap<Vec<usize>, usize>,
    neighbour: Arc<CriticalRegion>,
) {
    if !index.contains_key(&neighbour.active) && !found.iter().any(|r| r.active == neighbour.active)
    {
        found.push(neighbour);
    }
}

/// Calls `f` with every subset of `items` of the given size, in lexicographic order.
fn for_each_subset(items: &[usize], size: usize, f: &mut dyn FnMut(&[usize])) {
    fn rec(
        items: &[usize],
        size: usize,
        start: usize,
        cur: &mut Vec<usize>,
        f: &mut dyn FnMut(&[usize]),
    ) {
        if cur.len() == size {
            f(cur);
            return;
        }
        let need = size - cur.len();
        for i in start..=items.len().saturating_sub(need) {
            if items.len() < need {
                return;
            }
            cur.push(items[i]);
            rec(items, size, i + 1, cur, f);
            cur.pop();
        }
    }
    let mut cur = Vec::with_capacity(size);
    rec(items, size, 0, &mut cur, f);
}

/// The rows of a facet piece (to be read inside the facet's hyperplane): the region's rows
/// except the facet row `j`, plus the piece's extra rows.
fn piece_polytope(region: &CriticalRegion, j: usize, piece: &Piece) -> Polytope {
    let mut base = Polytope::new(region.poly.dim);
    for r in 0..region.poly.rows() {
        if r != j {
            base.push(region.poly.row(r), region.poly.b[r]);
        }
    }
    for (g, h) in &piece.extra {
        base.push(g, *h);
    }
    base
}

/// The `k`-th point to step out from across a facet piece, with the in-plane distance it keeps
/// from the piece's boundary: k = 0 the in-plane Chebyshev centre, then points half a radius
/// from it along ± the in-plane projections of the coordinate axes (axes nearly normal to the
/// facet skipped); `None` after the last. Computed on demand: the centre almost always works.
fn step_origin(piece: &Piece, normal: &[f64], k: usize) -> Option<(Vec<f64>, f64)> {
    if k == 0 {
        return Some((piece.center.clone(), piece.radius));
    }
    let mut index = 0;
    for axis in 0..normal.len() {
        let mut v: Vec<f64> = normal.iter().map(|n| -n * normal[axis]).collect();
        v[axis] += 1.0;
        let norm = dot(&v, &v).sqrt();
        if norm < 0.1 {
            continue;
        }
        for sign in [1.0, -1.0] {
            index += 1;
            if index == k {
                let shift = sign * 0.5 * piece.radius / norm;
                let origin = piece
                    .center
                    .iter()
                    .zip(&v)
                    .map(|(c, d)| c + shift * d)
                    .collect();
                return Some((origin, 0.5 * piece.radius));
            }
        }
    }
    None
}
