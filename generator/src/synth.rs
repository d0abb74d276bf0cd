//! From a validated problem to an artifact: condense, solve, package.

use nalgebra::{DMatrix, DVector};

use crate::artifact::{
    AffineLaw, Artifact, ArtifactKind, BoxDomain, Dimensions, QuadraticValue, Region, SolverReport,
    SolverStats, SCHEMA_VERSION,
};
use crate::problem::{Problem, ProblemKind};
use crate::solver::{self, SolvedRegion, SolverOptions, Tolerances};
use crate::tree::{build_tree, TreeError, TreeOptions};

/// Options of one synthesis run. Defaults: no progress bar, no limits, first input only.
#[derive(Clone, Debug, Default)]
pub struct SynthOptions {
    /// Show a progress bar when the run takes longer than a second.
    pub progress: bool,
    /// Stop with an error after this many seconds.
    pub time_limit_seconds: Option<f64>,
    /// Stop with an error after this many regions.
    pub region_limit: Option<usize>,
    /// Keep the full optimiser z(θ) per region, not only the first input.
    pub keep_full_sequence: bool,
    /// Solver tolerances (defaults documented on [`Tolerances`]).
    pub tolerances: Option<Tolerances>,
    /// Search-tree budget (default: [`TreeOptions::default`]).
    pub tree: Option<TreeOptions>,
    /// Do not build the search tree (the artifact's `tree` stays `None`; evaluators fall back
    /// to the region list). For timing the solver alone and for large PWA artifacts.
    pub skip_tree: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("{0}")]
    Problem(#[from] crate::problem::ProblemError),
    #[error("{0}")]
    Solver(#[from] solver::SolverError),
    #[error("{0}")]
    Tree(#[from] TreeError),
}

/// Canonical JSON of the problem specification and its hash.
pub fn problem_identity(problem: &Problem) -> (serde_json::Value, String) {
    let value = serde_json::to_value(&problem.spec).unwrap_or(serde_json::Value::Null);
    let text = serde_json::to_string(&value).unwrap_or_default();
    (value, crate::hash::fnv1a64(text.as_bytes()))
}

pub fn synthesize(problem: &Problem, options: &SynthOptions) -> Result<Artifact, SynthError> {
    let solver_options = SolverOptions {
        tolerances: options.tolerances.clone().unwrap_or_default(),
        time_limit_seconds: options.time_limit_seconds,
        region_limit: options.region_limit,
        progress: options.progress,
    };
    if let ProblemKind::Cftoc(c) = &problem.kind {
        if !c.is_linear() {
            return synthesize_pwa(problem, c, options, &solver_options);
        }
    }
    let mpqp = crate::condense::condense_problem(problem);
    let solution = solver::solve(&mpqp, &solver_options)?;
    let regions: Vec<(Vec<usize>, &SolvedRegion)> =
        solution.regions.iter().map(|r| (Vec::new(), r)).collect();
    let artifact = package(
        problem,
        &mpqp,
        options,
        &regions,
        &solution.counters,
        &solution.tolerances,
        solution.conditioning.clone(),
        None,
    );
    with_tree(artifact, options)
}

/// Adds the search tree (within the budget of `options.tree`).
fn with_tree(mut artifact: Artifact, options: &SynthOptions) -> Result<Artifact, SynthError> {
    if options.skip_tree {
        return Ok(artifact);
    }
    let tree_options = TreeOptions {
        progress: options.progress,
        ..options.tree.clone().unwrap_or_default()
    };
    artifact.tree = Some(build_tree(&artifact, &tree_options)?);
    Ok(artifact)
}

/// PWA CFTOC: every feasible mode sequence's mpQP, dominated regions removed
/// (see [`crate::pwa`]); the artifact is `overlapping` (lowest value wins).
fn synthesize_pwa(
    problem: &Problem,
    c: &crate::problem::Cftoc,
    options: &SynthOptions,
    solver_options: &SolverOptions,
) -> Result<Artifact, SynthError> {
    let solution = crate::pwa::solve_pwa(c, solver_options)?;
    // Dimensions and domain are those of any sequence's mpQP.
    let first = solution
        .regions
        .first()
        .map(|r| r.sequence.clone())
        .unwrap_or_else(|| vec![0; c.horizon]);
    let mpqp = crate::condense::condense(c, &first);
    let regions: Vec<(Vec<usize>, &SolvedRegion)> = solution
        .regions
        .iter()
        .map(|r| (r.sequence.clone(), &r.region))
        .collect();
    let mut artifact = package(
        problem,
        &mpqp,
        options,
        &regions,
        &solution.counters,
        &solver_options.tolerances,
        solution.conditioning.clone(),
        Some(solution.report.clone()),
    );
    artifact.overlapping = true;
    with_tree(artifact, options)
}

#[allow(clippy::too_many_arguments)]
fn package(
    problem: &Problem,
    mpqp: &crate::mpqp::MpQp,
    options: &SynthOptions,
    solved: &[(Vec<usize>, &SolvedRegion)],
    c: &solver::Counters,
    tolerances: &Tolerances,
    conditioning: crate::artifact::Conditioning,
    pwa: Option<crate::artifact::PwaReport>,
) -> Artifact {
    let (kind, theta_names, output_names, nout) = match &problem.kind {
        ProblemKind::Cftoc(c) => (
            ArtifactKind::Cftoc,
            problem.theta_names(),
            (1..=c.nu()).map(|i| format!("u{i}")).collect::<Vec<_>>(),
            c.nu(),
        ),
        ProblemKind::MpQp(m) => (
            ArtifactKind::Mpqp,
            (1..=m.p()).map(|i| format!("theta{i}")).collect(),
            (1..=m.n()).map(|i| format!("z{i}")).collect(),
            m.n(),
        ),
    };
    let regions = solved
        .iter()
        .map(|(sequence, r)| Region {
            a: rows(&r.a),
            b: r.b.iter().copied().collect(),
            center: r.center.iter().copied().collect(),
            radius: r.radius,
            law: law(&r.z_gain, &r.z_offset, nout),
            z_law: options
                .keep_full_sequence
                .then(|| law(&r.z_gain, &r.z_offset, r.z_gain.nrows())),
            value: QuadraticValue {
                quadratic: rows(&r.value_quadratic),
                linear: r.value_linear.iter().copied().collect(),
                constant: r.value_constant,
            },
            active_set: r.active_set.clone(),
            mode_sequence: sequence.clone(),
        })
        .collect::<Vec<_>>();
    let bound: Vec<f64> = mpqp
        .theta_min
        .iter()
        .zip(mpqp.theta_max.iter())
        .map(|(l, h)| l.abs().max(h.abs()))
        .collect();
    let regions = snap_laws(regions, &bound);
    let (problem_json, problem_hash) = problem_identity(problem);
    Artifact {
        schema_version: SCHEMA_VERSION,
        tool_version: env!("CARGO_PKG_VERSION").to_string(),
        problem_hash,
        name: problem.name.clone(),
        kind,
        problem: problem_json,
        dimensions: Dimensions {
            ntheta: mpqp.p(),
            nout,
            nz: mpqp.n(),
            theta_names,
            output_names,
        },
        domain: BoxDomain {
            min: mpqp.theta_min.iter().copied().collect(),
            max: mpqp.theta_max.iter().copied().collect(),
        },
        overlapping: false,
        solver: SolverReport {
            stats: SolverStats {
                regions: regions.len(),
                facets_explored: c.facets,
                qp_solves: c.qps,
                lp_solves: c.lps,
                lower_dimensional_dropped: c.lower_dimensional,
                degenerate_resolutions: c.degenerate,
                slivers_ignored: c.slivers,
                thin_pieces_skipped: c.thin_pieces,
            },
            tolerances: tolerances.as_map(),
            conditioning,
            pwa,
        },
        regions,
        tree: None,
    }
}

/// Two regions' first-input laws are taken to be one law when their outputs differ by at most
/// this · max(1, |offset|) anywhere in the domain box. Different active sets often give the same
/// law (a saturated input, the unconstrained LQ law), and the solver reproduces it only to its
/// accuracy (≈ 1e-10–1e-9 on the paper's quadrotor, cond(H) ≈ 5e8). Snapping them to one
/// representative, the first in canonical order, lets the tree store each law once; the error it
/// admits is two orders below the 1e-6 that `tessera verify` checks against the online optimum.
pub const LAW_SNAP_TOLERANCE: f64 = 1e-8;

/// Replaces each region's law by the first earlier law within [`LAW_SNAP_TOLERANCE`].
fn snap_laws(mut regions: Vec<Region>, bound: &[f64]) -> Vec<Region> {
    let mut representatives = LawIndex::new(bound);
    for r in &mut regions {
        match representatives.first_within(&r.law, LAW_SNAP_TOLERANCE) {
            Some(l) => r.law = l.clone(),
            None => representatives.push(r.law.clone()),
        }
    }
    regions
}

/// The representative laws, ordered by a scalar key so that the search for "the first earlier
/// law within tol" looks at a handful of candidates instead of all of them (a quadratic scan
/// took 10 minutes on the 82 000 regions of the paper's M = 5). The key is a weighted sum of
/// the outputs at one fixed point θ* of the box; two laws within tol differ there by at most
/// tol·Σ_k α_k·max(1, |offset_k|), so every law that `within` accepts lies in the key window
/// searched, and the answer (the lowest index that `within` accepts) is the one the scan gave.
struct LawIndex {
    bound: Vec<f64>,
    point: Vec<f64>,
    laws: Vec<AffineLaw>,
    by_key: std::collections::BTreeMap<LawKey, Vec<usize>>,
}

/// f64 with a total order, for the index.
#[derive(Clone, Copy, PartialEq)]
struct LawKey(f64);
impl Eq for LawKey {}
impl PartialOrd for LawKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for LawKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// Output weight α_k of the index key: positive and distinct, so laws that differ in any output
/// get different keys (generically).
fn output_weight(k: usize) -> f64 {
    1.0 + ((k + 1) as f64 * 0.754_877_666_246_692_7).fract()
}

impl LawIndex {
    fn new(bound: &[f64]) -> Self {
        // θ* spread over the box by the golden-ratio sequence, away from its centre and faces.
        let point = bound
            .iter()
            .enumerate()
            .map(|(i, m)| {
                m * (2.0 * (0.5 + (i + 1) as f64 * 0.618_033_988_749_894_9).fract() - 1.0)
            })
            .collect();
        Self {
            bound: bound.to_vec(),
            point,
            laws: Vec::new(),
            by_key: Default::default(),
        }
    }

    /// The key, and a bound on its rounding error.
    fn key(&self, law: &AffineLaw) -> (f64, f64) {
        let (mut key, mut size) = (0.0, 0.0);
        for (k, (gain, offset)) in law.gain.iter().zip(&law.offset).enumerate() {
            let value: f64 = offset
                + gain
                    .iter()
                    .zip(&self.point)
                    .map(|(g, t)| g * t)
                    .sum::<f64>();
            let magnitude: f64 = offset.abs()
                + gain
                    .iter()
                    .zip(&self.bound)
                    .map(|(g, m)| (g * m).abs())
                    .sum::<f64>();
            key += output_weight(k) * value;
            size += output_weight(k) * magnitude;
        }
        (key, 1e-12 * (1.0 + size))
    }

    fn first_within(&self, law: &AffineLaw, tol: f64) -> Option<&AffineLaw> {
        let (key, rounding) = self.key(law);
        // A representative l within tol has max(1, |l.offset_k|) ≤ max(1, |offset_k|)/(1 − tol);
        // the factor 2 covers that for any tol ≤ 1/2.
        let window: f64 = 2.0
            * tol
            * law
                .offset
                .iter()
                .enumerate()
                .map(|(k, o)| output_weight(k) * o.abs().max(1.0))
                .sum::<f64>()
            + 2.0 * rounding;
        self.by_key
            .range(LawKey(key - window)..=LawKey(key + window))
            .flat_map(|(_, indices)| indices.iter().copied())
            .filter(|&i| self.laws[i].within(law, &self.bound, tol))
            .min()
            .map(|i| &self.laws[i])
    }

    fn push(&mut self, law: AffineLaw) {
        let (key, _) = self.key(&law);
        self.by_key
            .entry(LawKey(key))
            .or_default()
            .push(self.laws.len());
        self.laws.push(law);
    }
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

fn law(gain: &DMatrix<f64>, offset: &DVector<f64>, n: usize) -> AffineLaw {
    AffineLaw {
        gain: (0..n)
            .map(|i| gain.row(i).iter().copied().collect())
            .collect(),
        offset: offset.iter().take(n).copied().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scan that `LawIndex` replaces: the first earlier representative within tol.
    fn snap_by_scan(laws: &[AffineLaw], bound: &[f64], tol: f64) -> Vec<AffineLaw> {
        let mut representatives: Vec<AffineLaw> = Vec::new();
        laws.iter()
            .map(
                |law| match representatives.iter().find(|l| l.within(law, bound, tol)) {
                    Some(l) => l.clone(),
                    None => {
                        representatives.push(law.clone());
                        law.clone()
                    }
                },
            )
            .collect()
    }

    #[test]
    fn indexed_snapping_picks_the_same_representative_as_the_scan() {
        let bound = [1.5, 1.0, 3.0];
        let mut rng = crate::rng::SplitMix64::new(7);
        let mut base: Vec<AffineLaw> = Vec::new();
        for _ in 0..40 {
            base.push(AffineLaw {
                gain: (0..2)
                    .map(|_| (0..3).map(|_| rng.range(-2.0, 2.0)).collect())
                    .collect(),
                // Offsets 0, saturated (±5) and in between: the cases the quadrotor has.
                offset: (0..2)
                    .map(|_| [0.0, 5.0, -5.0, rng.range(-50.0, 50.0)][rng.below(4)])
                    .collect(),
            });
        }
        // Every law repeated with perturbations below, near and above the tolerance, and
        // laws equal in the first output only.
        let mut laws = Vec::new();
        for _ in 0..2000 {
            let mut law = base[rng.below(base.len())].clone();
            let size = [0.0, 1e-10, 0.3e-8, 1e-8, 3e-8, 1e-3][rng.below(6)];
            for k in 0..2 {
                for g in &mut law.gain[k] {
                    *g += size * rng.range(-1.0, 1.0) / 3.0;
                }
                law.offset[k] += size * rng.range(-1.0, 1.0) / 3.0;
            }
            if rng.below(5) == 0 {
                law.gain[1][0] += 0.5;
            }
            laws.push(law);
        }
        let index_result: Vec<AffineLaw> = {
            let mut index = LawIndex::new(&bound);
            laws.iter()
                .map(|law| match index.first_within(law, LAW_SNAP_TOLERANCE) {
                    Some(l) => l.clone(),
                    None => {
                        index.push(law.clone());
                        law.clone()
                    }
                })
                .collect()
        };
        let scan = snap_by_scan(&laws, &bound, LAW_SNAP_TOLERANCE);
        assert_eq!(index_result, scan);
        let distinct = |v: &[AffineLaw]| {
            let mut d: Vec<&AffineLaw> = Vec::new();
            for l in v {
                if !d.contains(&l) {
                    d.push(l);
                }
            }
            d.len()
        };
        // The test means something: some laws merged, some did not.
        let n = distinct(&scan);
        assert!(n > 40 && n < 1500, "{n} distinct laws");
    }
}
