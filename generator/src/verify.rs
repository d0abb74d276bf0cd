//! `tessera verify`: sampling the artifact against the oracle.
//!
//! Two families of sample states, all drawn deterministically from `VerifyOptions::seed`:
//!
//! * **random**: uniform in the bounding box of the feasible parameter set
//!   ([`crate::oracle::feasible_box`]; the domain box if that fails), until `samples` feasible
//!   ones are found or `samples · max_tries_factor` have been drawn. Infeasible draws are tested
//!   too (they must evaluate to `outside`).
//! * **facet**: for every region and every half-space row, a point on the facet (the Chebyshev
//!   centre projected onto the facet hyperplane; if that projection leaves the region, the
//!   Chebyshev centre of the facet itself, from an LP; if that fails, the point where the segment
//!   from the centre toward the projection leaves the region), then that point stepped by
//!   ∓δ along the unit normal: one just inside, one just outside. δ = `facet_step · scale`.
//!
//! `scale = max(1, largest |domain bound|)`, as in [`crate::evaluate::containment_tolerance`].
//!
//! At every sample the explicit law ([`crate::evaluate::evaluate`]) is compared with the online
//! oracle ([`crate::oracle`]). What counts (β = `boundary_tolerance`):
//!
//! * **hole**: the oracle finds an optimum, the explicit law says `outside`, θ is in the domain,
//!   and neither excuse applies: (1) *near-infeasible*: the oracle with every inequality's
//!   right-hand side tightened by β·max(1, |rhs_i|) finds no optimum (θ is within β of the
//!   boundary of the feasible set); (2) *near-region*: some region's largest half-space violation
//!   at θ is ≤ β·scale (θ is within about β·scale of a region, i.e. in a crack thinner than that).
//!   Excused states are counted separately (`holes_excused_*`), never silently dropped.
//! * **false inside**: the explicit law returns an input, the oracle says infeasible, and the
//!   oracle with every inequality relaxed by β·max(1, |rhs_i|) says infeasible too (excused
//!   states, within β of feasible, are counted in `false_inside_excused`).
//! * **overlap** (only for artifacts with `overlapping = false`): θ lies in two or more regions
//!   (within the evaluator's containment tolerance) whose laws at θ differ by more than
//!   `max_input_error` in some entry.
//! * **tree mismatch** (artifacts with a search tree): the tree, which the generated code walks,
//!   gives another status than the sequential search, or inputs more than [`TREE_AGREEMENT`]
//!   apart. This is what certifies a forest too large for the differential tests' generated code.
//!   On an overlapping artifact a *tie* is not a mismatch: the tree's law is that of another
//!   region that contains θ (within the containment tolerance) and whose value at θ is within
//!   `max_value_gap` of the sequential search's winner, or a region on the far side of a jump
//!   that θ lies on within the containment tolerance: every region of lower value holds θ only
//!   within the tolerance, not strictly (the tree's splits are exact and can see one side
//!   only). Both kinds are counted as `tree_ties`.
//! * **input error**: max over samples where both answer of ‖u_explicit − u_online‖∞ (absolute,
//!   in the output's units).
//! * **value gap**: max over the same samples of (V_explicit(θ) − J_online(θ)) / max(1, |J_online|),
//!   how far the explicit law's cost lies *above* the online optimum (the issue's criterion). The
//!   other sign is reported as `max_value_below_online` and does not fail the check: at a state
//!   inside a region the explicit cost is that of a KKT point of one mode sequence's QP, so an
//!   online optimum above it is the online solver's inaccuracy (clarabel on the paper-literal
//!   quadrotor, cond(H) ≈ 5e8, is 2e-6 relative above the KKT point at some states); the input
//!   error, two-sided, still bounds how far the two solutions differ.
//! * **excused errors**: a state whose input error or value gap exceeds its tolerance is
//!   excused *near a region* in two cases, the PWA counterparts of a hole excused near a
//!   region. (1) *At a jump*: θ lies within β·scale of the boundary of the region whose law the
//!   evaluator used (largest half-space violation ≥ −β·scale) and a region within β·scale of θ
//!   carries the online optimum there (its law within `max_input_error` of u_online, its value
//!   within `max_value_gap` of J_online). Where a PWA value function jumps, the containment
//!   tolerance admits a state just outside the cheaper side, whose online problem is
//!   infeasible there. (2) *In a thin crack*: θ lies in no region of the online optimum's mode
//!   sequence but within β·scale of one (more than the containment tolerance outside it): a
//!   crack in that sequence's own partition thinner than β·scale (the solver keeps no critical
//!   region thinner than `min_radius`), covered by a costlier sequence's region. Without the
//!   overlap it would be a hole excused near a region. A wrong region that contains θ deeply,
//!   over a region of the optimal sequence that contains θ too, is never excused. Excused
//!   states are counted (`errors_excused_near_region`) and kept as examples, not added to the
//!   maxima or to `compared`.
//!
//! The report passes when the problem hash matches, there are no holes, no false insides, no
//! overlaps, no oracle failures, at least one feasible sample (unless the artifact has no
//! region), input error ≤ `max_input_error` and value gap ≤ `max_value_gap`.

use rayon::prelude::*;
use serde::Serialize;

use crate::artifact::{Artifact, ArtifactKind, Region};
use crate::evaluate::{self, Evaluation};
use crate::oracle::{Online, OracleError, OracleResult};
use crate::problem::{Problem, ProblemKind};
use crate::rng::SplitMix64;

/// Feasible random samples wanted by default.
pub const DEFAULT_SAMPLES: usize = 1000;
/// Default seed of the sample generator.
pub const DEFAULT_SEED: u64 = 0x7e55_e4a5_eed0_0001;
/// Default bound on ‖u_explicit − u_online‖∞ (absolute).
pub const DEFAULT_MAX_INPUT_ERROR: f64 = 1e-6;
/// Default bound on the relative value gap (V − J) / max(1, |J|).
pub const DEFAULT_MAX_VALUE_GAP: f64 = 1e-6;
/// Default facet step δ relative to the domain scale.
pub const DEFAULT_FACET_STEP: f64 = 1e-6;
/// Default boundary tolerance β (see the module docs); smaller than the facet step so that a
/// point stepped outside a facet is never excused as "near a region".
pub const DEFAULT_BOUNDARY_TOLERANCE: f64 = 1e-7;
/// Random draws allowed per wanted feasible sample.
pub const DEFAULT_MAX_TRIES_FACTOR: usize = 100;
/// Near-region samples lie within this many Chebyshev radii (per axis) of a region's centre.
pub const NEAR_REGION_SPREAD: f64 = 5.0;
/// Seed offset of the near-region draws, so that adding them leaves the random draws unchanged.
const NEAR_REGION_SEED: u64 = 0x6e65_6172_7265_6769;
/// Most feasible random samples (`--samples`) and most near-region samples (`--near-regions`)
/// one run takes: every state is held in memory with its oracle answer (a few hundred bytes),
/// so 1e7 is gigabytes and hours; a larger count is a typo. A longer verification runs in
/// pieces with `--part K/N`.
pub const MAX_SAMPLES: usize = 10_000_000;

/// The options' counts within [`MAX_SAMPLES`], or the error naming the flag and the fix.
pub fn check_options(options: &VerifyOptions) -> Result<(), String> {
    for (flag, n) in [
        ("--samples", options.samples),
        ("--near-regions", options.near_region_samples),
    ] {
        if n > MAX_SAMPLES {
            return Err(format!(
                "{flag} {n}: more than {MAX_SAMPLES} states in one run (each is held in memory \
                 with its online solution); fix: at most {MAX_SAMPLES}, and split a longer \
                 verification with --part K/N"
            ));
        }
    }
    Ok(())
}

/// How many example states of each kind of failure the report keeps.
pub const EXAMPLES_KEPT: usize = 10;

#[derive(Clone, Debug, Serialize)]
pub struct VerifyOptions {
    /// Feasible random samples wanted.
    pub samples: usize,
    pub seed: u64,
    /// Threshold on ‖u_explicit − u_online‖∞.
    pub max_input_error: f64,
    /// Threshold on |V − J| / max(1, |J|).
    pub max_value_gap: f64,
    /// δ / scale for the facet samples.
    pub facet_step: f64,
    /// β (see the module docs).
    pub boundary_tolerance: f64,
    /// Random draws are capped at `samples · max_tries_factor`.
    pub max_tries_factor: usize,
    /// Sample both sides of every facet of every region.
    pub facet_samples: bool,
    /// States drawn around randomly chosen regions (uniform in the box of half-width
    /// [`NEAR_REGION_SPREAD`] Chebyshev radii about the centre, clipped to the domain): where
    /// the feasible set is a sliver of the domain box (the paper-literal PWA quadrotor: 0.3 % of
    /// the random draws are feasible) these test the law where it is defined, the cracks
    /// between regions and the parts of the feasible set next to them.
    pub near_region_samples: usize,
    /// `Some((k, n))`: part k of n (0 ≤ k < n) of the run, so that a long verification can run
    /// in pieces: the random samples belong to part 0 (they are drawn until enough are
    /// feasible), the facet and near-region samples to the part of their index mod n. The
    /// states are the whole run's, so the parts together test exactly what one run tests, and
    /// the run passes when every part passes.
    pub part: Option<(usize, usize)>,
}

impl Default for VerifyOptions {
    fn default() -> Self {
        Self {
            samples: DEFAULT_SAMPLES,
            seed: DEFAULT_SEED,
            max_input_error: DEFAULT_MAX_INPUT_ERROR,
            max_value_gap: DEFAULT_MAX_VALUE_GAP,
            facet_step: DEFAULT_FACET_STEP,
            boundary_tolerance: DEFAULT_BOUNDARY_TOLERANCE,
            max_tries_factor: DEFAULT_MAX_TRIES_FACTOR,
            facet_samples: true,
            near_region_samples: 0,
            part: None,
        }
    }
}

/// Where a sample came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SampleSource {
    Random { index: usize },
    FacetInside { region: usize, row: usize },
    FacetOutside { region: usize, row: usize },
    NearRegion { region: usize },
}

/// One state of interest.
#[derive(Clone, Debug, Serialize)]
pub struct SampleReport {
    pub theta: Vec<f64>,
    pub source: SampleSource,
    /// Region the explicit law used, if any.
    pub region: Option<usize>,
    /// The measured quantity (error, gap) or 0 for hole/false-inside examples.
    pub value: f64,
    /// Extra detail (the oracle's message, the two overlapping regions, …).
    #[serde(skip_serializing_if = "String::is_empty")]
    pub detail: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct HashCheck {
    pub ok: bool,
    /// `problem_hash` as stored in the artifact.
    pub stored: String,
    /// Recomputed from the artifact's embedded `problem`.
    pub embedded: String,
    /// Computed from the problem being verified against (its spec).
    pub given: String,
    pub message: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct VerifyReport {
    pub passed: bool,
    /// Every reason `passed` is false, in words.
    pub failures: Vec<String>,
    pub options: VerifyOptions,
    pub hash: HashCheck,
    /// The box random samples were drawn from.
    pub sample_box_min: Vec<f64>,
    pub sample_box_max: Vec<f64>,
    /// Why the box is the domain box instead of the feasible bounding box, if it is.
    #[serde(skip_serializing_if = "String::is_empty")]
    pub sample_box_note: String,
    pub random_tries: usize,
    pub random_feasible: usize,
    pub facet_samples: usize,
    pub near_region_samples: usize,
    /// All states tested (random tries + facet samples + near-region samples).
    pub samples_tested: usize,
    pub explicit_ok: usize,
    pub explicit_outside: usize,
    pub oracle_optimal: usize,
    pub oracle_infeasible: usize,
    pub outside_domain: usize,
    /// States where both the explicit law and the oracle answered (compared).
    pub compared: usize,
    pub max_input_error: f64,
    pub max_input_error_at: Option<SampleReport>,
    /// States whose input error exceeds `max_input_error` (the first [`EXAMPLES_KEPT`]).
    pub input_error_examples: Vec<SampleReport>,
    pub max_value_gap: f64,
    pub max_value_gap_at: Option<SampleReport>,
    /// States whose value gap exceeds `max_value_gap` (the first [`EXAMPLES_KEPT`]).
    pub value_gap_examples: Vec<SampleReport>,
    /// States where the input error or the value gap exceeded its tolerance and an excuse of
    /// the module docs applies (at a jump, or in a thin crack of the optimal sequence); not in
    /// the maxima above, not in `compared`.
    pub errors_excused_near_region: usize,
    pub error_excused_examples: Vec<SampleReport>,
    /// Largest (J_online − V_explicit) / max(1, |J_online|): information, not a failure.
    pub max_value_below_online: f64,
    pub max_value_below_online_at: Option<SampleReport>,
    pub holes: usize,
    pub holes_excused_near_infeasible: usize,
    pub holes_excused_near_region: usize,
    pub hole_examples: Vec<SampleReport>,
    pub false_inside: usize,
    pub false_inside_excused: usize,
    pub false_inside_examples: Vec<SampleReport>,
    pub overlaps: usize,
    pub overlap_examples: Vec<SampleReport>,
    /// States where the artifact's search tree disagrees with the sequential search: another
    /// status, or inputs more than [`TREE_AGREEMENT`] apart (0 without a tree).
    pub tree_mismatches: usize,
    pub tree_mismatch_examples: Vec<SampleReport>,
    /// States where the tree took another candidate than the sequential search that is correct
    /// too: of equal value to `max_value_gap` and containing θ, or beyond a jump that θ lies on
    /// within the containment tolerance (overlapping artifacts; not mismatches; module docs).
    pub tree_ties: usize,
    pub tree_tie_examples: Vec<SampleReport>,
    pub oracle_failures: usize,
    pub oracle_failure_examples: Vec<SampleReport>,
}

pub use crate::hash::{canonical_json, problem_hash};

/// Rebuilds the validated problem from the spec embedded in an artifact.
pub fn problem_from_artifact(artifact: &Artifact) -> Result<Problem, String> {
    problem_from_spec(&artifact.problem).map_err(|e| {
        format!("{e} (pass the problem file with --problem, or regenerate the artifact)")
    })
}

/// Validates a problem specification as artifacts (and shard parts) embed it.
pub fn problem_from_spec(spec: &serde_json::Value) -> Result<Problem, String> {
    let spec: crate::problem::ProblemSpec = serde_json::from_value(spec.clone())
        .map_err(|e| format!("the embedded `problem` is not a valid problem specification: {e}"))?;
    crate::problem::validate::validate(spec)
        .map_err(|e| format!("the embedded problem does not validate: {e}"))
}

fn check_hash(artifact: &Artifact, problem: &Problem) -> HashCheck {
    let embedded = problem_hash(&artifact.problem);
    let given = match serde_json::to_value(&problem.spec) {
        Ok(v) => problem_hash(&v),
        Err(e) => format!("(problem spec does not serialise: {e})"),
    };
    let stored = artifact.problem_hash.clone();
    let mut message = Vec::new();
    if stored != embedded {
        message.push(format!(
            "the artifact's problem_hash {stored} does not match its embedded problem ({embedded}): the file was edited or is corrupt; regenerate it with `tessera synth`"
        ));
    }
    if given != embedded {
        message.push(format!(
            "the artifact was solved for a different problem (embedded {embedded}, given {given}); regenerate it with `tessera synth` or pass the problem it was built from"
        ));
    }
    HashCheck {
        ok: message.is_empty(),
        stored,
        embedded,
        given,
        message: message.join("; "),
    }
}

/// The parameter box synthesis partitions: [x(0) domain; parameter ranges] of a CFTOC,
/// `theta_min` / `theta_max` of a raw mpQP (what `synth` stores as the artifact's `domain`).
pub fn problem_box(problem: &Problem) -> (Vec<f64>, Vec<f64>) {
    match &problem.kind {
        ProblemKind::Cftoc(c) => (
            c.theta_min().iter().copied().collect(),
            c.theta_max().iter().copied().collect(),
        ),
        ProblemKind::MpQp(m) => (
            m.theta_min.iter().copied().collect(),
            m.theta_max.iter().copied().collect(),
        ),
    }
}

fn scale_of(artifact: &Artifact) -> f64 {
    artifact
        .domain
        .min
        .iter()
        .chain(&artifact.domain.max)
        .fold(1.0_f64, |m, v| m.max(v.abs()))
}

struct Sample {
    theta: Vec<f64>,
    source: SampleSource,
    oracle: Option<Result<OracleResult, OracleError>>,
}

#[derive(Default)]
struct Outcome {
    explicit_ok: bool,
    explicit_outside: bool,
    region: Option<usize>,
    oracle_optimal: bool,
    oracle_infeasible: bool,
    outside_domain: bool,
    oracle_failure: Option<String>,
    input_error: Option<f64>,
    value_gap: Option<f64>,
    value_below_online: Option<f64>,
    hole: bool,
    hole_excused_infeasible: bool,
    hole_excused_region: bool,
    false_inside: bool,
    false_inside_excused: bool,
    overlap: Option<String>,
    tree_mismatch: Option<String>,
    tree_tie: Option<String>,
    /// Why an input error or value gap over the tolerance was excused (near a region).
    error_excused: Option<String>,
}

/// Verifies `artifact` against `problem` by sampling; never panics on inconsistent input (the
/// inconsistency becomes a failure in the report).
// `!(x <= tol)` on purpose: a NaN error must fail.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn verify(artifact: &Artifact, problem: &Problem, options: &VerifyOptions) -> VerifyReport {
    let hash = check_hash(artifact, problem);
    let mut report = VerifyReport {
        passed: false,
        failures: Vec::new(),
        options: options.clone(),
        hash,
        sample_box_min: artifact.domain.min.clone(),
        sample_box_max: artifact.domain.max.clone(),
        sample_box_note: String::new(),
        random_tries: 0,
        random_feasible: 0,
        facet_samples: 0,
        near_region_samples: 0,
        samples_tested: 0,
        explicit_ok: 0,
        explicit_outside: 0,
        oracle_optimal: 0,
        oracle_infeasible: 0,
        outside_domain: 0,
        compared: 0,
        max_input_error: 0.0,
        max_input_error_at: None,
        input_error_examples: Vec::new(),
        max_value_gap: 0.0,
        max_value_gap_at: None,
        value_gap_examples: Vec::new(),
        errors_excused_near_region: 0,
        error_excused_examples: Vec::new(),
        max_value_below_online: 0.0,
        max_value_below_online_at: None,
        holes: 0,
        holes_excused_near_infeasible: 0,
        holes_excused_near_region: 0,
        hole_examples: Vec::new(),
        false_inside: 0,
        false_inside_excused: 0,
        false_inside_examples: Vec::new(),
        overlaps: 0,
        overlap_examples: Vec::new(),
        tree_mismatches: 0,
        tree_mismatch_examples: Vec::new(),
        tree_ties: 0,
        tree_tie_examples: Vec::new(),
        oracle_failures: 0,
        oracle_failure_examples: Vec::new(),
    };
    if !report.hash.ok {
        report.failures.push(report.hash.message.clone());
    }
    if let Err(e) = check_options(options) {
        report.failures.push(e);
        return report;
    }
    if let Err(e) = artifact.check() {
        report.failures.push(e.to_string());
        return report;
    }
    let pqp = match Online::from_problem(problem) {
        Ok(p) => p,
        Err(e) => {
            report
                .failures
                .push(format!("cannot build the oracle: {e}"));
            return report;
        }
    };
    let d = &artifact.dimensions;
    let expected_kind = match problem.kind {
        ProblemKind::Cftoc(_) => ArtifactKind::Cftoc,
        ProblemKind::MpQp(_) => ArtifactKind::Mpqp,
    };
    if d.ntheta != pqp.p() || d.nout != pqp.nout() || artifact.kind != expected_kind {
        report.failures.push(format!(
            "artifact and problem disagree: artifact is {:?} with θ of length {} and {} outputs, the problem is {:?} with θ of length {} and {} outputs",
            artifact.kind, d.ntheta, d.nout, expected_kind, pqp.p(), pqp.nout()
        ));
        return report;
    }
    // The domain is what every evaluator tests first (outside or not), so it must be the
    // problem's box exactly as synthesis copied it, not only self-consistent.
    let (box_min, box_max) = problem_box(problem);
    if artifact.domain.min != box_min || artifact.domain.max != box_max {
        report.failures.push(format!(
            "the artifact's domain (min {:?}, max {:?}) is not the problem's parameter box (min {box_min:?}, max {box_max:?}): the file was edited after synthesis or solved for another box; re-run `tessera synth`",
            artifact.domain.min, artifact.domain.max
        ));
        return report;
    }
    let scale = scale_of(artifact);

    // (a) Random samples in the feasible bounding box.
    let (lo, hi) = match pqp.feasible_box() {
        Ok(b) => b,
        Err(e) => {
            report.sample_box_note =
                format!("feasible bounding box failed ({e}); sampling the domain box");
            (artifact.domain.min.clone(), artifact.domain.max.clone())
        }
    };
    report.sample_box_min = lo.clone();
    report.sample_box_max = hi.clone();
    if let Some((k, n)) = options.part {
        if n == 0 || k >= n {
            report.failures.push(format!(
                "part {k} of {n}: the part must be K/N with 0 ≤ K < N (e.g. --part 0/4)"
            ));
            return report;
        }
    }
    let (part, parts) = options.part.unwrap_or((0, 1));
    let mut rng = SplitMix64::new(options.seed);
    let cap = if part == 0 {
        options
            .samples
            .saturating_mul(options.max_tries_factor.max(1))
    } else {
        0
    };
    let mut samples: Vec<Sample> = Vec::new();
    let mut feasible = 0usize;
    let mut tries = 0usize;
    while feasible < options.samples && tries < cap {
        // (Parts other than 0 have cap 0: the random samples are part 0's.)
        let batch = (2 * (options.samples - feasible))
            .clamp(64, 4096)
            .min(cap - tries);
        let thetas: Vec<Vec<f64>> = (0..batch)
            .map(|_| lo.iter().zip(&hi).map(|(l, h)| rng.range(*l, *h)).collect())
            .collect();
        let results: Vec<_> = thetas.par_iter().map(|t| pqp.solve_at(t)).collect();
        for (theta, result) in thetas.into_iter().zip(results) {
            if feasible >= options.samples {
                break;
            }
            if matches!(result, Ok(OracleResult::Optimal { .. })) {
                feasible += 1;
            }
            samples.push(Sample {
                theta,
                source: SampleSource::Random { index: tries },
                oracle: Some(result),
            });
            tries += 1;
        }
    }
    report.random_tries = tries;
    report.random_feasible = feasible;

    // Facet and near-region samples belong to the part of their index mod `parts`; every
    // state is still generated (the near-region RNG runs through all of them), so each part's
    // states are the whole run's.
    let mut index = 0usize;
    let mut in_part = || {
        index += 1;
        (index - 1) % parts == part
    };
    // (b) Both sides of every facet.
    if options.facet_samples {
        let delta = options.facet_step * scale;
        for (r, region) in artifact.regions.iter().enumerate() {
            for j in 0..region.a.len() {
                let Some(point) =
                    facet_point(region, j, &artifact.domain.min, &artifact.domain.max)
                else {
                    continue;
                };
                let norm = region.a[j]
                    .iter()
                    .map(|v| v * v)
                    .sum::<f64>()
                    .sqrt()
                    .max(f64::MIN_POSITIVE);
                for (sign, source) in [
                    (-1.0, SampleSource::FacetInside { region: r, row: j }),
                    (1.0, SampleSource::FacetOutside { region: r, row: j }),
                ] {
                    if !in_part() {
                        continue;
                    }
                    let theta = point
                        .iter()
                        .zip(&region.a[j])
                        .map(|(p, a)| p + sign * delta * a / norm)
                        .collect();
                    samples.push(Sample {
                        theta,
                        source,
                        oracle: None,
                    });
                    report.facet_samples += 1;
                }
            }
        }
    }
    // (c) Around randomly chosen regions.
    if !artifact.regions.is_empty() {
        let mut rng = SplitMix64::new(options.seed ^ NEAR_REGION_SEED);
        for _ in 0..options.near_region_samples {
            let r = rng.below(artifact.regions.len());
            let region = &artifact.regions[r];
            let reach = NEAR_REGION_SPREAD * region.radius * rng.uniform();
            let theta = region
                .center
                .iter()
                .zip(artifact.domain.min.iter().zip(&artifact.domain.max))
                .map(|(c, (l, h))| (c + reach * rng.range(-1.0, 1.0)).clamp(*l, *h))
                .collect();
            if !in_part() {
                continue;
            }
            samples.push(Sample {
                theta,
                source: SampleSource::NearRegion { region: r },
                oracle: None,
            });
            report.near_region_samples += 1;
        }
    }
    report.samples_tested = samples.len();

    let beta = options.boundary_tolerance;
    let containment = evaluate::containment_tolerance(artifact);
    let search = evaluate::SequentialSearch::new(artifact);
    let outcomes: Vec<Outcome> = samples
        .par_iter()
        .map(|s| {
            let oracle = match &s.oracle {
                Some(r) => r.clone(),
                None => pqp.solve_at(&s.theta),
            };
            assess(&search, &pqp, s, oracle, beta, scale, containment, options)
        })
        .collect();

    for (s, o) in samples.iter().zip(&outcomes) {
        let example = |value: f64, detail: String| SampleReport {
            theta: s.theta.clone(),
            source: s.source.clone(),
            region: o.region,
            value,
            detail,
        };
        report.explicit_ok += usize::from(o.explicit_ok);
        report.explicit_outside += usize::from(o.explicit_outside);
        report.oracle_optimal += usize::from(o.oracle_optimal);
        report.oracle_infeasible += usize::from(o.oracle_infeasible);
        report.outside_domain += usize::from(o.outside_domain);
        if let Some(msg) = &o.oracle_failure {
            tally(
                &mut report.oracle_failures,
                &mut report.oracle_failure_examples,
                || example(0.0, msg.clone()),
            );
        }
        if let Some(e) = o.input_error {
            report.compared += 1;
            if e > report.max_input_error || (report.max_input_error_at.is_none() && e.is_finite())
            {
                report.max_input_error = e;
                report.max_input_error_at = Some(example(e, String::new()));
            }
            if !(e <= options.max_input_error) {
                keep(&mut report.input_error_examples, || {
                    example(e, String::new())
                });
            }
        }
        if let Some(g) = o.value_gap {
            if g > report.max_value_gap || (report.max_value_gap_at.is_none() && g.is_finite()) {
                report.max_value_gap = g;
                report.max_value_gap_at = Some(example(g, String::new()));
            }
            if !(g <= options.max_value_gap) {
                keep(&mut report.value_gap_examples, || example(g, String::new()));
            }
        }
        if let Some(g) = o.value_below_online {
            if g > report.max_value_below_online {
                report.max_value_below_online = g;
                report.max_value_below_online_at = Some(example(g, String::new()));
            }
        }
        report.holes_excused_near_infeasible += usize::from(o.hole_excused_infeasible);
        report.holes_excused_near_region += usize::from(o.hole_excused_region);
        if o.hole {
            tally(&mut report.holes, &mut report.hole_examples, || {
                example(0.0, String::new())
            });
        }
        report.false_inside_excused += usize::from(o.false_inside_excused);
        if o.false_inside {
            tally(
                &mut report.false_inside,
                &mut report.false_inside_examples,
                || example(0.0, String::new()),
            );
        }
        let detailed = [
            (
                &o.error_excused,
                &mut report.errors_excused_near_region,
                &mut report.error_excused_examples,
            ),
            (
                &o.overlap,
                &mut report.overlaps,
                &mut report.overlap_examples,
            ),
            (
                &o.tree_tie,
                &mut report.tree_ties,
                &mut report.tree_tie_examples,
            ),
            (
                &o.tree_mismatch,
                &mut report.tree_mismatches,
                &mut report.tree_mismatch_examples,
            ),
        ];
        for (detail, count, examples) in detailed {
            if let Some(detail) = detail {
                tally(count, examples, || example(0.0, detail.clone()));
            }
        }
    }

    let f = &mut report.failures;
    if report.holes > 0 {
        f.push(format!(
            "{} hole(s): feasible states where the explicit law says outside",
            report.holes
        ));
    }
    if report.false_inside > 0 {
        f.push(format!(
            "{} false inside: infeasible states where the explicit law returns an input",
            report.false_inside
        ));
    }
    if report.overlaps > 0 {
        f.push(format!(
            "{} overlap(s): states in two regions with different laws",
            report.overlaps
        ));
    }
    if report.tree_mismatches > 0 {
        f.push(format!(
            "{} state(s) where the search tree disagrees with the sequential search over the regions",
            report.tree_mismatches
        ));
    }
    if report.oracle_failures > 0 {
        f.push(format!(
            "{} oracle failure(s): those states could not be checked",
            report.oracle_failures
        ));
    }
    if !(report.max_input_error <= options.max_input_error) {
        f.push(format!(
            "max input error {:e} exceeds the tolerance {:e}",
            report.max_input_error, options.max_input_error
        ));
    }
    if !(report.max_value_gap <= options.max_value_gap) {
        f.push(format!(
            "max relative value gap {:e} exceeds the tolerance {:e}",
            report.max_value_gap, options.max_value_gap
        ));
    }
    if report.random_feasible == 0
        && !artifact.regions.is_empty()
        && options.samples > 0
        && options.part.is_none_or(|(k, _)| k == 0)
    {
        f.push(format!(
            "no feasible random sample in {} tries: nothing was compared (raise --samples)",
            report.random_tries
        ));
    }
    report.passed = report.failures.is_empty();
    report
}

#[allow(clippy::too_many_arguments)]
// `!(x <= tol)` on purpose: a NaN error must fail.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn assess(
    search: &evaluate::SequentialSearch,
    pqp: &Online,
    s: &Sample,
    oracle: Result<OracleResult, OracleError>,
    beta: f64,
    scale: f64,
    containment: f64,
    options: &VerifyOptions,
) -> Outcome {
    let mut o = Outcome::default();
    let artifact = search.artifact();
    let explicit = match search.evaluate(&s.theta) {
        Ok(e) => e,
        Err(e) => {
            o.oracle_failure = Some(format!("evaluator: {e}"));
            return o;
        }
    };
    match tree_disagreement(artifact, &s.theta, &explicit, containment, options) {
        TreeCheck::Agrees => {}
        TreeCheck::Tie(why) => o.tree_tie = Some(why),
        TreeCheck::Differs(why) => o.tree_mismatch = Some(why),
    }
    let oracle = match oracle {
        Ok(r) => r,
        Err(e) => {
            o.oracle_failure = Some(e.to_string());
            return o;
        }
    };
    match &explicit {
        Evaluation::Ok { region, .. } => {
            o.explicit_ok = true;
            o.region = Some(*region);
        }
        Evaluation::Outside => o.explicit_outside = true,
        Evaluation::NonFinite => {}
    }
    match (&explicit, &oracle) {
        (_, OracleResult::OutsideDomain) => o.outside_domain = true,
        (Evaluation::Ok { region, output }, OracleResult::Optimal { u0, cost, .. }) => {
            o.oracle_optimal = true;
            let err = max_abs_diff(output, u0);
            let relative = relative_to(artifact.regions[*region].value.at(&s.theta), *cost);
            let wrong = !(err <= options.max_input_error) || !(relative <= options.max_value_gap);
            let near = wrong
                .then(|| {
                    let at = Answer { u0, cost: *cost };
                    excused_near_region(
                        artifact,
                        pqp,
                        &s.theta,
                        *region,
                        &at,
                        beta * scale,
                        containment,
                        options,
                    )
                })
                .flatten();
            if let Some(why) = near {
                o.error_excused = Some(format!(
                    "input error {err:e}, value gap {relative:e} with region {region}: {why}"
                ));
            } else {
                o.input_error = Some(err);
                o.value_gap = Some(relative.max(0.0));
                o.value_below_online = Some((-relative).max(0.0));
            }
        }
        (Evaluation::Outside, OracleResult::Optimal { .. }) => {
            o.oracle_optimal = true;
            match pqp.solve_at_shifted(&s.theta, -beta) {
                Ok(OracleResult::Optimal { .. }) => {
                    let nearest = artifact
                        .regions
                        .iter()
                        .map(|r| r.violation(&s.theta))
                        .fold(f64::INFINITY, f64::min);
                    if nearest <= beta * scale {
                        o.hole_excused_region = true;
                    } else {
                        o.hole = true;
                    }
                }
                Ok(_) => o.hole_excused_infeasible = true,
                Err(e) => o.oracle_failure = Some(format!("tightened re-check: {e}")),
            }
        }
        (Evaluation::Ok { .. }, OracleResult::Infeasible) => {
            o.oracle_infeasible = true;
            match pqp.solve_at_shifted(&s.theta, beta) {
                Ok(OracleResult::Optimal { .. }) => o.false_inside_excused = true,
                Ok(_) => o.false_inside = true,
                Err(e) => o.oracle_failure = Some(format!("relaxed re-check: {e}")),
            }
        }
        (_, OracleResult::Optimal { .. }) => o.oracle_optimal = true,
        (_, OracleResult::Infeasible) => o.oracle_infeasible = true,
    }
    if !artifact.overlapping && o.explicit_ok {
        let containing: Vec<usize> = artifact
            .regions
            .iter()
            .enumerate()
            .filter(|(_, r)| r.contains(&s.theta, containment))
            .map(|(i, _)| i)
            .collect();
        if let Some((&first, rest)) = containing.split_first() {
            let base = artifact.regions[first].law.apply(&s.theta);
            for &other in rest {
                let out = artifact.regions[other].law.apply(&s.theta);
                let diff = max_abs_diff(&base, &out);
                if diff > options.max_input_error {
                    o.overlap = Some(format!(
                        "regions {first} and {other} both contain θ; their laws differ by {diff:e}"
                    ));
                    break;
                }
            }
        }
    }
    o
}

/// Keeps an example while fewer than [`EXAMPLES_KEPT`] are kept.
fn keep(examples: &mut Vec<SampleReport>, example: impl FnOnce() -> SampleReport) {
    if examples.len() < EXAMPLES_KEPT {
        examples.push(example());
    }
}

/// Counts one state of a kind and keeps it as an example (see [`keep`]).
fn tally(
    count: &mut usize,
    examples: &mut Vec<SampleReport>,
    example: impl FnOnce() -> SampleReport,
) {
    *count += 1;
    keep(examples, example);
}

/// An answer at θ: an input and its cost.
struct Answer<'a> {
    u0: &'a [f64],
    cost: f64,
}

/// ‖a − b‖∞.
fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// (v − reference) / max(1, |reference|), the value gap's measure.
fn relative_to(v: f64, reference: f64) -> f64 {
    (v - reference) / reference.abs().max(1.0)
}

/// The first region within `reach` of θ (largest half-space violation ≤ `reach`) whose law at θ
/// is within `input_tolerance` of the answer's input and whose value is within `max_value_gap`
/// (relative) of its cost.
fn region_carrying(
    artifact: &Artifact,
    theta: &[f64],
    answer: &Answer,
    reach: f64,
    input_tolerance: f64,
    options: &VerifyOptions,
) -> Option<usize> {
    artifact.regions.iter().position(|r| {
        r.contains(theta, reach)
            && relative_to(r.value.at(theta), answer.cost).abs() <= options.max_value_gap
            && max_abs_diff(&r.law.apply(theta), answer.u0) <= input_tolerance
    })
}

/// Whether the tree's answer `output` at θ is the sequential search's answer on the far side of
/// a boundary that θ lies on within the containment tolerance: the region of lowest value that
/// contains θ (within `containment`) and carries `output` (to [`TREE_AGREEMENT`]), when every
/// region of lower value (by more than `max_value_gap`) that contains θ does so only within the
/// tolerance (θ strictly outside it). Returns that region and how far θ lies outside the regions
/// passed over. The tree's splits are exact, so at such a θ it may see only one side of a jump
/// of an overlapping law (the edge of one sequence's feasible set); the region list sees both.
fn boundary_tie(
    artifact: &Artifact,
    theta: &[f64],
    output: &[f64],
    containment: f64,
    options: &VerifyOptions,
) -> Option<(usize, f64)> {
    let carrier = artifact
        .regions
        .iter()
        .enumerate()
        .filter(|(_, r)| {
            r.contains(theta, containment)
                && max_abs_diff(&r.law.apply(theta), output) <= TREE_AGREEMENT
        })
        .map(|(i, r)| (i, r.value.at(theta)))
        .min_by(|x, y| x.1.total_cmp(&y.1))?;
    let mut outside = 0.0_f64;
    for r in &artifact.regions {
        if !r.contains(theta, containment)
            || relative_to(r.value.at(theta), carrier.1) >= -options.max_value_gap
        {
            continue;
        }
        let violation = r.violation(theta);
        if !(violation > 0.0) {
            return None;
        }
        outside = outside.max(violation);
    }
    Some((carrier.0, outside))
}

/// Why a wrong answer at θ is excused near a region (see the module docs), if it is:
/// * *at a jump*: θ lies within `reach` of the boundary of the region used (largest half-space
///   violation ≥ −`reach`) and a region within `reach` of θ carries the online optimum (its
///   law within `max_input_error` of u0, its value within `max_value_gap` of the cost);
/// * *in a thin crack*: θ lies in no region of the online optimum's mode sequence but within
///   `reach` of one (more than `containment` and at most `reach` outside it): a crack of that
///   sequence's partition thinner than β·scale, where a hole would be excused.
///
/// A wrong region that contains θ deeply, over a region of the optimal sequence that contains
/// θ too, is never excused.
#[allow(clippy::too_many_arguments)]
fn excused_near_region(
    artifact: &Artifact,
    pqp: &Online,
    theta: &[f64],
    used: usize,
    at: &Answer,
    reach: f64,
    containment: f64,
    options: &VerifyOptions,
) -> Option<String> {
    let used = artifact.regions[used].violation(theta);
    if used >= -reach {
        let carrier = region_carrying(artifact, theta, at, reach, options.max_input_error, options);
        if let Some(c) = carrier {
            return Some(format!(
                "θ is {used:e} outside it, at a jump; the online optimum is region {c}'s, {:e} outside that",
                artifact.regions[c].violation(theta)
            ));
        }
    }
    // The sample's oracle answer kept no sequence; solving again for it costs one PWA solve,
    // only at the few states that reach this point.
    let Ok((_, Some(sequence))) = pqp.solve_with_sequence(theta) else {
        return None;
    };
    let nearest = artifact
        .regions
        .iter()
        .filter(|r| r.mode_sequence == sequence)
        .map(|r| r.violation(theta))
        .fold(f64::INFINITY, f64::min);
    (nearest > containment && nearest <= reach).then(|| {
        format!(
            "θ lies in a crack of the optimal sequence {sequence:?}'s partition, {nearest:e} outside its nearest region"
        )
    })
}

/// Largest |u_tree − u_sequential| allowed at a state both evaluate: the tree merges laws that
/// differ by at most `LAW_MERGE_TOLERANCE` (`tree::build`) over a region's bounding box, and the
/// generated code must match the reference to 1e-9 (the differential tests' bound).
pub const TREE_AGREEMENT: f64 = 1e-9;

/// How the artifact's search tree (what the generated code walks) compares with the sequential
/// search at θ.
enum TreeCheck {
    Agrees,
    /// Another law, of a region that contains θ too and whose value at θ is within
    /// `max_value_gap` of the sequential search's: two candidates of an overlapping artifact
    /// that tie to the verification's precision (at a facet between regions of one sequence,
    /// or where two sequences' values cross); either answer is optimal to that precision.
    Tie(String),
    Differs(String),
}

/// How the artifact's search tree (what the generated code walks) disagrees with the
/// sequential search at θ, if it does.
fn tree_disagreement(
    artifact: &Artifact,
    theta: &[f64],
    explicit: &Evaluation,
    containment: f64,
    options: &VerifyOptions,
) -> TreeCheck {
    let Some(tree) = artifact.tree.as_ref() else {
        return TreeCheck::Agrees;
    };
    let by_tree = match crate::tree::evaluate_tree(tree, &artifact.domain, theta) {
        Ok(e) => e,
        Err(e) => return TreeCheck::Differs(format!("the tree failed: {e}")),
    };
    match (&by_tree, explicit) {
        (Evaluation::Ok { output: a, .. }, Evaluation::Ok { output: b, region }) => {
            let diff = max_abs_diff(a, b);
            if diff <= TREE_AGREEMENT {
                return TreeCheck::Agrees;
            }
            let best = artifact.regions[*region].value.at(theta);
            let answer = Answer { u0: a, cost: best };
            let tie = artifact.overlapping.then(|| {
                region_carrying(
                    artifact,
                    theta,
                    &answer,
                    containment,
                    TREE_AGREEMENT,
                    options,
                )
            });
            if let Some(t) = tie.flatten() {
                return TreeCheck::Tie(format!(
                    "tree and sequential search inputs differ by {diff:e}: the tree took region {t}'s law, the sequential search region {region}'s; both contain θ, their values differ by {:e} relative",
                    relative_to(artifact.regions[t].value.at(theta), best).abs()
                ));
            }
            let boundary = artifact
                .overlapping
                .then(|| boundary_tie(artifact, theta, a, containment, options))
                .flatten();
            match boundary {
                Some((t, outside)) => TreeCheck::Tie(format!(
                    "tree and sequential search inputs differ by {diff:e}: the tree took region {t}'s law; every region of lower value that the sequential search could take (region {region}'s law) holds θ only within the containment tolerance, up to {outside:e} outside it: the law jumps at that boundary and either side is correct to the tolerance"
                )),
                None => TreeCheck::Differs(format!(
                    "tree and sequential search inputs differ by {diff:e}"
                )),
            }
        }
        (Evaluation::Outside, Evaluation::Outside)
        | (Evaluation::NonFinite, Evaluation::NonFinite) => TreeCheck::Agrees,
        (t, e) => TreeCheck::Differs(format!(
            "tree says {}, sequential search {}",
            status_word(t),
            status_word(e)
        )),
    }
}

fn status_word(e: &Evaluation) -> &'static str {
    match e {
        Evaluation::Ok { .. } => "ok",
        Evaluation::Outside => "outside",
        Evaluation::NonFinite => "non-finite",
    }
}

/// A point on facet `j` of `region` (see the module docs), or `None` when none can be found.
fn facet_point(region: &Region, j: usize, dmin: &[f64], dmax: &[f64]) -> Option<Vec<f64>> {
    let a = &region.a[j];
    let norm2: f64 = a.iter().map(|v| v * v).sum();
    if norm2 == 0.0 {
        return None;
    }
    let c = &region.center;
    let dist = (crate::artifact::dot(a, c) - region.b[j]) / norm2;
    let proj: Vec<f64> = c.iter().zip(a).map(|(ci, ai)| ci - dist * ai).collect();
    let others_violation = |p: &[f64]| {
        region
            .a
            .iter()
            .zip(&region.b)
            .enumerate()
            .filter(|(i, _)| *i != j)
            .map(|(_, (row, b))| crate::artifact::dot(row, p) - b)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    if others_violation(&proj) <= 0.0 {
        return Some(proj);
    }
    if let Some(p) = facet_chebyshev(region, j, dmin, dmax) {
        return Some(p);
    }
    // The segment from the centre toward the projection, up to where it leaves the region.
    let dir: Vec<f64> = proj.iter().zip(c).map(|(p, c)| p - c).collect();
    let mut t_max: f64 = 1.0;
    for (row, b) in region.a.iter().zip(&region.b) {
        let ad = crate::artifact::dot(row, &dir);
        if ad > 0.0 {
            t_max = t_max.min((b - crate::artifact::dot(row, c)) / ad);
        }
    }
    Some(
        c.iter()
            .zip(&dir)
            .map(|(c, d)| c + t_max.max(0.0) * d)
            .collect(),
    )
}

/// The Chebyshev centre of facet `j` within the facet's hyperplane (an LP over (θ, r) with
/// clarabel): maximise r s.t. a_j·θ = b_j, a_i·θ + r‖P a_i‖ ≤ b_i (i ≠ j, P the projection
/// onto the hyperplane), θ in the domain box, r ≤ the region's radius.
fn facet_chebyshev(region: &Region, j: usize, dmin: &[f64], dmax: &[f64]) -> Option<Vec<f64>> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
    };
    let p = region.center.len();
    let aj = &region.a[j];
    let nj2: f64 = aj.iter().map(|v| v * v).sum();
    let (mut ti, mut tj, mut tv, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    let mut push = |coeffs: &[(usize, f64)], rhs: f64, b: &mut Vec<f64>| {
        for &(c, v) in coeffs {
            if v != 0.0 {
                ti.push(row);
                tj.push(c);
                tv.push(v);
            }
        }
        b.push(rhs);
        row += 1;
    };
    let coeffs: Vec<(usize, f64)> = aj.iter().copied().enumerate().collect();
    push(&coeffs, region.b[j], &mut b);
    for (i, (ai, bi)) in region.a.iter().zip(&region.b).enumerate() {
        if i == j {
            continue;
        }
        let along = crate::artifact::dot(ai, aj) / nj2;
        let pn: f64 = ai
            .iter()
            .zip(aj)
            .map(|(x, y)| (x - along * y).powi(2))
            .sum::<f64>()
            .sqrt();
        let mut coeffs: Vec<(usize, f64)> = ai.iter().copied().enumerate().collect();
        coeffs.push((p, pn));
        push(&coeffs, *bi, &mut b);
    }
    for k in 0..p {
        push(&[(k, 1.0)], dmax[k], &mut b);
        push(&[(k, -1.0)], -dmin[k], &mut b);
    }
    push(&[(p, 1.0)], region.radius.max(0.0), &mut b);
    let m = b.len();
    let a = CscMatrix::new_from_triplets(m, p + 1, ti, tj, tv);
    let pm = CscMatrix::new_from_triplets(p + 1, p + 1, vec![], vec![], vec![]);
    let mut q = vec![0.0; p + 1];
    q[p] = -1.0;
    let cones = [ZeroConeT(1), NonnegativeConeT(m - 1)];
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&pm, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
    let x = &solver.solution.x;
    (solver.solution.status == SolverStatus::Solved && x[p] > 0.0).then(|| x[..p].to_vec())
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::artifact::*;
    use crate::oracle::tests::tiny_mpqp_problem;

    fn region(
        a: Vec<f64>,
        b: Vec<f64>,
        center: f64,
        radius: f64,
        gain: f64,
        offset: f64,
    ) -> Region {
        // Value of min ½z² + θz at z = gain·θ + offset: ½(gθ+o)² + θ(gθ+o).
        let (g, o) = (gain, offset);
        Region {
            a: a.into_iter().map(|v| vec![v]).collect(),
            b,
            center: vec![center],
            radius,
            law: AffineLaw {
                gain: vec![vec![g]],
                offset: vec![o],
            },
            z_law: None,
            value: QuadraticValue {
                quadratic: vec![vec![0.5 * g * g + g]],
                linear: vec![g * o + o],
                constant: 0.5 * o * o,
            },
            active_set: vec![],
            mode_sequence: vec![],
        }
    }

    /// The explicit solution of the tiny mpQP of `oracle::tests`.
    pub(crate) fn tiny_artifact() -> Artifact {
        let spec = serde_json::to_value(crate::problem::ProblemSpec::default()).unwrap();
        Artifact {
            schema_version: SCHEMA_VERSION,
            tool_version: "test".into(),
            problem_hash: problem_hash(&spec),
            content_hash: Default::default(),
            name: "tiny".into(),
            kind: ArtifactKind::Mpqp,
            problem: spec,
            dimensions: Dimensions {
                ntheta: 1,
                nout: 1,
                nz: 1,
                theta_names: vec!["t1".into()],
                output_names: vec!["z1".into()],
            },
            domain: BoxDomain {
                min: vec![-2.0],
                max: vec![2.0],
            },
            regions: vec![
                region(vec![1.0, -1.0], vec![-1.0, 2.0], -1.5, 0.5, 0.0, 1.0),
                region(vec![1.0, -1.0], vec![1.0, 1.0], 0.0, 1.0, -1.0, 0.0),
                region(vec![1.0, -1.0], vec![2.0, -1.0], 1.5, 0.5, 0.0, -1.0),
            ],
            overlapping: false,
            solver: SolverReport::default(),
            tree: None,
        }
    }

    fn quick() -> VerifyOptions {
        VerifyOptions {
            samples: 200,
            ..VerifyOptions::default()
        }
    }

    #[test]
    fn correct_artifact_passes() {
        let r = verify(&tiny_artifact(), &tiny_mpqp_problem(), &quick());
        assert!(r.passed, "{:?}", r.failures);
        assert_eq!(r.random_feasible, 200);
        assert_eq!(r.facet_samples, 12);
        assert!(r.max_input_error < 1e-9, "{}", r.max_input_error);
        assert!(r.max_value_gap < 1e-9, "{}", r.max_value_gap);
        // Deterministic.
        let again = verify(&tiny_artifact(), &tiny_mpqp_problem(), &quick());
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            serde_json::to_string(&again).unwrap()
        );
    }

    #[test]
    fn search_tree_is_checked_against_the_sequential_search() {
        let mut a = tiny_artifact();
        a.tree = Some(crate::tree::build_tree(&a, &Default::default()).unwrap());
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(r.passed, "{:?}", r.failures);
        assert_eq!(r.tree_mismatches, 0);
        // A tree whose law table no longer matches the regions: every state of that law differs.
        let tree = a.tree.as_mut().unwrap();
        tree.laws[0].offset[0] += 1e-6;
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(!r.passed);
        assert!(r.tree_mismatches > 0, "{:?}", r.failures);
        assert!(
            r.failures.iter().any(|f| f.contains("search tree")),
            "{:?}",
            r.failures
        );
        assert!(r.tree_mismatch_examples[0].detail.contains("differ by"));
    }

    #[test]
    fn tree_taking_a_tied_candidate_is_a_tie_not_a_mismatch() {
        // Overlapping: region 3 is region 1 of another sequence, its law 1e-7 off and its value
        // 1e-12 lower, so the sequential search takes it inside (−1, 1).
        let mut a = tiny_artifact();
        a.overlapping = true;
        let mut twin = a.regions[1].clone();
        twin.law.offset[0] = 1e-7;
        twin.value.constant -= 1e-12;
        twin.mode_sequence = vec![1];
        a.regions.push(twin);
        a.tree = Some(crate::tree::build_tree(&a, &Default::default()).unwrap());
        let options = quick();
        let tol = evaluate::containment_tolerance(&a);
        let theta = [0.25];
        let explicit = evaluate::evaluate(&a, &theta).unwrap();
        assert!(matches!(explicit, Evaluation::Ok { region: 3, .. }));
        let check = |a: &Artifact| tree_disagreement(a, &theta, &explicit, tol, &options);
        assert!(matches!(check(&a), TreeCheck::Agrees));
        // The tree answers with region 1's law instead: a tie (both contain θ, equal values).
        let tree = a.tree.as_mut().unwrap();
        let k = tree.laws.iter().position(|l| l.offset[0] == 1e-7).unwrap();
        tree.laws[k].offset[0] = 0.0;
        assert!(matches!(check(&a), TreeCheck::Tie(_)));
        // With region 1's value far above, the same answer is a mismatch.
        let mut b = a.clone();
        b.regions[1].value.constant += 1.0;
        assert!(matches!(check(&b), TreeCheck::Differs(_)));
        // And a law no containing region has is a mismatch.
        b = a.clone();
        b.tree.as_mut().unwrap().laws[k].offset[0] = 5e-7;
        assert!(matches!(check(&b), TreeCheck::Differs(_)));
    }

    #[test]
    fn tree_seeing_one_side_of_a_jump_at_a_boundary_is_a_tie() {
        // Overlapping: region 3, of another sequence, ends 1e-10 below θ = 0.25 (within the
        // containment tolerance) with a much lower value and another law, so the sequential
        // search takes it at 0.25. A tree whose exact split leaves it out answers with
        // region 1's law there: a tie at the jump, but a mismatch where region 3 holds θ.
        let mut a = tiny_artifact();
        a.overlapping = true;
        let mut low = a.regions[1].clone();
        low.b[0] = 0.25 - 1e-10;
        low.law.offset[0] = 1e-3;
        low.value.constant -= 1.0;
        low.mode_sequence = vec![1];
        a.regions.push(low);
        a.tree = Some(crate::tree::build_tree(&a, &Default::default()).unwrap());
        let options = quick();
        let tol = evaluate::containment_tolerance(&a);
        assert!(1e-10 < tol);
        let tree = a.tree.as_mut().unwrap();
        let k = tree.laws.iter().position(|l| l.offset[0] == 1e-3).unwrap();
        tree.laws[k].offset[0] = 0.0;
        for (theta, tie) in [([0.25], true), ([0.2], false)] {
            let explicit = evaluate::evaluate(&a, &theta).unwrap();
            assert!(matches!(explicit, Evaluation::Ok { region: 3, .. }));
            let check = tree_disagreement(&a, &theta, &explicit, tol, &options);
            match check {
                TreeCheck::Tie(why) => assert!(tie && why.contains("within the containment")),
                TreeCheck::Differs(_) => assert!(!tie),
                TreeCheck::Agrees => panic!("the tree's law was changed"),
            }
        }
    }

    #[test]
    fn missing_region_is_a_hole() {
        let mut a = tiny_artifact();
        a.regions.remove(2);
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(!r.passed);
        assert!(r.holes > 0);
        assert!(r.hole_examples.iter().all(|e| e.theta[0] >= 1.0));
    }

    #[test]
    fn value_gap_counts_explicit_above_online_only() {
        let mut a = tiny_artifact();
        a.regions[1].value.constant += 1e-3;
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(
            !r.passed && (r.max_value_gap - 1e-3).abs() < 1e-9,
            "{}",
            r.max_value_gap
        );

        let mut a = tiny_artifact();
        a.regions[1].value.constant -= 1e-3;
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(r.passed, "{:?}", r.failures);
        assert!(r.max_value_gap < 1e-9, "{}", r.max_value_gap);
        assert!((r.max_value_below_online - 1e-3).abs() < 1e-9);
    }

    /// The parts of a run test exactly the run's states: counts add up, maxima agree.
    #[test]
    fn parts_add_up_to_the_whole_run() {
        let options = VerifyOptions {
            samples: 50,
            near_region_samples: 40,
            ..VerifyOptions::default()
        };
        let (a, p) = (tiny_artifact(), tiny_mpqp_problem());
        let whole = verify(&a, &p, &options);
        let parts: Vec<VerifyReport> = (0..3)
            .map(|k| {
                let options = VerifyOptions {
                    part: Some((k, 3)),
                    ..options.clone()
                };
                verify(&a, &p, &options)
            })
            .collect();
        assert!(whole.passed && parts.iter().all(|r| r.passed));
        let sum = |f: fn(&VerifyReport) -> usize| parts.iter().map(f).sum::<usize>();
        assert_eq!(sum(|r| r.samples_tested), whole.samples_tested);
        assert_eq!(sum(|r| r.compared), whole.compared);
        assert_eq!(sum(|r| r.facet_samples), whole.facet_samples);
        assert_eq!(sum(|r| r.near_region_samples), whole.near_region_samples);
        assert_eq!(sum(|r| r.random_tries), whole.random_tries);
        assert_eq!(parts[1].random_tries, 0);
        let max = parts.iter().map(|r| r.max_input_error).fold(0.0, f64::max);
        assert_eq!(max, whole.max_input_error);
        for bad in [(3, 3), (0, 0)] {
            let r = verify(
                &a,
                &p,
                &VerifyOptions {
                    part: Some(bad),
                    ..options.clone()
                },
            );
            assert!(
                !r.passed && r.failures[0].contains("--part"),
                "{:?}",
                r.failures
            );
        }
    }

    #[test]
    fn near_region_samples_find_a_crack() {
        let mut a = tiny_artifact();
        a.regions[1].b[0] = 0.9; // a crack (0.9, 1) between regions 1 and 2
        let options = VerifyOptions {
            samples: 0,
            facet_samples: false,
            near_region_samples: 300,
            ..VerifyOptions::default()
        };
        let r = verify(&a, &tiny_mpqp_problem(), &options);
        assert_eq!((r.near_region_samples, r.samples_tested), (300, 300));
        assert!(!r.passed && r.holes > 0, "{:?}", r.failures);
        assert!(r.hole_examples.iter().all(|e| e.theta[0] > 0.9
            && e.theta[0] < 1.0
            && matches!(e.source, SampleSource::NearRegion { .. })));
        // Without the crack they find nothing.
        let r = verify(&tiny_artifact(), &tiny_mpqp_problem(), &options);
        assert!(r.passed, "{:?}", r.failures);
    }

    #[test]
    fn wrong_answer_is_excused_only_at_a_jump_or_in_a_thin_crack() {
        let problem = tiny_mpqp_problem();
        let pqp = Online::from_problem(&problem).unwrap();
        let options = quick();
        let online = |t: f64| (vec![-t], -0.5 * t * t); // region 1's law z = −θ, its cost
        let excused = |a: &Artifact, t: f64, used: usize, du: f64| {
            let (mut u, j) = online(t);
            u[0] += du;
            let reach = options.boundary_tolerance * scale_of(a);
            let tol = evaluate::containment_tolerance(a);
            let at = Answer { u0: &u, cost: j };
            excused_near_region(a, &pqp, &[t], used, &at, reach, tol, &options)
        };

        // At a jump: region 3 (θ ∈ [−0.5, 0.9], law z = 0) is cheaper than the true region 1
        // and wrong wherever it holds.
        let mut a = tiny_artifact();
        a.overlapping = true;
        let mut cheap = region(vec![1.0, -1.0], vec![0.9, 0.5], 0.2, 0.7, 0.0, 0.0);
        cheap.value.constant = -10.0;
        cheap.mode_sequence = vec![1];
        a.regions.push(cheap);
        // Just outside region 3, within the evaluator's containment tolerance: it is used, and
        // excused, since region 1 holds the online answer.
        let edge = 0.9 + 0.5 * evaluate::containment_tolerance(&a);
        assert!(matches!(
            evaluate::evaluate(&a, &[edge]).unwrap(),
            Evaluation::Ok { region: 3, .. }
        ));
        assert!(excused(&a, edge, 3, 0.0).is_some_and(|w| w.contains("jump")));
        // Deep inside region 3, or with no region near θ carrying the online answer: not.
        assert_eq!(excused(&a, 0.5, 3, 0.0), None);
        assert_eq!(excused(&a, edge, 3, 1e-3), None);
        // So the wrong region still fails the verification.
        let r = verify(&a, &problem, &options);
        assert!(!r.passed && r.max_input_error > 0.1, "{:?}", r.failures);

        // In a thin crack: region 1 ends 1e-8 short of region 2, and a costlier region of
        // another sequence (law z = 0) covers the gap.
        let mut a = tiny_artifact();
        a.overlapping = true;
        a.regions[1].b[0] = 1.0 - 1e-8;
        let mut costly = region(vec![1.0, -1.0], vec![1.5, -0.5], 1.0, 0.5, 0.0, 0.0);
        costly.value.constant = 10.0;
        costly.mode_sequence = vec![1];
        a.regions.push(costly);
        let t = 1.0 - 5e-9;
        assert!(matches!(
            evaluate::evaluate(&a, &[t]).unwrap(),
            Evaluation::Ok { region: 3, .. }
        ));
        assert!(excused(&a, t, 3, 0.0).is_some_and(|w| w.contains("crack")));
        // A crack wider than β·scale is not excused, nor a state inside the optimal
        // sequence's region under a wrong cheaper one (above).
        a.regions[1].b[0] = 1.0 - 1e-5;
        assert_eq!(excused(&a, 1.0 - 5e-6, 3, 0.0), None);
    }

    #[test]
    fn wrong_law_overlap_and_hash_are_caught() {
        let mut a = tiny_artifact();
        a.regions[1].law.offset[0] = 1e-4;
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(!r.passed);
        assert!((r.max_input_error - 1e-4).abs() < 1e-9);

        let mut a = tiny_artifact();
        a.regions[0].b[0] = -0.5; // region 0 now reaches into region 1 with a different law
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(r.overlaps > 0, "{:?}", r.failures);

        let mut a = tiny_artifact();
        a.problem_hash = "fnv1a64:0000000000000000".into();
        let r = verify(&a, &tiny_mpqp_problem(), &quick());
        assert!(!r.passed && !r.hash.ok);
    }

    #[test]
    fn region_beyond_feasible_set_is_false_inside() {
        // x(1) = 0 CFTOC, feasible iff |x0| ≤ 1, law u = −x0; claim the region is [−2, 2].
        let p = crate::oracle::tests::scalar_cftoc(crate::problem::TerminalConstraint::Origin);
        let mut a = tiny_artifact();
        a.kind = ArtifactKind::Cftoc;
        a.domain = BoxDomain {
            min: vec![-3.0],
            max: vec![3.0],
        };
        let mut reg = region(vec![1.0, -1.0], vec![2.0, 2.0], 0.0, 2.0, -1.0, 0.0);
        reg.value = QuadraticValue {
            quadratic: vec![vec![2.0]],
            linear: vec![0.0],
            constant: 0.0,
        };
        a.regions = vec![reg];
        let r = verify(&a, &p, &quick());
        assert!(
            r.false_inside > 0,
            "{:?} {:?}",
            r.failures,
            r.oracle_failure_examples
        );
        assert!(!r.passed);
        // Shrunk to the true feasible set it passes.
        a.regions[0].b = vec![1.0, 1.0];
        a.regions[0].radius = 1.0;
        let r = verify(&a, &p, &quick());
        assert!(r.passed, "{:?} {:?}", r.failures, r.oracle_failure_examples);
    }

    #[test]
    fn canonical_json_sorts_keys() {
        let v: serde_json::Value =
            serde_json::from_str(r#"{"b":1,"a":{"d":[1,2],"c":null}}"#).unwrap();
        assert_eq!(canonical_json(&v), r#"{"a":{"c":null,"d":[1,2]},"b":1}"#);
    }
}
