//! Can an orthogonal (box) tree certify an approximation of a PWA artifact? The measurement
//! behind docs/reduction.md's verdict on Johansen–Grancharova-style trees.
//!
//! `cargo run --release --example box_certificates -- ARTIFACT [MAX_DEPTH [MAX_BOXES]]` on an
//! artifact synthesized with `tessera synth … --full-sequence` (defaults 40 and 300 000).
//!
//! A box leaf can keep every constraint by construction only if some region's full-horizon law
//! z(θ) is feasible for its mode sequence on the whole box; the sequence's rows A·z ≤ b + B·θ
//! are then linear in θ on the box, so their maximum over it is exact (centre plus half-widths
//! times |row|). The example reports (1) per region, the largest box centred at its Chebyshev
//! centre, as a fraction 2^-k of its bounding box, on which its own law stays feasible; (2) a
//! bisection of the feasible set's bounding box (longest relative edge first): how many boxes
//! some region's law is feasible on, before MAX_DEPTH splits.

use tessera::artifact::Artifact;
use tessera::condense::condense;
use tessera::polytope::Polytope;
use tessera::problem::ProblemKind;

/// Slack allowed on a row (absolute): above the rows' rounding at the regions' centres.
const ROW_SLACK: f64 = 1e-7;

/// One region's law as rows over θ: `rows`·θ + `offsets` ≤ 0 wherever the law is feasible.
struct FeasibleSet {
    rows: Vec<Vec<f64>>,
    offsets: Vec<f64>,
}

impl FeasibleSet {
    /// Every row holds on the box centre ± half.
    fn holds_on(&self, centre: &[f64], half: &[f64]) -> bool {
        self.rows.iter().zip(&self.offsets).all(|(row, off)| {
            let mut s = *off;
            for ((r, c), h) in row.iter().zip(centre).zip(half) {
                s += r * c + r.abs() * h;
            }
            s <= ROW_SLACK
        })
    }
}

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .expect("usage: box_certificates ARTIFACT [MAX_DEPTH [MAX_BOXES]]");
    let max_depth: usize = args.next().map_or(40, |s| s.parse().expect("MAX_DEPTH"));
    let max_boxes: usize = args
        .next()
        .map_or(300_000, |s| s.parse().expect("MAX_BOXES"));
    let art = Artifact::from_bytes(&std::fs::read(&path).expect("read")).expect("an artifact");
    let problem = tessera::verify::problem_from_artifact(&art).expect("its problem");
    let ProblemKind::Cftoc(cftoc) = &problem.kind else {
        panic!("{path} is not a control problem's artifact");
    };
    let p = art.dimensions.ntheta;
    let mut condensed = std::collections::BTreeMap::new();
    let mut sets = Vec::with_capacity(art.regions.len());
    let mut boxes = Vec::with_capacity(art.regions.len());
    for r in &art.regions {
        let mp = condensed
            .entry(r.mode_sequence.clone())
            .or_insert_with(|| condense(cftoc, &r.mode_sequence));
        let z = r.z_law.as_ref().expect("synthesize with --full-sequence");
        let (mut rows, mut offsets) = (Vec::new(), Vec::new());
        for i in (0..mp.m()).filter(|&i| !mp.is_equality(i)) {
            let a = |k: usize| mp.a[(i, k)];
            rows.push(
                (0..p)
                    .map(|j| {
                        (0..z.offset.len())
                            .map(|k| a(k) * z.gain[k][j])
                            .sum::<f64>()
                            - mp.b_theta[(i, j)]
                    })
                    .collect(),
            );
            offsets.push((0..z.offset.len()).map(|k| a(k) * z.offset[k]).sum::<f64>() - mp.b[i]);
        }
        sets.push(FeasibleSet { rows, offsets });
        let mut poly = Polytope::new(p);
        for (row, b) in r.a.iter().zip(&r.b) {
            poly.push(row, *b);
        }
        let (mut lo, mut hi) = (vec![0.0; p], vec![0.0; p]);
        for j in 0..p {
            let (mut up, mut down) = (vec![0.0; p], vec![0.0; p]);
            up[j] = 1.0;
            down[j] = -1.0;
            let s = poly.supports(&[&up, &down], Some(&r.center));
            hi[j] = s[0].unwrap_or(r.center[j]);
            lo[j] = -s[1].unwrap_or(-r.center[j]);
        }
        boxes.push((lo, hi));
    }

    // (1) the largest centred box each region's own law is feasible on.
    let mut by_scale = std::collections::BTreeMap::<u32, usize>::new();
    for ((r, set), (lo, hi)) in art.regions.iter().zip(&sets).zip(&boxes) {
        let mut k = 0;
        while k < 40 {
            let f = 0.5_f64.powi(k as i32 + 1);
            let half: Vec<f64> = lo.iter().zip(hi).map(|(l, h)| (h - l) * f).collect();
            if set.holds_on(&r.center, &half) {
                break;
            }
            k += 1;
        }
        *by_scale.entry(k).or_default() += 1;
    }
    println!("regions by the largest centred feasible box, 2^-k of their bounding box (k: count):");
    println!("  {by_scale:?}");

    // (2) bisection of the feasible set's bounding box.
    let (mut root_lo, mut root_hi) = (vec![f64::INFINITY; p], vec![f64::NEG_INFINITY; p]);
    for (lo, hi) in &boxes {
        for j in 0..p {
            root_lo[j] = root_lo[j].min(lo[j]);
            root_hi[j] = root_hi[j].max(hi[j]);
        }
    }
    let width: Vec<f64> = root_lo.iter().zip(&root_hi).map(|(l, h)| h - l).collect();
    let all: Vec<usize> = (0..boxes.len()).collect();
    let mut stack = vec![(root_lo.clone(), root_hi.clone(), 0usize, all)];
    let (mut visited, mut feasible, mut empty, mut at_limit) = (0usize, 0usize, 0usize, 0usize);
    while let Some((lo, hi, depth, parent)) = stack.pop() {
        visited += 1;
        if visited > max_boxes {
            break;
        }
        let meets: Vec<usize> = parent
            .into_iter()
            .filter(|&i| (0..p).all(|j| boxes[i].0[j] <= hi[j] && boxes[i].1[j] >= lo[j]))
            .collect();
        if meets.is_empty() {
            empty += 1;
            continue;
        }
        let centre: Vec<f64> = lo.iter().zip(&hi).map(|(l, h)| 0.5 * (l + h)).collect();
        let half: Vec<f64> = lo.iter().zip(&hi).map(|(l, h)| 0.5 * (h - l)).collect();
        if meets.iter().any(|&i| sets[i].holds_on(&centre, &half)) {
            feasible += 1;
            continue;
        }
        if depth >= max_depth {
            at_limit += 1;
            continue;
        }
        let axis = (0..p)
            .max_by(|&a, &b| ((hi[a] - lo[a]) / width[a]).total_cmp(&((hi[b] - lo[b]) / width[b])))
            .unwrap_or(0);
        let (mut left_hi, mut right_lo) = (hi.clone(), lo.clone());
        left_hi[axis] = centre[axis];
        right_lo[axis] = centre[axis];
        stack.push((right_lo, hi, depth + 1, meets.clone()));
        stack.push((lo, left_hi, depth + 1, meets));
    }
    println!(
        "bisection of the feasible set's bounding box to depth {max_depth} ({} boxes visited{}): \
         {feasible} with a law feasible on the whole box, {empty} outside every region's \
         bounding box, {at_limit} at the depth limit without one",
        visited.min(max_boxes),
        if visited > max_boxes {
            ", budget spent"
        } else {
            ""
        }
    );
}
