//! The C99 emitter: an artifact's search tree as `<name>.h` and `<name>.c` for firmware.
//!
//! The files come from the Tera templates `templates/controller.h.tera` and
//! `templates/controller.c.tera` at the workspace root, embedded in the crate with `include_str!`
//! (the binary works from any directory). The `.c` holds the tree as `static const` tables
//! (index tables in the smallest of `uint8_t`/`uint16_t`/`uint32_t`, laid out exactly as
//! [`TableLayout`] counts them, so that `tessera info`'s byte counts are this file's) and
//!
//! ```c
//! int <name>_evaluate(const <real> theta[<NAME>_NTHETA], <real> u[<NAME>_NU]);
//! ```
//!
//! returning `<NAME>_OK` (0, `u` written), `<NAME>_OUTSIDE` (1) or `<NAME>_NONFINITE` (2), with
//! `<real>` `double` or `float`. It implements exactly the evaluation documented on
//! [`SearchTree`](crate::artifact::SearchTree), with the same operation order as the generated
//! Rust: no allocation, no recursion, no stdio, no libm, every loop bounded by a table size.
//!
//! Output is deterministic: the same artifact and options give byte-identical files.

use super::{candidate_tables, CandidateTables};
use crate::artifact::{Artifact, ArtifactError, ArtifactKind, TreeNode};
use crate::tree::{compute_stats, index_bytes, TableLayout};
use serde::Serialize;
use std::path::{Path, PathBuf};

const HEADER_TEMPLATE: &str = include_str!("../../../templates/controller.h.tera");
const SOURCE_TEMPLATE: &str = include_str!("../../../templates/controller.c.tera");
pub use crate::tree::DOT_UNROLL_MAX;

/// The written-out sum of `row[j] * theta[j]` in [`crate::tree::lane_dot`]'s order: lane k
/// holds the entries j ≡ k (mod 4) left to right, then (lane 0 + lane 1) + (lane 2 + lane 3);
/// empty lanes (θ shorter than 4) are left out, as adding their zero changes nothing.
fn lane_dot_sum(ntheta: usize) -> String {
    let lanes: Vec<String> = crate::tree::dot_lanes(ntheta)
        .iter()
        .map(|lane| {
            lane.iter()
                .map(|j| format!("row[{j}] * theta[{j}]"))
                .collect::<Vec<_>>()
                .join(" + ")
        })
        .collect();
    let pair = |a: &[String]| match a {
        [x] => x.clone(),
        [x, y] => format!("({x}) + ({y})"),
        _ => String::new(),
    };
    match lanes.len() {
        0 => "0".into(),
        1 | 2 => pair(&lanes),
        _ => format!("({}) + ({})", pair(&lanes[..2]), pair(&lanes[2..])),
    }
}

/// The shortest θ whose generated C dot product has a SIMD form ([`simd_dot`]). Below it the
/// registers are not full: on the double integrator (θ ∈ R²) the SIMD dot was 3 % slower than the
/// scalar one (`bench/peers/eval/alternate.sh`, docs/benchmarks.md), at θ ∈ R⁶ 8–13 % faster.
pub const SIMD_DOT_MIN: usize = 4;

/// The SIMD body of the generated C dot product ([`simd_dot`]), for the template.
#[derive(Serialize)]
struct SimdDot {
    /// The intrinsics header and the macro that guards it and the body.
    header: &'static str,
    guard: &'static str,
    body: String,
}

/// The same sum as [`lane_dot_sum`] with x86 SIMD, for a compiler that targets it (`#if
/// defined(__SSE2__)` for double, `__SSE__` for float; x86-64 always has both): the lanes of
/// [`crate::tree::dot_lanes`] side by side, double keeping lanes 0, 1 in one register and lanes
/// 2, 3 in another, float all four in one. Each lane adds its entries left to right and the
/// lanes combine as (0 + 1) + (2 + 3), so the result is the scalar sum's bit for bit (up to the
/// sign of a zero: where a lane has no entry left, the load pads it with +0). `None` for θ
/// shorter than [`SIMD_DOT_MIN`] and for the loop of θ longer than [`DOT_UNROLL_MAX`].
fn simd_dot(ntheta: usize, real: CReal) -> Option<SimdDot> {
    if !(SIMD_DOT_MIN..=DOT_UNROLL_MAX).contains(&ntheta) {
        return None;
    }
    // θ has ≥ 4 entries: all four lanes are used, lane 0 the longest.
    let lanes = crate::tree::dot_lanes(ntheta);
    // Entry i of lanes `first..first + width` (those lanes that still have one): the load of
    // row and theta at lane `first`'s entry, padded with 0 where a lane has run out.
    let load = |base: &str, first: usize, width: usize, i: usize| -> String {
        let j = lanes[first][i];
        let present = (first..first + width)
            .filter(|&k| lanes[k].len() > i)
            .count();
        let at = if j == 0 {
            base.to_string()
        } else {
            format!("{base} + {j}")
        };
        match (real, present == width) {
            (CReal::Double, true) => format!("_mm_loadu_pd({at})"),
            (CReal::Double, false) => format!("_mm_load_sd({at})"),
            (CReal::Float, true) => format!("_mm_loadu_ps({at})"),
            (CReal::Float, false) => {
                // _mm_set_ps takes the lanes high to low.
                let e: Vec<String> = (0..width)
                    .rev()
                    .map(|k| {
                        if k < present {
                            format!("{base}[{}]", j + k)
                        } else {
                            "0.0f".to_string()
                        }
                    })
                    .collect();
                format!("_mm_set_ps({})", e.join(", "))
            }
        }
    };
    let (registers, width, vtype, mul, add): (&[(&str, usize)], usize, _, _, _) = match real {
        CReal::Double => (
            &[("lo", 0), ("hi", 2)],
            2,
            "__m128d",
            "_mm_mul_pd",
            "_mm_add_pd",
        ),
        CReal::Float => (&[("v", 0)], 4, "__m128", "_mm_mul_ps", "_mm_add_ps"),
    };
    let product = |first: usize, i: usize| {
        format!(
            "{mul}({}, {})",
            load("row", first, width, i),
            load("theta", first, width, i)
        )
    };
    let mut lines = Vec::new();
    // Declarations first, then the later entries of each register in order.
    for &(reg, first) in registers {
        lines.push(format!("    {vtype} {reg} = {};", product(first, 0)));
    }
    for i in 1..lanes[0].len() {
        for &(reg, first) in registers {
            if lanes[first].len() > i {
                lines.push(format!("    {reg} = {add}({reg}, {});", product(first, i)));
            }
        }
    }
    let lane: Vec<String> = match real {
        CReal::Double => ["lo", "hi"]
            .iter()
            .flat_map(|r| {
                [
                    format!("_mm_cvtsd_f64({r})"),
                    format!("_mm_cvtsd_f64(_mm_unpackhi_pd({r}, {r}))"),
                ]
            })
            .collect(),
        CReal::Float => (0..4)
            .map(|k| {
                if k == 0 {
                    "_mm_cvtss_f32(v)".to_string()
                } else {
                    format!("_mm_cvtss_f32(_mm_shuffle_ps(v, v, _MM_SHUFFLE({k}, {k}, {k}, {k})))")
                }
            })
            .collect(),
    };
    lines.push(format!(
        "    return ({} + {}) + ({} + {});",
        lane[0], lane[1], lane[2], lane[3]
    ));
    let (header, guard) = match real {
        CReal::Double => ("emmintrin.h", "__SSE2__"),
        CReal::Float => ("xmmintrin.h", "__SSE__"),
    };
    Some(SimdDot {
        header,
        guard,
        body: lines.join("\n"),
    })
}

/// Scalar type of the generated tables, of θ and of u.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum CReal {
    /// `double`: agrees with the reference evaluator to rounding.
    #[default]
    Double,
    /// `float`, for FPUs without double precision (Cortex-M4F). The tree's tolerance is kept as
    /// is (it is far below float resolution), so a state within float rounding of a boundary may
    /// be classified either way.
    Float,
}

impl CReal {
    fn c_type(self) -> &'static str {
        match self {
            CReal::Double => "double",
            CReal::Float => "float",
        }
    }
    fn bytes(self) -> usize {
        match self {
            CReal::Double => 8,
            CReal::Float => 4,
        }
    }
}

/// What the emitter produces.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct COptions {
    pub real: CReal,
    /// Prefix of every external name and the file names `<name>.h`, `<name>.c`; `None` takes
    /// the artifact's name made into a C identifier (see [`c_name`]).
    pub name: Option<String>,
}

/// The two generated files.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CFiles {
    /// The prefix used (`<name>_evaluate`, `<name>.h`).
    pub name: String,
    pub header: String,
    pub source: String,
    /// Bytes of the `static const` tables in the `.c` (the real tables in the chosen precision
    /// and the index tables; empty tables take one placeholder element, since C has no empty
    /// arrays).
    pub table_bytes: usize,
}

/// Why no C could be generated. Every message says what to do.
#[derive(Debug, thiserror::Error)]
pub enum CEmitError {
    #[error("artifact `{name}` has no search tree, and the generated C evaluates the tree; re-run `tessera synth` on its problem with this tessera to write an artifact with a tree")]
    NoTree { name: String },
    #[error(transparent)]
    Artifact(#[from] ArtifactError),
    #[error("artifact `{name}`, search tree: {problem} (the file is corrupt; regenerate it with `tessera synth`)")]
    InvalidTree { name: String, problem: String },
    #[error(
        "artifact `{name}` has {what} = 0; a C controller needs at least one entry in θ and in u"
    )]
    Empty { name: String, what: &'static str },
    #[error("`{name}` is not a usable C identifier prefix (letters, digits and `_`, not starting with a digit or `_`, not a keyword); pass a name such as `{suggestion}`")]
    InvalidName { name: String, suggestion: String },
    #[error(transparent)]
    Unrepresentable(#[from] super::Unrepresentable),
    #[error(transparent)]
    FileName(#[from] crate::output::NameError),
    #[error("cannot write `{}`: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("internal error: template `{template}` failed to render ({message}); please report this with the artifact")]
    Template {
        template: &'static str,
        message: String,
    },
}

const C_KEYWORDS: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
    // C++ keywords, since the header is meant for C++ too.
    "bool",
    "class",
    "delete",
    "new",
    "namespace",
    "template",
    "this",
    "throw",
    "try",
    "catch",
    "private",
    "public",
    "protected",
    "virtual",
    "operator",
    "friend",
];

/// The artifact's name as a C prefix: lower case, every other character an underscore, `c_`
/// before a leading digit or underscore (identifiers starting with `_` are reserved at file
/// scope), `_c` after a keyword.
pub fn c_name(artifact_name: &str) -> String {
    let mut s = super::identifier_chars(artifact_name);
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit() || c == '_') {
        s.insert_str(0, "c_");
    }
    if C_KEYWORDS.contains(&s.as_str()) {
        s.push_str("_c");
    }
    s
}

fn valid_name(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic())
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !C_KEYWORDS.contains(&name)
}

/// Text made safe inside a `/* … */` comment: no control characters, no `*/`, no `/*` (which
/// `-Wcomment` flags), no `??` (trigraphs are on in strict C99).
fn comment_safe(text: &str) -> String {
    let mut s: String = text
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    loop {
        let next = s
            .replace("*/", "* /")
            .replace("/*", "/ *")
            .replace("??", "? ?");
        if next == s {
            return s;
        }
        s = next;
    }
}

/// A C floating constant that reads back as exactly `x` in the chosen precision: Rust's
/// shortest round-trip form (always with a `.` or an exponent), `f`-suffixed for float.
fn real_literal(x: f64, real: CReal) -> String {
    match real {
        CReal::Double => format!("{x:?}"),
        CReal::Float => format!("{:?}f", x as f32),
    }
}

fn index_c_type(bytes: usize) -> &'static str {
    match bytes {
        1 => "uint8_t",
        2 => "uint16_t",
        _ => "uint32_t",
    }
}

#[derive(Serialize)]
struct Table {
    doc: String,
    ctype: &'static str,
    name: &'static str,
    len: usize,
    body: String,
    #[serde(skip)]
    bytes: usize,
}

/// `items` as initialiser lines of `per_line` entries each (at least one entry: C has no empty
/// arrays, so an empty table holds one unused `0`).
fn body(items: &[String], per_line: usize, zero: &str) -> (String, usize) {
    if items.is_empty() {
        return (
            format!("    {zero} /* empty table: placeholder, never read */"),
            1,
        );
    }
    let lines: Vec<String> = items
        .chunks(per_line.max(1))
        .map(|chunk| format!("    {},", chunk.join(", ")))
        .collect();
    (lines.join("\n"), items.len())
}

fn real_table(
    name: &'static str,
    doc: &str,
    values: &[f64],
    per_line: usize,
    real: CReal,
) -> Table {
    let items: Vec<String> = values.iter().map(|x| real_literal(*x, real)).collect();
    let zero = real_literal(0.0, real);
    let (body, len) = body(&items, per_line, &zero);
    Table {
        doc: doc.into(),
        ctype: real.c_type(),
        name,
        len,
        body,
        bytes: len * real.bytes(),
    }
}

/// An index table whose element type holds `fits` (the argument [`TableLayout`] uses).
fn index_table(name: &'static str, doc: &str, values: &[usize], fits: usize) -> Table {
    let bytes = index_bytes(fits);
    let items: Vec<String> = values.iter().map(|x| x.to_string()).collect();
    let (body, len) = body(&items, 16, "0");
    Table {
        doc: doc.into(),
        ctype: index_c_type(bytes),
        name,
        len,
        body,
        bytes: len * bytes,
    }
}

#[derive(Serialize)]
struct NamedEntry {
    index: usize,
    name: String,
    min: String,
    max: String,
}

/// Renders `<name>.h` and `<name>.c` for `artifact`.
pub fn emit_c(artifact: &Artifact, options: &COptions) -> Result<CFiles, CEmitError> {
    artifact.check()?;
    let aname = artifact.name.clone();
    let tree = artifact.tree.as_ref().ok_or_else(|| CEmitError::NoTree {
        name: aname.clone(),
    })?;
    crate::tree::check_tree(artifact, tree).map_err(|problem| CEmitError::InvalidTree {
        name: aname.clone(),
        problem,
    })?;
    let d = &artifact.dimensions;
    let (ntheta, nu) = (d.ntheta, d.nout);
    for (what, n) in [("ntheta", ntheta), ("nout", nu)] {
        if n == 0 {
            return Err(CEmitError::Empty { name: aname, what });
        }
    }
    let name = match &options.name {
        Some(n) if valid_name(n) => {
            // A C identifier has only safe characters; this bounds its length.
            crate::output::check_name("--name", n)?;
            n.clone()
        }
        Some(n) => {
            return Err(CEmitError::InvalidName {
                name: n.clone(),
                suggestion: c_name(n),
            })
        }
        None => c_name(&artifact.name),
    };
    let real = options.real;

    // ---- flatten the tree, in TableLayout's order -----------------------------------------
    let nh = tree.hyperplanes.len();
    let nnodes = tree.nodes.len();
    let nleaves = tree.leaves.len();
    let nlaws = tree.laws.len();
    let nvalues = tree.values.len();
    let mut node_a = Vec::with_capacity(nnodes);
    let mut node_left = Vec::with_capacity(nnodes);
    let mut node_right = Vec::with_capacity(nnodes);
    for node in &tree.nodes {
        match *node {
            TreeNode::Split {
                hyperplane,
                left,
                right,
            } => {
                node_a.push(hyperplane as usize);
                node_left.push(left as usize);
                node_right.push(right as usize);
            }
            TreeNode::Leaf { leaf } => {
                node_a.push(leaf as usize);
                node_left.push(0);
                node_right.push(0);
            }
        }
    }
    let CandidateTables {
        leaf_start,
        law: cand_law,
        value: cand_value,
        check_start: cand_check_start,
        forward: cand_forward,
        checks,
    } = candidate_tables(tree);
    let ncand = cand_law.len();

    let normals: Vec<f64> = tree
        .hyperplanes
        .iter()
        .flat_map(|h| h.normal.iter().copied())
        .collect();
    let offsets: Vec<f64> = tree.hyperplanes.iter().map(|h| h.offset).collect();
    let laws = super::law_tables(tree, nu);
    let (gains, law_offsets) = (&laws.gains, &laws.offsets);
    let (vq, vl, vc): (Vec<f64>, Vec<f64>, Vec<f64>) = if artifact.overlapping {
        (
            tree.values
                .iter()
                .flat_map(crate::tree::packed_quadratic)
                .collect(),
            tree.values
                .iter()
                .flat_map(|v| v.linear.iter().copied())
                .collect(),
            tree.values.iter().map(|v| v.constant).collect(),
        )
    } else {
        (vec![], vec![], vec![])
    };

    let width = match real {
        CReal::Double => super::Width::F64,
        CReal::Float => super::Width::F32,
    };
    super::check_representable(artifact, tree, width)?;

    let (box_low, box_high) = crate::tree::box_limits(&artifact.domain, tree.tolerance);
    let mut tables = vec![
        real_table(
            "box_low",
            "The box checked before the descent: domain min - tol, rounded once.",
            &box_low,
            ntheta,
            real,
        ),
        real_table(
            "box_high",
            "Domain max + tol, rounded once.",
            &box_high,
            ntheta,
            real,
        ),
        real_table(
            "hp_normal",
            &format!("Unit normals of the {nh} hyperplanes, NTHETA entries each."),
            &normals,
            ntheta,
            real,
        ),
        real_table(
            "hp_offset",
            "Offsets: hyperplane h is normal_h . theta = hp_offset[h].",
            &offsets,
            4,
            real,
        ),
        index_table(
            "node_a",
            "Per node (breadth-first, node 0 the root): the hyperplane of a split, the leaf index of a leaf.",
            &node_a,
            nh.max(nleaves),
        ),
        index_table(
            "node_left",
            "Left child (taken when normal . theta <= offset); 0 marks a leaf.",
            &node_left,
            nnodes,
        ),
        index_table("node_right", "Right child; 0 for a leaf.", &node_right, nnodes),
        index_table(
            "leaf_start",
            "Leaf l holds candidates leaf_start[l] .. leaf_start[l + 1] - 1, tried in order.",
            &leaf_start,
            ncand,
        ),
        index_table(
            "cand_law",
            "Law of each candidate (index into the law tables).",
            &cand_law,
            nlaws,
        ),
        index_table(
            "cand_check_start",
            "Candidate c checks normal_h . theta <= offset_h + tol for the first cand_forward[c] h in checks[cand_check_start[c]] .. checks[cand_check_start[c + 1] - 1], and >= offset_h - tol for the others.",
            &cand_check_start,
            checks.len(),
        ),
        index_table(
            "cand_forward",
            "Number of each candidate's checks that must hold as <= (the reversed ones follow).",
            &cand_forward,
            cand_forward.iter().copied().max().unwrap_or(0),
        ),
        index_table(
            "checks",
            "Hyperplanes of the candidates' boundary checks.",
            &checks,
            nh,
        ),
    ];
    let roots = tree.root_nodes();
    if artifact.overlapping {
        tables.push(index_table(
            "cand_value",
            "Value function of each candidate; among matching candidates the lowest value wins.",
            &cand_value,
            nvalues,
        ));
        tables.push(index_table(
            "roots",
            "Root node of each tree of the forest (one per mode sequence); every tree is descended.",
            &roots,
            nnodes,
        ));
        if !tree.root_boxes.is_empty() {
            let (low, high) = crate::tree::root_box_limits(tree);
            tables.push(real_table(
                "root_low",
                "Per tree, the bounding box of its regions widened by tol, NTHETA entries each: theta outside it skips the tree.",
                &low,
                ntheta,
                real,
            ));
            tables.push(real_table(
                "root_high",
                "Upper corners.",
                &high,
                ntheta,
                real,
            ));
        }
    }
    // The outputs that differ between laws, law by law; those every law shares once (C has no
    // empty arrays, so their tables only when there are some).
    tables.push(index_table(
        "law_output",
        "Outputs that differ between the laws, in the order of law_gain and law_offset.",
        &laws.varying,
        nu,
    ));
    tables.push(real_table(
        "law_gain",
        &format!("Gains of the {nlaws} laws for law_output, one NVARYING x NTHETA block each."),
        gains,
        ntheta,
        real,
    ));
    tables.push(real_table(
        "law_offset",
        "Offsets of the laws for law_output, NVARYING each.",
        law_offsets,
        laws.varying.len().max(1),
        real,
    ));
    if !laws.shared.is_empty() {
        tables.push(index_table(
            "shared_output",
            "Outputs that every law computes alike, with one gain row and offset each.",
            &laws.shared,
            nu,
        ));
        tables.push(real_table(
            "shared_gain",
            "Gains of the shared outputs, NTHETA each.",
            &laws.shared_gains,
            ntheta,
            real,
        ));
        tables.push(real_table(
            "shared_offset",
            "Offsets of the shared outputs.",
            &laws.shared_offsets,
            nu,
            real,
        ));
    }
    if artifact.overlapping {
        tables.push(real_table(
            "value_quadratic",
            "Value functions theta' Q theta + l' theta + c: Q's upper triangle packed row by row (Q[i][i], then Q[i][j] + Q[j][i] for j > i), NPACKED each.",
            &vq,
            ntheta,
            real,
        ));
        tables.push(real_table(
            "value_linear",
            "Linear terms l of the value functions, NTHETA each.",
            &vl,
            ntheta,
            real,
        ));
        tables.push(real_table(
            "value_constant",
            "Constants c of the value functions.",
            &vc,
            4,
            real,
        ));
    }
    let table_bytes: usize = tables.iter().map(|t| t.bytes).sum();
    debug_assert!(
        table_bytes >= TableLayout::of(tree, ntheta, nu).bytes(real.bytes()),
        "tables are at least what TableLayout counts"
    );

    // ---- render ----------------------------------------------------------------------------
    let fmt_bound = |x: f64| format!("{x:?}");
    let theta: Vec<NamedEntry> = d
        .theta_names
        .iter()
        .enumerate()
        .map(|(i, n)| NamedEntry {
            index: i,
            name: comment_safe(n),
            min: fmt_bound(artifact.domain.min[i]),
            max: fmt_bound(artifact.domain.max[i]),
        })
        .collect();
    let outputs: Vec<NamedEntry> = d
        .output_names
        .iter()
        .enumerate()
        .map(|(i, n)| NamedEntry {
            index: i,
            name: comment_safe(n),
            min: String::new(),
            max: String::new(),
        })
        .collect();
    let upper = name.to_ascii_uppercase();
    let mut ctx = tera::Context::new();
    ctx.insert("name", &name);
    ctx.insert("NAME", &upper);
    ctx.insert("guard", &format!("TESSERA_{upper}_H"));
    ctx.insert("tool_version", env!("CARGO_PKG_VERSION"));
    ctx.insert("artifact_name", &comment_safe(&artifact.name));
    ctx.insert(
        "artifact_tool_version",
        &comment_safe(&artifact.tool_version),
    );
    ctx.insert("schema_version", &artifact.schema_version);
    ctx.insert("problem_hash", &comment_safe(&artifact.problem_hash));
    ctx.insert(
        "kind",
        match artifact.kind {
            ArtifactKind::Cftoc => "CFTOC",
            ArtifactKind::Mpqp => "mpQP",
        },
    );
    ctx.insert("overlapping", &artifact.overlapping);
    ctx.insert("npacked", &crate::tree::packed_len(ntheta));
    ctx.insert("nvarying", &laws.varying.len());
    ctx.insert("nshared", &laws.shared.len());
    ctx.insert("float", &(real == CReal::Float));
    ctx.insert("real", real.c_type());
    ctx.insert("zero", &real_literal(0.0, real));
    ctx.insert("ntheta", &ntheta);
    ctx.insert("box_comparisons", &(2 * ntheta));
    ctx.insert("unroll_max", &DOT_UNROLL_MAX);
    ctx.insert("dot_sum", &lane_dot_sum(ntheta));
    ctx.insert("simd", &simd_dot(ntheta, real));
    ctx.insert("nu", &nu);
    ctx.insert("nnodes", &nnodes);
    ctx.insert("nroots", &roots.len());
    ctx.insert("root_boxes", &!tree.root_boxes.is_empty());
    ctx.insert("regions", &artifact.regions.len());
    ctx.insert("theta", &theta);
    ctx.insert("outputs", &outputs);
    // Recomputed from the tables, so the header is right even for hand-built trees.
    ctx.insert("stats", &compute_stats(tree, ntheta, nu));
    ctx.insert("table_bytes", &table_bytes);
    ctx.insert("tolerance", &real_literal(tree.tolerance, real));
    ctx.insert("tables", &tables);
    let render = |template: &'static str, text: &str| {
        tera::Tera::one_off(text, &ctx, false).map_err(|e| CEmitError::Template {
            template,
            message: format!("{e:?}"),
        })
    };
    let header = render("controller.h.tera", HEADER_TEMPLATE)?;
    let source = render("controller.c.tera", SOURCE_TEMPLATE)?;
    Ok(CFiles {
        name,
        header,
        source,
        table_bytes,
    })
}

/// Renders the files and writes `<dir>/<name>.h` and `<dir>/<name>.c` (creating `dir`).
/// Returns the two paths, header first.
pub fn write_c(
    artifact: &Artifact,
    options: &COptions,
    dir: &Path,
) -> Result<(PathBuf, PathBuf), CEmitError> {
    let files = emit_c(artifact, options)?;
    let h = dir.join(format!("{}.h", files.name));
    let c = dir.join(format!("{}.c", files.name));
    std::fs::create_dir_all(dir).map_err(|source| CEmitError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    // Both files to temporary files first, then renamed: a failure leaves the old pair.
    let write = |e: crate::output::WriteError| CEmitError::Write {
        path: e.path,
        source: e.source,
    };
    let mut staged = crate::output::Staged::new();
    staged.add(&h, &files.header).map_err(write)?;
    staged.add(&c, &files.source).map_err(write)?;
    staged.commit().map_err(write)?;
    Ok((h, c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_become_c_identifiers() {
        assert_eq!(c_name("double_integrator_n10"), "double_integrator_n10");
        assert_eq!(c_name("Quad-Rotor M5"), "quad_rotor_m5");
        assert_eq!(c_name("5x"), "c_5x");
        assert_eq!(c_name("_x"), "c__x");
        assert_eq!(c_name(""), "c_");
        assert_eq!(c_name("int"), "int_c");
        assert!(valid_name("abc_1") && !valid_name("1abc") && !valid_name("_a"));
        assert!(!valid_name("a-b") && !valid_name("float") && !valid_name(""));
    }

    #[test]
    fn comments_cannot_be_closed_early() {
        assert_eq!(comment_safe("a*/b/*c??/d\ne"), "a* /b/ *c? ?/d e");
        assert_eq!(comment_safe("***//"), "*** //");
        assert!(!comment_safe("*/*/").contains("*/"));
    }

    #[test]
    fn literals_round_trip() {
        assert_eq!(real_literal(1.0, CReal::Double), "1.0");
        assert_eq!(real_literal(-0.1, CReal::Double), "-0.1");
        assert_eq!(real_literal(1e-9, CReal::Double), "1e-9");
        assert_eq!(real_literal(0.1, CReal::Float), "0.1f");
        assert_eq!(real_literal(1e300, CReal::Double), "1e300");
    }

    /// The SIMD dot of every length that has one, both precisions, is the scalar sum bit for
    /// bit on random rows: a C program holds both (gcc, `-std=c99 -Wall -Wextra -Werror
    /// -pedantic -O2`) and counts the differing bit patterns. x86 only (elsewhere the SIMD path
    /// is not compiled in).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn simd_dot_is_the_scalar_sum_bit_for_bit() {
        let dir = std::env::temp_dir().join(format!("tessera-simd-dot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for real in [CReal::Double, CReal::Float] {
            let t = real.c_type();
            assert!(simd_dot(SIMD_DOT_MIN - 1, real).is_none());
            for ntheta in SIMD_DOT_MIN..=DOT_UNROLL_MAX {
                let SimdDot { header, body, .. } = simd_dot(ntheta, real).unwrap();
                let sum = lane_dot_sum(ntheta);
                let src = format!(
                    "#include <stdio.h>\n#include <string.h>\n#include <{header}>\n\
                     static {t} simd(const {t} *row, const {t} *theta)\n{{\n{body}\n}}\n\
                     static {t} scalar(const {t} *row, const {t} *theta)\n{{\n    return {sum};\n}}\n\
                     int main(void)\n{{\n    unsigned long s = 12345u;\n    int k, j, bad = 0;\n\
                     {t} row[{ntheta}], theta[{ntheta}], a, b;\n\
                     for (k = 0; k < 20000; ++k) {{\n\
                     for (j = 0; j < {ntheta}; ++j) {{\n\
                     s = s * 6364136223846793005ul + 1442695040888963407ul;\n\
                     row[j] = ({t})((double)(s >> 11) / 9007199254740992.0 * 2.0 - 1.0);\n\
                     s = s * 6364136223846793005ul + 1442695040888963407ul;\n\
                     theta[j] = ({t})(((double)(s >> 11) / 9007199254740992.0 * 2.0 - 1.0) * (double)(1 << (j % 7)));\n\
                     }}\n\
                     a = simd(row, theta);\n    b = scalar(row, theta);\n\
                     if (memcmp(&a, &b, sizeof a) != 0) {{\n            ++bad;\n        }}\n\
                     }}\n    printf(\"%d\\n\", bad);\n    return 0;\n}}\n"
                );
                let c = dir.join(format!("dot_{t}_{ntheta}.c"));
                std::fs::write(&c, src).unwrap();
                let exe = c.with_extension("");
                let out = std::process::Command::new("gcc")
                    .args([
                        "-std=c99",
                        "-Wall",
                        "-Wextra",
                        "-Werror",
                        "-pedantic",
                        "-O2",
                        "-o",
                    ])
                    .arg(&exe)
                    .arg(&c)
                    .output()
                    .expect("gcc runs");
                assert!(
                    out.status.success(),
                    "{}: {}",
                    c.display(),
                    String::from_utf8_lossy(&out.stderr)
                );
                let run = std::process::Command::new(&exe).output().unwrap();
                let bad = String::from_utf8_lossy(&run.stdout).trim().to_string();
                assert_eq!(
                    bad, "0",
                    "{t}, NTHETA = {ntheta}: {bad} of 20000 sums differ"
                );
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
