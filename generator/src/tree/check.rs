//! Validation of a search tree against every promise its evaluators rely on. Run once, when an
//! artifact is loaded ([`Artifact::check`](crate::artifact::Artifact::check)) and again by the emitters before they write tables
//! (they may be handed a tree built in memory).

use crate::artifact::{Artifact, Leaf, SearchTree, TreeNode};

/// The tree, checked against every promise the generated code relies on: indices in range,
/// children after their parent (so the descent terminates), dimensions, finite numbers.
pub fn check_tree(artifact: &Artifact, tree: &SearchTree) -> Result<(), String> {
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
    let checks: usize = tree.leaves.iter().map(Leaf::check_count).sum();
    if checks > u32::MAX as usize {
        return Err(format!(
            "{checks} boundary checks: more than u32 indices hold"
        ));
    }
    Ok(())
}
