//! Shared helpers for the cross-crate tests: hand-built fixture artifacts with hand-built search
//! trees (until the tree builder lands), a reference tree evaluator that follows the documented
//! `SearchTree` semantics literally, and state generators for the differential tests.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use tessera::artifact::{
    AffineLaw, Artifact, ArtifactKind, BoxDomain, Dimensions, Hyperplane, Leaf, LeafCandidate,
    QuadraticValue, Region, SearchTree, SolverReport, TreeNode, TreeStats, SCHEMA_VERSION,
};
use tessera::evaluate::{containment_tolerance, Evaluation};
use tessera::rng::SplitMix64 as Rng;

/// `tests/fixtures/`.
pub fn fixtures_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

fn law(gain: &[f64], offset: f64) -> AffineLaw {
    AffineLaw {
        gain: vec![gain.to_vec()],
        offset: vec![offset],
    }
}

fn value1(quadratic: f64, linear: f64, constant: f64) -> QuadraticValue {
    QuadraticValue {
        quadratic: vec![vec![quadratic]],
        linear: vec![linear],
        constant,
    }
}

/// θ ∈ [lo, hi] as a region with the given law and value.
fn interval(lo: f64, hi: f64, law: AffineLaw, value: QuadraticValue) -> Region {
    Region {
        a: vec![vec![1.0], vec![-1.0]],
        b: vec![hi, -lo],
        center: vec![(lo + hi) / 2.0],
        radius: (hi - lo) / 2.0,
        law,
        z_law: None,
        value,
        active_set: vec![],
        mode_sequence: vec![],
    }
}

fn plane(normal: &[f64], offset: f64) -> Hyperplane {
    Hyperplane {
        normal: normal.to_vec(),
        offset,
    }
}

fn cand(law: u32, checks: &[u32], reversed: &[u32], value: Option<u32>) -> LeafCandidate {
    LeafCandidate {
        law,
        checks: checks.to_vec(),
        checks_reversed: reversed.to_vec(),
        value,
    }
}

fn scalar_artifact(name: &str, regions: Vec<Region>, overlapping: bool) -> Artifact {
    let problem = serde_json::json!({ "hand_built": name });
    Artifact {
        schema_version: SCHEMA_VERSION,
        tool_version: "hand-built".into(),
        problem_hash: tessera::hash::fnv1a64(problem.to_string().as_bytes()),
        name: name.into(),
        kind: ArtifactKind::Mpqp,
        problem,
        dimensions: Dimensions {
            ntheta: 1,
            nout: 1,
            nz: 1,
            theta_names: vec!["theta".into()],
            output_names: vec!["z".into()],
        },
        domain: BoxDomain {
            min: vec![-2.0],
            max: vec![2.0],
        },
        regions,
        overlapping,
        solver: SolverReport {
            tolerances: BTreeMap::from([("contain".to_string(), 1e-9)]),
            ..SolverReport::default()
        },
        tree: None,
    }
}

/// min ½z² + θz s.t. |z| ≤ 1, θ ∈ [−2, 2]: z = −θ on [−1, 1], z = 1 left of it, z = −1 right of
/// it. The tree is written by hand: split at θ ≤ −1, then at θ ≤ 1; the outer leaves check the
/// domain boundary (the left one with a reversed check).
pub fn scalar_clip() -> Artifact {
    let mut a = scalar_artifact(
        "scalar_clip",
        vec![
            interval(-1.0, 1.0, law(&[-1.0], 0.0), value1(-0.5, 0.0, 0.0)),
            interval(-2.0, -1.0, law(&[0.0], 1.0), value1(0.0, 1.0, 0.5)),
            interval(1.0, 2.0, law(&[0.0], -1.0), value1(0.0, -1.0, 0.5)),
        ],
        false,
    );
    a.tree = Some(SearchTree {
        hyperplanes: vec![
            plane(&[1.0], -1.0), // h0: θ ≤ −1
            plane(&[1.0], 1.0),  // h1: θ ≤ 1
            plane(&[1.0], 2.0),  // h2: θ ≤ 2 (domain)
            plane(&[1.0], -2.0), // h3: θ ≥ −2 reversed (domain)
        ],
        nodes: vec![
            TreeNode::Split {
                hyperplane: 0,
                left: 1,
                right: 2,
            },
            TreeNode::Leaf { leaf: 0 },
            TreeNode::Split {
                hyperplane: 1,
                left: 3,
                right: 4,
            },
            TreeNode::Leaf { leaf: 1 },
            TreeNode::Leaf { leaf: 2 },
        ],
        leaves: vec![
            Leaf {
                candidates: vec![cand(1, &[], &[3], None)],
            },
            Leaf {
                candidates: vec![cand(0, &[], &[], None)],
            },
            Leaf {
                candidates: vec![cand(2, &[2], &[], None)],
            },
        ],
        laws: vec![law(&[-1.0], 0.0), law(&[0.0], 1.0), law(&[0.0], -1.0)],
        values: vec![],
        tolerance: containment_tolerance(&a),
        stats: TreeStats {
            depth: 2,
            nodes: 5,
            leaves: 3,
            hyperplanes: 4,
            laws: 3,
            max_candidates_per_leaf: 1,
            worst_case_comparisons: 3,
            worst_case_multiply_adds: 4,
            worst_case_boundary_checks: 1,
            ..TreeStats::default()
        },
    });
    a
}

/// Two overlapping regions (a PWA-style artifact): A = [−2, 1] with z = 1 and J = θ, B = [−1, 2]
/// with z = −θ and J = 0.25 − θ; on the overlap the lower value wins (A for θ < 0.125, tie at
/// 0.125 goes to A, the first). Split at θ ≤ 0, both leaves hold both candidates.
pub fn scalar_overlap() -> Artifact {
    let mut a = scalar_artifact(
        "scalar_overlap",
        vec![
            interval(-2.0, 1.0, law(&[0.0], 1.0), value1(0.0, 1.0, 0.0)),
            interval(-1.0, 2.0, law(&[-1.0], 0.0), value1(0.0, -1.0, 0.25)),
        ],
        true,
    );
    a.tree = Some(SearchTree {
        hyperplanes: vec![
            plane(&[1.0], 0.0),  // h0: θ ≤ 0
            plane(&[1.0], 1.0),  // h1
            plane(&[1.0], -1.0), // h2
            plane(&[1.0], 2.0),  // h3
            plane(&[1.0], -2.0), // h4
        ],
        nodes: vec![
            TreeNode::Split {
                hyperplane: 0,
                left: 1,
                right: 2,
            },
            TreeNode::Leaf { leaf: 0 },
            TreeNode::Leaf { leaf: 1 },
        ],
        leaves: vec![
            Leaf {
                candidates: vec![cand(0, &[], &[4], Some(0)), cand(1, &[], &[2], Some(1))],
            },
            Leaf {
                candidates: vec![cand(0, &[1], &[], Some(0)), cand(1, &[3], &[], Some(1))],
            },
        ],
        laws: vec![law(&[0.0], 1.0), law(&[-1.0], 0.0)],
        values: vec![value1(0.0, 1.0, 0.0), value1(0.0, -1.0, 0.25)],
        tolerance: containment_tolerance(&a),
        stats: TreeStats {
            depth: 1,
            nodes: 3,
            leaves: 2,
            hyperplanes: 5,
            laws: 2,
            max_candidates_per_leaf: 2,
            worst_case_comparisons: 3,
            worst_case_multiply_adds: 5,
            worst_case_boundary_checks: 2,
            ..TreeStats::default()
        },
    });
    a
}

/// A correct but unbalanced tree for any artifact (a stand-in until the tree builder lands):
/// one split on the first coordinate at the domain's midpoint, and both leaves hold every region
/// in order, each checking all of its rows and the domain box. Same answer as the reference
/// evaluator by construction; the point is to exercise the emitters on real artifacts.
pub fn with_flat_tree(mut artifact: Artifact) -> Artifact {
    let n = artifact.dimensions.ntheta;
    let mut hyperplanes: Vec<Hyperplane> = Vec::new();
    let index = |h: Hyperplane, hyperplanes: &mut Vec<Hyperplane>| -> u32 {
        match hyperplanes.iter().position(|g| *g == h) {
            Some(i) => i as u32,
            None => {
                hyperplanes.push(h);
                (hyperplanes.len() - 1) as u32
            }
        }
    };
    let unit = |i: usize, s: f64| -> Vec<f64> {
        let mut v = vec![0.0; n];
        v[i] = s;
        v
    };
    let mid = (artifact.domain.min[0] + artifact.domain.max[0]) / 2.0;
    let root = index(plane(&unit(0, 1.0), mid), &mut hyperplanes);
    let mut domain_checks = Vec::new();
    for i in 0..n {
        let (lo, hi) = (artifact.domain.min[i], artifact.domain.max[i]);
        domain_checks.push(index(plane(&unit(i, 1.0), hi), &mut hyperplanes));
        domain_checks.push(index(plane(&unit(i, -1.0), -lo), &mut hyperplanes));
    }
    let mut laws: Vec<AffineLaw> = Vec::new();
    let mut values = Vec::new();
    let mut candidates = Vec::new();
    for region in &artifact.regions {
        let mut checks = domain_checks.clone();
        for (a, b) in region.a.iter().zip(&region.b) {
            checks.push(index(plane(a, *b), &mut hyperplanes));
        }
        let law = match laws.iter().position(|l| *l == region.law) {
            Some(i) => i,
            None => {
                laws.push(region.law.clone());
                laws.len() - 1
            }
        };
        let value = artifact.overlapping.then(|| {
            values.push(region.value.clone());
            (values.len() - 1) as u32
        });
        candidates.push(LeafCandidate {
            law: law as u32,
            checks,
            checks_reversed: vec![],
            value,
        });
    }
    let stats = TreeStats {
        depth: 1,
        nodes: 3,
        leaves: 2,
        hyperplanes: hyperplanes.len(),
        laws: laws.len(),
        max_candidates_per_leaf: candidates.len(),
        ..TreeStats::default()
    };
    artifact.tree = Some(SearchTree {
        hyperplanes,
        nodes: vec![
            TreeNode::Split {
                hyperplane: root,
                left: 1,
                right: 2,
            },
            TreeNode::Leaf { leaf: 0 },
            TreeNode::Leaf { leaf: 1 },
        ],
        leaves: vec![
            Leaf {
                candidates: candidates.clone(),
            },
            Leaf { candidates },
        ],
        laws,
        values,
        tolerance: containment_tolerance(&artifact),
        stats,
    });
    artifact
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The `SearchTree` semantics of `artifact.rs`, read literally (tests only; the library's tree
/// evaluator lives with the tree builder). Returns the law index and the output.
pub fn evaluate_tree_reference(artifact: &Artifact, theta: &[f64]) -> Result<Vec<f64>, Evaluation> {
    let tree = artifact.tree.as_ref().expect("fixture has a tree");
    if theta.iter().any(|t| !t.is_finite()) {
        return Err(Evaluation::NonFinite);
    }
    let mut node = 0usize;
    let leaf = loop {
        match tree.nodes[node] {
            TreeNode::Split {
                hyperplane,
                left,
                right,
            } => {
                let h = &tree.hyperplanes[hyperplane as usize];
                node = if dot(&h.normal, theta) <= h.offset {
                    left
                } else {
                    right
                } as usize;
            }
            TreeNode::Leaf { leaf } => break leaf as usize,
        }
    };
    let holds = |c: &LeafCandidate| {
        c.checks.iter().all(|h| {
            let h = &tree.hyperplanes[*h as usize];
            dot(&h.normal, theta) <= h.offset + tree.tolerance
        }) && c.checks_reversed.iter().all(|h| {
            let h = &tree.hyperplanes[*h as usize];
            dot(&h.normal, theta) >= h.offset - tree.tolerance
        })
    };
    let mut best: Option<(u32, f64)> = None;
    for c in tree.leaves[leaf].candidates.iter().filter(|c| holds(c)) {
        if !artifact.overlapping {
            best = Some((c.law, 0.0));
            break;
        }
        let v = tree.values[c.value.expect("overlapping candidate has a value") as usize].at(theta);
        if best.is_none_or(|(_, b)| v < b) {
            best = Some((c.law, v));
        }
    }
    match best {
        Some((law, _)) => Ok(tree.laws[law as usize].apply(theta)),
        None => Err(Evaluation::Outside),
    }
}

/// Uniform states in the domain box widened by 10 % on each side (so that some are outside).
pub fn random_states(artifact: &Artifact, count: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed);
    let (lo, hi) = (&artifact.domain.min, &artifact.domain.max);
    (0..count)
        .map(|_| {
            lo.iter()
                .zip(hi)
                .map(|(l, h)| {
                    let w = h - l;
                    l - 0.1 * w + 1.2 * w * rng.uniform()
                })
                .collect()
        })
        .collect()
}

/// For every row of every region and every domain face: points just inside and just outside
/// (±`delta` along the normal) at the row's foot from the Chebyshev centre, and at a few random
/// points of the row's hyperplane near the region.
pub fn facet_states(artifact: &Artifact, delta: f64, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed);
    let n = artifact.dimensions.ntheta;
    let mut out = Vec::new();
    let push_pair = |foot: &[f64], normal: &[f64], out: &mut Vec<Vec<f64>>| {
        for s in [-delta, delta] {
            out.push(foot.iter().zip(normal).map(|(f, a)| f + s * a).collect());
        }
    };
    for region in &artifact.regions {
        for (a, b) in region.a.iter().zip(&region.b) {
            for k in 0..4 {
                let mut p = region.center.clone();
                if k > 0 {
                    for x in p.iter_mut() {
                        *x += region.radius * (2.0 * rng.uniform() - 1.0);
                    }
                }
                // Project onto a·θ = b (rows are unit-normalised).
                let gap = b - dot(a, &p);
                let foot: Vec<f64> = p.iter().zip(a).map(|(x, ai)| x + gap * ai).collect();
                push_pair(&foot, a, &mut out);
            }
        }
    }
    for i in 0..n {
        for (bound, sign) in [
            (artifact.domain.min[i], -1.0),
            (artifact.domain.max[i], 1.0),
        ] {
            for _ in 0..8 {
                let mut foot: Vec<f64> = artifact
                    .domain
                    .min
                    .iter()
                    .zip(&artifact.domain.max)
                    .map(|(l, h)| l + (h - l) * rng.uniform())
                    .collect();
                foot[i] = bound;
                let mut normal = vec![0.0; n];
                normal[i] = sign;
                push_pair(&foot, &normal, &mut out);
            }
        }
    }
    out
}
