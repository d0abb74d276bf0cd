//! H-polytopes {θ : a_i·θ ≤ b_i}: normalisation, Chebyshev balls (also restricted to one facet's
//! hyperplane), cut tests and redundancy removal. Rows are stored row-major in one `Vec` so that
//! they go to the dense LP without copying.

use std::cell::RefCell;

use crate::lp::{self, LpStatus};

/// A row whose normal is shorter than this (after the caller's scaling) is treated as a constant
/// constraint `0 ≤ b`.
pub const ZERO_ROW_NORM: f64 = 1e-12;

/// Rows whose in-plane weight is at most this do not set the warm start's radius in
/// [`Polytope::chebyshev_with`] (nearly parallel to the hyperplane: r₀ would be huge).
pub const WARM_START_MIN_WEIGHT: f64 = 1e-6;

/// A warm start deeper than this (r₀ < −WARM_START_MAX_DEPTH, in the unit-scaled parameter
/// space) is not used: phase 1 from the origin is better conditioned then.
pub const WARM_START_MAX_DEPTH: f64 = 1e3;

/// Two unit rows are the same half-space when normals and offsets agree to this.
pub const SAME_ROW_TOLERANCE: f64 = 1e-10;

/// [`Polytope::enclosing_simplex`] gives up on a simplex with a vertex farther than this from
/// the origin (unit-scaled parameters: the domain is [−1, 1]^p): such a simplex bounds nothing
/// the domain does not, and its vertices come from nearly parallel rows.
pub const SIMPLEX_MAX_REACH: f64 = 1e2;

/// [`Polytope::enclosing_simplex`] gives up when an entry of the inverse of its (p+1)×(p+1)
/// system exceeds this: the system's rows have norm √2, so its condition number stays below
/// about 1e7·p and the vertices (|v| ≤ [`SIMPLEX_MAX_REACH`]) are accurate to about 1e-7·p
/// times the unit roundoff, far inside the margin the caller tests them with.
pub const SIMPLEX_MAX_INVERSE: f64 = 1e6;

/// Outcome of normalising a single row.
#[derive(Clone, Debug, PartialEq)]
pub enum NormalisedRow {
    /// A proper half-space with a unit normal.
    Row(Vec<f64>, f64),
    /// `0 ≤ b` with b ≥ −tol: always true.
    AlwaysTrue,
    /// `0 ≤ b` with b < −tol: never true.
    Empty,
}

/// Scales `g·θ ≤ h` to a unit normal; constant rows are classified with tolerance `tol`.
pub fn normalise_row(g: &[f64], h: f64, tol: f64) -> NormalisedRow {
    let mut unit = Vec::new();
    match normalise_row_into(g, h, tol, &mut unit) {
        UnitRow::Offset(h) => NormalisedRow::Row(unit, h),
        UnitRow::AlwaysTrue => NormalisedRow::AlwaysTrue,
        UnitRow::Empty => NormalisedRow::Empty,
    }
}

/// [`normalise_row`] without the allocation: the unit normal goes to `unit` (cleared first).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UnitRow {
    /// A proper half-space `unit·θ ≤ offset`.
    Offset(f64),
    AlwaysTrue,
    Empty,
}

/// As [`normalise_row`], writing the unit normal into `unit` (for loops over many rows).
pub fn normalise_row_into(g: &[f64], h: f64, tol: f64, unit: &mut Vec<f64>) -> UnitRow {
    unit.clear();
    let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm <= ZERO_ROW_NORM {
        return if h >= -tol {
            UnitRow::AlwaysTrue
        } else {
            UnitRow::Empty
        };
    }
    unit.extend(g.iter().map(|v| v / norm));
    UnitRow::Offset(h / norm)
}

#[derive(Clone, Debug, PartialEq)]
pub struct Polytope {
    /// Dimension of θ.
    pub dim: usize,
    /// Row-major normals, `b.len()` rows of `dim` entries.
    pub a: Vec<f64>,
    pub b: Vec<f64>,
}

impl Polytope {
    pub fn new(dim: usize) -> Self {
        Self {
            dim,
            a: Vec::new(),
            b: Vec::new(),
        }
    }

    pub fn rows(&self) -> usize {
        self.b.len()
    }

    pub fn row(&self, i: usize) -> &[f64] {
        &self.a[i * self.dim..(i + 1) * self.dim]
    }

    pub fn push(&mut self, g: &[f64], h: f64) {
        debug_assert_eq!(g.len(), self.dim);
        self.a.extend_from_slice(g);
        self.b.push(h);
    }

    pub fn remove_row(&mut self, i: usize) {
        self.a.drain(i * self.dim..(i + 1) * self.dim);
        self.b.remove(i);
    }

    /// Keeps, in order, the rows i for which `keep(i, g_i, h_i)` holds, in one pass (removing
    /// rows one by one would move the rest each time); returns which rows were kept.
    pub fn retain_rows(&mut self, mut keep: impl FnMut(usize, &[f64], f64) -> bool) -> Vec<bool> {
        let d = self.dim;
        let kept: Vec<bool> = (0..self.rows())
            .map(|i| keep(i, self.row(i), self.b[i]))
            .collect();
        let mut to = 0;
        for (from, _) in kept.iter().enumerate().filter(|(_, k)| **k) {
            self.a.copy_within(from * d..(from + 1) * d, to * d);
            self.b[to] = self.b[from];
            to += 1;
        }
        self.a.truncate(to * d);
        self.b.truncate(to);
        kept
    }

    /// The box lo ≤ θ ≤ hi as 2·dim unit rows (upper bounds first, then lower bounds).
    pub fn from_box(lo: &[f64], hi: &[f64]) -> Self {
        let dim = lo.len();
        let mut p = Self::new(dim);
        let mut e = vec![0.0; dim];
        for i in 0..dim {
            e[i] = 1.0;
            p.push(&e, hi[i]);
            e[i] = -1.0;
            p.push(&e, -lo[i]);
            e[i] = 0.0;
        }
        p
    }

    /// max_i (a_i·θ − b_i).
    pub fn violation(&self, theta: &[f64]) -> f64 {
        (0..self.rows())
            .map(|i| dot(self.row(i), theta) - self.b[i])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Index of a row equal to (g, h) within [`SAME_ROW_TOLERANCE`] (unit rows assumed).
    pub fn find_row(&self, g: &[f64], h: f64) -> Option<usize> {
        (0..self.rows()).find(|&i| {
            (self.b[i] - h).abs() <= SAME_ROW_TOLERANCE * (1.0 + h.abs())
                && self
                    .row(i)
                    .iter()
                    .zip(g)
                    .all(|(x, y)| (x - y).abs() <= SAME_ROW_TOLERANCE)
        })
    }

    /// Largest inscribed ball (centre, radius) of the polytope, or of its intersection with the
    /// hyperplane `hyperplane.0 · θ = hyperplane.1` (unit normal), measured within that
    /// hyperplane. Rows must be unit-normalised. `None` when the LP is infeasible (empty set);
    /// a negative radius is never returned.
    pub fn chebyshev(
        &self,
        hyperplane: Option<(&[f64], f64)>,
        skip_row: Option<usize>,
    ) -> Option<(Vec<f64>, f64)> {
        self.chebyshev_with(hyperplane, skip_row, &[], None)
    }

    /// As [`Polytope::chebyshev`], with extra unit rows (g, h) appended, and the LP started from
    /// `anchor` (projected onto the hyperplane; the origin if `None`): a point inside or near
    /// the set saves pivots. The answer does not depend on it beyond the LP's tolerances.
    pub fn chebyshev_with(
        &self,
        hyperplane: Option<(&[f64], f64)>,
        skip_row: Option<usize>,
        extra: &[(&[f64], f64)],
        anchor: Option<&[f64]>,
    ) -> Option<(Vec<f64>, f64)> {
        with_lp_scratch(|lp| self.chebyshev_lp(hyperplane, skip_row, extra, anchor, None, lp))
            .map(|(x, r, _)| (x, r))
    }

    /// As [`Polytope::chebyshev_with`] (no extra rows), but the LP may stop at the first point
    /// whose ball radius exceeds `target`: (point, radius, whether it stopped there). A point
    /// where it stopped is not the centre; its radius is the LP's, to its tolerances.
    pub fn chebyshev_until(
        &self,
        hyperplane: Option<(&[f64], f64)>,
        skip_row: Option<usize>,
        anchor: Option<&[f64]>,
        target: f64,
    ) -> Option<(Vec<f64>, f64, bool)> {
        with_lp_scratch(|lp| self.chebyshev_lp(hyperplane, skip_row, &[], anchor, Some(target), lp))
    }

    /// The LP of [`Polytope::chebyshev_with`], built in `lp`.
    fn chebyshev_lp(
        &self,
        hyperplane: Option<(&[f64], f64)>,
        skip_row: Option<usize>,
        extra: &[(&[f64], f64)],
        anchor: Option<&[f64]>,
        target: Option<f64>,
        lp: &mut LpScratch,
    ) -> Option<(Vec<f64>, f64, bool)> {
        let d = self.dim;
        let n = d + 1;
        let LpScratch { a, b, c, start } = lp;
        let mut meq = 0;
        if let Some((normal, offset)) = hyperplane {
            a.extend_from_slice(normal);
            a.push(0.0);
            b.push(offset);
            meq = 1;
        }
        // A feasible start, so that the LP needs no phase 1: r is free, so (θ₀, r₀) with θ₀ on
        // the hyperplane (the anchor's projection) and r₀ the smallest weighted slack there is
        // feasible, unless a row parallel to the hyperplane is violated (the LP's own check of
        // the start then sends it to phase 1).
        match anchor {
            Some(p) if p.len() == d => start.extend_from_slice(p),
            _ => start.resize(d, 0.0),
        }
        if let Some((normal, offset)) = hyperplane {
            project_onto(start, normal, offset);
        }
        let theta0: &[f64] = start;
        let mut r0 = f64::INFINITY;
        let mut add = |g: &[f64], h: f64| {
            // Ball radius measured inside the hyperplane: use the in-plane part of the normal.
            let weight = hyperplane.map_or(1.0, |(normal, _)| in_plane_norm(g, normal));
            if weight > WARM_START_MIN_WEIGHT {
                r0 = r0.min((h - dot(g, theta0)) / weight);
            }
            a.extend_from_slice(g);
            a.push(weight);
            b.push(h);
        };
        for i in 0..self.rows() {
            if Some(i) != skip_row {
                add(self.row(i), self.b[i]);
            }
        }
        for (g, h) in extra {
            add(g, *h);
        }
        // No artificial cap on r: every polytope here is bounded (it contains the domain box
        // rows or is an irredundant description of a bounded set), and a large cap would widen
        // the LP's feasibility tolerance, which scales with max |b_i|.
        c.resize(n, 0.0);
        c[d] = 1.0;
        let warm = r0.is_finite() && r0 >= -WARM_START_MAX_DEPTH;
        start.push(r0);
        let start = warm.then_some(&start[..]);
        let sol = match target {
            Some(t) => lp::maximize_until(c, a, b, meq, start, t),
            None => lp::maximize_from(c, a, b, meq, start),
        };
        match sol.status {
            LpStatus::Optimal | LpStatus::Reached => {
                let r = sol.x[d];
                let mut x = sol.x;
                x.truncate(d);
                Some((x, r.max(0.0), sol.status == LpStatus::Reached))
            }
            // Only when every row is parallel to the hyperplane (e.g. a facet of a 1-D
            // polytope, which is a point): the in-plane ball is unbounded.
            LpStatus::Unbounded if sol.x.len() == n => {
                let mut x = sol.x;
                x.truncate(d);
                Some((x, f64::INFINITY, false))
            }
            _ => None,
        }
    }

    /// A point of row `row`'s hyperplane (unit rows) and the radius of the in-plane ball about
    /// it that satisfies every other row, without an LP: the projection of `anchor` and its
    /// smallest in-plane weighted slack. So a lower bound on the in-plane Chebyshev radius of
    /// [`Polytope::chebyshev`] on that hyperplane whenever it is positive (negative: the point
    /// violates a row; −∞: a row parallel to the hyperplane).
    pub fn facet_witness(&self, row: usize, anchor: &[f64]) -> (Vec<f64>, f64) {
        let normal = self.row(row);
        let mut point = anchor.to_vec();
        project_onto(&mut point, normal, self.b[row]);
        let mut radius = f64::INFINITY;
        for k in (0..self.rows()).filter(|&k| k != row) {
            let g = self.row(k);
            let slack = self.b[k] - dot(g, &point);
            radius = radius.min(in_plane_room(slack, in_plane_norm(g, normal)));
        }
        (point, radius)
    }

    /// [`Polytope::facet_witness`]'s radius for every row at once (unit rows): with the slacks
    /// s_k at `anchor` and G_ik = g_i·g_k, the projection onto row i's hyperplane leaves row k
    /// the slack s_k − s_i·G_ik over an in-plane weight √(‖g_k‖² − G_ik²), so each pair of
    /// rows costs one dot product (instead of three per ordered pair).
    pub fn facet_witness_radii(&self, anchor: &[f64]) -> Vec<f64> {
        let rows = self.rows();
        let slack: Vec<f64> = (0..rows)
            .map(|k| self.b[k] - dot(self.row(k), anchor))
            .collect();
        let norm2: Vec<f64> = (0..rows).map(|k| dot(self.row(k), self.row(k))).collect();
        let mut radius = vec![f64::INFINITY; rows];
        // Row k's bound on the witness radius of row i.
        let bound = |i: usize, k: usize, gik: f64| {
            in_plane_room(
                slack[k] - slack[i] * gik,
                (norm2[k] - gik * gik).max(0.0).sqrt(),
            )
        };
        for i in 0..rows {
            for k in i + 1..rows {
                let gik = dot(self.row(i), self.row(k));
                radius[i] = radius[i].min(bound(i, k, gik));
                radius[k] = radius[k].min(bound(k, i, gik));
            }
        }
        radius
    }

    /// The vertices of a simplex that contains the polytope: the one bounded by the p + 1 rows
    /// nearest to `center` (for the Chebyshev centre: the rows its ball touches). Any subset of
    /// the rows bounds a superset of the polytope, and p + 1 rows bound a simplex when their
    /// normals combine to zero with positive weights.
    ///
    /// With M = [G 1] (the p + 1 rows, and a column of ones: the Chebyshev LP's basis), the last
    /// row of M⁻¹ is those weights up to a positive factor, and the vertex opposite row j (the
    /// other p rows as equalities) lies on the line (θ, r) = M⁻¹h + t·M⁻¹e_j where r = 0.
    /// `None` when the rows do not bound a simplex, or (see [`SIMPLEX_MAX_REACH`] and
    /// [`SIMPLEX_MAX_INVERSE`]) not a useful or accurate one.
    pub fn enclosing_simplex(&self, center: &[f64]) -> Option<Vec<Vec<f64>>> {
        let d = self.dim;
        let n = d + 1;
        if d == 0 || self.rows() <= d {
            return None;
        }
        let slack: Vec<f64> = (0..self.rows())
            .map(|k| self.b[k] - dot(self.row(k), center))
            .collect();
        let mut order: Vec<usize> = (0..self.rows()).collect();
        order.select_nth_unstable_by(d, |&i, &j| slack[i].total_cmp(&slack[j]).then(i.cmp(&j)));
        let rows = &mut order[..n];
        rows.sort_unstable();
        let mut m = vec![0.0; n * n];
        for (r, &k) in rows.iter().enumerate() {
            m[r * n..r * n + d].copy_from_slice(self.row(k));
            m[r * n + d] = 1.0;
        }
        let mut inv = vec![0.0; n * n];
        if !lp::invert(n, &mut m, &mut inv, lp::LP_SINGULAR_TOL)
            || inv.iter().any(|v| !(v.abs() <= SIMPLEX_MAX_INVERSE))
        {
            return None;
        }
        let weights = &inv[d * n..];
        if !weights.iter().all(|&u| u > 0.0) {
            return None;
        }
        // (θ₀, r₀) = M⁻¹h: every row of the simplex at distance r₀.
        let mut point = vec![0.0; n];
        for (c, pc) in point.iter_mut().enumerate() {
            *pc = rows
                .iter()
                .enumerate()
                .map(|(r, &k)| inv[c * n + r] * self.b[k])
                .sum();
        }
        (0..n)
            .map(|j| {
                // Along column j of M⁻¹ only row j's equation changes; r reaches 0 at t.
                let t = -point[d] / inv[d * n + j];
                let v: Vec<f64> = (0..d).map(|c| point[c] + t * inv[c * n + j]).collect();
                v.iter().all(|x| x.abs() <= SIMPLEX_MAX_REACH).then_some(v)
            })
            .collect()
    }

    /// max (g·θ) over the polytope for each g of `objectives`, in order, each LP started
    /// from the previous one's vertex ([`lp::maximize_each`]); `None` where it is empty.
    pub fn supports(&self, objectives: &[&[f64]], start: Option<&[f64]>) -> Vec<Option<f64>> {
        self.supports_at(objectives, start)
            .into_iter()
            .map(|s| s.map(|(v, _)| v))
            .collect()
    }

    /// As [`Polytope::supports`], with the point where each maximum is attained (a vertex,
    /// when the LP ended at one).
    pub fn supports_at(
        &self,
        objectives: &[&[f64]],
        start: Option<&[f64]>,
    ) -> Vec<Option<(f64, Vec<f64>)>> {
        lp::maximize_each(objectives, &self.a, &self.b, start)
            .into_iter()
            .map(|sol| support_value(&sol).map(|v| (v, sol.x)))
            .collect()
    }

    /// max (g·θ) over the polytope, optionally within a hyperplane. `None` if empty. `start`, a
    /// point of the set if the caller knows one, spares the LP its phase 1.
    pub fn support(
        &self,
        g: &[f64],
        hyperplane: Option<(&[f64], f64)>,
        start: Option<&[f64]>,
    ) -> Option<f64> {
        let sol = match hyperplane {
            // The rows as they are: no copy.
            None => lp::maximize_from(g, &self.a, &self.b, 0, start),
            Some((normal, offset)) => with_lp_scratch(|lp| {
                lp.a.extend_from_slice(normal);
                lp.b.push(offset);
                lp.a.extend_from_slice(&self.a);
                lp.b.extend_from_slice(&self.b);
                lp::maximize_from(g, &lp.a, &lp.b, 1, start)
            }),
        };
        support_value(&sol)
    }
}

/// The value of a support LP: its optimum, +∞ when unbounded, `None` when the set is empty.
fn support_value(sol: &lp::LpSolution) -> Option<f64> {
    match sol.status {
        LpStatus::Optimal => Some(sol.objective),
        LpStatus::Unbounded => Some(f64::INFINITY),
        _ => None,
    }
}

/// The rows, objective and start of one LP as the Chebyshev and support LPs build them: kept per
/// thread, because the solver runs them by the hundred thousand and fresh buffers for each
/// were a tenth of its instructions (malloc, free, copies).
#[derive(Default)]
struct LpScratch {
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    start: Vec<f64>,
}

thread_local! {
    static LP_SCRATCH: RefCell<LpScratch> = RefCell::new(LpScratch::default());
}

/// Runs `f` on this thread's cleared [`LpScratch`] (on fresh buffers if it is in use).
fn with_lp_scratch<R>(f: impl FnOnce(&mut LpScratch) -> R) -> R {
    LP_SCRATCH.with(|cell| match cell.try_borrow_mut() {
        Ok(mut lp) => {
            lp.a.clear();
            lp.b.clear();
            lp.c.clear();
            lp.start.clear();
            f(&mut lp)
        }
        Err(_) => f(&mut LpScratch::default()),
    })
}

pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The in-plane room a row with `slack` at a point leaves a ball about it within a hyperplane,
/// `weight` being the norm of the row's normal within that hyperplane: a row parallel to the
/// hyperplane (weight 0) leaves all the room or none.
fn in_plane_room(slack: f64, weight: f64) -> f64 {
    if weight > 0.0 {
        slack / weight
    } else if slack >= 0.0 {
        f64::INFINITY
    } else {
        f64::NEG_INFINITY
    }
}

/// Moves θ along the unit `normal` onto the hyperplane `normal · θ = offset`.
pub fn project_onto(theta: &mut [f64], normal: &[f64], offset: f64) {
    let shift = offset - dot(normal, theta);
    for (t, n) in theta.iter_mut().zip(normal) {
        *t += shift * n;
    }
}

/// The norm of g's part within the hyperplane of unit `normal`: the change of g·θ per unit of
/// in-plane distance, the weight of a row in an in-plane ball.
fn in_plane_norm(g: &[f64], normal: &[f64]) -> f64 {
    let s = dot(g, normal);
    (dot(g, g) - s * s).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// The box [−1, 1]³ cut by `cuts` random unit rows at random offsets in (0.1, 1).
    fn random_polytope(rng: &mut SplitMix64, cuts: usize) -> Polytope {
        let mut poly = Polytope::from_box(&[-1.0; 3], &[1.0; 3]);
        for _ in 0..cuts {
            let g: Vec<f64> = (0..3).map(|_| rng.range(-1.0, 1.0)).collect();
            let norm = dot(&g, &g).sqrt();
            let g: Vec<f64> = g.iter().map(|v| v / norm).collect();
            poly.push(&g, rng.range(0.1, 1.0));
        }
        poly
    }

    #[test]
    fn facet_witness_is_a_point_of_the_facet_within_its_chebyshev_radius() {
        let mut rng = SplitMix64::new(0xface7);
        let (mut proved, mut tried) = (0, 0);
        for _ in 0..200 {
            let poly = random_polytope(&mut rng, 6);
            let (center, _) = poly.chebyshev(None, None).expect("contains a ball about 0");
            for row in 0..poly.rows() {
                tried += 1;
                let (point, radius) = poly.facet_witness(row, &center);
                let normal = poly.row(row);
                assert!((dot(normal, &point) - poly.b[row]).abs() <= 1e-12);
                if !(radius > 0.0) {
                    continue;
                }
                proved += 1;
                // Never more than the LP's in-plane radius on the same hyperplane.
                let (_, lp_radius) = poly
                    .chebyshev(Some((normal, poly.b[row])), Some(row))
                    .expect("the witness is a point of the facet");
                assert!(radius <= lp_radius + 1e-9, "{radius} > {lp_radius}");
                // Every point of the in-plane ball satisfies the other rows.
                for _ in 0..20 {
                    let v: Vec<f64> = (0..3).map(|_| rng.range(-1.0, 1.0)).collect();
                    let s = dot(&v, normal);
                    let v: Vec<f64> = v.iter().zip(normal).map(|(x, n)| x - s * n).collect();
                    let len = dot(&v, &v).sqrt();
                    let q: Vec<f64> = point
                        .iter()
                        .zip(&v)
                        .map(|(p, x)| p + radius * x / len)
                        .collect();
                    for k in (0..poly.rows()).filter(|&k| k != row) {
                        assert!(dot(poly.row(k), &q) <= poly.b[k] + 1e-12);
                    }
                }
            }
        }
        // The shortcut matters only if it proves facets often enough.
        assert!(proved * 4 > tried, "{proved} of {tried}");
    }

    /// The radii of all rows at once are the radii of one row at a time.
    #[test]
    fn facet_witness_radii_agree_with_facet_witness() {
        let mut rng = SplitMix64::new(0x4ad11);
        for _ in 0..100 {
            let mut poly = random_polytope(&mut rng, 8);
            // A row parallel to another, beyond and in front of it: ±∞ cases.
            poly.push(&[1.0, 0.0, 0.0], 2.0);
            let anchor: Vec<f64> = (0..3).map(|_| rng.range(-0.5, 0.5)).collect();
            let radii = poly.facet_witness_radii(&anchor);
            for (row, &radius) in radii.iter().enumerate() {
                let (_, one) = poly.facet_witness(row, &anchor);
                assert!(
                    radius == one || (radius - one).abs() <= 1e-12 * (1.0 + one.abs()),
                    "row {row}: {radius} vs {one}"
                );
            }
        }
    }

    /// Every support of the polytope is reached by a vertex of its enclosing simplex (the
    /// simplex contains it), and the simplex is found on almost every random polytope.
    #[test]
    fn enclosing_simplex_contains_the_polytope() {
        let mut rng = SplitMix64::new(0x51e7);
        let mut found = 0;
        for _ in 0..200 {
            let poly = random_polytope(&mut rng, 6);
            let (center, _) = poly.chebyshev(None, None).expect("contains a ball about 0");
            let Some(simplex) = poly.enclosing_simplex(&center) else {
                continue;
            };
            found += 1;
            assert_eq!(simplex.len(), 4);
            for _ in 0..20 {
                let g: Vec<f64> = (0..3).map(|_| rng.range(-1.0, 1.0)).collect();
                let support = poly.support(&g, None, Some(&center)).expect("bounded");
                let reach = simplex.iter().map(|v| dot(&g, v)).fold(f64::MIN, f64::max);
                assert!(support <= reach + 1e-9, "{support} > {reach}");
            }
        }
        assert!(found > 180, "{found} of 200");
        // Rows that cannot bound a simplex (a slab: opposite normals only): none.
        let mut slab = Polytope::new(2);
        for h in [1.0, 2.0, 3.0] {
            slab.push(&[1.0, 0.0], h);
            slab.push(&[-1.0, 0.0], h);
        }
        assert!(slab.enclosing_simplex(&[0.0, 0.0]).is_none());
    }

    #[test]
    fn retain_rows_keeps_the_chosen_rows_in_order() {
        let mut poly = Polytope::from_box(&[-1.0, -2.0], &[3.0, 4.0]);
        let kept = poly.retain_rows(|i, g, h| i != 1 && g[1] + h != 5.0);
        // Rows: (e₁, 3), (−e₁, 1), (e₂, 4), (−e₂, 2); row 1 by index, row 2 by content.
        assert_eq!(kept, vec![true, false, false, true]);
        assert_eq!(poly.rows(), 2);
        assert_eq!((poly.row(0), poly.b[0]), (&[1.0, 0.0][..], 3.0));
        assert_eq!((poly.row(1), poly.b[1]), (&[0.0, -1.0][..], 2.0));
        assert_eq!(poly.a.len(), 4);
    }

    #[test]
    fn facet_witness_is_minus_infinity_behind_a_parallel_row() {
        // θ₁ = 1 lies beyond θ₁ ≤ 0.5, a row parallel to it: that facet is empty.
        let mut poly = Polytope::from_box(&[-1.0; 2], &[1.0; 2]);
        poly.push(&[1.0, 0.0], 0.5);
        assert_eq!(poly.facet_witness(0, &[0.0, 0.0]).1, f64::NEG_INFINITY);
        // The opposite side, θ₁ = −1, is a facet of in-plane radius 1 about (−1, 0).
        let (point, radius) = poly.facet_witness(1, &[0.0, 0.0]);
        assert_eq!((point, radius), (vec![-1.0, 0.0], 1.0));
    }
}
