//! The binary search tree over an artifact's regions: its evaluator (always built, so that the
//! proc macro and emitters can test against it without the synthesis dependencies), the table
//! layout shared by the statistics and the C emitter, and (with the `synthesis` feature) the
//! builder in [`build`].
//!
//! The evaluation semantics are those documented on [`SearchTree`]; [`evaluate_tree`] is their
//! reference implementation.

use crate::artifact::{
    AffineLaw, BoxDomain, Leaf, QuadraticValue, SearchTree, TreeNode, TreeStats,
};
use crate::evaluate::{DimensionMismatch, Evaluation};

mod check;
pub use check::check_tree;

#[cfg(feature = "synthesis")]
mod build;
#[cfg(feature = "synthesis")]
mod vertices;
#[cfg(feature = "synthesis")]
pub use build::{build_tree, TreeError, TreeOptions, DEFAULT_NODES_PER_REGION, MIN_NODE_BUDGET};

/// Why a tree cannot be evaluated: the tables are inconsistent (a corrupt artifact).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TreeEvalError {
    #[error(transparent)]
    Dimension(#[from] DimensionMismatch),
    #[error("search tree is corrupt: {0} (regenerate the artifact with `tessera synth`)")]
    Corrupt(String),
}

/// Evaluates the tree at θ, exactly as documented on [`SearchTree`]; `domain` is the
/// artifact's partitioned box, checked before the descent.
///
/// `Evaluation::Ok { region, .. }` carries the index of the winning candidate's law in
/// `tree.laws` (the tree does not know region numbers; several regions may share one law).
pub fn evaluate_tree(
    tree: &SearchTree,
    domain: &BoxDomain,
    theta: &[f64],
) -> Result<Evaluation, TreeEvalError> {
    let ntheta = domain.min.len();
    same_length(theta, ntheta)?;
    if theta.iter().any(|t| !t.is_finite()) {
        return Ok(Evaluation::NonFinite);
    }
    if !in_widened_box(theta, domain, tree.tolerance) {
        return Ok(Evaluation::Outside);
    }
    let (best, _) = walk(tree, theta)?;
    match best {
        None => Ok(Evaluation::Outside),
        Some(law) => match tree.laws.get(law as usize) {
            Some(l) => Ok(Evaluation::Ok {
                region: law as usize,
                output: l.apply(theta),
            }),
            None => Err(TreeEvalError::Corrupt(format!("law {law} missing"))),
        },
    }
}

/// θ has the parameter's length.
fn same_length(theta: &[f64], ntheta: usize) -> Result<(), TreeEvalError> {
    if theta.len() == ntheta {
        return Ok(());
    }
    Err(DimensionMismatch {
        found: theta.len(),
        expected: ntheta,
        names: String::new(),
    }
    .into())
}

/// Steps 3–4 of the evaluation (after the box check): every tree whose root box holds θ is
/// descended and its leaf's candidates tried; returns the winning candidate's law, if any,
/// and what it cost ([`EvaluationCost`], without the law itself). The one walk behind
/// [`evaluate_tree`] and [`evaluation_cost`], so that the cost counted is the path taken.
fn walk(tree: &SearchTree, theta: &[f64]) -> Result<(Option<u32>, EvaluationCost), TreeEvalError> {
    let ntheta = theta.len();
    let corrupt = |s: String| Err(TreeEvalError::Corrupt(s));
    let side = |h: u32| -> Result<f64, TreeEvalError> {
        match tree.hyperplanes.get(h as usize) {
            Some(hp) if hp.normal.len() == ntheta => Ok(lane_dot(&hp.normal, theta) - hp.offset),
            _ => Err(TreeEvalError::Corrupt(format!("hyperplane {h} missing"))),
        }
    };
    let tol = tree.tolerance;
    let mut cost = EvaluationCost::default();
    let mut best: Option<(u32, f64)> = None;
    'roots: for (r, root) in tree.root_nodes().into_iter().enumerate() {
        // (the boxes' lengths were checked with the artifact, by check_tree)
        if tree
            .root_boxes
            .get(r)
            .is_some_and(|b| !in_widened_box(theta, b, tol))
        {
            continue;
        }
        cost.trees += 1;
        let mut node = root;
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
                    cost.multiply_adds += ntheta;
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
        'candidates: for c in &leaf.candidates {
            for &h in &c.checks {
                cost.multiply_adds += ntheta;
                if side(h)? > tol {
                    continue 'candidates;
                }
            }
            for &h in &c.checks_reversed {
                cost.multiply_adds += ntheta;
                if side(h)? < -tol {
                    continue 'candidates;
                }
            }
            cost.matches += 1;
            if !tree.values.is_empty() {
                if let Some(v) = c.value {
                    let Some(value) = tree.values.get(v as usize) else {
                        return corrupt(format!("value {v} missing"));
                    };
                    cost.multiply_adds += value_multiply_adds(ntheta);
                    let value = value.at(theta);
                    if best.is_none_or(|(_, b)| value < b) {
                        best = Some((c.law, value));
                    }
                    continue;
                }
            }
            best = Some((c.law, 0.0));
            break 'roots;
        }
    }
    Ok((best.map(|(law, _)| law), cost))
}

/// What one evaluation at θ spends, counted step by step as the generated code takes it (the
/// box checks, every descent, each candidate's checks up to the first that fails, the value of
/// each match of a forest, the law): the cost that [`TreeStats`]' worst case bounds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EvaluationCost {
    /// Trees descended (for a forest, those whose root box holds θ).
    pub trees: usize,
    /// Candidates that matched.
    pub matches: usize,
    pub multiply_adds: usize,
}

/// The [`EvaluationCost`] of [`evaluate_tree`] at θ (the same walk, counted): nothing beyond
/// the box check for θ that is non-finite or outside the box, the law's multiply-adds when a
/// candidate matches.
pub fn evaluation_cost(
    tree: &SearchTree,
    domain: &BoxDomain,
    theta: &[f64],
) -> Result<EvaluationCost, TreeEvalError> {
    let ntheta = domain.min.len();
    same_length(theta, ntheta)?;
    if theta.iter().any(|t| !t.is_finite()) || !in_widened_box(theta, domain, tree.tolerance) {
        return Ok(EvaluationCost::default());
    }
    let (best, mut cost) = walk(tree, theta)?;
    if let Some(law) = best.and_then(|l| tree.laws.get(l as usize)) {
        cost.multiply_adds += law.offset.len() * ntheta;
    }
    Ok(cost)
}

/// The limits of the box check that precedes the descent: `domain.min − tolerance` and
/// `domain.max + tolerance`, rounded once (the emitters write these values as constants, and
/// the reference evaluator's domain test computes the same sums), so that every evaluator
/// accepts exactly the same θ.
pub fn box_limits(domain: &BoxDomain, tolerance: f64) -> (Vec<f64>, Vec<f64>) {
    (
        domain.min.iter().map(|m| m - tolerance).collect(),
        domain.max.iter().map(|m| m + tolerance).collect(),
    )
}

/// θ lies in `b` widened by `tolerance`, with the limits of [`box_limits`] (the same roundings,
/// computed on the fly); false for NaN. The reference evaluator's domain test too.
pub fn in_widened_box(theta: &[f64], b: &BoxDomain, tolerance: f64) -> bool {
    theta
        .iter()
        .zip(b.min.iter().zip(&b.max))
        .all(|(t, (lo, hi))| *t >= lo - tolerance && *t <= hi + tolerance)
}

/// [`box_limits`] of every root box of a forest, one after the other (`NTHETA` entries per
/// root), as the emitters write them.
pub fn root_box_limits(tree: &SearchTree) -> (Vec<f64>, Vec<f64>) {
    let (mut low, mut high) = (Vec::new(), Vec::new());
    for b in &tree.root_boxes {
        let (l, h) = box_limits(b, tree.tolerance);
        low.extend(l);
        high.extend(h);
    }
    (low, high)
}

/// Partial sums of [`lane_dot`].
pub const DOT_LANES: usize = 4;
/// Up to this many parameters the emitters write the dot products out as one expression
/// instead of a loop (the loop's control was a third of an evaluation's instructions on the
/// paper quadrotor).
pub const DOT_UNROLL_MAX: usize = 16;

/// The dot product of a hyperplane side, in the one order the tree evaluator and the generated
/// Rust and C all use, so that they round alike: lane k (k < [`DOT_LANES`]) sums the products of
/// the entries j ≡ k (mod 4) left to right, and the result is (s₀ + s₁) + (s₂ + s₃). Four
/// short dependency chains instead of one long one: the descent waits on each side's sum.
pub fn lane_dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0_f64; DOT_LANES];
    for (j, (x, y)) in a.iter().zip(b).enumerate() {
        s[j % DOT_LANES] += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3])
}

/// The entries of each non-empty lane of [`lane_dot`] for θ of length `ntheta`, for the
/// emitters that write the sum out: lane k holds k, k + 4, k + 8, …
pub fn dot_lanes(ntheta: usize) -> Vec<Vec<usize>> {
    (0..DOT_LANES.min(ntheta))
        .map(|k| (k..ntheta).step_by(DOT_LANES).collect())
        .collect()
}

/// Entries of a packed value function's quadratic part: the upper triangle, nθ(nθ+1)/2.
pub fn packed_len(ntheta: usize) -> usize {
    ntheta * (ntheta + 1) / 2
}

/// The quadratic part of `v` as the emitters store it: row i holds `Q[i][i]`, then
/// `Q[i][j] + Q[j][i]` for j > i. θᵀQθ needs only these (a symmetric Q's lower half repeats
/// the upper): nearly half the bytes and multiply-adds of the full matrix.
/// [`QuadraticValue::at`] evaluates in this form's order.
pub fn packed_quadratic(v: &QuadraticValue) -> Vec<f64> {
    let q = &v.quadratic;
    let mut packed = Vec::with_capacity(packed_len(q.len()));
    for (i, row) in q.iter().enumerate() {
        packed.push(row[i]);
        packed.extend((i + 1..q.len()).map(|j| row[j] + q[j][i]));
    }
    packed
}

/// Per output, whether every law computes it alike (the same gain row and offset, bit for
/// bit): the emitters store such an output's row once instead of once per law. The paper
/// quadrotor's first input (the collective thrust) is zero in every attitude law. Never every
/// output (distinct laws differ somewhere), and none for fewer than two laws.
pub fn shared_outputs(laws: &[AffineLaw], nout: usize) -> Vec<bool> {
    let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
    let shared: Vec<bool> = (0..nout)
        .map(|i| {
            laws.len() >= 2
                && laws.iter().all(|l| {
                    l.offset[i].to_bits() == laws[0].offset[i].to_bits()
                        && same(&l.gain[i], &laws[0].gain[i])
                })
        })
        .collect();
    if shared.iter().all(|&s| s) {
        vec![false; nout]
    } else {
        shared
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
/// | `box_low`, `box_high` (the box check before the descent) | `2·nθ` | real |
/// | `hp_normal`, `hp_offset` | `nh·(nθ+1)` | real |
/// | `node_a` (hyperplane of a split, leaf index of a leaf) | `nodes` | index fitting max(nh, leaves) |
/// | `node_left`, `node_right` (0 for a leaf: node 0 is never a child) | `2·nodes` | index fitting nodes |
/// | `leaf_start` (first candidate of each leaf, plus the end) | `leaves+1` | index fitting candidates |
/// | `cand_law` | `candidates` | index fitting laws |
/// | `cand_value` (overlapping only) | `candidates` | index fitting values |
/// | `cand_check_start` | `candidates+1` | index fitting checks |
/// | `cand_forward` (checks of each candidate that hold as ≤; the reversed ones follow) | `candidates` | index fitting the most of one candidate |
/// | `checks` (hyperplane of each check) | `checks` | index fitting nh |
/// | `law_gain`, `law_offset` (the outputs that differ between laws, [`shared_outputs`]) | `laws·varying·(nθ+1)` | real |
/// | `law_output`, `shared_output` (the varying and the shared outputs) | `nout` | index fitting nout |
/// | `shared_gain`, `shared_offset` (one row per shared output) | `shared·(nθ+1)` | real |
/// | `value_*` (overlapping only; the quadratic part packed, [`packed_quadratic`]) | `values·(nθ(nθ+1)/2+nθ+1)` | real |
/// | `roots` (forests only) | `roots` | index fitting nodes |
/// | `root_low`, `root_high` (forests with root boxes) | `2·roots·nθ` | real |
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
        let checks: usize = tree.leaves.iter().map(Leaf::check_count).sum();
        let forward = tree
            .leaves
            .iter()
            .flat_map(|l| &l.candidates)
            .map(|c| c.checks.len())
            .max()
            .unwrap_or(0);
        let laws = tree.laws.len();
        let shared = shared_outputs(&tree.laws, nout)
            .iter()
            .filter(|&&s| s)
            .count();
        let values = tree.values.len();
        let mut indices = vec![
            (nodes, index_bytes(nh.max(leaves))),
            (2 * nodes, index_bytes(nodes)),
            (leaves + 1, index_bytes(candidates)),
            (candidates, index_bytes(laws)),
            (candidates + 1, index_bytes(checks)),
            (candidates, index_bytes(forward)),
            (checks, index_bytes(nh)),
        ];
        if values > 0 {
            indices.push((candidates, index_bytes(values)));
        }
        if !tree.roots.is_empty() {
            indices.push((tree.roots.len(), index_bytes(nodes)));
        }
        // `law_output`, and `shared_output` where outputs are shared: nout entries together.
        indices.push((nout, index_bytes(nout)));
        Self {
            reals: 2 * ntheta
                + 2 * tree.root_boxes.len() * ntheta
                + nh * (ntheta + 1)
                + (laws * (nout - shared) + shared) * (ntheta + 1)
                + values * (packed_len(ntheta) + ntheta + 1),
            indices,
        }
    }

    pub fn bytes(&self, real_bytes: usize) -> usize {
        self.reals * real_bytes + self.indices.iter().map(|(n, b)| n * b).sum::<usize>()
    }
}

/// Multiply-adds of one [`QuadraticValue::at`]: the packed rows, one product per row, the linear part.
pub fn value_multiply_adds(ntheta: usize) -> usize {
    packed_len(ntheta) + 2 * ntheta
}

/// Size and worst-case cost of the tree (see [`TreeStats`]). For a forest the worst cases add
/// up over the trees, since the evaluation descends every one.
pub fn compute_stats(tree: &SearchTree, ntheta: usize, nout: usize) -> TreeStats {
    // Depth and tree of every node by a walk from the roots (nodes are breadth-first per tree,
    // so a parent always precedes its children).
    let roots = tree.root_nodes();
    let mut depth = vec![0usize; tree.nodes.len()];
    let mut tree_of = vec![0usize; tree.nodes.len()];
    for (t, &r) in roots.iter().enumerate() {
        if let Some(x) = tree_of.get_mut(r) {
            *x = t;
        }
    }
    let mut leaf_at: Vec<(usize, usize)> = vec![(0, 0); tree.leaves.len()];
    for (i, node) in tree.nodes.iter().enumerate() {
        match *node {
            TreeNode::Split { left, right, .. } => {
                let (next, t) = (depth[i] + 1, tree_of[i]);
                for child in [left, right] {
                    if let Some(d) = depth.get_mut(child as usize) {
                        *d = next;
                        tree_of[child as usize] = t;
                    }
                }
            }
            TreeNode::Leaf { leaf } => {
                if let Some(d) = leaf_at.get_mut(leaf as usize) {
                    *d = (depth[i], tree_of[i]);
                }
            }
        }
    }
    let p = ntheta;
    let mut stats = TreeStats {
        depth: leaf_at.iter().map(|l| l.0).max().unwrap_or(0),
        nodes: tree.nodes.len(),
        leaves: tree.leaves.len(),
        hyperplanes: tree.hyperplanes.len(),
        laws: tree.laws.len(),
        ..TreeStats::default()
    };
    // Per tree, the worst leaf: (comparisons, multiply-adds, boundary checks), each with and
    // without the final comparison / law evaluation that a forest does only once.
    let law = nout * p;
    let mut per_tree = vec![[0usize; 5]; roots.len()];
    for (leaf, &(d, t)) in tree.leaves.iter().zip(&leaf_at) {
        let checks = leaf.check_count();
        let values = leaf.candidates.iter().filter(|c| c.value.is_some()).count();
        stats.max_candidates_per_leaf = stats.max_candidates_per_leaf.max(leaf.candidates.len());
        let leaf_law = if leaf.candidates.is_empty() { 0 } else { law };
        let madd = (d + checks) * p + values * value_multiply_adds(p);
        let w = &mut per_tree[t.min(roots.len() - 1)];
        w[0] = w[0].max(d + checks + values.saturating_sub(1));
        w[1] = w[1].max(d + checks + values);
        w[2] = w[2].max(madd + leaf_law);
        w[3] = w[3].max(madd);
        w[4] = w[4].max(checks);
    }
    // The box check before the descent: two comparisons per entry of θ, no multiply-adds.
    let box_comparisons = 2 * p;
    if let [w] = per_tree.as_slice() {
        stats.worst_case_comparisons = box_comparisons + w[0];
        stats.worst_case_multiply_adds = w[2];
        stats.worst_case_boundary_checks = w[4];
    } else {
        // A forest descends only the trees whose root box holds θ: the worst case adds up the
        // trees of the worst stack of boxes that share a point (all trees without boxes).
        let boxes: Vec<BoxDomain> = if tree.root_boxes.len() == per_tree.len() {
            tree.root_boxes
                .iter()
                .map(|b| {
                    let (min, max) = box_limits(b, tree.tolerance);
                    BoxDomain { min, max }
                })
                .collect()
        } else {
            Vec::new()
        };
        let worst = |k: usize| {
            let weights: Vec<usize> = per_tree.iter().map(|w| w[k]).collect();
            if boxes.is_empty() {
                weights.iter().sum()
            } else {
                heaviest_stack(&boxes, &weights)
            }
        };
        // Each tree's root box: 2·nθ comparisons more per tree.
        let root_comparisons = 2 * p * tree.root_boxes.len();
        stats.worst_case_comparisons =
            box_comparisons + root_comparisons + worst(1).saturating_sub(1);
        stats.worst_case_multiply_adds = worst(3) + law;
        stats.worst_case_boundary_checks = worst(4);
    }
    let layout = TableLayout::of(tree, ntheta, nout);
    stats.bytes_f64 = layout.bytes(8);
    stats.bytes_f32 = layout.bytes(4);
    stats
}

/// Subsets examined by [`heaviest_stack`] before it settles for the sum of all weights (an
/// upper bound too): far more than a forest of a few hundred boxes needs, since subsets no
/// heavier than the best found are not followed.
const STACK_SEARCH_LIMIT: usize = 1 << 22;

/// The largest total weight of boxes that share a common point (closed boxes).
///
/// Boxes meet in a point exactly when they meet coordinate by coordinate, and in one coordinate
/// the deepest point of a set of intervals is one of their lower ends. So the search fixes the
/// coordinates one after the other at the lower ends of the boxes still in play, keeps the
/// boxes that contain it, and follows a subset only while its weight can beat the best found.
/// Exact, and deterministic; past [`STACK_SEARCH_LIMIT`] subsets it returns the sum of all
/// weights, which bounds the answer from above.
pub fn heaviest_stack(boxes: &[BoxDomain], weights: &[usize]) -> usize {
    let all: Vec<usize> = (0..boxes.len().min(weights.len())).collect();
    let total: usize = all.iter().map(|&i| weights[i]).sum();
    let dims = boxes.first().map_or(0, |b| b.min.len());
    let mut best = 0usize;
    let mut visited = 0usize;
    // Depth-first over (coordinate, subset); false when the search gave up.
    fn search(
        boxes: &[BoxDomain],
        weights: &[usize],
        dims: usize,
        dim: usize,
        set: &[usize],
        best: &mut usize,
        visited: &mut usize,
    ) -> bool {
        let weight: usize = set.iter().map(|&i| weights[i]).sum();
        if weight <= *best {
            return true;
        }
        if dim == dims {
            *best = weight;
            return true;
        }
        *visited += 1;
        if *visited > STACK_SEARCH_LIMIT {
            return false;
        }
        let mut starts: Vec<f64> = set.iter().map(|&i| boxes[i].min[dim]).collect();
        starts.sort_by(f64::total_cmp);
        starts.dedup();
        let mut subsets: Vec<Vec<usize>> = starts
            .iter()
            .map(|&c| {
                set.iter()
                    .copied()
                    .filter(|&i| boxes[i].min[dim] <= c && c <= boxes[i].max[dim])
                    .collect()
            })
            .collect();
        // Heaviest first, so that the bound prunes most; equal subsets once.
        let weigh = |s: &Vec<usize>| s.iter().map(|&i| weights[i]).sum::<usize>();
        subsets.sort_by(|a, b| weigh(b).cmp(&weigh(a)).then_with(|| a.cmp(b)));
        subsets.dedup();
        subsets
            .iter()
            .all(|s| search(boxes, weights, dims, dim + 1, s, best, visited))
    }
    if search(boxes, weights, dims, 0, &all, &mut best, &mut visited) {
        best
    } else {
        total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: every point whose coordinates are lower ends of some box.
    fn heaviest_by_corners(boxes: &[BoxDomain], weights: &[usize]) -> usize {
        let dims = boxes[0].min.len();
        let mut best = 0;
        let n = boxes.len();
        for code in 0..n.pow(dims as u32) {
            let point: Vec<f64> = (0..dims)
                .map(|d| boxes[(code / n.pow(d as u32)) % n].min[d])
                .collect();
            let w: usize = (0..n)
                .filter(|&i| in_widened_box(&point, &boxes[i], 0.0))
                .map(|i| weights[i])
                .sum();
            best = best.max(w);
        }
        best
    }

    #[test]
    fn heaviest_stack_matches_brute_force() {
        let mut rng = crate::rng::SplitMix64::new(11);
        for trial in 0..200 {
            let dims = 1 + trial % 3;
            let n = 1 + rng.below(7);
            let boxes: Vec<BoxDomain> = (0..n)
                .map(|_| {
                    let (mut min, mut max) = (Vec::new(), Vec::new());
                    for _ in 0..dims {
                        let a = (rng.below(8)) as f64;
                        min.push(a);
                        max.push(a + rng.below(4) as f64);
                    }
                    BoxDomain { min, max }
                })
                .collect();
            let weights: Vec<usize> = (0..n).map(|_| rng.below(20)).collect();
            let found = heaviest_stack(&boxes, &weights);
            assert_eq!(
                found,
                heaviest_by_corners(&boxes, &weights),
                "{boxes:?} {weights:?}"
            );
            assert!(found <= weights.iter().sum());
        }
    }

    #[test]
    fn packed_value_is_the_quadratic_form() {
        let mut rng = crate::rng::SplitMix64::new(5);
        for p in 1..7 {
            // Not symmetric: the packed form adds Q[i][j] and Q[j][i].
            let quadratic: Vec<Vec<f64>> = (0..p)
                .map(|_| (0..p).map(|_| rng.range(-2.0, 2.0)).collect())
                .collect();
            let v = QuadraticValue {
                quadratic,
                linear: (0..p).map(|_| rng.range(-1.0, 1.0)).collect(),
                constant: rng.range(-1.0, 1.0),
            };
            let packed = packed_quadratic(&v);
            assert_eq!(packed.len(), packed_len(p));
            let theta: Vec<f64> = (0..p).map(|_| rng.range(-3.0, 3.0)).collect();
            let naive: f64 = (0..p)
                .flat_map(|i| (0..p).map(move |j| (i, j)))
                .map(|(i, j)| v.quadratic[i][j] * theta[i] * theta[j])
                .sum::<f64>()
                + v.linear.iter().zip(&theta).map(|(l, t)| l * t).sum::<f64>()
                + v.constant;
            let at = v.at(&theta);
            assert!(
                (at - naive).abs() <= 1e-12 * naive.abs().max(1.0),
                "{at} vs {naive}"
            );
            // The packed table evaluated in the documented order is `at`, bit for bit.
            let mut k = 0;
            let mut quad = 0.0;
            for i in 0..p {
                let mut row = 0.0;
                for t in &theta[i..] {
                    row += packed[k] * t;
                    k += 1;
                }
                quad += theta[i] * row;
            }
            assert_eq!(quad + lane_dot(&v.linear, &theta) + v.constant, at);
        }
    }

    #[test]
    fn disjoint_boxes_do_not_add_up() {
        let unit = |x: f64| BoxDomain {
            min: vec![x, 0.0],
            max: vec![x + 1.0, 1.0],
        };
        // [0,1] and [1,2] touch at x = 1 (closed boxes); [3,4] is apart.
        let boxes = [unit(0.0), unit(1.0), unit(3.0)];
        assert_eq!(heaviest_stack(&boxes, &[5, 7, 100]), 100);
        assert_eq!(heaviest_stack(&boxes, &[5, 7, 1]), 12);
    }
}
