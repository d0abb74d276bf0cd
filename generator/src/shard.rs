//! Synthesis in shards: a problem's work split into N parts that run anywhere
//! (`tessera synth PROBLEM --shard K/N`), merged exactly into the artifact one process would
//! have written (`tessera merge PARTS… -o DIR`). Both kinds of problem share the part file,
//! its checks and the merge's; what a shard holds differs.
//!
//! **PWA problems.** The mode sequences are enumerated by every shard alike (prefix LPs, deterministic), and
//! sequence `i` of the enumeration belongs to shard `i mod N`: neighbouring sequences in the
//! lexicographic order share prefixes and cost alike, so dealing them out like cards balances
//! the shards better than contiguous blocks would. A shard solves its sequences' mpQPs and
//! writes every result, exactly (f64 bits), to a CBOR part file. The merge checks the parts
//! (one problem, one enumeration, the same solver options, each shard once, no sequence
//! missing), then does what a single run does after the mpQPs, with the same code: the counts,
//! the region limit and the cross-sequence dominance pruning in sequence order
//! ([`crate::pwa::assemble`]), then the artifact and its tree ([`crate::synth`]). So the merged
//! artifact is the single run's, byte for byte.
//!
//! **Linear problems** (one mpQP). Shard k explores the regions that meet slab k of the
//! feasible parameter set ([`crate::solver::piece`]), each region computed whole but only its
//! facets that meet the slab crossed, and writes them with the work each caused
//! ([`crate::solver::solve_piece`]); a region straddling a cut is in the parts of both sides.
//! The merge keeps each region once (by active set, checking that the copies agree), checks
//! that every region a shard met beyond its slab, and every facet a shard left, was covered by
//! another, sums the work as the single run counts it, sorts the regions canonically and
//! packages them with the single run's code ([`crate::synth`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use std::collections::BTreeMap;

use crate::artifact::{Artifact, Conditioning};
use crate::problem::{Cftoc, Problem, ProblemKind};
use crate::pwa::{assemble, check_pwa, enumerate_sequences, solve_sequences, with_sequence};
use crate::solver::{self, Counters, FacetWork, SolvedRegion, SolverError};
use crate::synth::{
    linear_solver_options, package_linear, package_pwa, problem_identity, rows, solver_options,
    SynthError, SynthOptions,
};

/// Marks a part file (its `format` field).
pub const SHARD_FORMAT: &str = "tessera-shard";
/// Version of the part file's layout; a merge refuses parts of another.
pub const SHARD_SCHEMA_VERSION: u32 = 2;

/// Which part of the work: shard `index` of `count` (0-based). Also the form of `verify
/// --part K/N`, which parses with it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShardSpec {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for ShardSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}`: expected K/N with 0 ≤ K < N, e.g. 0/4 … 3/4");
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

impl ShardSpec {
    /// The part file's name for artifact `name`.
    pub fn file_name(&self, name: &str) -> String {
        format!("{name}.shard-{}-of-{}.cbor", self.index, self.count)
    }

    /// Whether sequence `i` of a PWA problem's enumeration is this shard's.
    pub fn owns(&self, i: usize) -> bool {
        i % self.count == self.index
    }
}

/// One region of a sequence's mpQP, as the solver gave it (matrices row by row).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct PartRegion {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    center: Vec<f64>,
    radius: f64,
    z_gain: Vec<Vec<f64>>,
    z_offset: Vec<f64>,
    value_quadratic: Vec<Vec<f64>>,
    value_linear: Vec<f64>,
    value_constant: f64,
    active_set: Vec<usize>,
}

fn matrix(rows: &[Vec<f64>], ncols: usize) -> nalgebra::DMatrix<f64> {
    nalgebra::DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}

impl PartRegion {
    fn from_solved(r: &SolvedRegion) -> Self {
        Self {
            a: rows(&r.a),
            b: r.b.iter().copied().collect(),
            center: r.center.iter().copied().collect(),
            radius: r.radius,
            z_gain: rows(&r.z_gain),
            z_offset: r.z_offset.iter().copied().collect(),
            value_quadratic: rows(&r.value_quadratic),
            value_linear: r.value_linear.iter().copied().collect(),
            value_constant: r.value_constant,
            active_set: r.active_set.clone(),
        }
    }

    /// Back to the solver's form, checking the shapes (a part file is input).
    fn to_solved(&self, p: usize) -> Result<SolvedRegion, String> {
        let square = |m: &[Vec<f64>]| m.iter().all(|r| r.len() == p);
        let nz = self.z_offset.len();
        let ok = square(&self.a)
            && self.a.len() == self.b.len()
            && self.center.len() == p
            && self.z_gain.len() == nz
            && square(&self.z_gain)
            && self.value_quadratic.len() == p
            && square(&self.value_quadratic)
            && self.value_linear.len() == p;
        if !ok {
            return Err("a region's matrices have the wrong shape".into());
        }
        Ok(SolvedRegion {
            a: matrix(&self.a, p),
            b: nalgebra::DVector::from_vec(self.b.clone()),
            center: nalgebra::DVector::from_vec(self.center.clone()),
            radius: self.radius,
            z_gain: matrix(&self.z_gain, p),
            z_offset: nalgebra::DVector::from_vec(self.z_offset.clone()),
            value_quadratic: matrix(&self.value_quadratic, p),
            value_linear: nalgebra::DVector::from_vec(self.value_linear.clone()),
            value_constant: self.value_constant,
            active_set: self.active_set.clone(),
        })
    }
}

/// What one sequence's mpQP gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
enum Outcome {
    /// No state of the domain is feasible for the sequence.
    Infeasible,
    Solved {
        regions: Vec<PartRegion>,
        counters: Counters,
        conditioning: Conditioning,
    },
}

/// One sequence of the enumeration and its result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct SequenceResult {
    /// Position in the enumeration.
    index: usize,
    sequence: Vec<usize>,
    outcome: Outcome,
}

/// A region a linear problem's shard covered, with the work it caused: finishing its active
/// set and mapping it back (`work`), and covering each of its rows that meets the shard's slab
/// (`facets`, row by row; the others are another shard's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct CoveredRegion {
    region: PartRegion,
    work: Counters,
    facets: Vec<FacetWork>,
}

/// An active set a linear problem's shard finished while covering, other than its regions'.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct FinishedSet {
    active_set: Vec<usize>,
    lps: usize,
    lower_dimensional: bool,
}

/// What a linear problem's shard found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct LinearPart {
    regions: Vec<CoveredRegion>,
    /// Active sets of regions met beyond the slab, which another shard must have covered.
    uncovered: Vec<Vec<usize>>,
    finished: Vec<FinishedSet>,
    /// The work of finding the first region (the same in every shard).
    initial: Counters,
    conditioning: Conditioning,
}

/// A part file: one shard's results, with what the merge checks them by.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Part {
    pub format: String,
    pub schema_version: u32,
    pub tool_version: String,
    pub name: String,
    pub problem_hash: String,
    /// The problem specification (as an artifact embeds it), from which the merge rebuilds it.
    pub problem: serde_json::Value,
    pub shard: usize,
    pub shards: usize,
    /// Sequences the enumeration kept, over all shards (0 for a linear problem).
    pub sequences: usize,
    /// The solver options that shape the results: tolerances and limits.
    pub solver: serde_json::Value,
    /// Seconds this shard's mpQPs took (not compared by the merge).
    pub seconds: f64,
    /// A PWA problem's sequences.
    results: Vec<SequenceResult>,
    /// A linear problem's regions.
    linear: Option<LinearPart>,
}

impl Part {
    /// LP solves the shard counted: a measure of its work that, unlike its time, does not
    /// depend on the machine or its load (a linear shard's counts the regions and facets on
    /// its slab's edges that the neighbouring shards count too).
    pub fn lp_solves(&self) -> usize {
        match &self.linear {
            Some(l) => {
                let facets = l.regions.iter().flat_map(|r| &r.facets);
                let crossing: usize = facets
                    .map(|f| match f {
                        FacetWork::Covered(c) => c.lps,
                        _ => 0,
                    })
                    .sum();
                let finishing: usize = l.regions.iter().map(|r| r.work.lps).sum();
                let others: usize = l.finished.iter().map(|f| f.lps).sum();
                l.initial.lps + crossing + finishing + others
            }
            None => self
                .results
                .iter()
                .map(|r| match &r.outcome {
                    Outcome::Solved { counters, .. } => counters.lps,
                    Outcome::Infeasible => 0,
                })
                .sum(),
        }
    }

    /// Regions in the part (over its sequences for a PWA problem).
    pub fn regions(&self) -> usize {
        match &self.linear {
            Some(l) => l.regions.len(),
            None => self
                .results
                .iter()
                .map(|r| match &r.outcome {
                    Outcome::Solved { regions, .. } => regions.len(),
                    Outcome::Infeasible => 0,
                })
                .sum(),
        }
    }
}

/// Why a shard or a merge cannot go on.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    #[error("{0}")]
    Synth(#[from] SynthError),
    #[error("{0}")]
    Parts(String),
}

/// The PWA problem of `problem`, `None` for a linear one (an mpQP, or a CFTOC of one mode).
fn pwa_of(problem: &Problem) -> Option<&Cftoc> {
    match &problem.kind {
        ProblemKind::Cftoc(c) if !c.is_linear() => Some(c),
        _ => None,
    }
}

/// The solver options a part records (and the merge compares).
fn solver_fingerprint(options: &SynthOptions) -> serde_json::Value {
    let s = solver_options(options);
    serde_json::json!({
        "tolerances": s.tolerances.as_map(),
        "time_limit_seconds": s.time_limit_seconds,
        "region_limit": s.region_limit,
    })
}

/// The part's header: what the merge checks the parts by.
fn header(
    problem: &Problem,
    options: &SynthOptions,
    spec: ShardSpec,
    sequences: usize,
    seconds: f64,
) -> Part {
    let (problem_json, problem_hash) = problem_identity(problem);
    Part {
        format: SHARD_FORMAT.into(),
        schema_version: SHARD_SCHEMA_VERSION,
        tool_version: env!("CARGO_PKG_VERSION").into(),
        name: problem.name.clone(),
        problem_hash,
        problem: problem_json,
        shard: spec.index,
        shards: spec.count,
        sequences,
        solver: solver_fingerprint(options),
        seconds,
        results: Vec::new(),
        linear: None,
    }
}

/// Runs shard `spec` of `problem`: a PWA problem's sequences' mpQPs, or a linear problem's
/// regions in its slab. A sequence that fails other than by being infeasible fails the shard
/// (as it fails a single run), naming the sequence.
pub fn run_shard(
    problem: &Problem,
    options: &SynthOptions,
    spec: ShardSpec,
) -> Result<Part, ShardError> {
    let Some(c) = pwa_of(problem) else {
        return run_linear_shard(problem, options, spec);
    };
    check_pwa(c).map_err(SynthError::from)?;
    let start = std::time::Instant::now();
    let en = enumerate_sequences(c);
    let mine: Vec<(usize, Vec<usize>)> = en
        .complete
        .iter()
        .enumerate()
        .filter(|(i, _)| spec.owns(*i))
        .map(|(i, s)| (i, s.clone()))
        .collect();
    let sequences: Vec<Vec<usize>> = mine.iter().map(|(_, s)| s.clone()).collect();
    let solved = solve_sequences(c, &solver_options(options), &sequences);
    let mut results = Vec::with_capacity(mine.len());
    for ((index, sequence), r) in mine.into_iter().zip(solved) {
        let outcome = match r {
            Ok(sol) => Outcome::Solved {
                regions: sol.regions.iter().map(PartRegion::from_solved).collect(),
                counters: sol.counters,
                conditioning: sol.conditioning,
            },
            Err(SolverError::Infeasible(_)) => Outcome::Infeasible,
            Err(e) => return Err(SynthError::from(with_sequence(e, &sequence)).into()),
        };
        results.push(SequenceResult {
            index,
            sequence,
            outcome,
        });
    }
    let seconds = start.elapsed().as_secs_f64();
    Ok(Part {
        results,
        ..header(problem, options, spec, en.complete.len(), seconds)
    })
}

/// Runs shard `spec` of a linear problem: the regions that meet its slab.
fn run_linear_shard(
    problem: &Problem,
    options: &SynthOptions,
    spec: ShardSpec,
) -> Result<Part, ShardError> {
    let start = std::time::Instant::now();
    let mpqp = crate::condense::condense_problem(problem);
    let piece = solver::solve_piece(
        &mpqp,
        &linear_solver_options(options),
        spec.index,
        spec.count,
    )
    .map_err(SynthError::from)?;
    let linear = LinearPart {
        regions: piece
            .regions
            .iter()
            .map(|(r, work, facets)| CoveredRegion {
                region: PartRegion::from_solved(r),
                work: *work,
                facets: facets.clone(),
            })
            .collect(),
        uncovered: piece.uncovered,
        finished: piece
            .finished
            .into_iter()
            .map(|(active_set, lps, lower_dimensional)| FinishedSet {
                active_set,
                lps,
                lower_dimensional,
            })
            .collect(),
        initial: piece.initial,
        conditioning: piece.conditioning,
    };
    let seconds = start.elapsed().as_secs_f64();
    Ok(Part {
        linear: Some(linear),
        ..header(problem, options, spec, 0, seconds)
    })
}

impl Part {
    /// The part as CBOR.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        ciborium::into_writer(self, &mut bytes).expect("a part serialises");
        bytes
    }

    /// A part from its CBOR bytes; `what` names it in errors.
    pub fn from_bytes(bytes: &[u8], what: &str) -> Result<Self, ShardError> {
        let part: Part = ciborium::from_reader(bytes).map_err(|e| {
            ShardError::Parts(format!(
                "{what}: not a shard part file ({e}); parts are written by `tessera synth \
                 PROBLEM --shard K/N`"
            ))
        })?;
        if part.format != SHARD_FORMAT || part.schema_version != SHARD_SCHEMA_VERSION {
            return Err(ShardError::Parts(format!(
                "{what}: format {:?} version {}, expected {SHARD_FORMAT:?} version \
                 {SHARD_SCHEMA_VERSION}; rerun the shard with this tessera",
                part.format, part.schema_version
            )));
        }
        Ok(part)
    }

    /// Whether this part is shard `spec` of `problem` under `options` (a rerun can skip it).
    pub fn is_shard_of(&self, problem: &Problem, options: &SynthOptions, spec: ShardSpec) -> bool {
        self.problem_hash == problem_identity(problem).1
            && self.shard == spec.index
            && self.shards == spec.count
            && self.solver == solver_fingerprint(options)
            && self.tool_version == env!("CARGO_PKG_VERSION")
    }
}

/// Merges the parts of one sharded run into its artifact: checks that they are the shards
/// 0 … N−1 of one problem under one set of solver options, each exactly once and each holding
/// exactly its sequences, then assembles, prunes and packages as a single run. `options` are
/// the merge's own (tree, full sequence, tolerances); the time and region limits are the
/// parts'.
///
/// The parts are read twice, one at a time: first their headers (checked against each other),
/// then their results, each converted and dropped before the next is read, so the merge holds
/// the regions once, as a single run does, plus one part.
pub fn merge(paths: &[&Path], options: &SynthOptions) -> Result<Artifact, ShardError> {
    let err = |m: String| Err(ShardError::Parts(m));
    let mut parts: Vec<(String, Part)> = Vec::with_capacity(paths.len());
    for path in paths {
        let (what, mut part) = read_part(path)?;
        part.results = Vec::new();
        part.linear = None;
        parts.push((what, part));
    }
    let Some((first_name, first)) = parts.first() else {
        return err("no part files given: pass every DIR/<name>.shard-K-of-N.cbor".into());
    };
    let n = first.shards;
    let mut seen: Vec<Option<&str>> = vec![None; n];
    for (what, p) in &parts {
        if p.problem_hash != first.problem_hash || p.name != first.name {
            return err(format!(
                "{what} is a shard of `{}` ({}), {first_name} of `{}` ({}): every part must \
                 come from the same problem",
                p.name, p.problem_hash, first.name, first.problem_hash
            ));
        }
        if p.shards != n || p.sequences != first.sequences || p.tool_version != first.tool_version {
            return err(format!(
                "{what} was split {} ways over {} sequences by tessera {}, {first_name} {n} ways \
                 over {} by tessera {}: rerun the shards with one --shard K/N and one tessera",
                p.shards, p.sequences, p.tool_version, first.sequences, first.tool_version
            ));
        }
        if p.solver != first.solver {
            return err(format!(
                "{what} ran with other solver options than {first_name} ({} against {}): rerun \
                 the shards with the same --time-limit, --region-limit and tolerances",
                p.solver, first.solver
            ));
        }
        match seen.get_mut(p.shard) {
            Some(Some(other)) => {
                return err(format!(
                    "shard {}/{n} is given twice: {other} and {what}; pass each part once",
                    p.shard
                ))
            }
            Some(slot) => *slot = Some(what),
            None => return err(format!("{what}: shard {} of {n} does not exist", p.shard)),
        }
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, s)| s.is_none())
        .map(|(k, _)| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return err(format!(
            "shard(s) {} missing: run `tessera synth PROBLEM --shard K/{n} -o DIR` for each and \
             pass all {n} parts",
            missing.join(", ")
        ));
    }
    let problem = crate::verify::problem_from_spec(&first.problem)
        .map_err(|e| ShardError::Parts(format!("{first_name}: {e}")))?;
    if problem_identity(&problem).1 != first.problem_hash {
        return err(format!(
            "{first_name}: the embedded problem does not match its hash: the part was edited"
        ));
    }
    // The limits the shards ran with are the merge's (a single run checks the region limit
    // over all sequences, after the mpQPs); the tolerances must be the same.
    let options = &SynthOptions {
        time_limit_seconds: first.solver["time_limit_seconds"].as_f64(),
        region_limit: first.solver["region_limit"]
            .as_u64()
            .and_then(|v| usize::try_from(v).ok()),
        ..options.clone()
    };
    let fingerprint = solver_fingerprint(options);
    if fingerprint != first.solver {
        return err(format!(
            "the merge's solver tolerances {fingerprint} differ from the parts' {}: merge with \
             the tolerances the shards ran with",
            first.solver
        ));
    }
    let Some(c) = pwa_of(&problem) else {
        return merge_linear(&problem, options, paths, &parts);
    };
    let solver_opts = solver_options(options);
    let en = enumerate_sequences(c);
    if en.complete.len() != first.sequences {
        return err(format!(
            "the parts enumerate {} sequences, this tessera {}: rerun the shards",
            first.sequences,
            en.complete.len()
        ));
    }
    let p = c.ntheta();
    // Every sequence from its owner, in enumeration order.
    let mut results: Vec<Option<Result<solver::Solution, SolverError>>> =
        (0..en.complete.len()).map(|_| None).collect();
    for (path, (what, header)) in paths.iter().zip(&parts) {
        let (_, mut part) = read_part(path)?;
        let part_results = std::mem::take(&mut part.results);
        if part.linear.is_some() {
            return err(format!(
                "{what} holds a linear problem's regions, but `{}` is PWA: the part was edited",
                part.name
            ));
        }
        if &part != header {
            return err(format!(
                "{what} changed while the merge read it: rerun the merge"
            ));
        }
        let spec = ShardSpec {
            index: part.shard,
            count: n,
        };
        for r in part_results {
            let owned = r.index < en.complete.len()
                && spec.owns(r.index)
                && en.complete[r.index] == r.sequence
                && results[r.index].is_none();
            if !owned {
                return err(format!(
                    "{what}: sequence {:?} at position {} is not shard {}/{n}'s (or is given \
                     twice): the part was edited",
                    r.sequence, r.index, spec.index
                ));
            }
            results[r.index] = Some(match r.outcome {
                Outcome::Infeasible => Err(SolverError::Infeasible(String::new())),
                Outcome::Solved {
                    regions,
                    counters,
                    conditioning,
                } => Ok(solver::Solution {
                    regions: regions
                        .iter()
                        .map(|x| x.to_solved(p))
                        .collect::<Result<_, _>>()
                        .map_err(|e| ShardError::Parts(format!("{what}: {e}")))?,
                    counters,
                    conditioning,
                    tolerances: solver_opts.tolerances.clone(),
                }),
            });
        }
    }
    if let Some(i) = results.iter().position(Option::is_none) {
        return err(format!(
            "sequence {:?} (position {i}) is in no part: shard {}/{n} is incomplete; rerun it",
            en.complete[i],
            i % n
        ));
    }
    let solution =
        assemble(c, &solver_opts, &en, results.into_iter().flatten()).map_err(SynthError::from)?;
    Ok(package_pwa(&problem, c, options, &solver_opts, &solution)?)
}

/// The merge of a linear problem's parts, whose headers `merge` checked: each region once,
/// every region met beyond a slab covered by some shard, the work summed as a single run
/// counts it; then the single run's packaging.
fn merge_linear(
    problem: &Problem,
    options: &SynthOptions,
    paths: &[&Path],
    headers: &[(String, Part)],
) -> Result<Artifact, ShardError> {
    let err = |m: String| Err(ShardError::Parts(m));
    let mpqp = crate::condense::condense_problem(problem);
    let p = mpqp.p();
    // Each region once, with the shard that gave it first (to name it when copies disagree).
    let mut regions: BTreeMap<Vec<usize>, (CoveredRegion, usize)> = BTreeMap::new();
    let mut finished: BTreeMap<Vec<usize>, (usize, bool)> = BTreeMap::new();
    let mut uncovered: BTreeMap<Vec<usize>, usize> = BTreeMap::new();
    let mut first: Option<(Counters, Conditioning, &str)> = None;
    for (path, (what, header)) in paths.iter().zip(headers) {
        let (_, mut part) = read_part(path)?;
        let linear = part.linear.take();
        let results = std::mem::take(&mut part.results);
        if &part != header {
            return err(format!(
                "{what} changed while the merge read it: rerun the merge"
            ));
        }
        let Some(linear) = linear else {
            return err(format!(
                "{what} holds no regions of the linear problem `{}`: the part was edited or \
                 written for a PWA problem; rerun the shard",
                part.name
            ));
        };
        if !results.is_empty() {
            return err(format!(
                "{what} holds mode sequences, but `{}` is linear: the part was edited",
                part.name
            ));
        }
        match &first {
            None => first = Some((linear.initial, linear.conditioning.clone(), what)),
            Some((initial, conditioning, by)) => {
                if *initial != linear.initial || *conditioning != linear.conditioning {
                    return err(format!(
                        "{what} prepared the problem or found its first region otherwise than \
                         {by}: the shards ran different builds; rerun them with one tessera"
                    ));
                }
            }
        }
        for r in linear.regions {
            let key = r.region.active_set.clone();
            let Some((other, by)) = regions.get_mut(&key) else {
                regions.insert(key, (r, part.shard));
                continue;
            };
            // The same region from two shards: the same bits, and each row covered by either.
            let rows_agree = other.facets.len() == r.facets.len()
                && other
                    .facets
                    .iter()
                    .zip(&r.facets)
                    .all(|(a, b)| match (a, b) {
                        (FacetWork::Covered(x), FacetWork::Covered(y)) => x == y,
                        (FacetWork::Skipped, FacetWork::Skipped | FacetWork::Covered(_))
                        | (FacetWork::Covered(_), FacetWork::Skipped) => true,
                        (FacetWork::Theta, FacetWork::Theta) => true,
                        _ => false,
                    });
            if other.region != r.region || other.work != r.work || !rows_agree {
                return err(format!(
                    "{what} and shard {by}/{n} computed the region with active set {key:?} \
                     differently: the shards ran different builds; rerun them with one \
                     tessera",
                    n = headers.len()
                ));
            }
            for (a, b) in other.facets.iter_mut().zip(r.facets) {
                if *a == FacetWork::Skipped {
                    *a = b;
                }
            }
        }
        for f in linear.finished {
            let entry = (f.lps, f.lower_dimensional);
            if *finished.entry(f.active_set.clone()).or_insert(entry) != entry {
                return err(format!(
                    "{what} finished the active set {:?} otherwise than an earlier part: the \
                     shards ran different builds; rerun them with one tessera",
                    f.active_set
                ));
            }
        }
        for u in linear.uncovered {
            uncovered.entry(u).or_insert(part.shard);
        }
    }
    let Some((initial, conditioning, _)) = first else {
        return err("no part files given".into());
    };
    let n = headers.len();
    if let Some((set, shard)) = uncovered.iter().find(|(u, _)| !regions.contains_key(*u)) {
        return err(format!(
            "the region with active set {set:?}, met by shard {shard}/{n} beyond its slab, was \
             covered by no shard: the slabs' explorations do not join up on this problem; run \
             it with fewer shards or without --shard"
        ));
    }
    let skipped = regions
        .iter()
        .find(|(_, (r, _))| r.facets.contains(&FacetWork::Skipped));
    if let Some((set, (_, shard))) = skipped {
        return err(format!(
            "a facet of the region with active set {set:?} (from shard {shard}/{n}) was covered \
             by no shard: the slabs' explorations do not join up on this problem; run it with \
             fewer shards or without --shard"
        ));
    }
    let solver_opts = linear_solver_options(options);
    // The single run's counters: the first region's work, each region's, and each other
    // finished set's, once.
    let mut counters = initial;
    for (set, (lps, lower_dimensional)) in &finished {
        if !regions.contains_key(set) {
            counters.lps += lps;
            counters.lower_dimensional += usize::from(*lower_dimensional);
        }
    }
    drop(finished);
    if let Some(limit) = solver_opts.region_limit {
        if regions.len() > limit {
            return Err(SynthError::from(SolverError::Limit(format!(
                "region limit {limit} reached ({} regions found); raise it with --region-limit",
                regions.len()
            )))
            .into());
        }
    }
    let mut solved = Vec::with_capacity(regions.len());
    for (_, (r, shard)) in regions {
        counters.add(&r.work);
        for facet in &r.facets {
            if let FacetWork::Covered(c) = facet {
                counters.add(c);
            }
        }
        solved.push(
            r.region
                .to_solved(p)
                .map_err(|e| ShardError::Parts(format!("shard {shard}/{n}: {e}")))?,
        );
    }
    solver::canonical_order(&mut solved);
    let solution = solver::Solution {
        regions: solved,
        counters,
        conditioning,
        tolerances: solver_opts.tolerances.clone(),
    };
    Ok(package_linear(problem, &mpqp, options, &solution)?)
}

/// Reads one part file, naming it when it fails.
pub fn read_part(path: &Path) -> Result<(String, Part), ShardError> {
    let what = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| ShardError::Parts(format!("cannot read part `{what}`: {e}")))?;
    let part = Part::from_bytes(&bytes, &what)?;
    Ok((what, part))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parts of the double integrator (N = 5) split `n` ways, edited by `edit`, written to a
    /// scratch directory and merged.
    fn merge_edited(n: usize, edit: impl Fn(&mut [LinearPart])) -> Result<Artifact, ShardError> {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems/double_integrator_n5.toml");
        let problem = crate::problem::load(&path).unwrap();
        let options = SynthOptions {
            skip_tree: true,
            ..SynthOptions::default()
        };
        let mut parts: Vec<Part> = (0..n)
            .map(|index| run_shard(&problem, &options, ShardSpec { index, count: n }).unwrap())
            .collect();
        let mut linear: Vec<LinearPart> =
            parts.iter_mut().map(|p| p.linear.take().unwrap()).collect();
        edit(&mut linear);
        let dir =
            std::env::temp_dir().join(format!("tessera-shard-unit-{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let paths: Vec<std::path::PathBuf> = parts
            .into_iter()
            .zip(linear)
            .enumerate()
            .map(|(k, (mut part, l))| {
                part.linear = Some(l);
                let path = dir.join(format!("{k}.cbor"));
                std::fs::write(&path, part.to_bytes()).unwrap();
                path
            })
            .collect();
        let refs: Vec<&Path> = paths.iter().map(|p| p.as_path()).collect();
        let merged = merge(&refs, &options);
        let _ = std::fs::remove_dir_all(&dir);
        merged
    }

    fn message(r: Result<Artifact, ShardError>) -> String {
        match r {
            Ok(_) => panic!("the edited parts merged"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn unedited_parts_merge() {
        assert!(merge_edited(3, |_| {}).is_ok());
    }

    #[test]
    fn a_region_that_no_shard_covered_is_refused() {
        // As if shard 0 had met one of its regions beyond its slab and left it to another.
        let err = message(merge_edited(3, |parts| {
            let r = parts[0].regions.pop().unwrap();
            for p in parts.iter_mut() {
                p.regions
                    .retain(|x| x.region.active_set != r.region.active_set);
            }
            parts[0].uncovered.push(r.region.active_set);
        }));
        assert!(err.contains("covered by no shard"), "{err}");
    }

    #[test]
    fn a_facet_that_no_shard_covered_is_refused() {
        let err = message(merge_edited(2, |parts| {
            for p in parts.iter_mut() {
                for r in &mut p.regions {
                    for f in &mut r.facets {
                        if matches!(f, FacetWork::Covered(_)) {
                            *f = FacetWork::Skipped;
                        }
                    }
                }
            }
        }));
        assert!(err.contains("a facet of the region"), "{err}");
    }

    #[test]
    fn copies_of_a_region_that_differ_are_refused() {
        let err = message(merge_edited(2, |parts| {
            let (a, b) = parts.split_at_mut(1);
            let shared = a[0]
                .regions
                .iter()
                .map(|r| r.region.active_set.clone())
                .find(|s| b[0].regions.iter().any(|r| &r.region.active_set == s))
                .expect("a region on the cut");
            let r = b[0]
                .regions
                .iter_mut()
                .find(|r| r.region.active_set == shared)
                .unwrap();
            r.region.value_constant = f64::from_bits(r.region.value_constant.to_bits() ^ 1);
        }));
        assert!(err.contains("differently"), "{err}");
    }
}
