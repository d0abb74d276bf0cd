//! The search tree's budget: exceeding `max_nodes` or `max_bytes` is a clear error that names
//! the option and how to raise it, never a panic or a silently truncated tree.

use tessera::synth::{synthesize, SynthOptions};
use tessera::tree::TreeOptions;

fn synth_with(tree: TreeOptions) -> Result<tessera::artifact::Artifact, String> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../problems/double_integrator_n5.toml");
    let p = tessera::problem::load(&path).unwrap();
    synthesize(
        &p,
        &SynthOptions {
            tree: Some(tree),
            ..SynthOptions::default()
        },
    )
    .map_err(|e| e.to_string())
}

#[test]
fn budget_errors_name_the_option_and_the_fix() {
    let e = synth_with(TreeOptions {
        max_nodes: 3,
        ..TreeOptions::default()
    })
    .unwrap_err();
    assert!(e.contains("exceeds its budget"), "{e}");
    assert!(e.contains("`max_nodes` = 3") && e.contains("nodes"), "{e}");
    assert!(e.contains("TreeOptions"), "{e}");

    let e = synth_with(TreeOptions {
        max_bytes: 100,
        ..TreeOptions::default()
    })
    .unwrap_err();
    assert!(
        e.contains("`max_bytes` = 100") && e.contains("bytes in f64"),
        "{e}"
    );

    let a = synth_with(TreeOptions::default()).unwrap();
    let p = a.dimensions.ntheta;
    let s = &a.tree.unwrap().stats;
    // What `tessera info` reports: depth, nodes, bytes per precision, worst-case cost.
    assert!(s.depth > 0 && s.nodes > 1 && s.bytes_f64 > s.bytes_f32 && s.bytes_f32 > 0);
    // The domain box's 2·p comparisons, then the hyperplane tests (p multiply-adds each).
    let hyperplane_tests = s.worst_case_comparisons - 2 * p;
    assert!(hyperplane_tests >= s.depth.max(s.worst_case_boundary_checks));
    assert!(s.worst_case_multiply_adds >= p * hyperplane_tests);
}
