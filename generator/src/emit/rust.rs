//! The Rust emitter: an artifact's search tree as a self-contained, `no_std`, allocation-free,
//! `forbid(unsafe_code)` Rust module.
//!
//! The module holds the tree as `static` tables (index tables in the smallest unsigned type that
//! holds their entries) and `evaluate`, which implements exactly the evaluation documented on
//! [`SearchTree`](crate::artifact::SearchTree). Three ways to use it:
//!
//! - `tessera_macros::include_controller!("artifact.json")` at the call site;
//! - [`Builder`] in a `build.rs`, which writes `$OUT_DIR/<name>.rs` for `include!`;
//! - [`emit_rust`] / [`emit_rust_file`] directly.
//!
//! An artifact without a tree is an error ([`EmitError::NoTree`]): there is no sequential-search
//! fallback, because its cost grows with the number of regions and a controller that is
//! silently a hundred times slower than its `tessera info` report is worse than a clear message.
//!
//! Output is deterministic: the same artifact and options give the same tokens, byte for byte.

use crate::artifact::{Artifact, ArtifactError, TreeNode};
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};
use std::path::{Path, PathBuf};

/// Scalar type of the generated tables, of θ and of the output.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Precision {
    /// `f64` tables and arithmetic (agrees with the reference evaluator to rounding).
    #[default]
    F64,
    /// `f32` tables and arithmetic, for FPUs without double precision. The tree's tolerance is
    /// kept as is (it is far below f32 resolution), so a state within f32 rounding of a
    /// boundary may be classified either way.
    F32,
}

impl Precision {
    fn ty(self) -> Ident {
        match self {
            Precision::F64 => format_ident!("f64"),
            Precision::F32 => format_ident!("f32"),
        }
    }
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "f64" | "F64" | "double" => Ok(Precision::F64),
            "f32" | "F32" | "float" => Ok(Precision::F32),
            other => Err(format!("unknown precision `{other}` (use `f64` or `f32`)")),
        }
    }
}

/// What the emitter produces.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RustOptions {
    pub precision: Precision,
    /// Name of the generated module; `None` takes the artifact's name, made into an identifier
    /// (see [`module_name`]).
    pub name: Option<String>,
    /// Visibility of the module, as Rust source: `"pub"` (the default), `"pub(crate)"`,
    /// `"pub(super)"` or `""` (private).
    pub visibility: String,
}

impl Default for RustOptions {
    fn default() -> Self {
        RustOptions {
            precision: Precision::F64,
            name: None,
            visibility: "pub".into(),
        }
    }
}

/// Why no code could be generated. Every message says what to do.
#[derive(Debug, thiserror::Error)]
pub enum EmitError {
    #[error("artifact `{name}` has no search tree, and the generated code evaluates the tree; re-run `tessera synth` on its problem with this tessera to write an artifact with a tree")]
    NoTree { name: String },
    #[error(transparent)]
    Artifact(#[from] ArtifactError),
    #[error("artifact `{name}`, search tree: {problem} (the file is corrupt; regenerate it with `tessera synth`)")]
    InvalidTree { name: String, problem: String },
    #[error("`{name}` is not a Rust identifier, so it cannot name the controller module; pass a name such as `{suggestion}`")]
    InvalidName { name: String, suggestion: String },
    #[error(transparent)]
    Unrepresentable(#[from] super::Unrepresentable),
    #[error(transparent)]
    FileName(#[from] crate::output::NameError),
    #[error("`{visibility}` is not a Rust visibility; use `pub`, `pub(crate)`, `pub(super)` or nothing (private)")]
    InvalidVisibility { visibility: String },
    #[error("cannot read artifact `{}`: {source} (check the path; it is relative to the package's manifest directory)", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("artifact `{}`: {source}", path.display())]
    ArtifactFile {
        path: PathBuf,
        source: ArtifactError,
    },
    #[error("cannot write `{}`: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("no artifact given; call `.artifact(\"path/to/artifact.json\")` before `.compile()`")]
    NoArtifact,
    #[error(
        "no output directory: call `.out_dir(...)`, or run from a build script (OUT_DIR is unset)"
    )]
    NoOutDir,
    #[error("internal error: the generated code does not parse ({0}); please report this with the artifact")]
    Internal(String),
}

/// The artifact's name as a module identifier: lower case, every other character an underscore,
/// a leading underscore before a digit, a trailing one after a keyword.
pub fn module_name(artifact_name: &str) -> String {
    let mut s = super::identifier_chars(artifact_name);
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, '_');
    }
    if s == "_" {
        s = "controller".into();
    }
    if syn::parse_str::<Ident>(&s).is_err() {
        s.push('_');
    }
    s
}

fn parse_name(name: &str) -> Result<Ident, EmitError> {
    match syn::parse_str::<Ident>(name) {
        Ok(ident) if name != "_" => Ok(ident),
        _ => Err(EmitError::InvalidName {
            name: name.into(),
            suggestion: module_name(name),
        }),
    }
}

fn parse_visibility(visibility: &str) -> Result<TokenStream, EmitError> {
    match syn::parse_str::<syn::Visibility>(visibility) {
        Ok(vis) => Ok(quote!(#vis)),
        Err(_) => Err(EmitError::InvalidVisibility {
            visibility: visibility.into(),
        }),
    }
}

use super::{candidate_tables, CandidateTables};
use crate::tree::check_tree;

/// The generated `dot`: [`crate::tree::lane_dot`]'s order (four partial sums over the entries
/// j ≡ k (mod 4), then (0 + 1) + (2 + 3)), written out as one expression over a fixed-size row
/// up to [`crate::tree::DOT_UNROLL_MAX`] parameters, a loop beyond.
fn dot_function(ntheta: usize) -> TokenStream {
    use crate::tree::DOT_UNROLL_MAX;
    let doc = quote! {
        /// Four partial sums over the entries j ≡ k (mod 4), then (0 + 1) + (2 + 3): short
        /// dependency chains, and the order of the tree evaluator.
    };
    if ntheta == 0 || ntheta > DOT_UNROLL_MAX {
        return quote! {
            #doc
            fn dot(row: &[Real], theta: &[Real; NTHETA]) -> Real {
                let mut s: [Real; 4] = [0.0; 4];
                for (j, (a, t)) in row.iter().zip(theta.iter()).enumerate() {
                    s[j % 4] += a * t;
                }
                (s[0] + s[1]) + (s[2] + s[3])
            }
        };
    }
    let lanes: Vec<TokenStream> = crate::tree::dot_lanes(ntheta)
        .iter()
        .map(|lane| {
            let mut terms = lane.iter().map(|&j| {
                let j = Literal::usize_unsuffixed(j);
                quote!(row[#j] * theta[#j])
            });
            let first = terms.next().unwrap_or_default();
            terms.fold(first, |acc, t| quote!(#acc + #t))
        })
        .collect();
    let pair = |a: &[TokenStream]| match a {
        [x] => x.clone(),
        [x, y] => quote!((#x) + (#y)),
        _ => TokenStream::new(),
    };
    let sum = match lanes.len() {
        1 | 2 => pair(&lanes),
        _ => {
            let (l, r) = (pair(&lanes[..2]), pair(&lanes[2..]));
            quote!((#l) + (#r))
        }
    };
    quote! {
        #doc
        fn dot(row: &[Real], theta: &[Real; NTHETA]) -> Real {
            // Every call passes NTHETA entries; a shorter row (impossible) gives NaN, which no
            // comparison accepts.
            let Some(row) = row.first_chunk::<NTHETA>() else {
                return Real::NAN;
            };
            #sum
        }
    }
}

/// A float literal that reads back as exactly `x` in the chosen precision (finite `x` only; the
/// tables are checked first). Negative numbers are a `-` and a literal, as Rust parses them.
fn real(x: f64, precision: Precision) -> TokenStream {
    let text = match precision {
        Precision::F64 => format!("{:?}", x.abs()),
        Precision::F32 => format!("{:?}", (x as f32).abs()),
    };
    // `{:?}` of a finite float is the shortest round-trip form and always has a `.` or an
    // exponent, so it is a float literal; fall back to an unsuffixed literal in any case.
    let lit: Literal = text
        .parse()
        .unwrap_or_else(|_| Literal::f64_unsuffixed(x.abs()));
    if x.is_sign_negative() {
        quote!(-#lit)
    } else {
        quote!(#lit)
    }
}

fn reals<'a>(xs: impl IntoIterator<Item = &'a f64>, precision: Precision) -> Vec<TokenStream> {
    xs.into_iter().map(|x| real(*x, precision)).collect()
}

/// The smallest unsigned type that holds `max`.
fn index_type(max: usize) -> Ident {
    if max <= u8::MAX as usize {
        format_ident!("u8")
    } else if max <= u16::MAX as usize {
        format_ident!("u16")
    } else {
        format_ident!("u32")
    }
}

fn index_lits(xs: &[usize]) -> Vec<Literal> {
    xs.iter().map(|x| Literal::usize_unsuffixed(*x)).collect()
}

/// `#[doc = " text"]` for every line of `text`.
fn doc(text: &str) -> TokenStream {
    let lines = text.lines().map(|l| format!(" {l}"));
    quote!(#(#[doc = #lines])*)
}

fn index_table(name: &str, docs: &str, values: &[usize]) -> TokenStream {
    let ident = format_ident!("{}", name);
    let ty = index_type(values.iter().copied().max().unwrap_or(0));
    let len = values.len();
    let lits = index_lits(values);
    let docs = doc(docs);
    quote! {
        #docs
        static #ident: [#ty; #len] = [#(#lits),*];
    }
}

/// The controller module for `artifact` as tokens: `#[forbid(unsafe_code)] <vis> mod <name> { … }`.
pub fn emit_rust(artifact: &Artifact, options: &RustOptions) -> Result<TokenStream, EmitError> {
    artifact.check()?;
    let tree = artifact.tree.as_ref().ok_or_else(|| EmitError::NoTree {
        name: artifact.name.clone(),
    })?;
    check_tree(artifact, tree).map_err(|problem| EmitError::InvalidTree {
        name: artifact.name.clone(),
        problem,
    })?;
    let name = match &options.name {
        Some(name) => parse_name(name)?,
        None => parse_name(&module_name(&artifact.name))?,
    };
    let vis = parse_visibility(&options.visibility)?;
    let p = options.precision;
    let width = match p {
        Precision::F64 => super::Width::F64,
        Precision::F32 => super::Width::F32,
    };
    super::check_representable(artifact, tree, width)?;
    let real_ty = p.ty();
    let d = &artifact.dimensions;
    let (ntheta, nu) = (d.ntheta, d.nout);
    let dot_fn = dot_function(ntheta);

    // ---- tables --------------------------------------------------------------------------
    let nh = tree.hyperplanes.len();
    let normals = reals(tree.hyperplanes.iter().flat_map(|h| &h.normal), p);
    let offsets = reals(tree.hyperplanes.iter().map(|h| &h.offset), p);
    let normals_len = nh * ntheta;

    let nnodes = tree.nodes.len();
    let node_rows: Vec<[usize; 3]> = tree
        .nodes
        .iter()
        .map(|n| match *n {
            TreeNode::Split {
                hyperplane,
                left,
                right,
            } => [hyperplane as usize, left as usize, right as usize],
            TreeNode::Leaf { leaf } => [leaf as usize, 0, 0],
        })
        .collect();
    let node_ty = index_type(node_rows.iter().flatten().copied().max().unwrap_or(0));
    let node_lits = node_rows.iter().map(|row| {
        let lits = index_lits(row);
        quote!([#(#lits),*])
    });

    let CandidateTables {
        leaf_start,
        law: cand_law,
        value: cand_value,
        check_start: cand_checks,
        forward: cand_forward,
        checks,
    } = candidate_tables(tree);

    let nlaws = tree.laws.len();
    let laws = super::law_tables(tree, nu);
    let gains = reals(&laws.gains, p);
    let law_offsets = reals(&laws.offsets, p);
    let gains_len = laws.gains.len();
    let law_offsets_len = laws.offsets.len();
    // Outputs that every law shares are written once (`SHARED_*`, empty when none is); the law
    // tables hold the others, in the order of `VARYING_OUTPUTS`.
    let (nvarying, nshared) = (laws.varying.len(), laws.shared.len());
    let out_ty = index_type(nu);
    let (varying, shared) = (index_lits(&laws.varying), index_lits(&laws.shared));
    let shared_gains = reals(&laws.shared_gains, p);
    let shared_offsets = reals(&laws.shared_offsets, p);
    let shared_gains_len = laws.shared_gains.len();
    let law_table_items = quote! {
        /// Outputs that differ between the laws, in the order of `LAW_GAIN` and `LAW_OFFSET`.
        static VARYING_OUTPUTS: [#out_ty; #nvarying] = [#(#varying),*];
        const NVARYING: usize = #nvarying;
        /// Gains of the laws for `VARYING_OUTPUTS`, one `NVARYING × NTHETA` block each.
        static LAW_GAIN: [Real; #gains_len] = [#(#gains),*];
        /// Offsets of the laws for `VARYING_OUTPUTS`, `NVARYING` each.
        static LAW_OFFSET: [Real; #law_offsets_len] = [#(#law_offsets),*];
        /// Outputs that every law computes alike, with their one gain row and offset.
        static SHARED_OUTPUTS: [#out_ty; #nshared] = [#(#shared),*];
        static SHARED_GAIN: [Real; #shared_gains_len] = [#(#shared_gains),*];
        static SHARED_OFFSET: [Real; #nshared] = [#(#shared_offsets),*];
    };

    let tolerance = real(tree.tolerance, p);
    let theta_names = &d.theta_names;
    let output_names = &d.output_names;
    let (box_low, box_high) = crate::tree::box_limits(&artifact.domain, tree.tolerance);
    let (box_low, box_high) = (reals(&box_low, p), reals(&box_high, p));
    let domain_min = reals(&artifact.domain.min, p);
    let domain_max = reals(&artifact.domain.max, p);
    let problem_hash = &artifact.problem_hash;
    let artifact_name = &artifact.name;
    let s = &tree.stats;
    let (depth, worst_cmp, worst_madd) = (
        s.depth,
        s.worst_case_comparisons,
        s.worst_case_multiply_adds,
    );

    let node_table_doc = doc(
        "The tree, breadth-first, node 0 the root. A split is `[hyperplane, left, right]`: go \
         left when `normal · θ ≤ offset`. A leaf is `[leaf, 0, 0]` (no split has child 0, \
         since children come after their parent).",
    );
    let leaf_table = index_table(
        "LEAF_CANDIDATES",
        "Leaf `l` holds candidates `LEAF_CANDIDATES[l]..LEAF_CANDIDATES[l + 1]`, tried in order.",
        &leaf_start,
    );
    let law_table = index_table(
        "CANDIDATE_LAW",
        "Law of each candidate (index into the law tables).",
        &cand_law,
    );
    let checks_table = index_table(
        "CANDIDATE_CHECKS",
        "Candidate `c` needs `normal · θ ≤ offset + TOLERANCE` for the first \
         `CANDIDATE_FORWARD[c]` hyperplanes of `CHECKS[CANDIDATE_CHECKS[c]..CANDIDATE_CHECKS[c + 1]]` \
         and `normal · θ ≥ offset − TOLERANCE` for the others.",
        &cand_checks,
    );
    let forward_table = index_table(
        "CANDIDATE_FORWARD",
        "Number of each candidate's checks that must hold as ≤ (the reversed ones follow).",
        &cand_forward,
    );
    let checks_list = index_table(
        "CHECKS",
        "Hyperplane indices of the candidates' boundary checks.",
        &checks,
    );

    // ---- candidate selection (first match, or lowest value when overlapping) ------------
    let (value_tables, select) = if artifact.overlapping {
        let nv = tree.values.len();
        let packed: Vec<f64> = tree
            .values
            .iter()
            .flat_map(crate::tree::packed_quadratic)
            .collect();
        let quad = reals(&packed, p);
        let lin = reals(tree.values.iter().flat_map(|v| &v.linear), p);
        let cst = reals(tree.values.iter().map(|v| &v.constant), p);
        let npacked = crate::tree::packed_len(ntheta);
        let (quad_len, lin_len) = (nv * npacked, nv * ntheta);
        let value_table = index_table(
            "CANDIDATE_VALUE",
            "Value function of each candidate; overlapping candidates resolve to the lowest value.",
            &cand_value,
        );
        let tables = quote! {
            #value_table
            /// Value functions `θᵀ·Q·θ + lᵀθ + c`, `Q`'s upper triangle packed row by row
            /// (`Q[i][i]`, then `Q[i][j] + Q[j][i]` for j > i), `NPACKED` entries each.
            static VALUE_QUADRATIC: [Real; #quad_len] = [#(#quad),*];
            static VALUE_LINEAR: [Real; #lin_len] = [#(#lin),*];
            static VALUE_CONSTANT: [Real; #nv] = [#(#cst),*];
            const NPACKED: usize = #npacked;

            fn value(v: usize, theta: &[Real; NTHETA]) -> Real {
                let q = &VALUE_QUADRATIC[v * NPACKED..(v + 1) * NPACKED];
                let mut quad: Real = 0.0;
                let mut k = 0;
                for i in 0..NTHETA {
                    let mut row: Real = 0.0;
                    for t in &theta[i..] {
                        row += q[k] * t;
                        k += 1;
                    }
                    quad += theta[i] * row;
                }
                quad + dot(&VALUE_LINEAR[v * NTHETA..(v + 1) * NTHETA], theta) + VALUE_CONSTANT[v]
            }
        };
        let roots = tree.root_nodes();
        let nroots = roots.len();
        let root_ty = index_type(roots.iter().copied().max().unwrap_or(0));
        let root_lits = index_lits(&roots);
        // Root boxes: a tree whose box (widened by the tolerance) misses θ is skipped.
        let (root_box_tables, skip) = if tree.root_boxes.is_empty() {
            (quote!(), quote!(let _ = r;))
        } else {
            let (low, high) = crate::tree::root_box_limits(tree);
            let len = low.len();
            let (low, high) = (reals(&low, p), reals(&high, p));
            (
                quote! {
                    /// Per tree, the bounding box of its regions widened by `TOLERANCE`,
                    /// `NTHETA` entries each: θ outside it skips the tree.
                    static ROOT_LOW: [Real; #len] = [#(#low),*];
                    static ROOT_HIGH: [Real; #len] = [#(#high),*];
                },
                quote! {
                    if !in_box(
                        theta,
                        &ROOT_LOW[r * NTHETA..(r + 1) * NTHETA],
                        &ROOT_HIGH[r * NTHETA..(r + 1) * NTHETA],
                    ) {
                        continue;
                    }
                },
            )
        };
        let tables = quote! {
            #tables
            /// Roots of the trees (one per mode sequence): every tree is descended.
            static ROOTS: [#root_ty; #nroots] = [#(#root_lits),*];
            #root_box_tables
        };
        let select = quote! {
            let mut best: Option<(usize, Real)> = None;
            for (r, &root) in ROOTS.iter().enumerate() {
                #skip
                let (first, end) = leaf_candidates(descend(root as usize, theta));
                for c in first..end {
                    if matches(c, theta) {
                        let v = value(CANDIDATE_VALUE[c] as usize, theta);
                        if best.map_or(true, |(_, b)| v < b) {
                            best = Some((CANDIDATE_LAW[c] as usize, v));
                        }
                    }
                }
            }
            match best {
                Some((law, _)) => Ok(law),
                None => Err(EvalError::Outside),
            }
        };
        (tables, select)
    } else {
        let select = quote! {
            let (first, end) = leaf_candidates(descend(0, theta));
            (first..end)
                .find(|&c| matches(c, theta))
                .map(|c| CANDIDATE_LAW[c] as usize)
                .ok_or(EvalError::Outside)
        };
        (quote!(), select)
    };

    let module_doc = doc(&format!(
        "Explicit MPC controller `{artifact_name}` (problem hash {problem_hash}), generated by \
         tessera {version} from its artifact: do not edit.\n\n\
         `evaluate` locates θ in the search tree (depth {depth}, {nnodes} nodes, {nlaws} \
         laws; worst case {worst_cmp} comparisons and {worst_madd} multiply-adds) and applies \
         that region's affine law. No allocation, no `std`, no `unsafe`.",
        version = env!("CARGO_PKG_VERSION"),
    ));
    let overlapping = artifact.overlapping;
    let real_doc = doc(&format!(
        "Scalar type of the tables, of θ and of the output ({real_ty})."
    ));

    Ok(quote! {
        #module_doc
        #[forbid(unsafe_code)]
        #[allow(dead_code, unknown_lints, clippy::excessive_precision, clippy::unreadable_literal, clippy::approx_constant, clippy::unnecessary_map_or)]
        #vis mod #name {
            #real_doc
            pub type Real = #real_ty;
            /// Length of the parameter θ (the state, and measured parameters where the problem has them).
            pub const NTHETA: usize = #ntheta;
            /// Length of the output (the first input u(0), or z for a raw mpQP).
            pub const NU: usize = #nu;
            /// Names of θ's entries.
            pub const THETA_NAMES: [&str; NTHETA] = [#(#theta_names),*];
            /// Names of the output's entries.
            pub const OUTPUT_NAMES: [&str; NU] = [#(#output_names),*];
            /// Lower corner of the partitioned parameter box.
            pub const DOMAIN_MIN: [Real; NTHETA] = [#(#domain_min),*];
            /// Upper corner of the partitioned parameter box.
            pub const DOMAIN_MAX: [Real; NTHETA] = [#(#domain_max),*];
            /// Absolute tolerance of the boundary checks.
            pub const TOLERANCE: Real = #tolerance;
            /// The box checked before the descent: `DOMAIN_MIN − TOLERANCE` and
            /// `DOMAIN_MAX + TOLERANCE`, rounded once. The leaf checks leave out what it implies.
            pub const BOX_LOW: [Real; NTHETA] = [#(#box_low),*];
            pub const BOX_HIGH: [Real; NTHETA] = [#(#box_high),*];
            /// Name of the artifact this module was generated from.
            pub const ARTIFACT_NAME: &str = #artifact_name;
            /// Hash of the problem the artifact solves.
            pub const PROBLEM_HASH: &str = #problem_hash;
            /// True when regions overlap and the lowest value function decides (PWA problems).
            pub const OVERLAPPING: bool = #overlapping;
            /// Number of distinct affine laws.
            pub const NLAWS: usize = #nlaws;

            /// Why `evaluate` returned no input.
            #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
            pub enum EvalError {
                /// θ lies in no region: outside the feasible set or the partitioned box. No law
                /// applies there; the caller must fall back (e.g. to a safe input).
                Outside,
                /// θ has a NaN or infinite entry.
                NonFinite,
            }

            impl ::core::fmt::Display for EvalError {
                fn fmt(&self, f: &mut ::core::fmt::Formatter<'_>) -> ::core::fmt::Result {
                    f.write_str(match self {
                        EvalError::Outside => "state outside the feasible set of the controller",
                        EvalError::NonFinite => "state has a NaN or infinite entry",
                    })
                }
            }

            /// Unit normals of the hyperplanes, `NTHETA` entries each.
            static NORMALS: [Real; #normals_len] = [#(#normals),*];
            /// Offsets of the hyperplanes: hyperplane `h` is `normal_h · θ = OFFSETS[h]`.
            static OFFSETS: [Real; #nh] = [#(#offsets),*];
            #node_table_doc
            static NODES: [[#node_ty; 3]; #nnodes] = [#(#node_lits),*];
            #leaf_table
            #law_table
            #checks_table
            #forward_table
            #checks_list
            #value_tables
            #law_table_items

            #dot_fn

            fn side(h: usize, theta: &[Real; NTHETA]) -> Real {
                dot(&NORMALS[h * NTHETA..(h + 1) * NTHETA], theta)
            }

            fn matches(c: usize, theta: &[Real; NTHETA]) -> bool {
                let first = CANDIDATE_CHECKS[c] as usize;
                let (reversed, end) = (
                    first + CANDIDATE_FORWARD[c] as usize,
                    CANDIDATE_CHECKS[c + 1] as usize,
                );
                CHECKS[first..reversed].iter().all(|&h| {
                    let h = h as usize;
                    side(h, theta) <= OFFSETS[h] + TOLERANCE
                }) && CHECKS[reversed..end].iter().all(|&h| {
                    let h = h as usize;
                    side(h, theta) >= OFFSETS[h] - TOLERANCE
                })
            }

            /// `low ≤ θ ≤ high` entry by entry (false for NaN).
            fn in_box(theta: &[Real; NTHETA], low: &[Real], high: &[Real]) -> bool {
                theta
                    .iter()
                    .zip(low.iter().zip(high.iter()))
                    .all(|(t, (low, high))| *t >= *low && *t <= *high)
            }

            /// The leaf reached from `node`: children come after their parent, so this ends.
            fn descend(mut node: usize, theta: &[Real; NTHETA]) -> usize {
                loop {
                    let [a, left, right] = NODES[node];
                    if left == 0 {
                        return a as usize;
                    }
                    let h = a as usize;
                    node = (if side(h, theta) <= OFFSETS[h] { left } else { right }) as usize;
                }
            }

            /// The candidates `first..end` of a leaf.
            fn leaf_candidates(leaf: usize) -> (usize, usize) {
                (LEAF_CANDIDATES[leaf] as usize, LEAF_CANDIDATES[leaf + 1] as usize)
            }

            /// The index (`0..NLAWS`) of the law that applies at θ: the tree descent and the
            /// leaf's boundary checks, without the law itself.
            pub fn locate(theta: &[Real; NTHETA]) -> Result<usize, EvalError> {
                // NaN fails every comparison and ±∞ is beyond the finite box, so finiteness is
                // asked only of states that fail the box.
                if !in_box(theta, &BOX_LOW, &BOX_HIGH) {
                    return Err(if theta.iter().all(|t| t.is_finite()) {
                        EvalError::Outside
                    } else {
                        EvalError::NonFinite
                    });
                }
                #select
            }

            /// The optimal input at θ, or why there is none (`EvalError::Outside` outside the
            /// feasible set, `EvalError::NonFinite` for a NaN or infinite entry).
            pub fn evaluate(theta: &[Real; NTHETA]) -> Result<[Real; NU], EvalError> {
                let law = locate(theta)?;
                let gain = &LAW_GAIN[law * NVARYING * NTHETA..(law + 1) * NVARYING * NTHETA];
                let offset = &LAW_OFFSET[law * NVARYING..(law + 1) * NVARYING];
                let mut u: [Real; NU] = [0.0; NU];
                for (k, &i) in VARYING_OUTPUTS.iter().enumerate() {
                    u[i as usize] = dot(&gain[k * NTHETA..(k + 1) * NTHETA], theta) + offset[k];
                }
                for (k, &i) in SHARED_OUTPUTS.iter().enumerate() {
                    u[i as usize] =
                        dot(&SHARED_GAIN[k * NTHETA..(k + 1) * NTHETA], theta) + SHARED_OFFSET[k];
                }
                Ok(u)
            }
        }
    })
}

/// The controller module as a formatted Rust source file (for `include!`).
pub fn emit_rust_file(artifact: &Artifact, options: &RustOptions) -> Result<String, EmitError> {
    let tokens = emit_rust(artifact, options)?;
    let file: syn::File = syn::parse2(tokens).map_err(|e| EmitError::Internal(e.to_string()))?;
    Ok(format!(
        "// @generated by tessera {} from artifact `{}`; do not edit.\n\n{}",
        env!("CARGO_PKG_VERSION"),
        artifact.name,
        prettyplease::unparse(&file)
    ))
}

/// Writes an artifact's controller module to a file from a build script, in the style of
/// prost-build:
///
/// ```no_run
/// // build.rs
/// tessera::emit::rust::Builder::new()
///     .artifact("controllers/attitude.json")
///     .name("attitude")
///     .precision(tessera::emit::rust::Precision::F32)
///     .compile()
///     .unwrap();
/// // src/lib.rs: include!(concat!(env!("OUT_DIR"), "/attitude.rs"));
/// ```
#[derive(Clone, Debug, Default)]
pub struct Builder {
    artifact: Option<PathBuf>,
    options: RustOptions,
    out_dir: Option<PathBuf>,
    no_rerun: bool,
}

impl Builder {
    pub fn new() -> Self {
        Self::default()
    }

    /// The artifact JSON (relative paths are relative to the working directory, which in a
    /// build script is the package's manifest directory).
    pub fn artifact(&mut self, path: impl AsRef<Path>) -> &mut Self {
        self.artifact = Some(path.as_ref().to_path_buf());
        self
    }

    /// Module name, and the file name `<name>.rs` (default: the artifact's name).
    pub fn name(&mut self, name: impl Into<String>) -> &mut Self {
        self.options.name = Some(name.into());
        self
    }

    pub fn precision(&mut self, precision: Precision) -> &mut Self {
        self.options.precision = precision;
        self
    }

    /// Module visibility as Rust source (`"pub"`, `"pub(crate)"`, `""`); default `pub`.
    pub fn visibility(&mut self, visibility: impl Into<String>) -> &mut Self {
        self.options.visibility = visibility.into();
        self
    }

    /// Output directory (default: `$OUT_DIR`).
    pub fn out_dir(&mut self, dir: impl AsRef<Path>) -> &mut Self {
        self.out_dir = Some(dir.as_ref().to_path_buf());
        self
    }

    /// Whether to print `cargo:rerun-if-changed=<artifact>` (default: yes).
    pub fn emit_rerun_if_changed(&mut self, yes: bool) -> &mut Self {
        self.no_rerun = !yes;
        self
    }

    /// Reads the artifact, generates the module and writes `<out_dir>/<name>.rs` (only when its
    /// content changed, so that dependents do not rebuild needlessly). Returns the file's path.
    pub fn compile(&self) -> Result<PathBuf, EmitError> {
        let path = self.artifact.as_ref().ok_or(EmitError::NoArtifact)?;
        if !self.no_rerun {
            println!("cargo:rerun-if-changed={}", path.display());
        }
        let out_dir = match &self.out_dir {
            Some(dir) => dir.clone(),
            None => std::env::var_os("OUT_DIR")
                .map(PathBuf::from)
                .ok_or(EmitError::NoOutDir)?,
        };
        let bytes = std::fs::read(path).map_err(|source| EmitError::Read {
            path: path.clone(),
            source,
        })?;
        let artifact = Artifact::from_bytes(&bytes).map_err(|source| EmitError::ArtifactFile {
            path: path.clone(),
            source,
        })?;
        let source = emit_rust_file(&artifact, &self.options)?;
        let name = match &self.options.name {
            Some(name) => {
                crate::output::check_name("name", name)?;
                name.clone()
            }
            None => module_name(&artifact.name),
        };
        let file = out_dir.join(format!("{name}.rs"));
        if std::fs::read_to_string(&file).ok().as_deref() != Some(source.as_str()) {
            std::fs::create_dir_all(&out_dir).map_err(|source| EmitError::Write {
                path: out_dir.clone(),
                source,
            })?;
            crate::output::write_file(&file, &source).map_err(|e| EmitError::Write {
                path: e.path,
                source: e.source,
            })?;
        }
        Ok(file)
    }
}
