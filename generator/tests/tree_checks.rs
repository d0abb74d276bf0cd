//! The leaf checks leave the domain box to the box check before the descent: no check of a
//! synthesised tree is a row that the box already implies (each such row would cost a dot
//! product per evaluation that can never fail), and the box check answers `outside` just
//! beyond the box as the reference evaluator does.

use tessera::artifact::Artifact;
use tessera::evaluate::{evaluate, Evaluation};
use tessera::synth::{synthesize, SynthOptions};
use tessera::tree::{evaluate_tree, in_widened_box};

fn synth(file: &str) -> Artifact {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../problems")
        .join(file);
    let p = tessera::problem::load(&path).unwrap();
    synthesize(&p, &SynthOptions::default()).unwrap()
}

#[test]
fn no_leaf_check_is_implied_by_the_domain_box() {
    for file in [
        "double_integrator_n5.toml",
        "quadrotor_m1_paper_ts05_gust.toml",
    ] {
        let a = synth(file);
        let tree = a.tree.as_ref().unwrap();
        let (lo, hi) = (&a.domain.min, &a.domain.max);
        let mut checks = 0;
        for c in tree.leaves.iter().flat_map(|l| &l.candidates) {
            for (&h, reversed) in c
                .checks
                .iter()
                .map(|h| (h, false))
                .chain(c.checks_reversed.iter().map(|h| (h, true)))
            {
                checks += 1;
                let hp = &tree.hyperplanes[h as usize];
                let s = if reversed { -1.0 } else { 1.0 };
                // max over the box of the check's row s·n·θ, against its offset s·o.
                let top: f64 = hp
                    .normal
                    .iter()
                    .zip(lo.iter().zip(hi))
                    .map(|(n, (l, u))| (s * n * l).max(s * n * u))
                    .sum();
                assert!(
                    top > s * hp.offset + 1e-9,
                    "{file}: check {h} (reversed {reversed}) holds on the whole box"
                );
            }
        }
        assert!(
            checks > 0,
            "{file}: the tree still checks the feasible set's facets"
        );

        // Just beyond each face of the box (by 2 tolerances), at the centre of the others:
        // outside for the tree, as for the reference evaluator; at the face itself the two agree.
        let centre: Vec<f64> = lo.iter().zip(hi).map(|(l, u)| 0.5 * (l + u)).collect();
        for i in 0..centre.len() {
            for (bound, dir) in [(lo[i], -1.0), (hi[i], 1.0)] {
                let mut theta = centre.clone();
                theta[i] = bound + dir * 2.0 * tree.tolerance;
                assert_eq!(evaluate(&a, &theta).unwrap(), Evaluation::Outside);
                assert_eq!(
                    evaluate_tree(tree, &a.domain, &theta).unwrap(),
                    Evaluation::Outside,
                    "{file}: θ_{i} beyond the box"
                );
                theta[i] = bound;
                let by_tree = evaluate_tree(tree, &a.domain, &theta).unwrap();
                let by_search = evaluate(&a, &theta).unwrap();
                assert_eq!(
                    matches!(by_tree, Evaluation::Ok { .. }),
                    matches!(by_search, Evaluation::Ok { .. }),
                    "{file}: θ_{i} at the face: tree {by_tree:?}, search {by_search:?}"
                );
            }
        }
    }
}

/// A forest's trees carry the bounding box of their regions, and skipping a tree whose box
/// misses θ changes no answer: with and without the boxes the tree evaluator agrees with
/// itself everywhere, and with the sequential search.
#[test]
fn skipping_trees_by_their_root_box_changes_no_answer() {
    let a = synth("pwa_two_mode_n3.toml");
    let tree = a.tree.as_ref().unwrap();
    assert!(a.overlapping && tree.roots.len() > 1);
    assert_eq!(tree.root_boxes.len(), tree.roots.len());
    // The first mode's guard splits the state space: some tree's box is a strict part of it.
    let skipping = tree
        .root_boxes
        .iter()
        .filter(|b| b.min != a.domain.min || b.max != a.domain.max)
        .count();
    assert!(skipping > 0, "every root box is the whole domain");
    let mut all_trees = tree.clone();
    all_trees.root_boxes.clear();

    let mut rng = tessera::rng::SplitMix64::new(17);
    let (mut ok, mut skipped) = (0, 0);
    for _ in 0..20_000 {
        let theta: Vec<f64> = a
            .domain
            .min
            .iter()
            .zip(&a.domain.max)
            .map(|(l, u)| {
                let w = u - l;
                rng.range(l - 0.1 * w, u + 0.1 * w)
            })
            .collect();
        let boxed = evaluate_tree(tree, &a.domain, &theta).unwrap();
        assert_eq!(boxed, evaluate_tree(&all_trees, &a.domain, &theta).unwrap());
        let search = evaluate(&a, &theta).unwrap();
        match (&boxed, &search) {
            (Evaluation::Ok { output: u, .. }, Evaluation::Ok { output: v, .. }) => {
                assert!(
                    u.iter().zip(v).all(|(x, y)| (x - y).abs() <= 1e-9),
                    "{theta:?}"
                );
                ok += 1;
            }
            (x, y) => assert_eq!(x, y, "at {theta:?}"),
        }
        skipped += tree
            .root_boxes
            .iter()
            .filter(|b| !in_widened_box(&theta, b, tree.tolerance))
            .count();
    }
    assert!(ok > 1000, "{ok} states with a law");
    assert!(
        skipped > 20_000,
        "only {skipped} trees skipped over 20 000 states"
    );
}

/// A corrupt tree is refused when the artifact is loaded, with the field named, so no
/// evaluator meets it: a root box of the wrong length, a child before its parent.
#[test]
fn loading_an_artifact_checks_its_tree() {
    let a = synth("pwa_two_mode_n3.toml");
    assert!(Artifact::from_json(&a.to_json()).is_ok());

    let mut short_box = a.clone();
    short_box.tree.as_mut().unwrap().root_boxes[1].min.pop();
    let e = Artifact::from_json(&short_box.to_json())
        .unwrap_err()
        .to_string();
    assert!(e.contains("tree") && e.contains("root_boxes[1]"), "{e}");

    let mut cycle = a.clone();
    let nodes = &mut cycle.tree.as_mut().unwrap().nodes;
    let Some(tessera::artifact::TreeNode::Split { left, .. }) = nodes.get_mut(0) else {
        panic!("the root of the two-mode forest is a split");
    };
    *left = 0;
    let e = Artifact::from_json(&cycle.to_json())
        .unwrap_err()
        .to_string();
    assert!(e.contains("tree") && e.contains("nodes[0]"), "{e}");
}

/// The worst case that `tessera info` reports bounds what an evaluation really spends: at
/// random states and at every region's centre, counted step by step (`evaluation_cost`), for a
/// single tree and for a forest, whose bound adds up only the root boxes that share a point.
#[test]
fn the_worst_case_bounds_every_evaluation() {
    for file in [
        "double_integrator_n5.toml",
        "quadrotor_m1_paper_ts05_gust.toml",
        "pwa_two_mode_n3.toml",
    ] {
        let a = synth(file);
        let tree = a.tree.as_ref().unwrap();
        let bound = tree.stats.worst_case_multiply_adds;
        let mut rng = tessera::rng::SplitMix64::new(3);
        let random = (0..20_000).map(|_| {
            (a.domain.min.iter().zip(&a.domain.max))
                .map(|(l, h)| rng.range(*l, *h))
                .collect::<Vec<f64>>()
        });
        let centres = a.regions.iter().map(|r| r.center.clone());
        let mut most = 0;
        for theta in random.chain(centres).collect::<Vec<_>>() {
            let cost = tessera::tree::evaluation_cost(tree, &a.domain, &theta).unwrap();
            assert!(
                cost.multiply_adds <= bound,
                "{file}: {} multiply-adds at {theta:?}, bound {bound}",
                cost.multiply_adds
            );
            let ok = matches!(
                evaluate_tree(tree, &a.domain, &theta).unwrap(),
                Evaluation::Ok { .. }
            );
            assert_eq!(cost.matches > 0, ok, "{file} at {theta:?}");
            most = most.max(cost.multiply_adds);
        }
        // A single tree's bound is not vacuous: the costliest state comes within a factor of
        // it. (A forest's takes every reached tree's worst leaf at once; loose by design.)
        if !a.overlapping {
            assert!(
                4 * most >= bound,
                "{file}: at most {most} of a bound of {bound}"
            );
        }
    }
}
