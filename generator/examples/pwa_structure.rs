//! How the regions of an overlapping (PWA) artifact stack up at sampled states, and what that
//! means for making its controller smaller: the numbers behind docs/reduction.md.
//!
//! `cargo run --release --example pwa_structure -- ARTIFACT [SAMPLES [STATES_FILE]]` (default
//! 3000 states). With STATES_FILE, the sampled states are also written there in the format of
//! `bench/peers/eval/tessera_bench.c` (a line `count ntheta`, then one state per line), so that
//! the generated C can be timed on them.
//!
//! States are drawn in and around random regions (within three Chebyshev radii of the centre,
//! else the centre), so they follow the feasible set however thin it is. Per state it counts
//! the regions and sequences that hold it, the forest's root boxes that hold it, and the
//! multiply-adds the forest's evaluation really spends there; then, for pairs of tolerances on
//! the input (relative to the input box's width) and on the value (relative to the optimum),
//! how many mode sequences a controller restricted to them would need so that at every sampled
//! state one of them is feasible and that close to the optimum (a greedy cover).

use std::collections::BTreeMap;

use tessera::artifact::Artifact;
use tessera::tree::evaluation_cost;

/// Per feasible mode sequence at one state: its lowest value there and that region's input.
type BestPerSequence<'a> = BTreeMap<&'a [usize], (f64, Vec<f64>)>;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: pwa_structure ARTIFACT [SAMPLES [STATES_FILE]]");
    let samples: usize = args
        .next()
        .map_or(3000, |s| s.parse().expect("SAMPLES: a count"));
    let states_file = args.next();
    let bytes = std::fs::read(&path).expect("read the artifact");
    let a = Artifact::from_bytes(&bytes).expect("a valid artifact");
    assert!(a.overlapping, "{path} is not an overlapping (PWA) artifact");
    let tree = a.tree.as_ref().expect("an artifact with its search tree");
    let p = a.dimensions.ntheta;
    let (umin, umax) = (
        &a.problem["constraints"]["u_min"],
        &a.problem["constraints"]["u_max"],
    );
    let width: Vec<f64> = (0..a.dimensions.nout)
        .map(|k| umax[k].as_f64().unwrap_or(1.0) - umin[k].as_f64().unwrap_or(0.0))
        .collect();
    let roots = tree.root_nodes();
    let mut rng = tessera::rng::SplitMix64::new(9);
    let histogram = |h: &mut BTreeMap<usize, usize>, k: usize| *h.entry(k).or_default() += 1;
    let (mut boxes_hist, mut layers_hist) = (BTreeMap::new(), BTreeMap::new());
    let mut madds = Vec::with_capacity(samples);
    let mut largest_input = vec![0.0_f64; width.len()];
    let mut per_state: Vec<BestPerSequence> = Vec::with_capacity(samples);
    let mut states = format!("{samples} {p}\n");
    while per_state.len() < samples {
        let r = &a.regions[rng.below(a.regions.len())];
        let mut theta: Vec<f64> = r
            .center
            .iter()
            .map(|c| c + 3.0 * r.radius * rng.range(-1.0, 1.0))
            .collect();
        if !r.contains(&theta, 0.0) {
            theta.clone_from(&r.center);
        }
        let line: Vec<String> = theta.iter().map(|t| format!("{t:e}")).collect();
        states.push_str(&line.join(" "));
        states.push('\n');
        let mut sequences = BestPerSequence::new();
        let mut layers = 0;
        for region in a
            .regions
            .iter()
            .filter(|g| g.contains(&theta, tree.tolerance))
        {
            layers += 1;
            let v = region.value.at(&theta);
            let e = sequences
                .entry(&region.mode_sequence[..])
                .or_insert((f64::INFINITY, Vec::new()));
            if v < e.0 {
                *e = (v, region.law.apply(&theta));
            }
        }
        histogram(&mut layers_hist, layers);
        if let Some((_, u)) = sequences.values().min_by(|x, y| x.0.total_cmp(&y.0)) {
            for (k, u) in u.iter().enumerate() {
                largest_input[k] = largest_input[k].max(u.abs() / width[k]);
            }
        }
        let cost = evaluation_cost(tree, &a.domain, &theta).expect("a checked tree");
        let reached = cost.trees;
        let spent = cost.multiply_adds;
        histogram(&mut boxes_hist, reached);
        madds.push(spent);
        per_state.push(sequences);
    }
    if let Some(file) = &states_file {
        std::fs::write(file, &states).expect("write the states file");
    }
    madds.sort_unstable();
    let show = |h: &BTreeMap<usize, usize>| {
        h.iter()
            .map(|(k, n)| format!("{k}:{n}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!(
        "{path}: {} regions, {} trees; {samples} states",
        a.regions.len(),
        roots.len()
    );
    // The tables as this version's emitters lay them out (the artifact's stored statistics are
    // those of the version that built the tree).
    let stats = tessera::tree::compute_stats(tree, p, a.dimensions.nout);
    println!(
        "tables: {} bytes (f32), {} (f64); worst case {} multiply-adds",
        stats.bytes_f32, stats.bytes_f64, stats.worst_case_multiply_adds
    );
    println!(
        "regions holding a state (count:states): {}",
        show(&layers_hist)
    );
    println!("root boxes holding a state: {}", show(&boxes_hist));
    println!(
        "multiply-adds of the forest's evaluation: median {}, 99th percentile {}, max {} (the bound: {})",
        madds[samples / 2],
        madds[samples * 99 / 100],
        madds[samples - 1],
        stats.worst_case_multiply_adds
    );
    let largest: Vec<String> = largest_input.iter().map(|x| format!("{x:.2e}")).collect();
    println!(
        "largest |u*| / input width, per input: {}",
        largest.join(", ")
    );
    let mut optimal: BTreeMap<&[usize], usize> = BTreeMap::new();
    for s in &per_state {
        if let Some((seq, _)) = s.iter().min_by(|x, y| x.1 .0.total_cmp(&y.1 .0)) {
            *optimal.entry(seq).or_default() += 1;
        }
    }
    println!(
        "sequences optimal somewhere: {} of {}",
        optimal.len(),
        roots.len()
    );
    let all: Vec<&[usize]> = {
        let mut v: Vec<&[usize]> = a.regions.iter().map(|r| &r.mode_sequence[..]).collect();
        v.dedup();
        v
    };
    for (input_tol, value_tol) in [
        (1e-3, f64::INFINITY),
        (f64::INFINITY, 0.01),
        (1e-3, 0.01),
        (1e-2, 0.1),
    ] {
        let serves = |k: usize, seq: &[usize]| {
            let s = &per_state[k];
            let (Some((v, u)), Some((v0, u0))) =
                (s.get(seq), s.values().min_by(|x, y| x.0.total_cmp(&y.0)))
            else {
                return false;
            };
            let du = u
                .iter()
                .zip(u0)
                .zip(&width)
                .map(|((a, b), w)| (a - b).abs() / w)
                .fold(0.0, f64::max);
            du <= input_tol && v - v0 <= value_tol * v0.abs()
        };
        let mut covered = vec![false; samples];
        let mut chosen: Vec<&[usize]> = Vec::new();
        loop {
            let (best, gain) = all
                .iter()
                .map(|&seq| {
                    (
                        seq,
                        (0..samples)
                            .filter(|&k| !covered[k] && serves(k, seq))
                            .count(),
                    )
                })
                .max_by_key(|&(_, n)| n)
                .unwrap_or((&[], 0));
            if gain == 0 {
                break;
            }
            (0..samples).for_each(|k| covered[k] |= serves(k, best));
            chosen.push(best);
        }
        let regions = a
            .regions
            .iter()
            .filter(|r| chosen.contains(&&r.mode_sequence[..]))
            .count();
        println!(
            "sequences to cover every state within |du| <= {input_tol:e} of the width and a value gap <= {value_tol:e}: {} ({} regions); states left: {}",
            chosen.len(),
            regions,
            covered.iter().filter(|c| !**c).count()
        );
    }
}
