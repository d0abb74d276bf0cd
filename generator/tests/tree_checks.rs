//! The leaf checks leave the domain box to the box check before the descent: no check of a
//! synthesised tree is a row that the box already implies (each such row would cost a dot
//! product per evaluation that can never fail), and the box check answers `outside` just
//! beyond the box as the reference evaluator does.

use tessera::artifact::Artifact;
use tessera::evaluate::{evaluate, Evaluation};
use tessera::synth::{synthesize, SynthOptions};
use tessera::tree::evaluate_tree;

fn synth(file: &str) -> Artifact {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../problems")
        .join(file);
    let p = tessera::problem::load(&path).unwrap();
    synthesize(&p, &SynthOptions::default()).unwrap()
}

#[test]
fn no_leaf_check_is_implied_by_the_domain_box() {
    for file in ["double_integrator_n5.toml", "quadrotor_m1_paper_ts05_gust.toml"] {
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
        assert!(checks > 0, "{file}: the tree still checks the feasible set's facets");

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
