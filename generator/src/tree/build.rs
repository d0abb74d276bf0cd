//! Building the search tree (Tøndel, Johansen & Bemporad 2003, with the leaf-law criterion).
//!
//! 1. *Dictionary.* Every region row and the 2·nθ domain-box rows, unit-normalised in θ units,
//!    de-duplicated: a row and its negation are one hyperplane (the region refers to it with a
//!    side). All geometry below runs in the scaled box θ̃ ∈ [−1, 1]ⁿ (θ = centre + half·θ̃), where
//!    each hyperplane is re-normalised, so tolerances are relative to the domain.
//! 2. *Partition.* Breadth-first from the root cell (the box). A node holds the regions that meet
//!    its cell with positive extent. For every dictionary hyperplane that cuts the cell, each
//!    region is classified by LP (max and min of h·θ̃ over region ∩ cell; a side counts when the
//!    region reaches more than [`EXTENT_TOLERANCE`] into it; cheap bounding-box and own-facet
//!    tests skip most LPs). The split minimises (distinct laws on the worse side, regions on the
//!    worse side, regions on both sides, hyperplane index). A node becomes a leaf when its
//!    regions share one law, or when no split lowers (laws, regions) of the worse side. Large
//!    nodes screen their candidate hyperplanes on a sample of their regions first
//!    ([`SCREEN_ABOVE`]).
//!
//!    Overlapping (PWA) artifacts get a *forest*: one tree per mode sequence, over that
//!    sequence's regions (which do not overlap each other), roots in sequence order. The
//!    evaluation descends every tree and keeps the matching candidate of lowest value. One
//!    tree over all sequences would have to separate up to 16 overlapping layers at a point
//!    (paper-literal M = 3) that no split can separate: it grew past 40 000 nodes in 7 minutes
//!    without reaching its leaves, while the forest needs a few hundred nodes per sequence.
//! 3. *Leaves.* One candidate per region meeting the cell, in region order (so a shared law
//!    merges into one `laws` entry but each region keeps its own checks: correct first). The
//!    checks are the region's rows minus those implied by the domain box, the path's
//!    half-spaces and the checks kept so far (sequential redundancy removal by LP). The box
//!    itself is checked before the descent, by 2·nθ comparisons without a multiplication
//!    (`SearchTree`, step 2), instead of a dot product per box facet at every leaf that
//!    touches it: together exactly the tests needed to say `outside` for a state outside the
//!    feasible set or the domain, and no more.

use std::collections::VecDeque;

use rayon::prelude::*;

use crate::artifact::{
    Artifact, BoxDomain, Hyperplane, Leaf, LeafCandidate, QuadraticValue, SearchTree, TreeNode,
};
use crate::evaluate::containment_tolerance;
use crate::lp::{self, LpStatus};

/// A region reaches into a side of a hyperplane when it extends beyond it by more than this (in
/// the scaled box, so relative to the domain half-width). Smaller is more conservative: a region
/// is then kept on both sides more often.
pub const EXTENT_TOLERANCE: f64 = 1e-10;
/// A check is dropped when the path and the other checks keep its row within this of its offset
/// (scaled box), well below the evaluator's containment tolerance.
pub const IMPLIED_TOLERANCE: f64 = 1e-11;
/// Two unit rows are one hyperplane when normals and offsets agree to this (θ units, offsets
/// relative to max(1, |offset|)).
pub const SAME_HYPERPLANE_TOLERANCE: f64 = 1e-10;
/// Two laws merge when their outputs differ by at most this · max(1, |offset|) anywhere in the
/// bounding box of the region that takes the other's law.
pub const LAW_MERGE_TOLERANCE: f64 = 1e-10;
/// A region row is a facet of the feasible set when no region reaches beyond it by more than
/// this (scaled box; below the evaluator's containment tolerance, so a state of K is never cut).
pub const OUTER_TOLERANCE: f64 = 1e-10;

/// Split candidates of a node that are classified exactly (by LP); the others are ranked out by
/// the cheap tests first (bounding boxes, own facets, region centres). Larger finds slightly
/// better splits at proportionally more LPs; the split chosen is always classified exactly.
pub const SPLIT_CANDIDATES_EXACT: usize = 8;
/// A node where (candidate hyperplanes × regions) exceeds this screens its candidates first:
/// each is estimated on [`SCREEN_SAMPLE`] regions (every k-th, deterministic), and only the
/// [`SCREEN_KEEP`] best are estimated on all regions. The shipped linear artifacts stay below it
/// (their trees are unchanged); the PWA artifacts with 10⁴ regions and 10⁵ hyperplanes would
/// otherwise spend hours in the estimate alone.
pub const SCREEN_ABOVE: usize = 4_000_000;
/// Regions in the screening sample.
pub const SCREEN_SAMPLE: usize = 256;
/// Candidates that survive the screening.
pub const SCREEN_KEEP: usize = 256;

/// Budget of one build.
#[derive(Clone, Debug)]
pub struct TreeOptions {
    /// Stop with [`TreeError::Budget`] when the tree needs more nodes than this.
    pub max_nodes: usize,
    /// Stop with [`TreeError::Budget`] when the f64 tables need more bytes than this.
    pub max_bytes: usize,
    /// Show a spinner with the node count on stderr when the build takes longer than a second.
    pub progress: bool,
    /// Forests (overlapping artifacts): a node with at most this many regions becomes a leaf
    /// even if their laws differ. Every candidate of a forest leaf carries its own region's
    /// checks and value anyway, so this only trades a few checks at the leaf for far fewer
    /// splits: 6-D regions of one sequence fragment into ≈ 6.5 leaves each when split down to
    /// one law. 1 splits down to one law, as for non-overlapping artifacts.
    pub forest_leaf_regions: usize,
}

/// Default of [`TreeOptions::forest_leaf_regions`].
pub const DEFAULT_FOREST_LEAF_REGIONS: usize = 4;

impl Default for TreeOptions {
    fn default() -> Self {
        Self {
            max_nodes: 1 << 20,
            max_bytes: 64 << 20,
            progress: false,
            forest_leaf_regions: DEFAULT_FOREST_LEAF_REGIONS,
        }
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TreeError {
    #[error("search tree exceeds its budget: {} > `{option}` = {limit}; raise `{option}` in the tree options (`tessera::tree::TreeOptions`, passed to synthesis as `SynthOptions::tree`; `max_bytes` is `tessera synth --tree-max-bytes N` on the command line) or shrink the problem (shorter horizon, smaller domain, fewer constraints)", budget_need(option, *needed))]
    Budget {
        option: &'static str,
        limit: usize,
        needed: usize,
    },
    #[error("artifact cannot be turned into a search tree: {0}")]
    Invalid(String),
}

/// What a budget error needed, in words.
fn budget_need(option: &str, needed: usize) -> String {
    match option {
        "max_nodes" => format!("the tree needs at least {needed} nodes"),
        "max_bytes" => format!("its tables need {needed} bytes in f64"),
        _ => format!("it needs {needed}"),
    }
}

/// A dictionary hyperplane in θ units and in the scaled box.
struct Hp {
    normal: Vec<f64>,
    offset: f64,
    /// Unit normal and offset in the scaled box.
    sn: Vec<f64>,
    so: f64,
}

/// A half-space `±h`: `(index, reversed)`; reversed means `−n·θ ≤ −o`.
type Side = (u32, bool);

struct Builder<'a> {
    p: usize,
    hps: Vec<Hp>,
    /// Each region's rows as dictionary half-spaces (rows that vanish in the box are dropped).
    region_rows: Vec<Vec<Side>>,
    /// Bounding box of each region in the scaled box.
    region_box: Vec<(Vec<f64>, Vec<f64>)>,
    region_law: Vec<u32>,
    /// Chebyshev centre of each region in the scaled box, and a radius of a ball about it that
    /// lies in the region (the radius over the largest half-width of the box).
    region_centre: Vec<Vec<f64>>,
    region_radius: Vec<f64>,
    /// Memo of [`Builder::global_sides`].
    global_cache: std::sync::Mutex<std::collections::HashMap<(u32, u32), (bool, bool)>>,
    box_rows: Vec<Side>,
    /// Per region, the box rows that its own rows do not imply (within [`IMPLIED_TOLERANCE`]):
    /// the only ones its LPs and its leaf checks need. Regions of an mpQP over the box usually
    /// carry the box facets they touch, so this is mostly empty.
    region_box_rows: Vec<Vec<Side>>,
    artifact: &'a Artifact,
}

impl Builder<'_> {
    fn row(&self, (h, rev): Side) -> (impl Iterator<Item = f64> + '_, f64) {
        let hp = &self.hps[h as usize];
        let s = if rev { -1.0 } else { 1.0 };
        (hp.sn.iter().map(move |v| s * v), s * hp.so)
    }

    /// max c·θ̃ over the half-spaces (plus the unit box if `boxed`): `Some(value)`, `+∞` when
    /// unbounded, `None` when empty or the LP failed.
    fn lp_max(&self, c: &[f64], rows: &[Side], boxed: bool) -> Option<f64> {
        let p = self.p;
        let mut a = Vec::with_capacity((rows.len() + 2 * p) * p);
        let mut b = Vec::with_capacity(rows.len() + 2 * p);
        for &r in rows {
            let (n, o) = self.row(r);
            a.extend(n);
            b.push(o);
        }
        if boxed {
            for i in 0..p {
                for s in [1.0, -1.0] {
                    a.extend((0..p).map(|j| if i == j { s } else { 0.0 }));
                    b.push(1.0);
                }
            }
        }
        if b.is_empty() {
            return Some(if c.iter().all(|v| *v == 0.0) {
                0.0
            } else {
                f64::INFINITY
            });
        }
        let sol = lp::maximize(c, &a, &b, 0);
        match sol.status {
            LpStatus::Optimal => Some(sol.objective),
            LpStatus::Unbounded => Some(f64::INFINITY),
            _ => None,
        }
    }

    fn count_laws(&self, regions: &[u32]) -> usize {
        let mut laws: Vec<u32> = regions
            .iter()
            .map(|&r| self.region_law[r as usize])
            .collect();
        laws.sort_unstable();
        laws.dedup();
        laws.len()
    }

    /// Which sides of hyperplane `h` region `r` reaches into within the cell: (left, right).
    /// `None` when the LP failed (the caller then keeps the region on both sides).
    fn classify(
        &self,
        r: u32,
        h: u32,
        cell: &[Side],
        cell_box: &(Vec<f64>, Vec<f64>),
    ) -> (bool, bool) {
        let hp = &self.hps[h as usize];
        let rows = &self.region_rows[r as usize];
        let (mut left, mut right) = self.classify_cheap(r, h, cell_box);
        if left && right && self.ball_straddles(r, hp, cell) {
            return (true, true);
        }
        if left && right && !cell.is_empty() {
            // The region as a whole on one side is that side within any cell too; cached, as
            // the same pairs come back in every node below.
            match self.global_sides(r, h) {
                (true, false) => return (true, false),
                (false, true) => return (false, true),
                _ => {}
            }
        }
        if left && right {
            let mut all: Vec<Side> = rows.clone();
            all.extend_from_slice(cell);
            all.extend_from_slice(&self.region_box_rows[r as usize]);
            // A centre inside the cell decides its own side without an LP.
            let c = &self.region_centre[r as usize];
            let d: f64 = hp.sn.iter().zip(c).map(|(a, x)| a * x).sum::<f64>() - hp.so;
            let centre_in_cell = cell.iter().all(|&side| {
                let (n, o) = self.row(side);
                n.zip(c).map(|(a, x)| a * x).sum::<f64>() <= o
            });
            let known_right = centre_in_cell && d > EXTENT_TOLERANCE;
            let known_left = centre_in_cell && d < -EXTENT_TOLERANCE;
            let max = if known_right {
                Some(f64::INFINITY)
            } else {
                self.lp_max(&hp.sn, &all, false)
            };
            let min = if known_left {
                Some(f64::NEG_INFINITY)
            } else {
                let neg: Vec<f64> = hp.sn.iter().map(|v| -v).collect();
                self.lp_max(&neg, &all, false).map(|v| -v)
            };
            match (max, min) {
                (Some(max), Some(min)) => {
                    right = max - hp.so > EXTENT_TOLERANCE;
                    left = hp.so - min > EXTENT_TOLERANCE;
                }
                // Empty or failed: keep the region on both sides (safe).
                _ => return (true, true),
            }
        }
        (left || !right, right)
    }

    /// [`Self::classify`] of region `r` against hyperplane `h` without a cell (the root's answer),
    /// memoised.
    fn global_sides(&self, r: u32, h: u32) -> (bool, bool) {
        if let Some(v) = self
            .global_cache
            .lock()
            .ok()
            .and_then(|c| c.get(&(r, h)).copied())
        {
            return v;
        }
        let v = self.classify(r, h, &[], &(vec![-1.0; self.p], vec![1.0; self.p]));
        if let Ok(mut c) = self.global_cache.lock() {
            c.insert((r, h), v);
        }
        v
    }

    /// Exact "both sides" without an LP: the region's inscribed ball lies in the cell and the
    /// hyperplane passes through it with more than [`EXTENT_TOLERANCE`] to spare on each side.
    fn ball_straddles(&self, r: u32, hp: &Hp, cell: &[Side]) -> bool {
        let c = &self.region_centre[r as usize];
        let rho = self.region_radius[r as usize];
        let d: f64 = hp.sn.iter().zip(c).map(|(a, x)| a * x).sum::<f64>() - hp.so;
        d.abs() + EXTENT_TOLERANCE < rho
            && cell.iter().all(|&side| {
                let (n, o) = self.row(side);
                n.zip(c).map(|(a, x)| a * x).sum::<f64>() - o <= -rho
            })
    }

    /// Whether the scaled point lies in some region (every row satisfied, no tolerance).
    fn inside_some_region(&self, x: &[f64]) -> bool {
        self.region_rows.iter().enumerate().any(|(r, rows)| {
            let (lo, hi) = &self.region_box[r];
            x.iter()
                .zip(lo.iter().zip(hi))
                .all(|(v, (l, h))| *v >= *l && *v <= *h)
                && rows.iter().all(|&side| {
                    let (n, o) = self.row(side);
                    n.zip(x).map(|(a, b)| a * b).sum::<f64>() <= o
                })
        })
    }

    /// The sides of `h` that region `r` reaches into by the cheap tests only (own facet, bounding
    /// box within the cell): `(left, right)`, both `true` when undecided.
    fn classify_cheap(&self, r: u32, h: u32, cell_box: &(Vec<f64>, Vec<f64>)) -> (bool, bool) {
        let hp = &self.hps[h as usize];
        let rows = &self.region_rows[r as usize];
        if rows.contains(&(h, false)) {
            return (true, false);
        }
        if rows.contains(&(h, true)) {
            return (false, true);
        }
        let (rlo, rhi) = &self.region_box[r as usize];
        let (clo, chi) = cell_box;
        let (mut lo, mut hi) = (0.0, 0.0);
        for i in 0..self.p {
            let l = rlo[i].max(clo[i]);
            let u = rhi[i].min(chi[i]);
            let (a, b) = (hp.sn[i] * l, hp.sn[i] * u);
            lo += a.min(b);
            hi += a.max(b);
        }
        let right = hi - hp.so > EXTENT_TOLERANCE;
        let left = hp.so - lo > EXTENT_TOLERANCE;
        (left || !right, right)
    }

    /// The bounding box of the half-spaces, within the unit box if `boxed` (entries ±∞ where
    /// an unboxed set is unbounded); `None` when empty or an LP failed.
    fn bounding_box_of(&self, rows: &[Side], boxed: bool) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.p;
        let cap = if boxed { 1.0 } else { f64::INFINITY };
        let mut lo = vec![-cap; p];
        let mut hi = vec![cap; p];
        let mut e = vec![0.0; p];
        for i in 0..p {
            e[i] = 1.0;
            hi[i] = self.lp_max(&e, rows, boxed)?.min(cap);
            e[i] = -1.0;
            lo[i] = (-self.lp_max(&e, rows, boxed)?).max(-cap);
            e[i] = 0.0;
        }
        Some((lo, hi))
    }

    fn bounding_box(&self, rows: &[Side]) -> Option<(Vec<f64>, Vec<f64>)> {
        self.bounding_box_of(rows, true)
    }

    /// Checks for a leaf with path half-spaces `path`: `rows` minus those that the domain box
    /// (checked before the descent), the path and the checks kept so far imply. Rows implied by
    /// the bounding box of the path within the box are dropped first without an LP, the rest
    /// by sequential redundancy removal (an LP each).
    fn checks(&self, rows: &[Side], path: &[Side]) -> (Vec<u32>, Vec<u32>) {
        let cell_box = self.bounding_box(path);
        let mut kept: Vec<Side> = Vec::new();
        for &s in rows {
            if kept.contains(&s) {
                continue;
            }
            if let Some((lo, hi)) = &cell_box {
                let (n, o) = self.row(s);
                let top: f64 = n
                    .zip(lo.iter().zip(hi))
                    .map(|(a, (l, h))| (a * l).max(a * h))
                    .sum();
                if top <= o + IMPLIED_TOLERANCE {
                    continue;
                }
            }
            kept.push(s);
        }
        let mut i = 0;
        while i < kept.len() {
            let target = kept[i];
            let mut others: Vec<Side> = path.to_vec();
            others.extend(
                kept.iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, s)| *s),
            );
            let (c, o) = self.row(target);
            let c: Vec<f64> = c.collect();
            match self.lp_max(&c, &others, true) {
                Some(v) if v <= o + IMPLIED_TOLERANCE => {
                    kept.remove(i);
                }
                _ => i += 1,
            }
        }
        kept.sort_unstable();
        let checks = kept.iter().filter(|s| !s.1).map(|s| s.0).collect();
        let reversed = kept.iter().filter(|s| s.1).map(|s| s.0).collect();
        (checks, reversed)
    }

    /// The region rows that hold on every region (within [`OUTER_TOLERANCE`]): the facets of
    /// the feasible set K, which is convex for an mpQP, so that K = box ∩ these half-spaces.
    fn outer_sides(&self, centres: &[Vec<f64>]) -> Vec<Side> {
        let mut sides: Vec<Side> = self.region_rows.iter().flatten().copied().collect();
        sides.sort_unstable();
        sides.dedup();
        let valid: Vec<bool> = sides
            .par_iter()
            .map(|&s| {
                let (n, o) = self.row(s);
                let n: Vec<f64> = n.collect();
                let over = |x: &[f64]| n.iter().zip(x).map(|(a, b)| a * b).sum::<f64>() - o;
                if centres.iter().any(|c| over(c) > OUTER_TOLERANCE) {
                    return false;
                }
                // Exact rejection without LPs: a point a little beyond the hyperplane (the
                // projections of the region centres that have this side as a row) that lies in
                // some region shows that K reaches beyond it.
                let beyond = 10.0 * OUTER_TOLERANCE;
                for (r, rows) in self.region_rows.iter().enumerate() {
                    if !rows.contains(&s) {
                        continue;
                    }
                    let c = &centres[r];
                    let d = over(c);
                    let x: Vec<f64> = c
                        .iter()
                        .zip(&n)
                        .map(|(ci, ni)| ci - (d - beyond) * ni)
                        .collect();
                    if self.inside_some_region(&x) {
                        return false;
                    }
                }
                self.region_rows.iter().enumerate().all(|(r, rows)| {
                    if rows.contains(&s) {
                        return true;
                    }
                    let (lo, hi) = &self.region_box[r];
                    let top: f64 = n
                        .iter()
                        .zip(lo.iter().zip(hi))
                        .map(|(a, (l, h))| (a * l).max(a * h))
                        .sum();
                    if top <= o + OUTER_TOLERANCE {
                        return true;
                    }
                    matches!(self.lp_max(&n, rows, true), Some(v) if v <= o + OUTER_TOLERANCE)
                })
            })
            .collect();
        sides
            .into_iter()
            .zip(valid)
            .filter_map(|(s, v)| v.then_some(s))
            .collect()
    }
}

/// One tree of a forest (or the only tree), numbered locally: root 0, nodes in breadth-first
/// order, leaves in the order they were closed.
struct GrownTree {
    nodes: Vec<TreeNode>,
    leaves: Vec<(Vec<Side>, Vec<u32>)>,
}

/// Grows one tree over `regions` breadth-first; `report(nodes, pending, leaves)` is called
/// before each node for the progress display.
fn grow_tree(
    b: &Builder,
    artifact: &Artifact,
    options: &TreeOptions,
    regions: Vec<u32>,
    report: &(dyn Fn(usize, usize, usize) + Sync),
) -> Result<GrownTree, TreeError> {
    struct Pending {
        id: usize,
        path: Vec<Side>,
        regions: Vec<u32>,
    }
    let mut nodes: Vec<Option<TreeNode>> = vec![None];
    let mut leaves: Vec<(Vec<Side>, Vec<u32>)> = Vec::new();
    let mut queue = VecDeque::from([Pending {
        id: 0,
        path: Vec::new(),
        regions,
    }]);
    while let Some(node) = queue.pop_front() {
        report(nodes.len(), queue.len() + 1, leaves.len());
        let nlaws = b.count_laws(&node.regions);
        let small_forest_leaf =
            artifact.overlapping && node.regions.len() <= options.forest_leaf_regions;
        let split = if nlaws <= 1 || small_forest_leaf {
            None
        } else {
            choose_split(b, &node.path, &node.regions, nlaws)
        };
        match split {
            Some((h, left, right)) => {
                let l = nodes.len();
                if l + 2 > options.max_nodes {
                    return Err(TreeError::Budget {
                        option: "max_nodes",
                        limit: options.max_nodes,
                        needed: l + 2,
                    });
                }
                nodes[node.id] = Some(TreeNode::Split {
                    hyperplane: h,
                    left: l as u32,
                    right: l as u32 + 1,
                });
                nodes.push(None);
                nodes.push(None);
                let mut lp = node.path.clone();
                lp.push((h, false));
                let mut rp = node.path;
                rp.push((h, true));
                queue.push_back(Pending {
                    id: l,
                    path: lp,
                    regions: left,
                });
                queue.push_back(Pending {
                    id: l + 1,
                    path: rp,
                    regions: right,
                });
            }
            None => {
                nodes[node.id] = Some(TreeNode::Leaf {
                    leaf: leaves.len() as u32,
                });
                leaves.push((node.path, node.regions));
            }
        }
    }
    Ok(GrownTree {
        // Every id was filled: a node is pushed only together with its queue entry.
        nodes: nodes
            .into_iter()
            .map(|n| n.unwrap_or(TreeNode::Leaf { leaf: 0 }))
            .collect(),
        leaves,
    })
}

/// Builds the search tree of an artifact (which must pass [`Artifact::check`]).
pub fn build_tree(artifact: &Artifact, options: &TreeOptions) -> Result<SearchTree, TreeError> {
    artifact
        .check()
        .map_err(|e| TreeError::Invalid(e.to_string()))?;
    let p = artifact.dimensions.ntheta;
    let nout = artifact.dimensions.nout;
    if p == 0 {
        return Err(TreeError::Invalid("the parameter θ has no entries".into()));
    }
    let lo = &artifact.domain.min;
    let hi = &artifact.domain.max;
    let centre: Vec<f64> = lo.iter().zip(hi).map(|(l, h)| 0.5 * (l + h)).collect();
    let half: Vec<f64> = lo
        .iter()
        .zip(hi)
        .map(|(l, h)| {
            let w = 0.5 * (h - l);
            if w > 0.0 {
                w
            } else {
                1.0
            }
        })
        .collect();

    // Hyperplane dictionary.
    let mut hps: Vec<Hp> = Vec::new();
    // Sorted by the first normal entry for a windowed duplicate search.
    let mut lookup: Vec<(f64, u32)> = Vec::new();
    let mut add = |normal: &[f64], offset: f64| -> Option<Side> {
        let norm = normal.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm > 1e-12) || !norm.is_finite() {
            return None;
        }
        let mut n: Vec<f64> = normal.iter().map(|v| v / norm).collect();
        let mut o = offset / norm;
        // Canonical sign: the largest-magnitude entry positive (first one on ties).
        let k = (0..p).fold(0, |k, i| if n[i].abs() > n[k].abs() { i } else { k });
        let rev = n[k] < 0.0;
        if rev {
            n.iter_mut().for_each(|v| *v = -*v);
            o = -o;
        }
        let start = lookup.partition_point(|(f, _)| *f < n[0] - SAME_HYPERPLANE_TOLERANCE);
        for &(f, idx) in &lookup[start..] {
            if f > n[0] + SAME_HYPERPLANE_TOLERANCE {
                break;
            }
            let hp = &hps[idx as usize];
            if (hp.offset - o).abs() <= SAME_HYPERPLANE_TOLERANCE * o.abs().max(1.0)
                && hp
                    .normal
                    .iter()
                    .zip(&n)
                    .all(|(a, b)| (a - b).abs() <= SAME_HYPERPLANE_TOLERANCE)
            {
                return Some((idx, rev));
            }
        }
        // Scaled: (n∘half)·θ̃ ≤ o − n·centre.
        let sn: Vec<f64> = n.iter().zip(&half).map(|(a, s)| a * s).collect();
        let snorm = sn.iter().map(|v| v * v).sum::<f64>().sqrt();
        let so = o - n.iter().zip(&centre).map(|(a, c)| a * c).sum::<f64>();
        let (sn, so) = if snorm > 0.0 {
            (sn.iter().map(|v| v / snorm).collect(), so / snorm)
        } else {
            (sn, so)
        };
        let idx = hps.len() as u32;
        let pos = lookup.partition_point(|(f, _)| *f < n[0]);
        lookup.insert(pos, (n[0], idx));
        hps.push(Hp {
            normal: n,
            offset: o,
            sn,
            so,
        });
        Some((idx, rev))
    };
    let mut box_rows = Vec::with_capacity(2 * p);
    for i in 0..p {
        let mut e = vec![0.0; p];
        e[i] = 1.0;
        box_rows.extend(add(&e, hi[i]));
        e[i] = -1.0;
        box_rows.extend(add(&e, -lo[i]));
    }
    let region_rows: Vec<Vec<Side>> = artifact
        .regions
        .iter()
        .map(|r| {
            let mut rows: Vec<Side> = Vec::new();
            for (a, b) in r.a.iter().zip(&r.b) {
                if let Some(s) = add(a, *b) {
                    if !rows.contains(&s) {
                        rows.push(s);
                    }
                }
            }
            rows
        })
        .collect();

    // Equal value functions share one table entry: the first region's. Looked up by the bit
    // patterns (−0 as +0), which for finite entries is exactly `==`; a scan was quadratic in
    // the regions (4e9 comparisons for the M = 5's 91 k).
    let mut values: Vec<QuadraticValue> = Vec::new();
    let mut value_index: std::collections::HashMap<Vec<u64>, u32> = Default::default();
    let region_value: Vec<Option<u32>> = artifact
        .regions
        .iter()
        .map(|r| {
            artifact.overlapping.then(|| {
                let v = &r.value;
                let key: Vec<u64> = v
                    .quadratic
                    .iter()
                    .flatten()
                    .chain(&v.linear)
                    .chain(std::iter::once(&v.constant))
                    .map(|x| (x + 0.0).to_bits())
                    .collect();
                *value_index.entry(key).or_insert_with(|| {
                    values.push(v.clone());
                    (values.len() - 1) as u32
                })
            })
        })
        .collect();

    let centres: Vec<Vec<f64>> = artifact
        .regions
        .iter()
        .map(|r| {
            r.center
                .iter()
                .zip(centre.iter().zip(&half))
                .map(|(x, (c, h))| (x - c) / h)
                .collect()
        })
        .collect();
    let mut builder = Builder {
        p,
        hps,
        region_rows,
        region_box: Vec::new(),
        region_law: Vec::new(),
        region_centre: centres,
        global_cache: Default::default(),
        region_radius: artifact
            .regions
            .iter()
            .map(|r| r.radius / half.iter().copied().fold(0.0, f64::max))
            .collect(),
        box_rows,
        region_box_rows: Vec::new(),
        artifact,
    };
    builder.region_box_rows = (0..artifact.regions.len())
        .into_par_iter()
        .map(|r| {
            let rows = &builder.region_rows[r];
            builder
                .box_rows
                .iter()
                .filter(|&&side| {
                    let (c, o) = builder.row(side);
                    let c: Vec<f64> = c.collect();
                    !matches!(builder.lp_max(&c, rows, false), Some(v) if v <= o + IMPLIED_TOLERANCE)
                })
                .copied()
                .collect()
        })
        .collect();
    let boxes: Vec<Option<(Vec<f64>, Vec<f64>)>> = (0..artifact.regions.len())
        .into_par_iter()
        .map(|r| builder.bounding_box(&builder.region_rows[r]))
        .collect();
    // Regions that are empty in the box (or whose LP failed) keep the whole box: safe.
    let root: Vec<u32> = (0..artifact.regions.len() as u32).collect();
    builder.region_box = boxes
        .into_iter()
        .map(|b| b.unwrap_or_else(|| (vec![-1.0; p], vec![1.0; p])))
        .collect();
    // Laws: a region takes an earlier law when the two differ by at most LAW_MERGE_TOLERANCE
    // anywhere in the region's bounding box (laws computed from different active sets that are
    // the same law up to rounding merge; the error this admits stays far below the differential
    // tests' 1e-9).
    // Indexed by offsets alone (θ* = 0 lies in every region's bounding box): same result as
    // scanning the earlier laws (crate::law_index).
    let mut laws = crate::law_index::LawIndex::new(&vec![0.0; p]);
    let region_law: Vec<u32> = artifact
        .regions
        .iter()
        .enumerate()
        .map(|(r, region)| {
            let (blo, bhi) = &builder.region_box[r];
            let bound: Vec<f64> = (0..p)
                .map(|i| {
                    let a = centre[i] + half[i] * blo[i];
                    let z = centre[i] + half[i] * bhi[i];
                    a.abs().max(z.abs())
                })
                .collect();
            match laws.position_within(&region.law, &bound, LAW_MERGE_TOLERANCE) {
                Some(i) => i as u32,
                None => laws.push(region.law.clone()) as u32,
            }
        })
        .collect();
    let laws = laws.into_laws();
    builder.region_law = region_law;
    let b = &builder;

    // Trees: one per mode sequence for overlapping artifacts (regions of a sequence are
    // contiguous in canonical order), else one over all regions.
    let groups: Vec<Vec<u32>> = if artifact.overlapping {
        let mut groups: Vec<Vec<u32>> = Vec::new();
        for (i, r) in artifact.regions.iter().enumerate() {
            match groups.last_mut() {
                Some(g) if artifact.regions[g[0] as usize].mode_sequence == r.mode_sequence => {
                    g.push(i as u32)
                }
                _ => groups.push(vec![i as u32]),
            }
        }
        groups
    } else {
        vec![root]
    };
    // A forest's trees carry the bounding box of their regions (in θ, from the regions' LP
    // boxes in the scaled box), so that the evaluation skips a tree whose box misses θ: at a
    // state, most mode sequences are infeasible (for one, the first mode's guard holds θ's own
    // rates).
    let root_boxes: Vec<BoxDomain> = if groups.len() > 1 {
        groups
            .iter()
            .map(|group| {
                let mut min = vec![f64::INFINITY; p];
                let mut max = vec![f64::NEG_INFINITY; p];
                for &r in group {
                    let (l, h) = &b.region_box[r as usize];
                    for i in 0..p {
                        min[i] = min[i].min(l[i]);
                        max[i] = max[i].max(h[i]);
                    }
                }
                let to_theta = |i: usize, v: f64| (centre[i] + half[i] * v).clamp(lo[i], hi[i]);
                BoxDomain {
                    min: (0..p).map(|i| to_theta(i, min[i])).collect(),
                    max: (0..p).map(|i| to_theta(i, max[i])).collect(),
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let progress = crate::solver::Progress::new(options.progress);
    let ntrees = groups.len();
    let done = std::sync::atomic::AtomicUsize::new(0);
    // The trees of a forest are independent: grown in parallel (each with local node and leaf
    // numbers), then laid out one after the other in sequence order, exactly as growing them
    // one by one would.
    let grow = |group: Vec<u32>| {
        let tree = grow_tree(b, artifact, options, group, &|nodes, pending, leaves| {
            progress.message(|| {
                format!(
                    "search tree {}/{ntrees} done; this one: {nodes} nodes, {pending} pending, {leaves} leaves",
                    done.load(std::sync::atomic::Ordering::Relaxed)
                )
            })
        });
        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        tree
    };
    let trees: Vec<GrownTree> = if ntrees > 1 {
        groups.into_par_iter().map(grow).collect::<Result<_, _>>()?
    } else {
        groups.into_iter().map(grow).collect::<Result<_, _>>()?
    };
    let mut nodes: Vec<TreeNode> = Vec::new();
    // (path, regions) of every leaf, in leaf order.
    let mut leaf_specs: Vec<(Vec<Side>, Vec<u32>)> = Vec::new();
    let mut roots: Vec<u32> = Vec::with_capacity(ntrees);
    for tree in trees {
        let (node_base, leaf_base) = (nodes.len() as u32, leaf_specs.len() as u32);
        if nodes.len() + tree.nodes.len() > options.max_nodes {
            return Err(TreeError::Budget {
                option: "max_nodes",
                limit: options.max_nodes,
                needed: nodes.len() + tree.nodes.len(),
            });
        }
        roots.push(node_base);
        nodes.extend(tree.nodes.into_iter().map(|n| match n {
            TreeNode::Split {
                hyperplane,
                left,
                right,
            } => TreeNode::Split {
                hyperplane,
                left: left + node_base,
                right: right + node_base,
            },
            TreeNode::Leaf { leaf } => TreeNode::Leaf {
                leaf: leaf + leaf_base,
            },
        }));
        leaf_specs.extend(tree.leaves);
    }
    if roots.len() == 1 {
        roots.clear(); // one tree: the implicit root 0
    }
    // Non-overlapping: K is convex (the feasible set of a convex mpQP), so a leaf whose regions
    // share one law needs one candidate that checks K's facets and the box.
    let outer = if artifact.overlapping {
        Vec::new()
    } else {
        b.outer_sides(&b.region_centre)
    };
    progress.message(|| format!("search tree: checks of {} leaves", leaf_specs.len()));
    let leaves: Vec<Leaf> = leaf_specs
        .par_iter()
        .map(|(path, regions)| {
            if !artifact.overlapping && !regions.is_empty() && b.count_laws(regions) == 1 {
                let (checks, checks_reversed) = b.checks(&outer, path);
                return Leaf {
                    candidates: vec![LeafCandidate {
                        law: b.region_law[regions[0] as usize],
                        checks,
                        checks_reversed,
                        value: None,
                    }],
                };
            }
            Leaf {
                candidates: regions
                    .iter()
                    .map(|&r| {
                        let (checks, checks_reversed) = b.checks(&b.region_rows[r as usize], path);
                        LeafCandidate {
                            law: b.region_law[r as usize],
                            checks,
                            checks_reversed,
                            value: region_value[r as usize],
                        }
                    })
                    .collect(),
            }
        })
        .collect();
    progress.finish();
    let hyperplanes = b
        .hps
        .iter()
        .map(|h| Hyperplane {
            normal: h.normal.clone(),
            offset: h.offset,
        })
        .collect();
    let _ = b.artifact;
    let mut tree = SearchTree {
        hyperplanes,
        nodes,
        roots,
        root_boxes,
        leaves,
        laws,
        values,
        tolerance: containment_tolerance(artifact),
        stats: Default::default(),
    };
    compact_hyperplanes(&mut tree);
    tree.stats = super::compute_stats(&tree, p, nout);
    if tree.stats.bytes_f64 > options.max_bytes {
        return Err(TreeError::Budget {
            option: "max_bytes",
            limit: options.max_bytes,
            needed: tree.stats.bytes_f64,
        });
    }
    Ok(tree)
}

/// Drops dictionary hyperplanes that no split and no check uses, renumbering in first-use order
/// (splits breadth-first, then checks leaf by leaf), which keeps the numbering deterministic.
fn compact_hyperplanes(tree: &mut SearchTree) {
    let mut map: Vec<Option<u32>> = vec![None; tree.hyperplanes.len()];
    let mut order: Vec<usize> = Vec::new();
    let mut touch = |h: &mut u32| {
        let i = *h as usize;
        let new = *map[i].get_or_insert_with(|| {
            order.push(i);
            (order.len() - 1) as u32
        });
        *h = new;
    };
    for node in &mut tree.nodes {
        if let TreeNode::Split { hyperplane, .. } = node {
            touch(hyperplane);
        }
    }
    for leaf in &mut tree.leaves {
        for c in &mut leaf.candidates {
            c.checks.iter_mut().for_each(&mut touch);
            c.checks_reversed.iter_mut().for_each(&mut touch);
        }
    }
    let old = std::mem::take(&mut tree.hyperplanes);
    tree.hyperplanes = order.into_iter().map(|i| old[i].clone()).collect();
}

/// The cheap estimate of splitting `regions` by `h`: (laws on the worse side, regions on the
/// worse side, h), regions the cheap tests leave undecided placed by their centre.
fn estimate_split(
    b: &Builder<'_>,
    h: u32,
    regions: &[u32],
    cell_box: &(Vec<f64>, Vec<f64>),
) -> (usize, usize, u32) {
    let hp = &b.hps[h as usize];
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for &r in regions {
        let (mut l, mut rt) = b.classify_cheap(r, h, cell_box);
        if l && rt {
            let c = &b.region_centre[r as usize];
            let over: f64 = hp.sn.iter().zip(c).map(|(a, x)| a * x).sum::<f64>() - hp.so;
            (l, rt) = (over <= 0.0, over > 0.0);
        }
        if l {
            left.push(r);
        }
        if rt {
            right.push(r);
        }
    }
    let laws = b.count_laws(&left).max(b.count_laws(&right));
    (laws, left.len().max(right.len()), h)
}

/// Best split of a node: (hyperplane, left regions, right regions), or `None` when no split
/// lowers (laws, regions) on the worse side.
fn choose_split(
    b: &Builder<'_>,
    path: &[Side],
    regions: &[u32],
    nlaws: usize,
) -> Option<(u32, Vec<u32>, Vec<u32>)> {
    let cell_box = b.bounding_box(path)?;
    // Candidate hyperplanes: every row of the node's regions that cuts the cell's bounding box.
    let mut cands: Vec<u32> = regions
        .iter()
        .flat_map(|&r| b.region_rows[r as usize].iter().map(|s| s.0))
        .collect();
    cands.sort_unstable();
    cands.dedup();
    cands.retain(|&h| {
        if path.iter().any(|s| s.0 == h) {
            return false;
        }
        let hp = &b.hps[h as usize];
        let (mut lo, mut hi) = (0.0, 0.0);
        for i in 0..b.p {
            let (x, y) = (hp.sn[i] * cell_box.0[i], hp.sn[i] * cell_box.1[i]);
            lo += x.min(y);
            hi += x.max(y);
        }
        hi - hp.so > EXTENT_TOLERANCE && hp.so - lo > EXTENT_TOLERANCE
    });
    // Rank the candidates by the cheap tests (undecided regions placed by their centre: an
    // optimistic estimate), then classify them exactly by LP in that order, a batch of
    // SPLIT_CANDIDATES_EXACT at a time, until a batch holds a split that makes progress. On
    // large nodes the candidates are first screened on a sample of the regions (the cheap
    // estimate over all of them costs candidates × regions, quadratic in the region count).
    if cands.len() > SPLIT_CANDIDATES_EXACT {
        if cands.len() * regions.len() > SCREEN_ABOVE {
            let step = regions.len().div_ceil(SCREEN_SAMPLE);
            let sample: Vec<u32> = regions.iter().copied().step_by(step).collect();
            let mut screened: Vec<((usize, usize, u32), u32)> = cands
                .par_iter()
                .map(|&h| (estimate_split(b, h, &sample, &cell_box), h))
                .collect();
            screened.sort_unstable();
            cands = screened
                .into_iter()
                .take(SCREEN_KEEP)
                .map(|(_, h)| h)
                .collect();
        }
        let mut estimated: Vec<((usize, usize, u32), u32)> = cands
            .par_iter()
            .map(|&h| (estimate_split(b, h, regions, &cell_box), h))
            .collect();
        estimated.sort_unstable();
        cands = estimated.into_iter().map(|(_, h)| h).collect();
    }
    // (score, regions on the left, regions on the right) of a split candidate.
    type Scored = ((usize, usize, usize, u32), Vec<u32>, Vec<u32>);
    let progress = |s: &Scored| {
        let ((laws, worst, _, _), left, right) = s;
        (*laws, *worst) < (nlaws, regions.len()) && !left.is_empty() && !right.is_empty()
    };
    let mut best: Option<Scored> = None;
    for batch in cands.chunks(SPLIT_CANDIDATES_EXACT) {
        let scored: Vec<Scored> = batch
            .par_iter()
            .map(|&h| {
                let mut left = Vec::new();
                let mut right = Vec::new();
                for &r in regions {
                    let (l, rt) = b.classify(r, h, path, &cell_box);
                    if l {
                        left.push(r);
                    }
                    if rt {
                        right.push(r);
                    }
                }
                let laws = b.count_laws(&left).max(b.count_laws(&right));
                let worst = left.len().max(right.len());
                ((laws, worst, left.len() + right.len(), h), left, right)
            })
            .collect();
        let batch_best = scored.into_iter().filter(progress).min_by_key(|s| s.0);
        if batch_best.is_some() {
            best = batch_best;
            break;
        }
    }
    // Only splits that make progress are kept in `best`.
    best.map(|((_, _, _, h), left, right)| (h, left, right))
}
