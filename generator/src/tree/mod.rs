//! The binary search tree over an artifact's regions: its evaluator (always built, so that the
//! proc macro and emitters can test against it without the synthesis dependencies), the table
//! layout shared by the statistics and the C emitter, and (with the `synthesis` feature) the
//! builder in [`build`].
//!
//! The evaluation semantics are those documented on [`SearchTree`]; [`evaluate_tree`] is their
//! reference implementation.

use crate::artifact::{dot, SearchTree, TreeNode, TreeStats};
use crate::evaluate::{DimensionMismatch, Evaluation};

#[cfg(feature = "synthesis")]
mod build;
#[cfg(feature = "synthesis")]
pub use build::{build_tree, TreeError, TreeOptions};

/// Why a tree cannot be evaluated: the tables are inconsistent (a corrupt artifact).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TreeEvalError {
    #[error(transparent)]
    Dimension(#[from] DimensionMismatch),
    #[error("search tree is corrupt: {0} (regenerate the artifact with `tessera synth`)")]
    Corrupt(String),
}

/// Evaluates the tree at θ, exactly as documented on [`SearchTree`].
///
/// `Evaluation::Ok { region, .. }` carries the index of the winning candidate's law in
/// `tree.laws` (the tree does not know region numbers; several regions may share one law).
/// `names` are θ's entry names, for the dimension-mismatch message only.
pub fn evaluate_tree(
    tree: &SearchTree,
    ntheta: usize,
    theta: &[f64],
) -> Result<Evaluation, TreeEvalError> {
    if theta.len() != ntheta {
        return Err(DimensionMismatch {
            found: theta.len(),
            expected: ntheta,
            names: String::new(),
        }
        .into());
    }
    if theta.iter().any(|t| !t.is_finite()) {
        return Ok(Evaluation::NonFinite);
    }
    let corrupt = |s: String| Err(TreeEvalError::Corrupt(s));
    let side = |h: u32| -> Result<f64, TreeEvalError> {
        match tree.hyperplanes.get(h as usize) {
            Some(hp) if hp.normal.len() == ntheta => Ok(dot(&hp.normal, theta) - hp.offset),
            _ => Err(TreeEvalError::Corrupt(format!("hyperplane {h} missing"))),
        }
    };
    let mut node = 0usize;
    // A path longer than the node count means a cycle.
    let mut steps = 0usize;
    let leaf = loop {
        steps += 1;
        if steps > tree.nodes.len() {
            return corrupt("node graph has a cycle".into());
        }
        match tree.nodes.get(node) {
            Some(TreeNode::Split {
                hyperplane,
                left,
                right,
            }) => {
                node = if side(*hyperplane)? <= 0.0 {
                    *left
                } else {
                    *right
                } as usize
            }
            Some(TreeNode::Leaf { leaf }) => break *leaf as usize,
            None => return corrupt(format!("node {node} missing")),
        }
    };
    let Some(leaf) = tree.leaves.get(leaf) else {
        return corrupt(format!("leaf {leaf} missing"));
    };
    let tol = tree.tolerance;
    let mut best: Option<(u32, f64)> = None;
    'candidates: for c in &leaf.candidates {
        for &h in &c.checks {
            if side(h)? > tol {
                continue 'candidates;
            }
        }
        for &h in &c.checks_reversed {
            if side(h)? < -tol {
                continue 'candidates;
            }
        }
        if !tree.values.is_empty() {
            if let Some(v) = c.value {
                let Some(value) = tree.values.get(v as usize) else {
                    return corrupt(format!("value {v} missing"));
                };
                let value = value.at(theta);
                if best.is_none_or(|(_, b)| value < b) {
                    best = Some((c.law, value));
                }
                continue;
            }
        }
        best = Some((c.law, 0.0));
        break;
    }
    match best {
        None => Ok(Evaluation::Outside),
        Some((law, _)) => match tree.laws.get(law as usize) {
            Some(l) => Ok(Evaluation::Ok {
                region: law as usize,
                output: l.apply(theta),
            }),
            None => corrupt(format!("law {law} missing")),
        },
    }
}

/// Bytes of the smallest unsigned integer type that holds `max_value`.
pub fn index_bytes(max_value: usize) -> usize {
    if max_value <= u8::MAX as usize {
        1
    } else if max_value <= u16::MAX as usize {
        2
    } else {
        4
    }
}

/// Element counts of the flattened tables, as the C emitter lays them out:
///
/// | table | elements | type |
/// | --- | --- | --- |
/// | `hp_normal`, `hp_offset` | `nh·(nθ+1)` | real |
/// | `node_a` (hyperplane of a split, leaf index of a leaf) | `nodes` | index fitting max(nh, leaves) |
/// | `node_left`, `node_right` (0 for a leaf: node 0 is never a child) | `2·nodes` | index fitting nodes |
/// | `leaf_start` (first candidate of each leaf, plus the end) | `leaves+1` | index fitting candidates |
/// | `cand_law` | `candidates` | index fitting laws |
/// | `cand_value` (overlapping only) | `candidates` | index fitting values |
/// | `cand_check_start` | `candidates+1` | index fitting checks |
/// | `checks` (2·hyperplane + reversed) | `checks` | index fitting 2·nh |
/// | `law_gain`, `law_offset` | `laws·nout·(nθ+1)` | real |
/// | `value_*` (overlapping only) | `values·(nθ²+nθ+1)` | real |
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TableLayout {
    pub reals: usize,
    /// (elements, bytes per element) of each index table.
    pub indices: Vec<(usize, usize)>,
}

impl TableLayout {
    pub fn of(tree: &SearchTree, ntheta: usize, nout: usize) -> Self {
        let nh = tree.hyperplanes.len();
        let nodes = tree.nodes.len();
        let leaves = tree.leaves.len();
        let candidates: usize = tree.leaves.iter().map(|l| l.candidates.len()).sum();
        let checks: usize = tree
            .leaves
            .iter()
            .flat_map(|l| &l.candidates)
            .map(|c| c.checks.len() + c.checks_reversed.len())
            .sum();
        let laws = tree.laws.len();
        let values = tree.values.len();
        let mut indices = vec![
            (nodes, index_bytes(nh.max(leaves))),
            (2 * nodes, index_bytes(nodes)),
            (leaves + 1, index_bytes(candidates)),
            (candidates, index_bytes(laws)),
            (candidates + 1, index_bytes(checks)),
            (checks, index_bytes(2 * nh + 1)),
        ];
        if values > 0 {
            indices.push((candidates, index_bytes(values)));
        }
        Self {
            reals: nh * (ntheta + 1)
                + laws * nout * (ntheta + 1)
                + values * (ntheta * ntheta + ntheta + 1),
            indices,
        }
    }

    pub fn bytes(&self, real_bytes: usize) -> usize {
        self.reals * real_bytes + self.indices.iter().map(|(n, b)| n * b).sum::<usize>()
    }
}

/// Size and worst-case cost of the tree (see [`TreeStats`]).
pub fn compute_stats(tree: &SearchTree, ntheta: usize, nout: usize) -> TreeStats {
    // Depth of every leaf node by a walk from the root (nodes are breadth-first, so a parent
    // always precedes its children).
    let mut depth = vec![0usize; tree.nodes.len()];
    let mut leaf_depth = vec![0usize; tree.leaves.len()];
    for (i, node) in tree.nodes.iter().enumerate() {
        match *node {
            TreeNode::Split { left, right, .. } => {
                let next = depth[i] + 1;
                for child in [left, right] {
                    if let Some(d) = depth.get_mut(child as usize) {
                        *d = next;
                    }
                }
            }
            TreeNode::Leaf { leaf } => {
                if let Some(d) = leaf_depth.get_mut(leaf as usize) {
                    *d = depth[i];
                }
            }
        }
    }
    let p = ntheta;
    let mut stats = TreeStats {
        depth: leaf_depth.iter().copied().max().unwrap_or(0),
        nodes: tree.nodes.len(),
        leaves: tree.leaves.len(),
        hyperplanes: tree.hyperplanes.len(),
        laws: tree.laws.len(),
        ..TreeStats::default()
    };
    for (leaf, d) in tree.leaves.iter().zip(&leaf_depth) {
        let checks: usize = leaf
            .candidates
            .iter()
            .map(|c| c.checks.len() + c.checks_reversed.len())
            .sum();
        let values = leaf.candidates.iter().filter(|c| c.value.is_some()).count();
        stats.max_candidates_per_leaf = stats.max_candidates_per_leaf.max(leaf.candidates.len());
        stats.worst_case_boundary_checks = stats.worst_case_boundary_checks.max(checks);
        stats.worst_case_comparisons = stats
            .worst_case_comparisons
            .max(d + checks + values.saturating_sub(1));
        let law = if leaf.candidates.is_empty() {
            0
        } else {
            nout * p
        };
        stats.worst_case_multiply_adds = stats
            .worst_case_multiply_adds
            .max((d + checks) * p + values * (p * p + p) + law);
    }
    let layout = TableLayout::of(tree, ntheta, nout);
    stats.bytes_f64 = layout.bytes(8);
    stats.bytes_f32 = layout.bytes(4);
    stats
}
