//! The controller artifact: a versioned file that carries the problem as solved, every region
//! with its affine law and value function, the search tree, and the solver's statistics and
//! tolerances. The tree builder, the emitters and `include_controller!` read only this.
//!
//! Two encodings of the same serde data model ([`ArtifactFormat`]): pretty JSON, readable and
//! diffable (the controllers under `generated/`), and CBOR (RFC 8949), for large artifacts: a
//! number takes the shortest of 2, 4 or 8 bytes that holds it exactly, and nothing is indented
//! or printed in decimal, so the file is smaller and loads several times faster. Readers tell
//! them apart by the first byte, and both decode to the same [`Artifact`].
//!
//! Plain `Vec`s (no nalgebra) so that the proc macro can depend on this module alone.

use serde::{Deserialize, Serialize};

/// Bumped whenever a field changes meaning, is removed or becomes required; readers refuse
/// other versions. 2: `content_hash` (an artifact proves its own content).
pub const SCHEMA_VERSION: u32 = 2;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Artifact {
    pub schema_version: u32,
    /// `tessera` version that wrote the file.
    pub tool_version: String,
    /// Hash of the canonical JSON of `problem` ([`crate::hash::problem_hash`]).
    pub problem_hash: String,
    /// Hashes of every other part of the file, written by [`Artifact::seal`] and checked on
    /// every load ([`ContentHash`]).
    pub content_hash: ContentHash,
    pub name: String,
    pub kind: ArtifactKind,
    /// The problem specification as solved (defaults filled in).
    pub problem: serde_json::Value,
    pub dimensions: Dimensions,
    /// The partitioned parameter box.
    pub domain: BoxDomain,
    /// Critical regions in canonical order.
    pub regions: Vec<Region>,
    /// True when regions may overlap and the evaluator must pick the lowest value (PWA).
    #[serde(default)]
    pub overlapping: bool,
    pub solver: SolverReport,
    /// The binary search tree over the regions (built by `tessera synth`; what the emitters and
    /// `include_controller!` compile). Absent in artifacts written before it was built.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tree: Option<SearchTree>,
}

/// What an artifact proves about itself: one FNV-1a 64 hash ([`crate::hash::Fnv1a64`]) per part
/// of the file, so that a load names the part that changed. Together the parts cover every
/// field but `content_hash` itself (test `the_content_hash_covers_every_field`).
///
/// A part's hash is over its CBOR encoding ([`Artifact::to_cbor`]'s encoder), not over the file's
/// text: the same numbers give the same hash whether the file is JSON or CBOR, however the JSON
/// is indented. It catches a file edited or damaged after synthesis; it does not authenticate
/// (whoever edits a file can recompute it).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContentHash {
    /// `schema_version`, `tool_version`, `name`, `kind`, `overlapping`.
    pub header: String,
    /// `problem` and `problem_hash`.
    pub problem: String,
    pub dimensions: String,
    pub domain: String,
    /// Every region: half-spaces, centre, laws, value function, active set, mode sequence.
    pub regions: String,
    /// Counters, tolerances, conditioning, PWA report.
    pub solver: String,
    /// The search tree (or its absence): nodes, hyperplanes, leaves, laws, values, tolerance.
    pub tree: String,
}

impl ContentHash {
    /// (part, stored hash) in field order.
    fn parts(&self) -> [(&'static str, &str); 7] {
        [
            ("header", &self.header),
            ("problem", &self.problem),
            ("dimensions", &self.dimensions),
            ("domain", &self.domain),
            ("regions", &self.regions),
            ("solver", &self.solver),
            ("tree", &self.tree),
        ]
    }
}

/// FNV-1a 64 of `value`'s CBOR encoding, streamed into the hasher (no copy of the bytes).
fn hash_part<T: Serialize + ?Sized>(value: &T) -> String {
    let mut hasher = crate::hash::Fnv1a64::default();
    ciborium::into_writer(value, &mut hasher).expect("hashing writes to memory and cannot fail");
    hasher.finish()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArtifactKind {
    /// θ = x(0) (plus measured parameters); the law is the first input u(0).
    Cftoc,
    /// A raw mpQP; the law is the whole optimiser z.
    Mpqp,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dimensions {
    /// Length of the parameter vector θ.
    pub ntheta: usize,
    /// Length of the law's output (nu for a CFTOC, nz for a raw mpQP).
    pub nout: usize,
    /// Number of decision variables of the mpQP.
    pub nz: usize,
    /// Names of θ's entries (e.g. `x1`, …), for messages and generated code.
    pub theta_names: Vec<String>,
    /// Names of the output entries (`u1`, … or `z1`, …).
    pub output_names: Vec<String>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxDomain {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

/// An affine map y = gain·θ + offset; `gain` is stored row by row.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AffineLaw {
    pub gain: Vec<Vec<f64>>,
    pub offset: Vec<f64>,
}

impl AffineLaw {
    pub fn apply(&self, theta: &[f64]) -> Vec<f64> {
        self.gain
            .iter()
            .zip(&self.offset)
            .map(|(row, g)| dot(row, theta) + g)
            .collect()
    }

    /// Whether the two laws' outputs differ by at most `tol · max(1, |offset|)` (per output)
    /// everywhere in the box |θ_i| ≤ `bound[i]`; laws of different shapes never are.
    pub fn within(&self, other: &AffineLaw, bound: &[f64], tol: f64) -> bool {
        self.offset.len() == other.offset.len()
            && self.offset.iter().enumerate().all(|(k, off)| {
                let gain: f64 = self.gain[k]
                    .iter()
                    .zip(&other.gain[k])
                    .zip(bound)
                    .map(|((x, y), m)| (x - y).abs() * m)
                    .sum();
                gain + (off - other.offset[k]).abs() <= tol * off.abs().max(1.0)
            })
    }
}

/// J(θ) = θᵀ·quadratic·θ + linearᵀθ + constant: the optimal cost on the region.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadraticValue {
    pub quadratic: Vec<Vec<f64>>,
    pub linear: Vec<f64>,
    pub constant: f64,
}

impl QuadraticValue {
    /// J(θ), in the one order that every evaluator (region list, tree, generated Rust and C)
    /// uses: Σᵢ θᵢ·(Σ_{j ≥ i} Pᵢⱼ·θⱼ) over the packed rows P of
    /// [`crate::tree::packed_quadratic`] (Pᵢᵢ = Qᵢᵢ, Pᵢⱼ = Qᵢⱼ + Qⱼᵢ), each sum left to right,
    /// then `+ lane_dot(linear, θ) + constant` ([`crate::tree::lane_dot`]).
    pub fn at(&self, theta: &[f64]) -> f64 {
        let q = &self.quadratic;
        let p = q.len().min(theta.len());
        let mut quad = 0.0;
        for i in 0..p {
            let mut row = 0.0;
            for j in i..p {
                let coefficient = if j == i { q[i][i] } else { q[i][j] + q[j][i] };
                row += coefficient * theta[j];
            }
            quad += theta[i] * row;
        }
        quad + crate::tree::lane_dot(&self.linear, theta) + self.constant
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Half-spaces a_i·θ ≤ b_i with ‖a_i‖₂ = 1, redundant rows removed.
    pub a: Vec<Vec<f64>>,
    pub b: Vec<f64>,
    /// Chebyshev centre and radius (largest inscribed ball).
    pub center: Vec<f64>,
    pub radius: f64,
    /// The output law on this region (first input, or all of z for a raw mpQP).
    pub law: AffineLaw,
    /// The full optimiser z(θ), when requested.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z_law: Option<AffineLaw>,
    pub value: QuadraticValue,
    /// Indices of the mpQP rows active on the region (original row numbering).
    pub active_set: Vec<usize>,
    /// Mode sequence the region came from (PWA problems), empty otherwise.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mode_sequence: Vec<usize>,
}

impl Region {
    /// Largest violation max_i (a_i·θ − b_i); ≤ 0 inside.
    pub fn violation(&self, theta: &[f64]) -> f64 {
        self.a
            .iter()
            .zip(&self.b)
            .map(|(row, b)| dot(row, theta) - b)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Every half-space holds at θ to within `tol`. Same arithmetic as [`Region::violation`]
    /// (`violation ≤ tol` exactly when this holds), but it stops at the first row that fails.
    pub fn contains(&self, theta: &[f64], tol: f64) -> bool {
        self.a
            .iter()
            .zip(&self.b)
            .all(|(row, b)| dot(row, theta) - b <= tol)
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverReport {
    /// Deterministic counters (no wall-clock times: the artifact must be byte-identical).
    pub stats: SolverStats,
    /// Every tolerance the solver used, by name.
    pub tolerances: std::collections::BTreeMap<String, f64>,
    /// What was done about conditioning, in words and numbers.
    pub conditioning: Conditioning,
    /// PWA synthesis statistics (mode sequences, dominance pruning); absent for linear problems.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pwa: Option<PwaReport>,
}

/// What the PWA synthesis did (`tessera::pwa`): mode sequences explored and pruned, regions
/// before and after removing those that can never be optimal.
///
/// `sequences_total = sequences_pruned + sequences_infeasible + sequences_feasible`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PwaReport {
    /// Number of modes M.
    pub modes: usize,
    /// Horizon N.
    pub horizon: usize,
    /// M^N (saturating).
    pub sequences_total: usize,
    /// Complete sequences never built because a proper prefix was infeasible for every θ.
    pub sequences_pruned: usize,
    /// Complete sequences whose mpQP is infeasible (LP on all N steps, or no full-dimensional
    /// region).
    pub sequences_infeasible: usize,
    /// Complete sequences with at least one full-dimensional region.
    pub sequences_feasible: usize,
    /// Prefix-feasibility LPs solved (prefixes of every length 1..N).
    pub prefix_lps: usize,
    /// Regions of all feasible sequences.
    pub regions_before_pruning: usize,
    /// Regions kept in the artifact.
    pub regions_after_pruning: usize,
    /// Regions removed as dominated.
    pub regions_dominated: usize,
    /// Ordered pairs (R, R′) that passed the cheap filter (bounding box, centre, value at the
    /// centre) and got the exact test.
    pub dominance_candidates: usize,
    /// LPs spent on the exact dominance tests.
    pub dominance_lps: usize,
    /// The dominance test, in words.
    pub dominance_test: String,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverStats {
    pub regions: usize,
    pub facets_explored: usize,
    pub qp_solves: usize,
    pub lp_solves: usize,
    /// Regions visited that turned out lower-dimensional and were dropped.
    pub lower_dimensional_dropped: usize,
    /// Degenerate points where more than one candidate active set had to be tried.
    pub degenerate_resolutions: usize,
    /// Facet pieces thinner than the coverage tolerance left unexplored (a certificate gap bound).
    pub slivers_ignored: usize,
    /// Facet pieces left uncovered because every region met beyond them was thinner than the
    /// solver's `min_radius` (lower-dimensional to the LPs' accuracy). Omitted when zero.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub thin_pieces_skipped: usize,
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Conditioning {
    /// Condition number of the Hessian as given (after eliminating equalities).
    pub hessian_condition_before: f64,
    /// After scaling.
    pub hessian_condition_after: f64,
    /// Human-readable list of what was done (scalings, eliminated rows, dropped duplicates).
    pub actions: Vec<String>,
}

/// A binary search tree for point location, flattened into tables.
///
/// Evaluation (identical in the tree evaluator, the generated Rust and the generated C):
/// 1. reject non-finite θ (`nonfinite`);
/// 2. θ outside the artifact's `domain` box widened by `tolerance` (some θ_i < min_i − tolerance
///    or > max_i + tolerance, each limit rounded once): `outside`. No multiplications; the leaf
///    checks leave out every row this box implies;
/// 3. start at node 0; at `Split { hyperplane: h, left, right }` go `left` if
///    `hyperplanes[h].normal · θ ≤ hyperplanes[h].offset`, else `right`; stop at `Leaf { leaf }`;
/// 4. scan `leaves[leaf].candidates` in order: a candidate matches when every `checks` hyperplane
///    holds (`normal · θ ≤ offset + tolerance`) and every `checks_reversed` hyperplane holds
///    reversed (`normal · θ ≥ offset − tolerance`); without `overlapping` the first match wins,
///    with it the match of lowest `values[value]` (ties: first);
/// 5. no match: `outside` (the state is outside the feasible set).
///
/// A forest (`roots` non-empty, overlapping artifacts only: one tree per mode sequence) does
/// steps 3–4 from every root in order and keeps the match of lowest value over all trees; a
/// tree whose `root_boxes` entry (widened by `tolerance`, as in step 2) does not contain θ is
/// skipped, since its regions lie in that box.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchTree {
    /// De-duplicated, unit-normalised hyperplanes.
    pub hyperplanes: Vec<Hyperplane>,
    /// Nodes in breadth-first order per tree; node 0 is the (first) root.
    pub nodes: Vec<TreeNode>,
    /// The roots of a forest: overlapping (PWA) artifacts get one tree per mode sequence, and
    /// the evaluation descends every tree and keeps the matching candidate of lowest value.
    /// Empty: one tree, rooted at node 0.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub roots: Vec<u32>,
    /// Per root of a forest, the bounding box of its tree's regions: θ outside it (by more than
    /// `tolerance`) skips that tree. Empty: no tree is skipped (also in artifacts written
    /// before the field existed, which therefore still load).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub root_boxes: Vec<BoxDomain>,
    pub leaves: Vec<Leaf>,
    /// Distinct output laws (regions with equal laws share one).
    pub laws: Vec<AffineLaw>,
    /// Value functions referenced by candidates (overlapping artifacts only; empty otherwise).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub values: Vec<QuadraticValue>,
    /// Absolute tolerance of the leaf checks (the evaluator's containment tolerance).
    pub tolerance: f64,
    pub stats: TreeStats,
}

impl SearchTree {
    /// The root nodes: `roots`, or node 0 when that is empty.
    pub fn root_nodes(&self) -> Vec<usize> {
        if self.roots.is_empty() {
            vec![0]
        } else {
            self.roots.iter().map(|&r| r as usize).collect()
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hyperplane {
    pub normal: Vec<f64>,
    pub offset: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TreeNode {
    Split {
        hyperplane: u32,
        left: u32,
        right: u32,
    },
    Leaf {
        leaf: u32,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Leaf {
    pub candidates: Vec<LeafCandidate>,
}

impl Leaf {
    /// Boundary checks of all candidates, both directions.
    pub fn check_count(&self) -> usize {
        self.candidates
            .iter()
            .map(|c| c.checks.len() + c.checks_reversed.len())
            .sum()
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeafCandidate {
    /// Index into `laws`.
    pub law: u32,
    /// Hyperplanes that must hold (≤) for the candidate to apply: the boundary rows of its
    /// region(s) that the path to the leaf does not already imply.
    pub checks: Vec<u32>,
    /// Hyperplanes that must hold reversed (≥).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub checks_reversed: Vec<u32>,
    /// Index into `values` (overlapping artifacts).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<u32>,
}

/// Size and worst-case cost of one evaluation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TreeStats {
    pub depth: usize,
    pub nodes: usize,
    pub leaves: usize,
    pub hyperplanes: usize,
    pub laws: usize,
    pub max_candidates_per_leaf: usize,
    /// Worst case of the comparisons of one evaluation: the 2·nθ of the domain-box check, then
    /// over all leaves (splits on the path + boundary checks + value comparisons).
    pub worst_case_comparisons: usize,
    /// Worst case multiply-adds (hyperplane tests, value functions and the law).
    pub worst_case_multiply_adds: usize,
    /// Boundary checks (hyperplane tests) in the worst leaf: with the domain-box check, the
    /// cost of saying "outside".
    pub worst_case_boundary_checks: usize,
    /// Table bytes with f64 and with f32 storage (smallest index types).
    pub bytes_f64: usize,
    pub bytes_f32: usize,
}

/// How an artifact file is encoded (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ArtifactFormat {
    /// Pretty-printed JSON, `.json`.
    Json,
    /// CBOR (RFC 8949), `.cbor`.
    Cbor,
}

impl ArtifactFormat {
    /// Both formats, JSON first.
    pub const ALL: [ArtifactFormat; 2] = [ArtifactFormat::Json, ArtifactFormat::Cbor];

    /// The file extension, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            ArtifactFormat::Json => "json",
            ArtifactFormat::Cbor => "cbor",
        }
    }

    /// The format whose [`ArtifactFormat::extension`] is `extension` (`json`, `cbor`).
    pub fn of_extension(extension: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.extension() == extension)
    }

    /// The format of a path's extension (`.json`, `.cbor`), if it names one.
    pub fn of_path(path: &std::path::Path) -> Option<Self> {
        Self::of_extension(path.extension()?.to_str()?)
    }

    /// The format of a file's contents: an artifact is a map, which in JSON starts with `{`
    /// (after white space) and in CBOR with a map header (major type 5, bytes 0xA0–0xBF).
    pub fn of_bytes(bytes: &[u8]) -> Option<Self> {
        match bytes.iter().find(|b| !b.is_ascii_whitespace())? {
            b'{' => Some(ArtifactFormat::Json),
            0xA0..=0xBF => Some(ArtifactFormat::Cbor),
            _ => None,
        }
    }
}

/// Why an artifact could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ArtifactError {
    #[error("artifact is not valid JSON for schema {SCHEMA_VERSION}: {0} (regenerate it with `tessera synth`)")]
    Json(#[from] serde_json::Error),
    #[error("artifact is not valid CBOR for schema {SCHEMA_VERSION}: {0} (regenerate it with `tessera synth`)")]
    Cbor(String),
    #[error("file is not an artifact: it starts neither with `{{` (JSON) nor with a CBOR map (write artifacts with `tessera synth`)")]
    UnknownFormat,
    #[error("artifact has schema_version {found}, this tessera reads {SCHEMA_VERSION}; regenerate it with `tessera synth`")]
    SchemaVersion { found: u64 },
    #[error("artifact field `{field}`: {problem} (the file is corrupt; regenerate it with `tessera synth`)")]
    Invalid { field: String, problem: String },
    #[error("artifact content hash mismatch: the file was edited after synthesis ({changes}); re-run `tessera synth`")]
    ContentHash {
        /// The parts whose content no longer matches their hash (`problem` first when it no
        /// longer matches `problem_hash`, then in field order).
        parts: Vec<String>,
        /// Per part, what was stored and what the content hashes to.
        changes: String,
    },
}

impl Artifact {
    /// Parses and checks an artifact: schema version first (so an old file gets the right
    /// message), then every dimension and every number.
    pub fn from_json(text: &str) -> Result<Self, ArtifactError> {
        let raw: serde_json::Value = serde_json::from_str(text)?;
        match raw.get("schema_version").and_then(|v| v.as_u64()) {
            Some(v) if v == u64::from(SCHEMA_VERSION) => {}
            Some(v) => return Err(ArtifactError::SchemaVersion { found: v }),
            None => {
                return Err(ArtifactError::Invalid {
                    field: "schema_version".into(),
                    problem: "missing or not an integer".into(),
                })
            }
        }
        let artifact: Artifact = serde_json::from_value(raw)?;
        artifact.check_content_hash()?;
        artifact.check()?;
        Ok(artifact)
    }

    /// The artifact as pretty JSON, sealed: the `content_hash` written is that of the content
    /// written ([`Artifact::sealed`]).
    pub fn to_json(&self) -> String {
        let sealed = self.sealed();
        let mut s = serde_json::to_string_pretty(&*sealed).expect("artifact serialises");
        s.push('\n');
        s
    }

    /// The hashes of the content as it is now (see [`ContentHash`]).
    pub fn compute_content_hash(&self) -> ContentHash {
        ContentHash {
            header: hash_part(&(
                self.schema_version,
                &self.tool_version,
                &self.name,
                self.kind,
                self.overlapping,
            )),
            problem: hash_part(&(&self.problem, &self.problem_hash)),
            dimensions: hash_part(&self.dimensions),
            domain: hash_part(&self.domain),
            regions: hash_part(&self.regions),
            solver: hash_part(&self.solver),
            tree: hash_part(&self.tree),
        }
    }

    /// Stores the hashes of the current content in `content_hash`. `tessera synth` seals what it
    /// writes; the encoders seal on the way out anyway ([`Artifact::sealed`]).
    pub fn seal(&mut self) {
        self.content_hash = self.compute_content_hash();
    }

    /// `self` when its `content_hash` matches its content (a loaded or sealed artifact: no
    /// copy), else a sealed copy. Every encoder writes this, so a file an encoder wrote always
    /// proves its content, also for an artifact built or changed in memory; only an edit of
    /// the file itself breaks the hash.
    pub fn sealed(&self) -> std::borrow::Cow<'_, Artifact> {
        let hash = self.compute_content_hash();
        if hash == self.content_hash {
            std::borrow::Cow::Borrowed(self)
        } else {
            let mut copy = self.clone();
            copy.content_hash = hash;
            std::borrow::Cow::Owned(copy)
        }
    }

    /// Checks, before anything else reads the content, that the file is what synthesis wrote:
    /// the embedded problem matches `problem_hash`, and every part matches its `content_hash`.
    /// The error names each part that changed.
    pub fn check_content_hash(&self) -> Result<(), ArtifactError> {
        let mut parts = Vec::new();
        let mut changes = Vec::new();
        let problem = crate::hash::problem_hash(&self.problem);
        if problem != self.problem_hash {
            parts.push("problem".to_string());
            changes.push(format!(
                "`problem` changed: `problem_hash` is {}, the embedded problem hashes to {problem}",
                self.problem_hash
            ));
        }
        let problem_reported = !parts.is_empty();
        let found = self.compute_content_hash();
        for ((part, stored), (_, content)) in
            self.content_hash.parts().into_iter().zip(found.parts())
        {
            // A changed problem is reported once, by the problem_hash check above.
            if stored != content && !(part == "problem" && problem_reported) {
                parts.push(part.to_string());
                changes.push(format!(
                    "`{part}` changed{}: `content_hash.{part}` is {stored}, the content hashes to {content}",
                    part_fields(part)
                ));
            }
        }
        if parts.is_empty() {
            return Ok(());
        }
        Err(ArtifactError::ContentHash {
            parts,
            changes: changes.join("; "),
        })
    }

    /// Parses and checks a CBOR artifact, with the same checks as [`Artifact::from_json`].
    pub fn from_cbor(bytes: &[u8]) -> Result<Self, ArtifactError> {
        match ciborium::from_reader::<Artifact, _>(bytes) {
            Ok(artifact) if artifact.schema_version == SCHEMA_VERSION => {
                artifact.check_content_hash()?;
                artifact.check()?;
                Ok(artifact)
            }
            Ok(artifact) => Err(ArtifactError::SchemaVersion {
                found: u64::from(artifact.schema_version),
            }),
            Err(e) => {
                // The error of an older or newer schema is its version, not the first field
                // that no longer fits.
                #[derive(Deserialize)]
                struct Version {
                    schema_version: Option<u64>,
                }
                match ciborium::from_reader::<Version, _>(bytes) {
                    Ok(Version {
                        schema_version: Some(v),
                    }) if v != u64::from(SCHEMA_VERSION) => {
                        Err(ArtifactError::SchemaVersion { found: v })
                    }
                    _ => Err(ArtifactError::Cbor(e.to_string())),
                }
            }
        }
    }

    /// The artifact as CBOR, sealed like [`Artifact::to_json`]; deterministic (fields in
    /// declaration order, maps of the embedded problem sorted, each number in the shortest exact
    /// width).
    pub fn to_cbor(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        ciborium::into_writer(&*self.sealed(), &mut bytes).expect("artifact serialises");
        bytes
    }

    /// Parses and checks an artifact in either format, told apart by its first byte.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ArtifactError> {
        match ArtifactFormat::of_bytes(bytes) {
            Some(ArtifactFormat::Json) => {
                let text = std::str::from_utf8(bytes).map_err(|e| ArtifactError::Invalid {
                    field: "(file)".into(),
                    problem: format!("JSON that is not UTF-8: {e}"),
                })?;
                Self::from_json(text)
            }
            Some(ArtifactFormat::Cbor) => Self::from_cbor(bytes),
            None => Err(ArtifactError::UnknownFormat),
        }
    }

    /// The artifact in `format`.
    pub fn encode(&self, format: ArtifactFormat) -> Vec<u8> {
        match format {
            ArtifactFormat::Json => self.to_json().into_bytes(),
            ArtifactFormat::Cbor => self.to_cbor(),
        }
    }

    /// Structural validation: every vector has the length the dimensions promise, every number
    /// is finite, and the search tree (if any) keeps every promise of [`crate::tree::check_tree`].
    pub fn check(&self) -> Result<(), ArtifactError> {
        let bad = |field: String, problem: String| Err(ArtifactError::Invalid { field, problem });
        let d = &self.dimensions;
        let len = |field: &str, found: usize, expected: usize| -> Result<(), ArtifactError> {
            if found != expected {
                return bad(field.into(), format!("length {found}, expected {expected}"));
            }
            Ok(())
        };
        len("dimensions.theta_names", d.theta_names.len(), d.ntheta)?;
        len("dimensions.output_names", d.output_names.len(), d.nout)?;
        len("domain.min", self.domain.min.len(), d.ntheta)?;
        len("domain.max", self.domain.max.len(), d.ntheta)?;
        for (i, (lo, hi)) in self.domain.min.iter().zip(&self.domain.max).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return bad(
                    format!("domain[{i}]"),
                    format!("min {lo}, max {hi}: need finite min ≤ max"),
                );
            }
        }
        for (r, region) in self.regions.iter().enumerate() {
            let f = |name: &str| format!("regions[{r}].{name}");
            len(&f("b"), region.b.len(), region.a.len())?;
            for (i, row) in region.a.iter().enumerate() {
                len(&f(&format!("a[{i}]")), row.len(), d.ntheta)?;
            }
            len(&f("center"), region.center.len(), d.ntheta)?;
            len(&f("law.offset"), region.law.offset.len(), d.nout)?;
            len(&f("law.gain"), region.law.gain.len(), d.nout)?;
            for (i, row) in region.law.gain.iter().enumerate() {
                len(&f(&format!("law.gain[{i}]")), row.len(), d.ntheta)?;
            }
            if let Some(z) = &region.z_law {
                len(&f("z_law.offset"), z.offset.len(), d.nz)?;
                len(&f("z_law.gain"), z.gain.len(), d.nz)?;
                for (i, row) in z.gain.iter().enumerate() {
                    len(&f(&format!("z_law.gain[{i}]")), row.len(), d.ntheta)?;
                }
            }
            len(&f("value.linear"), region.value.linear.len(), d.ntheta)?;
            len(
                &f("value.quadratic"),
                region.value.quadratic.len(),
                d.ntheta,
            )?;
            for (i, row) in region.value.quadratic.iter().enumerate() {
                len(&f(&format!("value.quadratic[{i}]")), row.len(), d.ntheta)?;
            }
            let numbers = region
                .a
                .iter()
                .flatten()
                .chain(&region.b)
                .chain(&region.center)
                .chain(std::iter::once(&region.radius))
                .chain(region.law.gain.iter().flatten())
                .chain(&region.law.offset)
                .chain(region.value.quadratic.iter().flatten())
                .chain(&region.value.linear)
                .chain(std::iter::once(&region.value.constant));
            if let Some(x) = numbers.into_iter().find(|x| !x.is_finite()) {
                return bad(f("*"), format!("non-finite number {x}"));
            }
        }
        if let Some(tree) = &self.tree {
            crate::tree::check_tree(self, tree).map_err(|problem| ArtifactError::Invalid {
                field: "tree".into(),
                problem: format!("{problem} (regenerate the artifact with `tessera synth`)"),
            })?;
        }
        Ok(())
    }
}

/// The fields a part of [`ContentHash`] covers when they are not just the part's name, for
/// messages.
fn part_fields(part: &str) -> &'static str {
    match part {
        "header" => " (schema_version, tool_version, name, kind or overlapping)",
        "problem" => " (problem or problem_hash)",
        _ => "",
    }
}

pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    const FIXTURE: &str = include_str!("../../tests/fixtures/pwa_two_mode_n3.json");

    /// Every field of the file but `content_hash` is in some part of it: a field added to
    /// `Artifact` without a part fails here, and changing any field's content changes its part.
    #[test]
    fn the_content_hash_covers_every_field() {
        let a = Artifact::from_json(FIXTURE).unwrap();
        let doc = serde_json::to_value(&a).unwrap();
        let fields: Vec<&str> = doc
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let covered = [
            "schema_version",
            "tool_version",
            "name",
            "kind",
            "overlapping",
            "problem",
            "problem_hash",
            "dimensions",
            "domain",
            "regions",
            "solver",
            "tree",
        ];
        for f in &fields {
            assert!(
                *f == "content_hash" || covered.contains(f),
                "`{f}` is in no part"
            );
        }
        // One change per field, each caught by exactly its part.
        type Change = fn(&mut Artifact);
        let changes: [(&str, Change); 12] = [
            ("header", |a| a.schema_version += 1),
            ("header", |a| a.tool_version.push('x')),
            ("header", |a| a.name.push('x')),
            ("header", |a| a.kind = ArtifactKind::Mpqp),
            ("header", |a| a.overlapping = !a.overlapping),
            ("problem", |a| a.problem["horizon"] = 9.into()),
            ("problem", |a| a.problem_hash.push('x')),
            ("dimensions", |a| a.dimensions.nz += 1),
            ("domain", |a| {
                a.domain.max[0] = f64::from_bits(a.domain.max[0].to_bits() + 1)
            }),
            ("regions", |a| a.regions[3].active_set.push(0)),
            ("solver", |a| a.solver.stats.lp_solves += 1),
            ("tree", |a| a.tree.as_mut().unwrap().tolerance *= 2.0),
        ];
        let parts = |h: &ContentHash| h.parts().map(|(p, s)| (p, s.to_string()));
        for (part, change) in changes {
            let mut b = a.clone();
            change(&mut b);
            let (before, after) = (parts(&a.content_hash), parts(&b.compute_content_hash()));
            for ((p, x), (_, y)) in before.iter().zip(&after) {
                assert_eq!(x != y, p == &part, "{part}: part {p}");
            }
        }
        // A sealed artifact is written as is; an unsealed one is sealed on the way out.
        assert!(matches!(a.sealed(), std::borrow::Cow::Borrowed(_)));
        let mut c = a.clone();
        c.content_hash = ContentHash::default();
        assert_eq!(Artifact::from_json(&c.to_json()).unwrap(), a);
        assert_eq!(Artifact::from_cbor(&c.to_cbor()).unwrap(), a);
    }

    /// The content hash is over the numbers as read, so a JSON artifact must read back the
    /// exact f64s synthesis wrote: serde_json's `float_roundtrip` (without it, 17-digit numbers
    /// could come back one ulp off, and the hash would call a good file edited).
    #[test]
    fn json_numbers_read_back_exactly() {
        // Numbers of the double-integrator fixture that a best-effort parser reads one ulp off.
        for text in [
            "0.9469705582094425",
            "-1.2439288539037145",
            "0.24558996769412278",
        ] {
            let exact: f64 = text.parse().unwrap();
            let direct: f64 = serde_json::from_str(text).unwrap();
            let value: serde_json::Value = serde_json::from_str(text).unwrap();
            assert_eq!(direct.to_bits(), exact.to_bits(), "{text}");
            assert_eq!(value.as_f64().unwrap().to_bits(), exact.to_bits(), "{text}");
        }
        let mut rng = crate::rng::SplitMix64::new(27);
        for k in 0..400_000 {
            // Half with any exponent, half of the magnitudes artifacts hold.
            let x = if k % 2 == 0 {
                f64::from_bits(rng.next_u64())
            } else {
                rng.range(-1.0, 1.0) * 10f64.powi(rng.below(13) as i32 - 6)
            };
            if !x.is_finite() {
                continue;
            }
            let text = serde_json::to_string(&x).unwrap();
            let back: f64 = serde_json::from_str(&text).unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{text}");
        }
    }
}
