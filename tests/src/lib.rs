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
        content_hash: Default::default(),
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
        roots: Vec::new(),
        root_boxes: Vec::new(),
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
        roots: Vec::new(),
        root_boxes: Vec::new(),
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
        roots: Vec::new(),
        root_boxes: Vec::new(),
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
    let d = &artifact.domain;
    let in_box = theta
        .iter()
        .enumerate()
        .all(|(i, t)| *t >= d.min[i] - tree.tolerance && *t <= d.max[i] + tree.tolerance);
    if !in_box {
        return Err(Evaluation::Outside);
    }
    let holds = |c: &LeafCandidate| {
        c.checks.iter().all(|h| {
            let h = &tree.hyperplanes[*h as usize];
            dot(&h.normal, theta) <= h.offset + tree.tolerance
        }) && c.checks_reversed.iter().all(|h| {
            let h = &tree.hyperplanes[*h as usize];
            dot(&h.normal, theta) >= h.offset - tree.tolerance
        })
    };
    // A forest (`roots`) is descended from every root; one tree from node 0.
    let mut best: Option<(u32, f64)> = None;
    'roots: for root in tree.root_nodes() {
        let mut node = root;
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
        for c in tree.leaves[leaf].candidates.iter().filter(|c| holds(c)) {
            if !artifact.overlapping {
                best = Some((c.law, 0.0));
                break 'roots;
            }
            let v =
                tree.values[c.value.expect("overlapping candidate has a value") as usize].at(theta);
            if best.is_none_or(|(_, b)| v < b) {
                best = Some((c.law, v));
            }
        }
    }
    match best {
        Some((law, _)) => Ok(tree.laws[law as usize].apply(theta)),
        None => Err(Evaluation::Outside),
    }
}

/// A float evaluation may say ok where the reference says outside (or the reverse) only within
/// this · the largest |bound| of the domain of a region's boundary: the float code keeps the
/// double tolerance, far below float resolution, and rounding a unit-normal check over θ ∈ R⁸
/// costs a few float epsilons (1.2e-7) times that size.
pub const FLOAT_BOUNDARY_BAND_REL: f64 = 1e-6;

/// Whether a float status that differs from the reference's at θ is excused: one says ok and the
/// other outside (`ok_vs_outside`), and θ lies within [`FLOAT_BOUNDARY_BAND_REL`] · `scale` of
/// some region's boundary (inside or out). Returns that distance when excused.
pub fn float_status_flip(
    artifact: &Artifact,
    theta: &[f64],
    ok_vs_outside: bool,
    scale: f64,
) -> Option<f64> {
    let distance = artifact
        .regions
        .iter()
        .map(|r| r.violation(theta).abs())
        .fold(f64::INFINITY, f64::min);
    (ok_vs_outside && distance <= FLOAT_BOUNDARY_BAND_REL * scale).then_some(distance)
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

/// Shared by the evaluation benchmark (`benches/evaluate.rs`), `examples/evalcount.rs` and the C
/// differential test (`tests/tests/c_differential.rs`): the C controllers of `generated/` and
/// `tests/fixtures/` (compiled by `build.rs` and linked statically), and the fixed state sets.
pub mod evalbench {
    use std::ffi::c_int;
    use std::hint::black_box;
    use tessera::artifact::Artifact;
    use tessera::evaluate::{evaluate, Evaluation};
    use tessera::rng::SplitMix64;

    /// Where a [`CController`]'s artifact is checked in.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Source {
        /// `generated/` (what ships; the double C is the checked-in `generated/<c_name>.c`)
        Generated,
        /// `tests/fixtures/` (the double C is emitted by `build.rs`)
        Fixture,
    }

    /// One controller compiled from C by `build.rs`: double as checked in (`generated/`) or
    /// emitted (`tests/fixtures/`), float emitted with the prefix `<c_name>_f32`.
    pub struct CController {
        /// The artifact's `name`.
        pub artifact: &'static str,
        /// The artifact JSON, relative to `tests/` (as [`load`] takes it).
        pub file: &'static str,
        pub source: Source,
        pub c_name: &'static str,
        pub ntheta: usize,
        pub nu: usize,
        pub double: unsafe extern "C" fn(*const f64, *mut f64) -> c_int,
        pub float: unsafe extern "C" fn(*const f32, *mut f32) -> c_int,
    }

    include!(concat!(env!("OUT_DIR"), "/c_controllers.rs"));

    impl CController {
        /// The controller of `generated/` whose artifact is named `artifact`.
        pub fn find(artifact: &str) -> Option<&'static CController> {
            C_CONTROLLERS
                .iter()
                .find(|c| c.source == Source::Generated && c.artifact == artifact)
        }
        /// Reads the artifact this C was compiled from.
        pub fn load_artifact(&self) -> Artifact {
            load(self.file)
        }
        /// `<name>_evaluate` in double; `theta.len()` must be `ntheta`, `u.len()` `nu`.
        #[inline]
        pub fn eval_double(&self, theta: &[f64], u: &mut [f64]) -> i32 {
            assert!(theta.len() == self.ntheta && u.len() == self.nu);
            // SAFETY: the lengths are the C function's array sizes, checked above.
            unsafe { (self.double)(theta.as_ptr(), u.as_mut_ptr()) }
        }
        /// `<name>_f32_evaluate` in float.
        #[inline]
        pub fn eval_float(&self, theta: &[f32], u: &mut [f32]) -> i32 {
            assert!(theta.len() == self.ntheta && u.len() == self.nu);
            // SAFETY: as above.
            unsafe { (self.float)(theta.as_ptr(), u.as_mut_ptr()) }
        }
    }

    /// Feasible states in the benchmark set.
    pub const INSIDE: usize = 10_000;
    /// Infeasible states (outside the feasible set, within the domain widened by 10 %).
    pub const OUTSIDE: usize = 1_000;
    pub const SEED: u64 = 0x7e55_e7a0_e7a1;

    /// The fixed benchmark states of an artifact: `INSIDE` states drawn uniformly from the
    /// feasible set (rejection from the domain box, by sequential search) and `OUTSIDE` states
    /// drawn uniformly from the box widened by 10 % on each side that lie in no region, shuffled
    /// together with `SplitMix64(SEED)`. Deterministic. Panics when fewer than 1 in 10 000
    /// draws are feasible (then rejection is the wrong sampler).
    pub fn bench_states(artifact: &Artifact) -> Vec<Vec<f64>> {
        let mut rng = SplitMix64::new(SEED);
        let (lo, hi) = (&artifact.domain.min, &artifact.domain.max);
        let draw = |rng: &mut SplitMix64, widen: f64| -> Vec<f64> {
            lo.iter()
                .zip(hi)
                .map(|(l, h)| {
                    let w = h - l;
                    l - widen * w + (1.0 + 2.0 * widen) * w * rng.uniform()
                })
                .collect()
        };
        let feasible = |t: &[f64]| matches!(evaluate(artifact, t), Ok(Evaluation::Ok { .. }));
        let mut out = Vec::with_capacity(INSIDE + OUTSIDE);
        let mut tries = 0usize;
        while out.len() < INSIDE {
            tries += 1;
            assert!(
                tries < 10_000 * INSIDE,
                "{}: feasible set too small for rejection sampling",
                artifact.name
            );
            let t = draw(&mut rng, 0.0);
            if feasible(&t) {
                out.push(t);
            }
        }
        let mut outside = 0;
        while outside < OUTSIDE {
            let t = draw(&mut rng, 0.1);
            if !feasible(&t) {
                out.push(t);
                outside += 1;
            }
        }
        for i in (1..out.len()).rev() {
            out.swap(i, rng.below(i + 1));
        }
        out
    }

    /// The states file the peers' harnesses read: `count ntheta` on the first line, then one
    /// state a line, entries in Rust's shortest round-trip exponent form (`1.5e0`; `strtod` reads it).
    pub fn write_states(path: &std::path::Path, states: &[Vec<f64>]) -> std::io::Result<()> {
        use std::fmt::Write as _;
        let n = states.first().map_or(0, |s| s.len());
        let mut s = format!("{} {}\n", states.len(), n);
        for t in states {
            let row: Vec<String> = t.iter().map(|x| format!("{x:e}")).collect();
            writeln!(s, "{}", row.join(" ")).unwrap();
        }
        std::fs::write(path, s)
    }

    /// Reads the file of [`write_states`].
    pub fn read_states(path: &std::path::Path) -> Vec<Vec<f64>> {
        let text =
            std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let head: Vec<usize> = lines
            .next()
            .unwrap()
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        let states: Vec<Vec<f64>> = lines
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
            .collect();
        assert_eq!(states.len(), head[0]);
        states
    }

    /// Loads an artifact JSON, `file` relative to `tests/` (`../generated/<name>.json`,
    /// `fixtures/<name>.json`).
    pub fn load(file: &str) -> Artifact {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        Artifact::from_json(
            &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
        )
        .unwrap()
    }

    /// The controllers of `generated/` compiled by `include_controller!`, f64 and f32. To bench
    /// another one, add a line (path relative to `tests/`); its C is picked up by `build.rs`.
    macro_rules! rust_controllers {
        ($($m64:ident, $m32:ident: $file:tt;)*) => {
            $(
                tessera_macros::include_controller!($file, name = $m64);
                tessera_macros::include_controller!($file, name = $m32, precision = f32);
            )*
            /// (file relative to `tests/`, f64 loop, f32 loop): each loop evaluates every state
            /// of a flat slice (`NTHETA` entries a state) and returns the number of OK results.
            pub static RUST_CONTROLLERS: &[(&str, fn(&[f64]) -> usize, fn(&[f32]) -> usize)] = &[$(
                ($file,
                 |flat| {
                     let mut ok = 0;
                     for t in flat.chunks_exact($m64::NTHETA) {
                         let theta: [f64; $m64::NTHETA] = t.try_into().unwrap();
                         ok += black_box($m64::evaluate(black_box(&theta))).is_ok() as usize;
                     }
                     ok
                 },
                 |flat| {
                     let mut ok = 0;
                     for t in flat.chunks_exact($m32::NTHETA) {
                         let theta: [f32; $m32::NTHETA] = t.try_into().unwrap();
                         ok += black_box($m32::evaluate(black_box(&theta))).is_ok() as usize;
                     }
                     ok
                 }),
            )*];
        };
    }

    rust_controllers! {
        di10_64, di10_32: "../generated/double_integrator_n10.json";
        quad_m1_64, quad_m1_32: "../generated/quadrotor_m1_paper_ts05_gust.json";
        quad_m1_ts01_64, quad_m1_ts01_32: "../generated/quadrotor_m1_paper_ts01.json";
        quad_m1_wind_64, quad_m1_wind_32: "../generated/quadrotor_m1_paper_ts05_wind.json";
    }

    /// What is timed.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Impl {
        /// generated C, double (`generated/<name>.c`)
        CDouble,
        /// generated C, float (emitted by `build.rs`)
        CFloat,
        /// `include_controller!`, f64
        RustF64,
        /// `include_controller!`, f32
        RustF32,
        /// `tessera::tree::evaluate_tree`
        Tree,
        /// `tessera::evaluate::evaluate` (sequential search over the regions)
        Sequential,
    }

    impl Impl {
        pub const ALL: [Impl; 6] = [
            Impl::CDouble,
            Impl::CFloat,
            Impl::RustF64,
            Impl::RustF32,
            Impl::Tree,
            Impl::Sequential,
        ];
        pub fn label(self) -> &'static str {
            match self {
                Impl::CDouble => "c_double",
                Impl::CFloat => "c_float",
                Impl::RustF64 => "rust_f64",
                Impl::RustF32 => "rust_f32",
                Impl::Tree => "tree",
                Impl::Sequential => "sequential",
            }
        }
        pub fn parse(s: &str) -> Option<Impl> {
            Impl::ALL.into_iter().find(|i| i.label() == s)
        }
    }

    /// The generated Rust's `locate`, in f64 and in f32.
    type Locators = (fn(&[f64]) -> usize, fn(&[f32]) -> usize);

    /// One controller with its benchmark states.
    pub struct BenchSet {
        pub file: &'static str,
        pub artifact: Artifact,
        pub states: Vec<Vec<f64>>,
        pub flat64: Vec<f64>,
        pub flat32: Vec<f32>,
        pub c: &'static CController,
        rust: Locators,
    }

    impl BenchSet {
        /// Every controller of [`RUST_CONTROLLERS`], with [`bench_states`] (or the states of
        /// `states` when given).
        pub fn new(file: &'static str, states: Option<Vec<Vec<f64>>>) -> BenchSet {
            let &(file, r64, r32) = RUST_CONTROLLERS
                .iter()
                .find(|r| r.0 == file)
                .expect("file in RUST_CONTROLLERS");
            let artifact = load(file);
            let c = CController::find(&artifact.name)
                .unwrap_or_else(|| panic!("{}: no C compiled by build.rs", artifact.name));
            let states = states.unwrap_or_else(|| bench_states(&artifact));
            let flat64: Vec<f64> = states.iter().flatten().copied().collect();
            let flat32 = flat64.iter().map(|&x| x as f32).collect();
            BenchSet {
                file,
                artifact,
                states,
                flat64,
                flat32,
                c,
                rust: (r64, r32),
            }
        }

        /// Evaluates the first `n` states with `imp`; returns how many were OK.
        pub fn run(&self, imp: Impl, n: usize) -> usize {
            let nt = self.artifact.dimensions.ntheta;
            let f64s = &self.flat64[..n * nt];
            let f32s = &self.flat32[..n * nt];
            let mut ok = 0;
            match imp {
                Impl::CDouble => {
                    let mut u = vec![0.0f64; self.c.nu];
                    for t in f64s.chunks_exact(nt) {
                        ok += (black_box(self.c.eval_double(black_box(t), &mut u)) == 0) as usize;
                    }
                }
                Impl::CFloat => {
                    let mut u = vec![0.0f32; self.c.nu];
                    for t in f32s.chunks_exact(nt) {
                        ok += (black_box(self.c.eval_float(black_box(t), &mut u)) == 0) as usize;
                    }
                }
                Impl::RustF64 => ok = (self.rust.0)(f64s),
                Impl::RustF32 => ok = (self.rust.1)(f32s),
                Impl::Tree => {
                    let tree = self.artifact.tree.as_ref().unwrap();
                    for t in f64s.chunks_exact(nt) {
                        ok += matches!(
                            black_box(tessera::tree::evaluate_tree(
                                tree,
                                &self.artifact.domain,
                                black_box(t)
                            )),
                            Ok(Evaluation::Ok { .. })
                        ) as usize;
                    }
                }
                Impl::Sequential => {
                    for t in f64s.chunks_exact(nt) {
                        ok += matches!(
                            black_box(evaluate(&self.artifact, black_box(t))),
                            Ok(Evaluation::Ok { .. })
                        ) as usize;
                    }
                }
            }
            ok
        }
    }
}
