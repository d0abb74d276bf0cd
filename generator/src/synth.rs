//! From a validated problem to an artifact: condense, solve, package.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::artifact::{
    AffineLaw, Artifact, ArtifactKind, BoxDomain, Dimensions, QuadraticValue, Region, SolverReport,
    SolverStats, SCHEMA_VERSION,
};
use crate::law_index::{spread_point, LawIndex};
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
    // In parallel: building the rows is allocation-bound (with glibc, serially, 6.6 s of a 47 s
    // synthesis of random_p8_n30_m60_s5's 259 665 regions, the freeing of the explorer's
    // regions that happened there included); collected in order.
    let regions = solved
        .par_iter()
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

/// Replaces each region's law by the first earlier law within [`LAW_SNAP_TOLERANCE`]. The index
/// borrows the representatives where they are (on random_p8_n30_m60_s5's 259 665 regions of 30
/// outputs, cloning them took 3.1 s and 0.9 GB).
fn snap_laws(mut regions: Vec<Region>, bound: &[f64]) -> Vec<Region> {
    let representative: Vec<usize> = {
        let mut index = LawIndex::new(&spread_point(bound));
        let mut owner: Vec<usize> = Vec::new();
        regions
            .iter()
            .enumerate()
            .map(
                |(i, r)| match index.position_within(&r.law, bound, LAW_SNAP_TOLERANCE) {
                    Some(k) => owner[k],
                    None => {
                        index.push(&r.law);
                        owner.push(i);
                        i
                    }
                },
            )
            .collect()
    };
    // A representative keeps its own law, so no law is read after it was replaced.
    for (i, rep) in representative.into_iter().enumerate() {
        if rep != i {
            regions[i].law = regions[rep].law.clone();
        }
    }
    regions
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
