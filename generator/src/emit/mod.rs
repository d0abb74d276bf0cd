//! Code generators: the search tree of an artifact as source code.
//!
//! Not behind the `synthesis` feature: `include_controller!` and build scripts use the emitters
//! with only the artifact types. [`rust`] (feature `emit-rust`) writes a `no_std` Rust module,
//! [`c`] (feature `emit-c`) a C99 header and source; both check the tree with the same
//! [`check_tree`] first.

#[cfg(feature = "emit-rust")]
pub mod rust;

#[cfg(feature = "emit-c")]
pub mod c;

use crate::artifact::{Artifact, SearchTree, TreeNode};

/// An artifact name folded to identifier characters: ASCII letters lower-cased and digits kept,
/// everything else an underscore. Each emitter adds its language's rules on top.
pub(crate) fn identifier_chars(artifact_name: &str) -> String {
    artifact_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}

/// The leaves' candidates as the flat index tables both emitters write (the order of
/// [`crate::tree::TableLayout`]): candidates `leaf_start[l]..leaf_start[l + 1]` belong to leaf
/// l; candidate c checks `checks[check_start[c]..reversed[c]]` as `≤` and
/// `checks[reversed[c]..check_start[c + 1]]` as `≥`.
#[cfg_attr(not(any(feature = "emit-rust", feature = "emit-c")), allow(dead_code))]
pub(crate) struct CandidateTables {
    pub leaf_start: Vec<usize>,
    pub law: Vec<usize>,
    /// 0 for a candidate without a value function (non-overlapping artifacts).
    pub value: Vec<usize>,
    pub check_start: Vec<usize>,
    pub reversed: Vec<usize>,
    pub checks: Vec<usize>,
}

#[cfg_attr(not(any(feature = "emit-rust", feature = "emit-c")), allow(dead_code))]
pub(crate) fn candidate_tables(tree: &SearchTree) -> CandidateTables {
    let mut t = CandidateTables {
        leaf_start: vec![0],
        law: Vec::new(),
        value: Vec::new(),
        check_start: vec![0],
        reversed: Vec::new(),
        checks: Vec::new(),
    };
    for leaf in &tree.leaves {
        for cand in &leaf.candidates {
            t.law.push(cand.law as usize);
            t.value.push(cand.value.unwrap_or(0) as usize);
            t.checks.extend(cand.checks.iter().map(|h| *h as usize));
            t.reversed.push(t.checks.len());
            t.checks
                .extend(cand.checks_reversed.iter().map(|h| *h as usize));
            t.check_start.push(t.checks.len());
        }
        t.leaf_start.push(t.law.len());
    }
    t
}

/// The tree, checked against every promise the generated code relies on: indices in range,
/// children after their parent (so the descent terminates), dimensions, finite numbers.
#[cfg_attr(not(any(feature = "emit-rust", feature = "emit-c")), allow(dead_code))]
pub(crate) fn check_tree(artifact: &Artifact, tree: &SearchTree) -> Result<(), String> {
    let d = &artifact.dimensions;
    let (nh, nn, nl, nlaw, nv) = (
        tree.hyperplanes.len(),
        tree.nodes.len(),
        tree.leaves.len(),
        tree.laws.len(),
        tree.values.len(),
    );
    if !(tree.tolerance.is_finite() && tree.tolerance >= 0.0) {
        return Err(format!(
            "tolerance {} is not a finite number ≥ 0",
            tree.tolerance
        ));
    }
    for (i, h) in tree.hyperplanes.iter().enumerate() {
        if h.normal.len() != d.ntheta {
            return Err(format!(
                "hyperplanes[{i}].normal has length {}, expected ntheta = {}",
                h.normal.len(),
                d.ntheta
            ));
        }
        if !(h.offset.is_finite() && h.normal.iter().all(|x| x.is_finite())) {
            return Err(format!("hyperplanes[{i}] has a non-finite number"));
        }
    }
    if !artifact.overlapping && nv > 0 {
        return Err(format!(
            "{nv} value functions, but the artifact is not overlapping (only overlapping artifacts compare values)"
        ));
    }
    if nn == 0 {
        return Err("no nodes (the root, node 0, must exist)".into());
    }
    if !tree.roots.is_empty() {
        if tree.roots[0] != 0 {
            return Err(format!("roots[0] is {}, must be node 0", tree.roots[0]));
        }
        if !artifact.overlapping {
            return Err(format!(
                "{} roots, but the artifact is not overlapping (only overlapping artifacts are forests)",
                tree.roots.len()
            ));
        }
        if let Some(w) = tree
            .roots
            .windows(2)
            .find(|w| w[1] <= w[0] || w[1] as usize >= nn)
        {
            return Err(format!(
                "roots {} then {}: roots must increase and name existing nodes ({nn} nodes)",
                w[0], w[1]
            ));
        }
    }
    if !tree.root_boxes.is_empty() {
        if tree.root_boxes.len() != tree.roots.len() {
            return Err(format!(
                "{} root_boxes for {} roots: one box per root, or none",
                tree.root_boxes.len(),
                tree.roots.len()
            ));
        }
        for (i, b) in tree.root_boxes.iter().enumerate() {
            if b.min.len() != d.ntheta || b.max.len() != d.ntheta {
                return Err(format!(
                    "root_boxes[{i}] has {} / {} bounds, expected ntheta = {}",
                    b.min.len(),
                    b.max.len(),
                    d.ntheta
                ));
            }
            if !b.min.iter().chain(&b.max).all(|x| x.is_finite()) {
                return Err(format!("root_boxes[{i}] has a non-finite bound"));
            }
        }
    }
    for (i, node) in tree.nodes.iter().enumerate() {
        match *node {
            TreeNode::Split {
                hyperplane,
                left,
                right,
            } => {
                if hyperplane as usize >= nh {
                    return Err(format!(
                        "nodes[{i}] splits on hyperplane {hyperplane}, but there are {nh}"
                    ));
                }
                for child in [left, right] {
                    let c = child as usize;
                    if c >= nn || c <= i {
                        return Err(format!(
                            "nodes[{i}] has child {child}: children must come after their parent (breadth-first order) and exist ({nn} nodes)"
                        ));
                    }
                }
            }
            TreeNode::Leaf { leaf } => {
                if leaf as usize >= nl {
                    return Err(format!(
                        "nodes[{i}] is leaf {leaf}, but there are {nl} leaves"
                    ));
                }
            }
        }
    }
    for (l, leaf) in tree.leaves.iter().enumerate() {
        for (c, cand) in leaf.candidates.iter().enumerate() {
            let at = format!("leaves[{l}].candidates[{c}]");
            if cand.law as usize >= nlaw {
                return Err(format!("{at} has law {}, but there are {nlaw}", cand.law));
            }
            if let Some(h) = cand
                .checks
                .iter()
                .chain(&cand.checks_reversed)
                .find(|h| **h as usize >= nh)
            {
                return Err(format!("{at} checks hyperplane {h}, but there are {nh}"));
            }
            if artifact.overlapping {
                match cand.value {
                    Some(v) if (v as usize) < nv => {}
                    Some(v) => {
                        return Err(format!("{at} has value {v}, but there are {nv}"));
                    }
                    None => {
                        return Err(format!(
                            "{at} has no value function, but the artifact is overlapping"
                        ));
                    }
                }
            }
        }
    }
    for (k, law) in tree.laws.iter().enumerate() {
        if law.offset.len() != d.nout
            || law.gain.len() != d.nout
            || law.gain.iter().any(|row| row.len() != d.ntheta)
        {
            return Err(format!(
                "laws[{k}] is not {} × {} with {} offsets",
                d.nout, d.ntheta, d.nout
            ));
        }
        if !law
            .gain
            .iter()
            .flatten()
            .chain(&law.offset)
            .all(|x| x.is_finite())
        {
            return Err(format!("laws[{k}] has a non-finite number"));
        }
    }
    if artifact.overlapping {
        for (k, v) in tree.values.iter().enumerate() {
            if v.linear.len() != d.ntheta
                || v.quadratic.len() != d.ntheta
                || v.quadratic.iter().any(|row| row.len() != d.ntheta)
            {
                return Err(format!(
                    "values[{k}] is not {0} × {0} with {0} linear terms",
                    d.ntheta
                ));
            }
            let numbers = v.quadratic.iter().flatten().chain(&v.linear);
            if !(v.constant.is_finite() && numbers.into_iter().all(|x| x.is_finite())) {
                return Err(format!("values[{k}] has a non-finite number"));
            }
        }
    }
    let checks: usize = tree
        .leaves
        .iter()
        .flat_map(|l| &l.candidates)
        .map(|c| c.checks.len() + c.checks_reversed.len())
        .sum();
    if checks > u32::MAX as usize {
        return Err(format!(
            "{checks} boundary checks: more than u32 indices hold"
        ));
    }
    Ok(())
}
