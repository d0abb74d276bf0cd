//! Building the search tree (Tøndel, Johansen & Bemporad 2003, with the leaf-law criterion).
//!
//! 1. *Dictionary.* Every region row and the 2·nθ domain-box rows, unit-normalised in θ units,
//!    de-duplicated: a row and its negation are one hyperplane (the region refers to it with a
//!    side). All geometry below runs in the scaled box θ̃ ∈ [−1, 1]ⁿ (θ = centre + half·θ̃), where
//!    each hyperplane is re-normalised, so tolerances are relative to the domain.
//! 2. *Partition.* From the root cell (the box), the worst node first: the one with the most
//!    distinct laws, then the most regions ([`TreeOptions::nodes_per_region`] bounds the nodes;
//!    where it stops, the leaves hold several candidates). A node holds the regions that meet
//!    its cell with positive extent, each with a *witness*, a point of region ∩ cell (at the
//!    root its Chebyshev centre). For a candidate hyperplane each region is classified: which
//!    sides of it region ∩ cell reaches into by more than [`EXTENT_TOLERANCE`]. The cheap tests
//!    come first (own facet, bounding box within the cell's box, an inscribed ball cut by the
//!    hyperplane); then the witness settles its own side, a step from it straight across the
//!    hyperplane as far as the rows allow settles the other side when it ends beyond, and only
//!    what remains is an LP (max or min of h·θ̃ over region ∩ cell, started from the witness,
//!    stopped at the first point beyond the hyperplane when one is all the question needs).
//!    Up to [`VERTEX_MAX_DIM`] entries of θ all of that is replaced by the vertices of
//!    region ∩ cell ([`VertexSet`]): the classification reads the extreme values at the
//!    vertices (exact, no LP), the split cuts the vertex sets into the children's, and a leaf
//!    candidate's checks are the region rows that are facets of region ∩ cell, read from the
//!    vertices' tight rows; a region whose vertex set would grow too large keeps the LPs.
//!    The points found on each side are the children's witnesses. What a node learns about a
//!    region is handed down, since a child's cell lies in its parent's ([`Known`]): the
//!    hyperplanes an LP showed region ∩ cell stays on one side of (asked again in a child, no
//!    LP), and up to [`MAX_POINTS`] further points of region ∩ cell (the LP vertices and steps
//!    of the other candidates), each of which settles a side it lies beyond by more than
//!    [`CERTIFICATE_MARGIN`]. Candidates are the rows of
//!    the node's regions that cut the cell (of a sample of [`CANDIDATE_REGIONS`] regions on
//!    large nodes), ranked by the cheap tests with undecided regions placed by their centre
//!    (on a sample of [`ESTIMATE_SAMPLE`] regions, after a screening on [`SCREEN_SAMPLE`] when
//!    candidates × regions exceed [`SCREEN_ABOVE`]), then classified exactly in batches
//!    ([`SPLIT_CANDIDATES_EXACT`], [`EXACT_PAIRS_PER_BATCH`], [`SPLIT_BATCHES_EXACT`]). The
//!    split minimises (distinct laws on the worse side, regions on the worse side, regions on
//!    both sides, hyperplane index). A batch's candidates are classified one after the other,
//!    first without LPs, then the undecided regions by LP in chunks; every part of that score
//!    only grows as regions are added, so a candidate whose partial score already exceeds the
//!    batch's best is dropped unfinished (the split is the one full classification gives). A node becomes a leaf when its regions share one law, when
//!    no classified split lowers (laws, regions) of the worse side, or when the budget is spent.
//!    Whether and how a node splits depends only on its path and regions, so a tree within its
//!    budget is the same tree whatever the order of growth; nodes are numbered breadth-first.
//!
//!    Why a budget: a facet hyperplane of one region cuts many others, more so the higher the
//!    dimension (a random mpQP in θ ∈ R⁵ with 558 regions needed 288 539 nodes to separate
//!    every law). Splitting until one law per leaf grows faster than the region count; the
//!    budget keeps the tree linear in it, and worst-first growth spends it where the leaves are
//!    largest. The shipped controllers' trees need less than one node per region and are
//!    unaffected.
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
//!    half-spaces and the checks kept so far (sequential redundancy removal by LP; the rows the
//!    path alone implies are found first for all of a leaf's candidates at once, by LPs over
//!    the same rows each started from the last basis, and a step from the witness across a row
//!    that ends beyond it keeps the row without an LP). The box
//!    itself is checked before the descent, by 2·nθ comparisons without a multiplication
//!    (`SearchTree`, step 2), instead of a dot product per box facet at every leaf that
//!    touches it: together exactly the tests needed to say `outside` for a state outside the
//!    feasible set or the domain, and no more.

use std::collections::VecDeque;
use std::sync::Arc;

use rayon::prelude::*;

use crate::artifact::{
    Artifact, BoxDomain, Hyperplane, Leaf, LeafCandidate, QuadraticValue, SearchTree, TreeNode,
};
use crate::evaluate::containment_tolerance;
use crate::lp::{self, LpStatus};

use super::vertices::VertexSet;

/// Up to this many entries of θ, the builder keeps the vertices of every region ∩ cell
/// ([`VertexSet`]) and classifies, cuts and checks regions from them, without an LP. Vertex
/// counts grow quickly with the dimension, and above this enumerating them costs more than the
/// LPs they replace (docs/benchmarks.md). A region whose vertex set would
/// exceed [`super::vertices::MAX_VERTICES`] falls back to the LPs on its own.
pub const VERTEX_MAX_DIM: usize = 6;
/// The label of a split's row in a region's vertex set (the region's own rows are labelled by
/// their position among its rows).
const PATH_ROW: u32 = super::vertices::BOX_FACE - 1;

/// A region reaches into a side of a hyperplane when it extends beyond it by more than this (in
/// the scaled box, so relative to the domain half-width). Smaller is more conservative: a region
/// is then kept on both sides more often.
pub const EXTENT_TOLERANCE: f64 = 1e-10;
/// A check is dropped when the path and the other checks keep its row within this of its offset
/// (scaled box), well below the evaluator's containment tolerance.
pub const IMPLIED_TOLERANCE: f64 = 1e-11;
/// Two unit rows are one hyperplane when normals and offsets agree to this (θ units, offsets
/// relative to max(1, |offset|)). The reference evaluator leaves a region row that this merges
/// with a face of the domain box to the box test, as the tree does, so it is the evaluator's
/// [`crate::evaluate::BOX_FACE_TOLERANCE`].
pub const SAME_HYPERPLANE_TOLERANCE: f64 = crate::evaluate::BOX_FACE_TOLERANCE;
/// Two laws merge when their outputs differ by at most this · max(1, |offset|) anywhere in the
/// bounding box of the region that takes the other's law.
pub const LAW_MERGE_TOLERANCE: f64 = 1e-10;
/// A region row is a facet of the feasible set when no region reaches beyond it by more than
/// this (scaled box; below the evaluator's containment tolerance, so a state of K is never cut).
pub const OUTER_TOLERANCE: f64 = 1e-10;

/// A certificate without an LP (a point, a ray) decides only when it clears the tolerance of the
/// test by this much more, so that it answers as the LP it replaces would, LP tolerances
/// included (scaled box).
pub const CERTIFICATE_MARGIN: f64 = 1e-8;

/// Split candidates of a node that are classified exactly (by LP) at a time; the others are
/// ranked out by the cheap tests first (bounding boxes, own facets, region centres). Larger
/// finds slightly better splits at proportionally more LPs; the split chosen is always
/// classified exactly.
pub const SPLIT_CANDIDATES_EXACT: usize = 8;
/// A node with more regions than this / [`SPLIT_CANDIDATES_EXACT`] classifies fewer candidates
/// per batch (at least one), so that a batch costs about this many region classifications.
/// The nodes of the shipped controllers' trees stay below it (their trees are unchanged).
pub const EXACT_PAIRS_PER_BATCH: usize = 2048;
/// Batches of [`SPLIT_CANDIDATES_EXACT`] classified before a node gives up and becomes a leaf.
/// Where the best-ranked candidates make no progress the others seldom do, and trying every
/// candidate of a node whose regions no split separates cost thousands of LPs per region.
pub const SPLIT_BATCHES_EXACT: usize = 4;
/// Nodes with more regions take their split candidates from the rows of every k-th region
/// only, about this many regions (a node's candidates are otherwise most of the dictionary,
/// and ranking them cost more than classifying the best). The nodes of the shipped
/// controllers' trees stay below it.
pub const CANDIDATE_REGIONS: usize = 256;
/// Nodes with more regions rank their candidates on every k-th region only (k chosen so that
/// about this many remain): the ranking only orders the exact classification.
pub const ESTIMATE_SAMPLE: usize = 1024;
/// A node where (candidate hyperplanes × regions) exceeds this screens its candidates first:
/// each is estimated on [`SCREEN_SAMPLE`] regions (every k-th, deterministic), and only the
/// [`SCREEN_KEEP`] best are estimated on all regions. The shipped linear artifacts stay below it
/// (their trees are unchanged); the PWA artifacts with 10⁴ regions and 10⁵ hyperplanes would
/// otherwise spend hours in the estimate alone.
pub const SCREEN_ABOVE: usize = 65_536;
/// Regions in the screening sample.
pub const SCREEN_SAMPLE: usize = 256;
/// Candidates that survive the screening.
pub const SCREEN_KEEP: usize = 32;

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
    /// Each tree stops splitting once it has this many nodes per region (at least
    /// [`MIN_NODE_BUDGET`]): the leaves left then hold several candidates. The trees of the
    /// shipped controllers need less than one node per region; a random mpQP in θ ∈ R⁵ needs
    /// hundreds to separate every law, and more the higher the dimension, because every
    /// facet hyperplane cuts many other regions. Growth is worst node first, so the budget
    /// goes where the leaves are largest.
    pub nodes_per_region: usize,
}

/// Default of [`TreeOptions::nodes_per_region`].
pub const DEFAULT_NODES_PER_REGION: usize = 8;
/// The smallest node budget of a tree, whatever its region count.
pub const MIN_NODE_BUDGET: usize = 64;

/// Default of [`TreeOptions::forest_leaf_regions`].
pub const DEFAULT_FOREST_LEAF_REGIONS: usize = 4;

impl Default for TreeOptions {
    fn default() -> Self {
        Self {
            max_nodes: 1 << 20,
            max_bytes: 64 << 20,
            progress: false,
            forest_leaf_regions: DEFAULT_FOREST_LEAF_REGIONS,
            nodes_per_region: DEFAULT_NODES_PER_REGION,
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

/// Which sides of a hyperplane a region reaches into within a cell, with a point of
/// region ∩ cell on each reached side where one is known (the witnesses of the children).
#[derive(Default)]
struct Classified {
    left: bool,
    right: bool,
    left_point: Option<Vec<f64>>,
    right_point: Option<Vec<f64>>,
    /// An LP showed that region ∩ cell does not reach the side it is not on: true of every
    /// descendant cell too (see [`Known::sides`]).
    by_lp: bool,
    /// Only the sides found without an LP are set (see [`Builder::classify`]'s `lp`).
    pending: bool,
}

impl Classified {
    /// Both sides, no points: the safe answer when an LP fails.
    fn both() -> Self {
        Self {
            left: true,
            right: true,
            ..Self::default()
        }
    }
}

/// A half-space `±h`: `(index, reversed)`; reversed means `−n·θ ≤ −o`.
type Side = (u32, bool);

/// [`Builder::classify`] from the vertices of region ∩ cell: exact, as the LP over the polytope
/// would be (a linear function is extreme at a vertex). A one-sided answer is a proof, kept for the descendants like an LP's.
fn classify_by_vertices(v: &VertexSet, hp: &Hp) -> Classified {
    let (lo, hi) = v.range(&hp.sn, hp.so);
    let right = hi > EXTENT_TOLERANCE;
    // Within tolerance of the hyperplane: on the left, as the LPs have it.
    let left = lo < -EXTENT_TOLERANCE || !right;
    Classified {
        left,
        right,
        // No points: the children get this region's vertices instead, and the vertex sets
        // rarely fail to split (where one does, the LPs start without a point).
        left_point: None,
        right_point: None,
        by_lp: !(left && right),
        pending: false,
    }
}

/// The box about every piece box: where the node's regions ∩ cell lie, which serves wherever
/// the cell's own box does (and is tighter).
fn union_box(boxes: &[(Vec<f64>, Vec<f64>)], p: usize) -> (Vec<f64>, Vec<f64>) {
    let mut lo = vec![f64::INFINITY; p];
    let mut hi = vec![f64::NEG_INFINITY; p];
    for (l, h) in boxes {
        for i in 0..p {
            lo[i] = lo[i].min(l[i]);
            hi[i] = hi[i].max(h[i]);
        }
    }
    (lo, hi)
}

/// Checks and reversed checks of a leaf candidate as the two index lists the tables hold.
fn side_lists(mut kept: Vec<Side>) -> (Vec<u32>, Vec<u32>) {
    kept.sort_unstable();
    kept.dedup();
    let checks = kept.iter().filter(|s| !s.1).map(|s| s.0).collect();
    let reversed = kept.iter().filter(|s| s.1).map(|s| s.0).collect();
    (checks, reversed)
}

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
    box_rows: Vec<Side>,
    /// Per region, the box rows that its own rows do not imply (within [`IMPLIED_TOLERANCE`]):
    /// the only ones its LPs and its leaf checks need. Regions of an mpQP over the box usually
    /// carry the box facets they touch, so this is mostly empty.
    region_box_rows: Vec<Vec<Side>>,
    /// The vertices of each region within the box, where kept (see [`VERTEX_MAX_DIM`]).
    region_vertices: Vec<Option<Arc<VertexSet>>>,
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
        self.lp_max_from(c, rows, boxed, None)
    }

    /// [`Self::lp_max`] starting from `start`, a point of the half-spaces (phase 1 skipped;
    /// the answer is the same up to the LP's tolerances).
    fn lp_max_from(
        &self,
        c: &[f64],
        rows: &[Side],
        boxed: bool,
        start: Option<&[f64]>,
    ) -> Option<f64> {
        self.lp_argmax(c, rows, boxed, start).map(|(v, _)| v)
    }

    /// [`Self::lp_max_from`] with the maximiser, when the LP found one.
    fn lp_argmax(
        &self,
        c: &[f64],
        rows: &[Side],
        boxed: bool,
        start: Option<&[f64]>,
    ) -> Option<(f64, Option<Vec<f64>>)> {
        self.lp_argmax_until(c, rows, boxed, start, None)
    }

    /// [`Self::lp_argmax`] that may stop at the first point whose objective exceeds `target`
    /// (its value and the point are returned then): for a question any such point answers.
    fn lp_argmax_until(
        &self,
        c: &[f64],
        rows: &[Side],
        boxed: bool,
        start: Option<&[f64]>,
        target: Option<f64>,
    ) -> Option<(f64, Option<Vec<f64>>)> {
        if rows.is_empty() && !boxed {
            let unbounded = c.iter().any(|v| *v != 0.0);
            return Some((if unbounded { f64::INFINITY } else { 0.0 }, None));
        }
        let (a, b) = self.stacked_rows(rows, boxed);
        let sol = match target {
            Some(t) => lp::maximize_until(c, &a, &b, 0, start, t),
            None => lp::maximize_from(c, &a, &b, 0, start),
        };
        match sol.status {
            LpStatus::Optimal | LpStatus::Reached => Some((sol.objective, Some(sol.x))),
            LpStatus::Unbounded => Some((f64::INFINITY, None)),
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

    /// Which sides of hyperplane `h` region `r` reaches into within the cell, with a point of
    /// region ∩ cell on each side it reaches when one is known. `witness` is a point of
    /// region ∩ cell (or `None`): its own side needs no LP, and the LP of the other side
    /// starts from it. When the LP fails the region is kept on both sides (safe). `known` is
    /// what the ancestors learnt of the region; without `lp`, a region the tests without an LP
    /// leave undecided comes back `pending`, with the sides they proved.
    #[allow(clippy::too_many_arguments)]
    fn classify(
        &self,
        r: u32,
        h: u32,
        cell: &[Side],
        piece_box: &(Vec<f64>, Vec<f64>),
        witness: Option<&[f64]>,
        known: &Known,
        vertices: Option<&VertexSet>,
        lp: bool,
    ) -> Classified {
        let hp = &self.hps[h as usize];
        let rows = &self.region_rows[r as usize];
        let one_side = |left: bool, right: bool| Classified {
            left,
            right,
            // The region meets one side only: the cell's point is that side's point.
            left_point: (left && !right)
                .then(|| witness.map(<[f64]>::to_vec))
                .flatten(),
            right_point: (right && !left)
                .then(|| witness.map(<[f64]>::to_vec))
                .flatten(),
            by_lp: false,
            pending: false,
        };
        let (left, right) = self.classify_cheap(r, h, piece_box);
        if !(left && right) {
            return one_side(left, right);
        }
        if let Some(v) = vertices {
            return classify_by_vertices(v, hp);
        }
        // An ancestor's LP showed the region on one side (and the cell only shrank since).
        if known.sides.contains(&(h, false)) {
            return one_side(true, false);
        }
        if known.sides.contains(&(h, true)) {
            return one_side(false, true);
        }
        if let Some(points) = self.ball_straddles(r, hp, cell) {
            return points;
        }
        let mut all: Vec<Side> = rows.clone();
        all.extend_from_slice(cell);
        all.extend_from_slice(&self.region_box_rows[r as usize]);
        let over = |x: &[f64]| hp.sn.iter().zip(x).map(|(a, v)| a * v).sum::<f64>() - hp.so;
        // The witness decides its own side without an LP.
        let w_over = witness.map(over);
        let mut out = Classified::default();
        if let Some(d) = w_over {
            if d > EXTENT_TOLERANCE {
                out.right = true;
                out.right_point = witness.map(<[f64]>::to_vec);
            }
            if d < -EXTENT_TOLERANCE {
                out.left = true;
                out.left_point = witness.map(<[f64]>::to_vec);
            }
        }
        // The other points of region ∩ cell found so far decide the sides they lie beyond by a
        // clear margin.
        for x in &known.points {
            if out.left && out.right {
                break;
            }
            let d = over(x);
            if !out.right && d > EXTENT_TOLERANCE + CERTIFICATE_MARGIN {
                out.right = true;
                out.right_point = Some(x.clone());
            }
            if !out.left && d < -(EXTENT_TOLERANCE + CERTIFICATE_MARGIN) {
                out.left = true;
                out.left_point = Some(x.clone());
            }
        }
        if out.left && out.right {
            return out;
        }
        // A step from the witness straight across the hyperplane, as far as the rows allow,
        // that ends beyond it proves that side without an LP (and gives its point).
        if let (Some(w), Some(d)) = (witness, w_over) {
            let sign = if out.right { -1.0 } else { 1.0 };
            if !(out.left && out.right) {
                let reach = self.ray_reach(&all, w, &hp.sn, sign);
                // Along the ray the hyperplane's value is d + sign·t.
                if sign * d + reach > EXTENT_TOLERANCE {
                    let t = 0.5 * (reach - sign * d);
                    let x: Vec<f64> = w
                        .iter()
                        .zip(&hp.sn)
                        .map(|(x, n)| x + sign * t * n)
                        .collect();
                    if sign > 0.0 {
                        out.right = true;
                        out.right_point = Some(x);
                    } else {
                        out.left = true;
                        out.left_point = Some(x);
                    }
                }
            }
        }
        if !lp {
            out.pending = true;
            return out;
        }
        if !out.right {
            let target = hp.so + EXTENT_TOLERANCE + CERTIFICATE_MARGIN;
            match self.lp_argmax_until(&hp.sn, &all, false, witness, Some(target)) {
                Some((v, x)) => {
                    out.right = v - hp.so > EXTENT_TOLERANCE;
                    if !out.right {
                        out.by_lp = true;
                    }
                    out.right_point = x.filter(|x| out.right && over(x) > EXTENT_TOLERANCE);
                }
                None => return Classified::both(),
            }
        }
        if !out.left {
            let neg: Vec<f64> = hp.sn.iter().map(|v| -v).collect();
            let target = -hp.so + EXTENT_TOLERANCE + CERTIFICATE_MARGIN;
            match self.lp_argmax_until(&neg, &all, false, witness, Some(target)) {
                Some((v, x)) => {
                    out.left = hp.so + v > EXTENT_TOLERANCE;
                    if !out.left {
                        out.by_lp = true;
                    }
                    out.left_point = x.filter(|x| out.left && over(x) < -EXTENT_TOLERANCE);
                }
                None => return Classified::both(),
            }
        }
        if !out.left && !out.right {
            // Within tolerance of the hyperplane: on the left, as the cheap tests have it.
            out.left = true;
            out.left_point = witness.map(<[f64]>::to_vec);
        }
        out
    }

    /// How far the ray x + t·sign·n (t ≥ 0) stays in the half-spaces, from a point x of them
    /// (+∞ when no row stops it).
    fn ray_reach(&self, rows: &[Side], x: &[f64], n: &[f64], sign: f64) -> f64 {
        let mut reach = f64::INFINITY;
        for &side in rows {
            let (a, o) = self.row(side);
            let (mut ax, mut an) = (0.0, 0.0);
            for ((ai, xi), ni) in a.zip(x).zip(n) {
                ax += ai * xi;
                an += ai * ni;
            }
            let an = sign * an;
            if an > 0.0 {
                reach = reach.min(((o - ax) / an).max(0.0));
            }
        }
        reach
    }

    /// How far beyond `c·θ̃ ≤ o` the ray from `x` along `c` gets while it stays in the
    /// half-spaces `rows` and the unit box: `c·(x + t·c) − o` at the largest such t (+∞ when
    /// nothing stops it), or −∞ when `x` itself is outside the rows or the box (no certificate).
    fn ray_beyond(&self, c: &[f64], o: f64, rows: &[Side], x: &[f64]) -> f64 {
        let mut reach = f64::INFINITY;
        for (&xi, &ci) in x.iter().zip(c) {
            if !(xi.abs() <= 1.0) {
                return f64::NEG_INFINITY;
            }
            if ci > 0.0 {
                reach = reach.min((1.0 - xi) / ci);
            } else if ci < 0.0 {
                reach = reach.min((-1.0 - xi) / ci);
            }
        }
        for &side in rows {
            let (a, ob) = self.row(side);
            let (mut ax, mut ac) = (0.0, 0.0);
            for ((ai, xi), ci) in a.zip(x).zip(c) {
                ax += ai * xi;
                ac += ai * ci;
            }
            if ax > ob {
                return f64::NEG_INFINITY;
            }
            if ac > 0.0 {
                reach = reach.min((ob - ax) / ac);
            }
        }
        let cx: f64 = c.iter().zip(x).map(|(a, b)| a * b).sum();
        let cc: f64 = c.iter().map(|a| a * a).sum();
        if reach == f64::INFINITY {
            return if cc > 0.0 { f64::INFINITY } else { cx - o };
        }
        cx + reach * cc - o
    }

    /// Exact "both sides" without an LP: the region's inscribed ball lies in the cell and the
    /// hyperplane passes through it with more than [`EXTENT_TOLERANCE`] to spare on each side.
    /// The points of the ball on the normal through the centre, halfway between the hyperplane
    /// and the sphere, are the two sides' points.
    fn ball_straddles(&self, r: u32, hp: &Hp, cell: &[Side]) -> Option<Classified> {
        let c = &self.region_centre[r as usize];
        let rho = self.region_radius[r as usize];
        let d: f64 = hp.sn.iter().zip(c).map(|(a, x)| a * x).sum::<f64>() - hp.so;
        let straddles = d.abs() + EXTENT_TOLERANCE < rho
            && cell.iter().all(|&side| {
                let (n, o) = self.row(side);
                n.zip(c).map(|(a, x)| a * x).sum::<f64>() - o <= -rho
            });
        let along = |t: f64| -> Vec<f64> { c.iter().zip(&hp.sn).map(|(x, n)| x + t * n).collect() };
        straddles.then(|| Classified {
            left: true,
            right: true,
            left_point: Some(along(-(rho + d) / 2.0)),
            right_point: Some(along((rho - d) / 2.0)),
            by_lp: false,
            pending: false,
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
    fn classify_cheap(&self, r: u32, h: u32, piece_box: &(Vec<f64>, Vec<f64>)) -> (bool, bool) {
        let rows = &self.region_rows[r as usize];
        if rows.contains(&(h, false)) {
            return (true, false);
        }
        if rows.contains(&(h, true)) {
            return (false, true);
        }
        self.box_sides(h, piece_box)
    }

    /// A box about region `r` ∩ cell: the region's box within the cell's.
    fn clipped_box(&self, r: u32, cell_box: &(Vec<f64>, Vec<f64>)) -> (Vec<f64>, Vec<f64>) {
        let (rlo, rhi) = &self.region_box[r as usize];
        let lo = rlo
            .iter()
            .zip(&cell_box.0)
            .map(|(a, b)| a.max(*b))
            .collect();
        let hi = rhi
            .iter()
            .zip(&cell_box.1)
            .map(|(a, b)| a.min(*b))
            .collect();
        (lo, hi)
    }

    /// The bounding-box part of [`Self::classify_cheap`]: the sides of `h` that the box of
    /// region `r` within the cell reaches into, both `true` when undecided.
    fn box_sides(&self, h: u32, piece_box: &(Vec<f64>, Vec<f64>)) -> (bool, bool) {
        let hp = &self.hps[h as usize];
        let (l, u) = piece_box;
        let (mut lo, mut hi) = (0.0, 0.0);
        for i in 0..self.p {
            let (a, b) = (hp.sn[i] * l[i], hp.sn[i] * u[i]);
            lo += a.min(b);
            hi += a.max(b);
        }
        let right = hi - hp.so > EXTENT_TOLERANCE;
        let left = hp.so - lo > EXTENT_TOLERANCE;
        (left || !right, right)
    }

    /// The bounding box of the half-spaces within the unit box; its LPs start from `start`, a
    /// point of the half-spaces, when one is known. `None` when empty or an LP failed.
    fn bounding_box(&self, rows: &[Side], start: Option<&[f64]>) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.p;
        let mut lo = vec![-1.0; p];
        let mut hi = vec![1.0; p];
        let mut e = vec![0.0; p];
        for i in 0..p {
            e[i] = 1.0;
            hi[i] = self.lp_max_from(&e, rows, true, start)?.min(1.0);
            e[i] = -1.0;
            lo[i] = (-self.lp_max_from(&e, rows, true, start)?).max(-1.0);
            e[i] = 0.0;
        }
        Some((lo, hi))
    }

    /// `rows` as an LP's constraint matrix (row-major) and right-hand side, followed by the unit
    /// box's 2·nθ rows when `boxed`.
    fn stacked_rows(&self, rows: &[Side], boxed: bool) -> (Vec<f64>, Vec<f64>) {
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
        (a, b)
    }

    /// [`Self::bounding_box`] of a cell (the path's half-spaces within the unit box): the 2·nθ
    /// LPs over the same rows, each started from the basis the previous one ended with.
    fn cell_box(&self, path: &[Side], start: Option<&[f64]>) -> Option<(Vec<f64>, Vec<f64>)> {
        let p = self.p;
        let (a, b) = self.stacked_rows(path, true);
        let objectives: Vec<Vec<f64>> = [1.0, -1.0]
            .iter()
            .flat_map(|&s| {
                (0..p).map(move |i| (0..p).map(|j| if i == j { s } else { 0.0 }).collect())
            })
            .collect();
        let refs: Vec<&[f64]> = objectives.iter().map(|c| &c[..]).collect();
        let sols = lp::maximize_each(&refs, &a, &b, start);
        let mut lo = vec![-1.0; p];
        let mut hi = vec![1.0; p];
        for (k, sol) in sols.iter().enumerate() {
            let v = match sol.status {
                LpStatus::Optimal => sol.objective,
                LpStatus::Unbounded => f64::INFINITY,
                _ => return None,
            };
            if k < p {
                hi[k] = v.min(1.0);
            } else {
                lo[k - p] = (-v).max(-1.0);
            }
        }
        Some((lo, hi))
    }

    /// Checks for a leaf with path half-spaces `path`: `rows` minus those that the domain box
    /// (checked before the descent), the path and the checks kept so far imply. Rows implied by
    /// the bounding box of the path within the box are dropped first without an LP, the rest
    /// by sequential redundancy removal (an LP each, from `start`, a point of the rows and the
    /// path when one is known).
    fn checks(
        &self,
        rows: &[Side],
        path: &[Side],
        cell_box: Option<&(Vec<f64>, Vec<f64>)>,
        start: Option<&[f64]>,
        implied: &[Side],
    ) -> (Vec<u32>, Vec<u32>) {
        let mut kept: Vec<Side> = Vec::new();
        for &s in rows {
            if kept.contains(&s) || implied.binary_search(&s).is_ok() {
                continue;
            }
            if let Some((lo, hi)) = cell_box {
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
            // A step from the start straight across the row, as far as the others and the box
            // allow, that ends beyond it by a clear margin shows the row is needed: the LP's
            // maximum is at least as far, so it would keep the row too.
            if start.is_some_and(|w| {
                self.ray_beyond(&c, o, &others, w) > IMPLIED_TOLERANCE + CERTIFICATE_MARGIN
            }) {
                i += 1;
                continue;
            }
            match self.lp_max_from(&c, &others, true, start) {
                Some(v) if v <= o + IMPLIED_TOLERANCE => {
                    kept.remove(i);
                }
                _ => i += 1,
            }
        }
        side_lists(kept)
    }

    /// [`Self::checks`] from the vertices of region ∩ cell, without an LP: the region's rows
    /// that are facets of it ([`VertexSet::facet_labels`]), less those the path or the domain
    /// box (checked before the descent) already are.
    fn checks_by_vertices(
        &self,
        rows: &[Side],
        path: &[Side],
        v: &VertexSet,
    ) -> (Vec<u32>, Vec<u32>) {
        let scaled: Vec<(Vec<f64>, f64)> = rows
            .iter()
            .map(|&s| {
                let (n, o) = self.row(s);
                (n.collect(), o)
            })
            .collect();
        // The vertices' tight rows are labelled by their position in `rows`.
        let kept = v
            .facet_labels(&scaled)
            .into_iter()
            .filter_map(|label| rows.get(label as usize).copied())
            .filter(|s| !path.iter().any(|q| q.0 == s.0) && !self.box_rows.contains(s))
            .collect();
        side_lists(kept)
    }

    /// The vertices of region `r` within the unit box, cut from the box by its rows; `None`
    /// when it has more than [`super::vertices::MAX_VERTICES`] or none (the LPs serve then).
    fn root_vertices(&self, r: usize) -> Option<VertexSet> {
        let mut v = VertexSet::from_box(&vec![-1.0; self.p], &vec![1.0; self.p])?;
        for (i, &side) in self.region_rows[r].iter().enumerate() {
            let (n, o) = self.row(side);
            let n: Vec<f64> = n.collect();
            v = v.cut(&n, o, i as u32).ok()??;
        }
        Some(v)
    }

    /// The sides among `sides` (sorted, distinct) that the path within the unit box implies
    /// (within [`IMPLIED_TOLERANCE`]), sorted: one LP per side over the same rows, each started
    /// from the last one's basis. A row the path implies is implied by the path and any other
    /// rows, so [`Self::checks`] drops it without its own LP.
    fn implied_by_path(&self, sides: &[Side], path: &[Side], start: Option<&[f64]>) -> Vec<Side> {
        if sides.is_empty() {
            return Vec::new();
        }
        let (a, b) = self.stacked_rows(path, true);
        let objectives: Vec<Vec<f64>> = sides.iter().map(|&s| self.row(s).0.collect()).collect();
        let refs: Vec<&[f64]> = objectives.iter().map(|c| &c[..]).collect();
        lp::maximize_each(&refs, &a, &b, start)
            .into_iter()
            .zip(sides)
            .filter(|(sol, &s)| {
                sol.status == LpStatus::Optimal
                    && sol.objective <= self.row(s).1 + IMPLIED_TOLERANCE
            })
            .map(|(_, &s)| s)
            .collect()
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
                    if let Some(v) = &self.region_vertices[r] {
                        return v.range(&n, o).1 <= OUTER_TOLERANCE;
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
/// order, leaves in breadth-first order.
struct GrownTree {
    nodes: Vec<TreeNode>,
    leaves: Vec<LeafSpec>,
}

/// A leaf before its checks: the path to it, the regions that meet its cell and a point of
/// region ∩ cell per region where known.
struct LeafSpec {
    path: Vec<Side>,
    regions: Vec<u32>,
    witnesses: Vec<Option<Vec<f64>>>,
    vertices: Vec<Option<Arc<VertexSet>>>,
}

/// A node waiting to be split or closed: the half-spaces on the way to it, the regions that
/// meet its cell and their distinct laws.
struct Pending {
    path: Vec<Side>,
    regions: Vec<u32>,
    /// A point of region ∩ cell per region, where known.
    witnesses: Vec<Option<Vec<f64>>>,
    /// What is known of each region within the cell besides its witness.
    known: Vec<Known>,
    /// The vertices of each region ∩ cell, where kept.
    vertices: Vec<Option<Arc<VertexSet>>>,
    laws: usize,
}

impl Pending {
    /// The order of growth of node `id` (ids in creation order), largest first: the most
    /// distinct laws, then the most regions, then the oldest. It is the worst leaf the tree
    /// would have if it stopped now.
    fn priority(&self, id: usize) -> (usize, usize, std::cmp::Reverse<usize>) {
        (self.laws, self.regions.len(), std::cmp::Reverse(id))
    }
}

/// The node budget of one tree over `regions` regions: [`TreeOptions::nodes_per_region`] nodes
/// per region, at least [`MIN_NODE_BUDGET`].
fn node_budget(options: &TreeOptions, regions: usize) -> usize {
    options
        .nodes_per_region
        .saturating_mul(regions)
        .max(MIN_NODE_BUDGET)
}

/// Grows one tree over `regions`, worst node first (see [`Pending::priority`]), until every
/// node is a leaf or the node budget is spent; `report(nodes, pending, leaves)` is called
/// before each node for the progress display.
///
/// Whether a node splits, and how, depends only on its path and its regions, never on the
/// order of growth: a tree that stays within its budget is the tree that splitting every node
/// would give. Within the budget, growing worst-first leaves the smallest worst leaf; the
/// leaves where it stops hold several candidates, each with its own checks (correct, and
/// dearer to evaluate). The nodes are then numbered breadth-first.
fn grow_tree(
    b: &Builder,
    artifact: &Artifact,
    options: &TreeOptions,
    regions: Vec<u32>,
    report: &(dyn Fn(usize, usize, usize) + Sync),
) -> Result<GrownTree, TreeError> {
    let budget = node_budget(options, regions.len());
    // Every node in creation order: waiting, split (hyperplane, children), or a leaf.
    enum Grown {
        Waiting(Pending),
        Split(u32, usize, usize),
        Leaf(LeafSpec),
    }
    // At the root the cell is the box: each region's centre is its point.
    let witnesses = regions
        .iter()
        .map(|&r| Some(b.region_centre[r as usize].clone()))
        .collect();
    let vertices = regions
        .iter()
        .map(|&r| b.region_vertices[r as usize].clone())
        .collect();
    let root = Pending {
        path: Vec::new(),
        laws: b.count_laws(&regions),
        known: vec![Known::default(); regions.len()],
        regions,
        witnesses,
        vertices,
    };
    let mut heap = std::collections::BinaryHeap::from([(root.priority(0), 0usize)]);
    let mut grown = vec![Grown::Waiting(root)];
    let mut leaves = 0usize;
    while let Some((_, id)) = heap.pop() {
        // Each id enters the heap once, while its node waits; it is a split or a leaf below
        // (or the build fails), so the placeholder never stays.
        let Grown::Waiting(node) = std::mem::replace(&mut grown[id], Grown::Split(0, 0, 0)) else {
            continue;
        };
        report(grown.len(), heap.len() + 1, leaves);
        let small_forest_leaf =
            artifact.overlapping && node.regions.len() <= options.forest_leaf_regions;
        let split = if node.laws <= 1 || small_forest_leaf || grown.len() + 2 > budget {
            None
        } else {
            choose_split(
                b,
                &node.path,
                &node.regions,
                &node.witnesses,
                &node.known,
                &node.vertices,
                node.laws,
            )
        };
        match split {
            Some((h, left, right)) => {
                let l = grown.len();
                if l + 2 > options.max_nodes {
                    return Err(TreeError::Budget {
                        option: "max_nodes",
                        limit: options.max_nodes,
                        needed: l + 2,
                    });
                }
                grown[id] = Grown::Split(h, l, l + 1);
                let mut lp = node.path.clone();
                lp.push((h, false));
                let mut rp = node.path;
                rp.push((h, true));
                for (child_id, path, members) in [(l, lp, left), (l + 1, rp, right)] {
                    let child = Pending {
                        path,
                        laws: b.count_laws(&members.regions),
                        regions: members.regions,
                        witnesses: members.witnesses,
                        known: members.known,
                        vertices: members.vertices,
                    };
                    heap.push((child.priority(child_id), child_id));
                    grown.push(Grown::Waiting(child));
                }
            }
            None => {
                leaves += 1;
                grown[id] = Grown::Leaf(LeafSpec {
                    path: node.path,
                    regions: node.regions,
                    witnesses: node.witnesses,
                    vertices: node.vertices,
                });
            }
        }
    }
    // Breadth-first numbering: a node's children get the next two numbers when it is
    // reached, leaves are numbered in the order they are reached.
    let mut nodes: Vec<TreeNode> = Vec::with_capacity(grown.len());
    let mut leaf_specs: Vec<LeafSpec> = Vec::with_capacity(leaves);
    let mut grown: Vec<Option<Grown>> = grown.into_iter().map(Some).collect();
    let mut queue = VecDeque::from([0usize]);
    while let Some(g) = queue.pop_front() {
        match grown[g].take() {
            Some(Grown::Split(h, l, r)) => {
                let first = (nodes.len() + queue.len() + 1) as u32;
                nodes.push(TreeNode::Split {
                    hyperplane: h,
                    left: first,
                    right: first + 1,
                });
                queue.push_back(l);
                queue.push_back(r);
            }
            Some(Grown::Leaf(spec)) => {
                nodes.push(TreeNode::Leaf {
                    leaf: leaf_specs.len() as u32,
                });
                leaf_specs.push(spec);
            }
            Some(Grown::Waiting(_)) | None => {
                return Err(TreeError::Invalid(format!(
                    "search tree node {g} was never grown (a bug in the builder)"
                )))
            }
        }
    }
    Ok(GrownTree {
        nodes,
        leaves: leaf_specs,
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
        region_radius: artifact
            .regions
            .iter()
            .map(|r| r.radius / half.iter().copied().fold(0.0, f64::max))
            .collect(),
        box_rows,
        region_box_rows: Vec::new(),
        region_vertices: Vec::new(),
        artifact,
    };
    builder.region_vertices = if p <= VERTEX_MAX_DIM {
        (0..artifact.regions.len())
            .into_par_iter()
            .map(|r| builder.root_vertices(r).map(Arc::new))
            .collect()
    } else {
        vec![None; artifact.regions.len()]
    };
    builder.region_box_rows = (0..artifact.regions.len())
        .into_par_iter()
        .map(|r| {
            // Only the LPs need these; a region with vertices uses them only where a cut
            // failed, and the whole box is a valid (if larger) choice there.
            if builder.region_vertices[r].is_some() {
                return builder.box_rows.clone();
            }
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
        .map(|r| match &builder.region_vertices[r] {
            Some(v) => Some(v.bounding_box()),
            None => builder.bounding_box(&builder.region_rows[r], None),
        })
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
    let mut leaf_specs: Vec<LeafSpec> = Vec::new();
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
        .map(|spec| {
            let (path, regions) = (&spec.path, &spec.regions);
            let pieces: Option<Vec<&VertexSet>> =
                spec.vertices.iter().map(|v| v.as_deref()).collect();
            // A one-law leaf of a partition checks the feasible set's facets, which its
            // regions' vertices do not tell apart from lower faces as sharply: the LPs serve.
            let one_law = !artifact.overlapping && b.count_laws(regions) == 1;
            if let Some(pieces) = pieces.filter(|v| !v.is_empty() && !one_law) {
                return vertex_leaf(b, path, regions, &pieces, &region_value);
            }
            let any_witness = spec.witnesses.iter().flatten().next().map(|w| &w[..]);
            // The path's box in the unit box: once per leaf, for every candidate's checks.
            let cell_box = b.cell_box(path, any_witness);
            let cell_box = cell_box.as_ref();
            // The rows the path alone implies, found for all candidates at once (they share
            // most of their rows): the rows left after the cell's box.
            let implied_for = |rows: &mut dyn Iterator<Item = Side>| {
                let mut sides: Vec<Side> = rows
                    .filter(|&s| {
                        let Some((lo, hi)) = cell_box else {
                            return true;
                        };
                        let (n, o) = b.row(s);
                        let top: f64 = n
                            .zip(lo.iter().zip(hi))
                            .map(|(a, (l, h))| (a * l).max(a * h))
                            .sum();
                        top > o + IMPLIED_TOLERANCE
                    })
                    .collect();
                sides.sort_unstable();
                sides.dedup();
                b.implied_by_path(&sides, path, any_witness)
            };
            if !artifact.overlapping && !regions.is_empty() && b.count_laws(regions) == 1 {
                // Every region lies in K, so a point of one of them is a point of K's facets.
                let implied = implied_for(&mut outer.iter().copied());
                let (checks, checks_reversed) =
                    b.checks(&outer, path, cell_box, any_witness, &implied);
                return Leaf {
                    candidates: vec![LeafCandidate {
                        law: b.region_law[regions[0] as usize],
                        checks,
                        checks_reversed,
                        value: None,
                    }],
                };
            }
            let implied = implied_for(
                &mut regions
                    .iter()
                    .flat_map(|&r| b.region_rows[r as usize].iter().copied()),
            );
            Leaf {
                candidates: regions
                    .iter()
                    .zip(&spec.witnesses)
                    .map(|(&r, w)| {
                        let rows = &b.region_rows[r as usize];
                        let checks = b.checks(rows, path, cell_box, w.as_deref(), &implied);
                        region_candidate(b, r, &region_value, checks)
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

/// A leaf whose regions all have their vertices within the cell: one candidate per region, with
/// its checks found without an LP (see [`Builder::checks_by_vertices`]).
fn vertex_leaf(
    b: &Builder<'_>,
    path: &[Side],
    regions: &[u32],
    pieces: &[&VertexSet],
    region_value: &[Option<u32>],
) -> Leaf {
    Leaf {
        candidates: regions
            .iter()
            .zip(pieces)
            .map(|(&r, v)| {
                let rows = &b.region_rows[r as usize];
                let checks = b.checks_by_vertices(rows, path, v);
                region_candidate(b, r, region_value, checks)
            })
            .collect(),
    }
}

/// Region `r`'s leaf candidate with its (checks, reversed checks).
fn region_candidate(
    b: &Builder<'_>,
    r: u32,
    region_value: &[Option<u32>],
    (checks, checks_reversed): (Vec<u32>, Vec<u32>),
) -> LeafCandidate {
    LeafCandidate {
        law: b.region_law[r as usize],
        checks,
        checks_reversed,
        value: region_value[r as usize],
    }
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
    sample: &[usize],
    regions: &[u32],
    piece_boxes: &[(Vec<f64>, Vec<f64>)],
) -> (usize, usize, u32) {
    let hp = &b.hps[h as usize];
    let (mut left, mut right) = (Vec::new(), Vec::new());
    for &i in sample {
        let r = regions[i];
        // The own-facet test of classify_cheap is left out: the centre, strictly inside the
        // region, puts a region on the side of its own facet anyway.
        let (mut l, mut rt) = b.box_sides(h, &piece_boxes[i]);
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
    witnesses: &[Option<Vec<f64>>],
    known: &[Known],
    vertices: &[Option<Arc<VertexSet>>],
    nlaws: usize,
) -> Option<(u32, Members, Members)> {
    // A box about each region ∩ cell, for the cheap tests: exact from the vertices where all
    // are kept (their union is then the node's box, no LP), else the region's box within the
    // cell's LP box.
    let (cell_box, piece_boxes) = if !regions.is_empty() && vertices.iter().all(Option::is_some) {
        let boxes: Vec<_> = vertices
            .iter()
            .flatten()
            .map(|v| v.bounding_box())
            .collect();
        (union_box(&boxes, b.p), boxes)
    } else {
        let cell_box = b.cell_box(path, None)?;
        let boxes = regions
            .iter()
            .zip(vertices)
            .map(|(&r, v)| match v {
                Some(v) => v.bounding_box(),
                None => b.clipped_box(r, &cell_box),
            })
            .collect();
        (cell_box, boxes)
    };
    // Candidate hyperplanes: every row of the node's regions (of every k-th region on large
    // nodes, about CANDIDATE_REGIONS of them) that cuts the cell's bounding box.
    let step = regions.len().div_ceil(CANDIDATE_REGIONS).max(1);
    let mut cands: Vec<u32> = regions
        .iter()
        .step_by(step)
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
            let sample: Vec<usize> = (0..regions.len()).step_by(step).collect();
            let mut screened: Vec<((usize, usize, u32), u32)> = cands
                .par_iter()
                .map(|&h| (estimate_split(b, h, &sample, regions, &piece_boxes), h))
                .collect();
            screened.sort_unstable();
            cands = screened
                .into_iter()
                .take(SCREEN_KEEP)
                .map(|(_, h)| h)
                .collect();
        }
        // Above ESTIMATE_SAMPLE regions the estimate itself runs on a sample.
        let step = regions.len().div_ceil(ESTIMATE_SAMPLE).max(1);
        let sample: Vec<usize> = (0..regions.len()).step_by(step).collect();
        let mut estimated: Vec<((usize, usize, u32), u32)> = cands
            .par_iter()
            .map(|&h| (estimate_split(b, h, &sample, regions, &piece_boxes), h))
            .collect();
        estimated.sort_unstable();
        cands = estimated.into_iter().map(|(_, h)| h).collect();
    }
    // Score and the classification of every region of a split candidate.
    type Scored = ((usize, usize, usize, u32), Vec<Classified>);
    let progress = |s: &Scored| {
        let ((laws, worst, total, _), _) = s;
        // Both sides non-empty: the worse side holds fewer than all.
        (*laws, *worst) < (nlaws, regions.len()) && *total > *worst
    };
    let mut best: Option<usize> = None;
    let mut tried: Vec<Scored> = Vec::new();
    // The score of the regions classified so far: each part only grows as more regions are
    // classified, so a candidate whose partial score already exceeds the best one's cannot
    // win and is dropped (the split chosen is the one classifying every candidate would give).
    let partial = |sides: &[Classified], h: u32| {
        let (mut left, mut right) = (Vec::new(), Vec::new());
        for (&r, c) in regions.iter().zip(sides) {
            if c.left {
                left.push(r);
            }
            if c.right {
                right.push(r);
            }
        }
        let laws = b.count_laws(&left).max(b.count_laws(&right));
        let worst = left.len().max(right.len());
        (laws, worst, left.len() + right.len(), h)
    };
    // Wide batches on small nodes, one candidate at a time on large ones: the exact
    // classification costs (candidates × regions) LPs at worst.
    let width = (EXACT_PAIRS_PER_BATCH / regions.len()).clamp(1, SPLIT_CANDIDATES_EXACT);
    let chunk = regions.len().div_ceil(PRUNE_CHECKS).max(PRUNE_CHUNK_MIN);
    for batch in cands.chunks(width).take(SPLIT_BATCHES_EXACT) {
        let base = tried.len();
        let mut batch_best: Option<usize> = None;
        for &h in batch {
            // Without LPs first (what the cheap tests, known sides and points decide), then the
            // LPs chunk by chunk, each time checked against the batch's best.
            let mut sides: Vec<Classified> = regions
                .par_iter()
                .zip(witnesses.par_iter().zip(known))
                .zip(vertices.par_iter().zip(&piece_boxes))
                .map(|((&r, (w, k)), (v, pb))| {
                    b.classify(r, h, path, pb, w.as_deref(), k, v.as_deref(), false)
                })
                .collect();
            let beaten = |sides: &[Classified]| {
                batch_best.is_some_and(|k: usize| partial(sides, h) > tried[k].0)
            };
            let pending: Vec<usize> = (0..regions.len()).filter(|&i| sides[i].pending).collect();
            let mut pruned = beaten(&sides);
            for part in pending.chunks(chunk) {
                if pruned {
                    break;
                }
                let done: Vec<Classified> = part
                    .par_iter()
                    .map(|&i| {
                        let (w, k, v) = (&witnesses[i], &known[i], vertices[i].as_deref());
                        let pb = &piece_boxes[i];
                        b.classify(regions[i], h, path, pb, w.as_deref(), k, v, true)
                    })
                    .collect();
                for (&i, c) in part.iter().zip(done) {
                    sides[i] = c;
                }
                pruned = beaten(&sides);
            }
            if pruned {
                // What was classified still holds (the rest only keeps its LP-free sides).
                for c in &mut sides {
                    if c.pending {
                        *c = Classified::default();
                    }
                }
                tried.push(((usize::MAX, 0, 0, h), sides));
                continue;
            }
            let score = partial(&sides, h);
            tried.push((score, sides));
            let k = tried.len() - 1;
            if progress(&tried[k]) && batch_best.is_none_or(|kb| tried[k].0 < tried[kb].0) {
                batch_best = Some(k);
            }
        }
        debug_assert!(batch_best.is_none_or(|k| k >= base));
        if batch_best.is_some() {
            best = batch_best;
            break;
        }
    }
    // Only splits that make progress are kept in `best`.
    let k = best?;
    let h = tried[k].0 .3;
    let hp = &b.hps[h as usize];
    let over = |x: &[f64]| hp.sn.iter().zip(x).map(|(a, v)| a * v).sum::<f64>() - hp.so;
    let mut children = [Members::default(), Members::default()];
    for (i, &r) in regions.iter().enumerate() {
        let c = &tried[k].1[i];
        for (side, child) in children.iter_mut().enumerate() {
            let right = side == 1;
            if !(if right { c.right } else { c.left }) {
                continue;
            }
            let witness = if right {
                c.right_point.clone()
            } else {
                c.left_point.clone()
            };
            let in_child = |x: &[f64]| {
                let d = over(x);
                if right {
                    d >= 0.0
                } else {
                    d <= 0.0
                }
            };
            let mut sides: Vec<Side> = Vec::new();
            let mut points: Vec<Vec<f64>> = Vec::new();
            let add_point = |x: &Vec<f64>, points: &mut Vec<Vec<f64>>| {
                if points.len() < MAX_POINTS
                    && in_child(x)
                    && witness.as_ref() != Some(x)
                    && !points.contains(x)
                {
                    points.push(x.clone());
                }
            };
            // Newest first: the points of the other candidates' LPs (vertices of region ∩ this
            // cell), then the parent's witness and points.
            for (t, (score, other)) in tried.iter().enumerate() {
                if t == k {
                    continue;
                }
                let o = &other[i];
                if o.by_lp {
                    sides.push((score.3, o.right));
                }
                for x in o.left_point.iter().chain(&o.right_point) {
                    add_point(x, &mut points);
                }
            }
            if let Some(w) = &witnesses[i] {
                add_point(w, &mut points);
            }
            for x in &known[i].points {
                add_point(x, &mut points);
            }
            for &sd in &known[i].sides {
                if sides.len() >= MAX_KNOWN_SIDES {
                    break;
                }
                if !sides.contains(&sd) {
                    sides.push(sd);
                }
            }
            // Region ∩ child cell: the parent's vertices where the region stays on this side,
            // else the half the split cuts off (the LPs serve a half that cannot be cut).
            let piece = vertices[i].as_ref().and_then(|v| {
                if !(c.left && c.right) {
                    return Some(v.clone());
                }
                let (below, above) = v.split(&hp.sn, hp.so, PATH_ROW).ok()?;
                (if right { above } else { below }).map(Arc::new)
            });
            child.regions.push(r);
            child.witnesses.push(witness);
            child.known.push(Known { points, sides });
            child.vertices.push(piece);
        }
    }
    let [left, right] = children;
    Some((h, left, right))
}

/// The regions of a node, each with a point of region ∩ cell when one is known.
#[derive(Default)]
struct Members {
    regions: Vec<u32>,
    witnesses: Vec<Option<Vec<f64>>>,
    known: Vec<Known>,
    vertices: Vec<Option<Arc<VertexSet>>>,
}

/// What a node knows of one of its regions besides the witness, handed down to its children
/// (what holds in a cell holds in every cell within it).
#[derive(Clone, Default)]
struct Known {
    /// Further points of region ∩ cell: the points that the classification of the parent's
    /// other split candidates found (LP vertices, steps across), at most [`MAX_POINTS`].
    points: Vec<Vec<f64>>,
    /// Hyperplanes that an LP showed region ∩ cell does not cross, with the side it stays on
    /// (`(h, false)`: left only), at most [`MAX_KNOWN_SIDES`].
    sides: Vec<Side>,
}

/// Times a split candidate's partial score is checked against the best one's while its regions
/// are classified by LP (chunks of at least [`PRUNE_CHUNK_MIN`] regions).
const PRUNE_CHECKS: usize = 8;
/// Smallest chunk of regions classified by LP between two checks of the partial score.
const PRUNE_CHUNK_MIN: usize = 16;

/// Points kept per region and node besides the witness ([`Known::points`]).
const MAX_POINTS: usize = 8;
/// One-sided hyperplanes kept per region and node ([`Known::sides`]).
const MAX_KNOWN_SIDES: usize = 64;
