//! insta snapshots: a human-readable summary of every controller in `generated/` (regions, laws,
//! tree shape, bytes) and the generated sources of a small problem, so that every change of a
//! generated table shows up in review (`cargo insta review`, or `INSTA_UPDATE=always cargo test`
//! and read the diff).

use std::fmt::Write;
use std::path::PathBuf;

use tessera::artifact::Artifact;
use tessera::emit::rust::{emit_rust_file, RustOptions};
use tessera::synth::{synthesize, SynthOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Laws equal to 1e-9 (relative to max(1, |entry|)) count once.
fn distinct_laws(a: &Artifact) -> usize {
    let same = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .all(|(p, q)| (p - q).abs() <= 1e-9 * p.abs().max(q.abs()).max(1.0))
    };
    let mut seen: Vec<Vec<f64>> = Vec::new();
    for r in &a.regions {
        let flat: Vec<f64> = r
            .law
            .gain
            .iter()
            .flatten()
            .chain(&r.law.offset)
            .copied()
            .collect();
        if !seen.iter().any(|s| same(s, &flat)) {
            seen.push(flat);
        }
    }
    seen.len()
}

fn summary(a: &Artifact) -> String {
    let mut s = String::new();
    let d = &a.dimensions;
    writeln!(
        s,
        "name: {} ({:?}), problem hash {}",
        a.name, a.kind, a.problem_hash
    )
    .unwrap();
    writeln!(s, "theta: {} {:?}", d.ntheta, d.theta_names).unwrap();
    writeln!(s, "outputs: {} {:?}", d.nout, d.output_names).unwrap();
    writeln!(s, "overlapping: {}", a.overlapping).unwrap();
    let halfspaces: Vec<usize> = a.regions.iter().map(|r| r.a.len()).collect();
    writeln!(
        s,
        "regions: {}, distinct laws: {}, half-spaces: {} (max {} per region)",
        a.regions.len(),
        distinct_laws(a),
        halfspaces.iter().sum::<usize>(),
        halfspaces.iter().max().unwrap_or(&0)
    )
    .unwrap();
    if let Some(p) = &a.solver.pwa {
        writeln!(
            s,
            "pwa: {} modes, N {}, sequences {} total / {} pruned / {} infeasible / {} feasible, regions {} -> {}",
            p.modes,
            p.horizon,
            p.sequences_total,
            p.sequences_pruned,
            p.sequences_infeasible,
            p.sequences_feasible,
            p.regions_before_pruning,
            p.regions_after_pruning
        )
        .unwrap();
    }
    match &a.tree {
        Some(t) => {
            let t = &t.stats;
            writeln!(
                s,
                "tree: depth {}, {} nodes, {} leaves, {} hyperplanes, {} laws, <= {} candidates per leaf",
                t.depth, t.nodes, t.leaves, t.hyperplanes, t.laws, t.max_candidates_per_leaf
            )
            .unwrap();
            writeln!(
                s,
                "worst case: {} comparisons ({} of the domain box, {} boundary checks), {} multiply-adds",
                t.worst_case_comparisons,
                2 * a.dimensions.ntheta,
                t.worst_case_boundary_checks,
                t.worst_case_multiply_adds
            )
            .unwrap();
            writeln!(
                s,
                "tables: {} bytes (f64), {} bytes (f32)",
                t.bytes_f64, t.bytes_f32
            )
            .unwrap();
        }
        None => writeln!(s, "tree: none").unwrap(),
    }
    s
}

#[test]
fn generated_controller_summaries() {
    let dir = root().join("generated");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no artifacts under {}", dir.display());
    for f in files {
        let a = Artifact::from_json(&std::fs::read_to_string(&f).unwrap()).unwrap();
        insta::assert_snapshot!(format!("summary_{}", a.name), summary(&a));
    }
}

#[test]
fn generated_rust_source_of_a_small_problem() {
    let p = tessera::problem::load(&root().join("problems/double_integrator_n2.toml")).unwrap();
    let a = synthesize(&p, &SynthOptions::default()).unwrap();
    insta::assert_snapshot!(
        "double_integrator_n2_rs",
        emit_rust_file(&a, &RustOptions::default()).unwrap()
    );
}

#[test]
fn generated_c_source_of_a_small_problem() {
    let p = tessera::problem::load(&root().join("problems/double_integrator_n2.toml")).unwrap();
    let a = synthesize(&p, &SynthOptions::default()).unwrap();
    let files = tessera::emit::c::emit_c(&a, &Default::default()).unwrap();
    insta::assert_snapshot!("double_integrator_n2_h", files.header);
    insta::assert_snapshot!("double_integrator_n2_c", files.source);
}
