//! Pieces of the parameter box for a sharded exploration of one mpQP.
//!
//! Shard k of N explores the regions that meet slab k of the feasible parameter set: the set's
//! extent along one axis of the unit-scaled θ̃ cut into N slabs of equal width. The axis is the
//! one along which the first region (the one at the feasible set's centre, which every shard
//! finds) is narrowest relative to the set: along an axis the regions do not vary with (a
//! parameter the constraints hardly involve), every region would span every slab. The cut
//! depends on the prepared problem and N alone, so every shard computes the same slabs. A
//! region is always computed whole; one that straddles a cut is met, and covered, by the shards
//! on both sides (the merge keeps it once).

use super::prepare::Prepared;
use super::region::CriticalRegion;

/// A region is explored by a shard when its intersection with the shard's slab holds a ball of
/// this radius (unit-scaled θ̃). A region meeting the slab in less lies, by convexity, mostly
/// beyond the cut and is explored by the neighbouring shard, whose slab holds a ball of at
/// least half its own Chebyshev radius (≥ `min_radius` / 2, far above this).
pub const PIECE_MEET_RADIUS: f64 = 1e-9;

/// Slab `lo ≤ θ̃[axis] ≤ hi` (an end slab is open towards the box's face).
#[derive(Clone, Debug, PartialEq)]
pub struct Slab {
    pub axis: usize,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
}

impl Slab {
    /// The slab's rows as unit rows (g, h), g·θ̃ ≤ h.
    pub fn rows(&self, p: usize) -> Vec<(Vec<f64>, f64)> {
        let unit = |s: f64| {
            let mut g = vec![0.0; p];
            g[self.axis] = s;
            g
        };
        let mut rows = Vec::new();
        if let Some(lo) = self.lo {
            rows.push((unit(-1.0), -lo));
        }
        if let Some(hi) = self.hi {
            rows.push((unit(1.0), hi));
        }
        rows
    }

    /// Whether θ̃ lies in the closed slab.
    fn contains(&self, theta: &[f64]) -> bool {
        let v = theta[self.axis];
        self.lo.is_none_or(|lo| v >= lo) && self.hi.is_none_or(|hi| v <= hi)
    }

    /// Whether `region` meets the slab in a ball of [`PIECE_MEET_RADIUS`]: at once when its
    /// Chebyshev centre lies in the slab (half its ball does), otherwise by one LP.
    pub fn meets(&self, region: &CriticalRegion) -> bool {
        if self.contains(&region.center) {
            return true;
        }
        let rows = self.rows(region.poly.dim);
        let extra: Vec<(&[f64], f64)> = rows.iter().map(|(g, h)| (g.as_slice(), *h)).collect();
        region
            .poly
            .chebyshev_with(None, None, &extra, Some(&region.center))
            .is_some_and(|(_, r)| r > PIECE_MEET_RADIUS)
    }
}

impl Slab {
    /// Whether facet `j` of `region` meets the slab in an in-plane ball of
    /// [`PIECE_MEET_RADIUS`]: at once when the facet's known point lies in the slab (half its
    /// in-plane ball does, or all of it when the facet is parallel to the cuts), otherwise by one
    /// LP within the facet's hyperplane.
    pub fn meets_facet(&self, region: &CriticalRegion, j: usize) -> bool {
        let facet = &region.facets[j];
        if self.contains(&facet.point) {
            return true;
        }
        let rows = self.rows(region.poly.dim);
        let extra: Vec<(&[f64], f64)> = rows.iter().map(|(g, h)| (g.as_slice(), *h)).collect();
        let plane = Some((region.poly.row(j), region.poly.b[j]));
        region
            .poly
            .chebyshev_with(plane, Some(j), &extra, Some(&facet.point))
            .is_some_and(|(_, r)| r > PIECE_MEET_RADIUS)
    }
}

/// The rows of the lifted feasible set {(w, θ̃, r): A w − B θ̃ + ‖(1, B_i)‖ r ≤ b, θ̃ ∈ Θ
/// (and `extra` θ̃-rows) with margin r}, row-major over the nw + p + 1 variables, with the cap
/// r ≤ 1: its largest r is the radius of the largest ball in the feasible set's lifting.
pub(super) fn lifted_rows(prep: &Prepared, extra: &[(Vec<f64>, f64)]) -> (Vec<f64>, Vec<f64>) {
    let (nw, p) = (prep.nw, prep.p);
    let nv = nw + p + 1;
    let mut a = Vec::new();
    let mut b = Vec::new();
    for i in 0..prep.m() {
        for c in 0..nw {
            a.push(prep.a[(i, c)]);
        }
        let mut bt_norm = 0.0;
        for c in 0..p {
            a.push(-prep.b_theta[(i, c)]);
            bt_norm += prep.b_theta[(i, c)].powi(2);
        }
        a.push((1.0 + bt_norm).sqrt());
        b.push(prep.b[i]);
    }
    let theta_rows = (0..prep.theta_set.rows())
        .map(|i| (prep.theta_set.row(i), prep.theta_set.b[i]))
        .chain(extra.iter().map(|(g, h)| (g.as_slice(), *h)));
    for (g, h) in theta_rows {
        a.extend(std::iter::repeat_n(0.0, nw));
        a.extend_from_slice(g);
        a.push(1.0);
        b.push(h);
    }
    let mut cap = vec![0.0; nv];
    cap[nv - 1] = 1.0;
    a.extend_from_slice(&cap);
    b.push(1.0);
    (a, b)
}

/// The `count` slabs of the feasible parameter set, cut along the axis where `first` is
/// narrowest relative to the set (see the module's description), or `None` when an extent LP
/// fails.
pub fn slabs(prep: &Prepared, count: usize, first: &CriticalRegion) -> Option<Vec<Slab>> {
    let (nw, p) = (prep.nw, prep.p);
    let nv = nw + p + 1;
    let (mut a, mut b) = lifted_rows(prep, &[]);
    // r ≥ 0: the extent of the set itself, not of a set loosened by a negative margin.
    let mut floor = vec![0.0; nv];
    floor[nv - 1] = -1.0;
    a.extend_from_slice(&floor);
    b.push(0.0);
    let mut directions = vec![0.0; 2 * p * p];
    for d in 0..p {
        directions[d * p + d] = 1.0;
        directions[(p + d) * p + d] = -1.0;
    }
    let objectives: Vec<&[f64]> = directions.chunks_exact(p).collect();
    let reach = first.poly.supports(&objectives, Some(&first.center));
    // (axis, the first region's share of the set's extent, the extent)
    let mut narrowest: Option<(usize, f64, f64, f64)> = None;
    for axis in 0..p {
        let mut ends = [0.0; 2];
        for (end, sign) in ends.iter_mut().zip([1.0, -1.0]) {
            let mut c = vec![0.0; nv];
            c[nw + axis] = sign;
            let sol = crate::lp::maximize(&c, &a, &b, 0);
            if sol.status != crate::lp::LpStatus::Optimal {
                return None;
            }
            *end = sol.x[nw + axis];
        }
        let (hi, lo) = (ends[0], ends[1]);
        let (rhi, rlo) = (reach[axis]?, -reach[p + axis]?);
        let share = if hi > lo {
            (rhi - rlo) / (hi - lo)
        } else {
            1.0
        };
        if narrowest.is_none_or(|(_, s, _, _)| share < s) {
            narrowest = Some((axis, share, lo, hi));
        }
    }
    let (axis, _, lo, hi) = narrowest?;
    let width = (hi - lo) / count as f64;
    let cut = |k: usize| lo + width * k as f64;
    Some(
        (0..count)
            .map(|k| Slab {
                axis,
                lo: (k > 0).then(|| cut(k)),
                hi: (k + 1 < count).then(|| cut(k + 1)),
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_slabs_are_open_and_rows_match_the_bounds() {
        let s = Slab {
            axis: 1,
            lo: Some(-0.5),
            hi: None,
        };
        assert_eq!(s.rows(3), vec![(vec![0.0, -1.0, 0.0], 0.5)]);
        assert!(s.contains(&[9.0, -0.5, 9.0]));
        assert!(!s.contains(&[0.0, -0.6, 0.0]));
        let whole = Slab {
            axis: 0,
            lo: None,
            hi: None,
        };
        assert!(whole.rows(2).is_empty());
    }
}
