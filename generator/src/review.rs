//! The review summary of an artifact: the few lines a reviewer reads to see what a change did to
//! a controller (regions, distinct laws, PWA enumeration, tree shape, worst case, table bytes).
//! `tessera info --review` prints it; a crate that generates its own controllers can
//! snapshot-test it (insta's `assert_snapshot!(tessera::review::summary(&artifact))`), as this
//! repository does for every controller of `generated/`. The format is stable: a line changes
//! only when what it reports changes.

use std::fmt::Write;

use crate::artifact::Artifact;
use crate::law_index::count_distinct;

/// Laws are one law when every gain and offset entry agrees to this · max(1, |entry|).
pub const LAW_EQUALITY_TOLERANCE: f64 = 1e-9;

/// The summary, one fact per line, ending in a newline.
pub fn summary(a: &Artifact) -> String {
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
        count_distinct(a.regions.iter().map(|r| &r.law), LAW_EQUALITY_TOLERANCE),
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
