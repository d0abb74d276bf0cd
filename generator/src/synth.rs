//! From a validated problem to an artifact: condense, solve, package.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::artifact::{
    AffineLaw, Artifact, ArtifactKind, BoxDomain, ContentHash, Dimensions, QuadraticValue, Region,
    SolverReport, SolverStats, SCHEMA_VERSION,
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

/// The problem specification as JSON and its hash ([`crate::hash::problem_hash`], the one
/// definition that every load and `tessera verify` check).
pub fn problem_identity(problem: &Problem) -> (serde_json::Value, String) {
    let value = serde_json::to_value(&problem.spec).unwrap_or(serde_json::Value::Null);
    let hash = crate::hash::problem_hash(&value);
    (value, hash)
}

/// The solver's options of a synthesis run.
pub(crate) fn solver_options(options: &SynthOptions) -> SolverOptions {
    SolverOptions {
        tolerances: options.tolerances.clone().unwrap_or_default(),
        time_limit_seconds: options.time_limit_seconds,
        region_limit: options.region_limit,
        progress: options.progress,
        independent_regions: false,
    }
}

/// The solver's options of a linear problem's single mpQP: its regions independent of the
/// order they are found in, so that a run in shards does the same work
/// ([`SolverOptions::independent_regions`]).
pub(crate) fn linear_solver_options(options: &SynthOptions) -> SolverOptions {
    SolverOptions {
        independent_regions: true,
        ..solver_options(options)
    }
}

pub fn synthesize(problem: &Problem, options: &SynthOptions) -> Result<Artifact, SynthError> {
    if let ProblemKind::Cftoc(c) = &problem.kind {
        if !c.is_linear() {
            return synthesize_pwa(problem, c, options, &solver_options(options));
        }
    }
    let mpqp = crate::condense::condense_problem(problem);
    let solution = solver::solve(&mpqp, &linear_solver_options(options))?;
    package_linear(problem, &mpqp, options, &solution)
}

/// The artifact (and its tree) of a linear problem's solution: what a single run and a merge
/// of shards share, so that both write the same bytes.
pub(crate) fn package_linear(
    problem: &Problem,
    mpqp: &crate::mpqp::MpQp,
    options: &SynthOptions,
    solution: &solver::Solution,
) -> Result<Artifact, SynthError> {
    let regions: Vec<(Vec<usize>, &SolvedRegion)> =
        solution.regions.iter().map(|r| (Vec::new(), r)).collect();
    let artifact = package(
        problem,
        mpqp,
        options,
        &regions,
        &solution.counters,
        &solution.tolerances,
        solution.conditioning.clone(),
        None,
    );
    with_tree(artifact, options)
}

/// Adds the search tree (within the budget of `options.tree`), then seals the artifact
/// ([`Artifact::seal`]): from here on, a change of any part is detected on load.
fn with_tree(mut artifact: Artifact, options: &SynthOptions) -> Result<Artifact, SynthError> {
    if !options.skip_tree {
        let tree_options = TreeOptions {
            progress: options.progress,
            ..options.tree.clone().unwrap_or_default()
        };
        artifact.tree = Some(build_tree(&artifact, &tree_options)?);
    }
    artifact.seal();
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
    package_pwa(problem, c, options, solver_options, &solution)
}

/// The artifact (and its tree) of a PWA solution: what a single run and a merge of shards
/// share, so that both write the same bytes.
pub(crate) fn package_pwa(
    problem: &Problem,
    c: &crate::problem::Cftoc,
    options: &SynthOptions,
    solver_options: &SolverOptions,
    solution: &crate::pwa::PwaSolution,
) -> Result<Artifact, SynthError> {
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
    // In parallel: building the rows is allocation-bound, and on problems with hundreds of
    // thousands of regions it is a noticeable part of the synthesis when done serially;
    // collected in order, so the artifact does not depend on the number of threads.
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
        content_hash: ContentHash::default(),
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
/// borrows the representatives where they are: cloning every representative law costs seconds
/// and a gigabyte on problems with hundreds of thousands of regions.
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

/// A matrix row by row (the artifact's and the shard parts' form).
pub(crate) fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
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
