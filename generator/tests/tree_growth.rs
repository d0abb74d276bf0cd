//! The tree's node budget: growth stops at `TreeOptions::nodes_per_region` nodes per region,
//! worst node first, and the leaves left with several candidates still answer exactly as the
//! region list does; where the budget does not bind it changes nothing.

use tessera::artifact::{Artifact, SearchTree};
use tessera::evaluate::{evaluate, Evaluation};
use tessera::problem::{Problem, ProblemKind, ProblemSpec};
use tessera::random_mpqp::{random_mpqp, random_name};
use tessera::rng::SplitMix64 as Rng;
use tessera::synth::{synthesize, SynthOptions};
use tessera::tree::{evaluate_tree, TreeOptions, MIN_NODE_BUDGET};

/// The default tree options with `nodes_per_region` nodes per region.
fn budget(nodes_per_region: usize) -> TreeOptions {
    TreeOptions {
        nodes_per_region,
        ..TreeOptions::default()
    }
}

fn synth_with(problem: &Problem, tree: TreeOptions) -> Artifact {
    let options = SynthOptions {
        tree: Some(tree),
        ..SynthOptions::default()
    };
    synthesize(problem, &options).unwrap()
}

fn synth_random(seed: u64, p: usize, n: usize, m: usize, tree: TreeOptions) -> Artifact {
    let problem = Problem {
        name: random_name(seed, p, n, m),
        kind: ProblemKind::MpQp(random_mpqp(seed, p, n, m)),
        spec: ProblemSpec::default(),
    };
    synth_with(&problem, tree)
}

fn synth_file(file: &str, tree: TreeOptions) -> Artifact {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../problems")
        .join(file);
    synth_with(&tessera::problem::load(&path).unwrap(), tree)
}

/// The tree and the region list agree at `theta`: same status, outputs within 1e-9.
fn assert_same_answer(a: &Artifact, tree: &SearchTree, theta: &[f64]) -> bool {
    let by_list = evaluate(a, theta).unwrap();
    let by_tree = evaluate_tree(tree, &a.domain, theta).unwrap();
    match (&by_list, &by_tree) {
        (Evaluation::Ok { output: u, .. }, Evaluation::Ok { output: v, .. }) => {
            let err = u
                .iter()
                .zip(v)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(err <= 1e-9, "θ = {theta:?}: outputs differ by {err:e}");
            true
        }
        (Evaluation::Outside, Evaluation::Outside) => false,
        _ => panic!("θ = {theta:?}: region list {by_list:?}, tree {by_tree:?}"),
    }
}

#[test]
fn a_tree_cut_short_by_its_budget_answers_as_the_region_list() {
    // One node per region: far below what separating every law needs in θ ∈ R⁴.
    let a = synth_random(1, 4, 5, 20, budget(1));
    let tree = a.tree.as_ref().unwrap();
    let budget = a.regions.len().max(MIN_NODE_BUDGET);
    assert!(
        tree.nodes.len() <= budget,
        "{} nodes for a budget of {budget}",
        tree.nodes.len()
    );
    let most = tree
        .leaves
        .iter()
        .map(|l| l.candidates.len())
        .max()
        .unwrap();
    assert!(most > 1, "the budget did not bind: one candidate per leaf");

    // Random states of the box, and each region's centre and points near it.
    let (lo, hi) = (&a.domain.min, &a.domain.max);
    let mut rng = Rng::new(7);
    let mut inside = 0;
    for _ in 0..20_000 {
        let theta: Vec<f64> = lo.iter().zip(hi).map(|(l, h)| rng.range(*l, *h)).collect();
        inside += assert_same_answer(&a, tree, &theta) as usize;
    }
    assert!(
        inside > 1_000,
        "only {inside} of 20 000 random states are feasible"
    );
    for r in &a.regions {
        assert!(
            assert_same_answer(&a, tree, &r.center),
            "a region's centre is outside"
        );
        for _ in 0..4 {
            let theta: Vec<f64> = r
                .center
                .iter()
                .map(|c| c + 2.0 * r.radius * rng.range(-1.0, 1.0))
                .collect();
            assert_same_answer(&a, tree, &theta);
        }
    }
}

#[test]
fn a_budget_that_does_not_bind_changes_nothing() {
    // The shipped trees need less than one node per region; a far larger budget gives the
    // same tree, so the order of growth does not show in the result.
    for file in ["double_integrator_n10.toml", "quadrotor_m1_paper_ts05.toml"] {
        let default = synth_file(file, TreeOptions::default());
        let large = synth_file(file, budget(1_000));
        assert_eq!(default.tree, large.tree, "{file}");
    }
}

#[test]
fn the_budget_grows_the_worst_leaves_first() {
    // Raising the budget never makes the worst leaf larger.
    let mut last = usize::MAX;
    for nodes_per_region in [1, 2, 4] {
        let a = synth_random(1, 4, 5, 20, budget(nodes_per_region));
        let tree = a.tree.as_ref().unwrap();
        let worst = tree
            .leaves
            .iter()
            .map(|l| l.candidates.len())
            .max()
            .unwrap();
        assert!(
            worst <= last,
            "{nodes_per_region} nodes per region: worst leaf {worst} > {last}"
        );
        last = worst;
    }
}
