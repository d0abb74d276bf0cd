//! Vertex sets of polytopes in the scaled box, kept by double description: every vertex with
//! the set of rows tight at it. They let the tree builder decide exactly, without an LP, which
//! sides of a hyperplane a region ∩ cell reaches (the extreme values of a linear function over a
//! polytope are at its vertices), cut a region by a split, and find a leaf's checks.
//!
//! A cut keeps the vertices on the kept side and adds the crossing points of the edges that the
//! hyperplane cuts. Two vertices span an edge when the rows tight at both leave one degree of
//! freedom; that is decided from the tight sets alone (no rank computation): for two simple
//! vertices (exactly `p` tight rows) when they share `p − 1`, otherwise when no third vertex is
//! tight on every row they share (the smallest face holding both holds no other vertex).

/// A vertex this close to a cutting hyperplane (scaled box) lies on it: it is kept on both sides
/// and the hyperplane joins its tight rows. Far below the tree's extent tolerance, so that a
/// region is never cut where the builder says it does not reach.
pub const ON_TOLERANCE: f64 = 1e-12;

/// A vertex set that grows beyond this many vertices is given up (the caller falls back to its
/// LPs): the cuts cost the product of the vertex counts on either side.
pub const MAX_VERTICES: usize = 4096;

/// The vertices of a bounded polytope in R^p, each with the set of local rows tight at it.
/// Local rows are numbered in the order they were added (the box faces first).
#[derive(Clone, Debug)]
pub struct VertexSet {
    p: usize,
    /// Words of 64 bits per vertex in `tight`.
    words: usize,
    rows: usize,
    /// The caller's label of each local row ([`BOX_FACE`] for the box's faces).
    labels: Vec<u32>,
    points: Vec<f64>,
    tight: Vec<u64>,
}

/// The label of the box faces a vertex set starts from.
pub const BOX_FACE: u32 = u32::MAX;

impl VertexSet {
    /// The box `lo ≤ x ≤ hi` (every `lo[i] < hi[i]`): 2^p vertices; local row `2i` is the face
    /// `x_i = lo_i`, row `2i + 1` the face `x_i = hi_i`. `None` when 2^p exceeds
    /// [`MAX_VERTICES`].
    pub fn from_box(lo: &[f64], hi: &[f64]) -> Option<Self> {
        let p = lo.len();
        if p == 0 || p >= 32 || (1usize << p) > MAX_VERTICES {
            return None;
        }
        let rows = 2 * p;
        let words = rows.div_ceil(64);
        let n = 1usize << p;
        let mut points = Vec::with_capacity(n * p);
        let mut tight = vec![0u64; n * words];
        for k in 0..n {
            for i in 0..p {
                let upper = k >> i & 1 == 1;
                points.push(if upper { hi[i] } else { lo[i] });
                let bit = 2 * i + usize::from(upper);
                tight[k * words + bit / 64] |= 1 << (bit % 64);
            }
        }
        Some(Self {
            p,
            words,
            rows,
            labels: vec![BOX_FACE; rows],
            points,
            tight,
        })
    }

    pub fn len(&self) -> usize {
        self.points.len() / self.p.max(1)
    }

    /// The vertices, one slice of length p each.
    pub fn points(&self) -> impl Iterator<Item = &[f64]> {
        self.points.chunks_exact(self.p)
    }

    /// max and min of `n·x − o` over the vertices (over the polytope).
    pub fn range(&self, n: &[f64], o: f64) -> (f64, f64) {
        let mut hi = f64::NEG_INFINITY;
        let mut lo = f64::INFINITY;
        for x in self.points() {
            let d = dot(n, x) - o;
            hi = hi.max(d);
            lo = lo.min(d);
        }
        (lo, hi)
    }

    /// The bounding box of the vertices (of the polytope).
    pub fn bounding_box(&self) -> (Vec<f64>, Vec<f64>) {
        let mut lo = vec![f64::INFINITY; self.p];
        let mut hi = vec![f64::NEG_INFINITY; self.p];
        for x in self.points() {
            for i in 0..self.p {
                lo[i] = lo[i].min(x[i]);
                hi[i] = hi[i].max(x[i]);
            }
        }
        (lo, hi)
    }

    /// The labels of the rows that are facets: rows tight on some vertex whose set of tight
    /// vertices lies in no other row's (a face below a facet lies in that facet's row, and every
    /// facet is some row's). Decided from the tight sets alone; a vertex within
    /// [`ON_TOLERANCE`] of a row counts as tight on it for its own row's set, so that a vertex
    /// set rounded off a row keeps that row rather than drops it.
    pub fn facet_labels(&self, rows: &[(Vec<f64>, f64)]) -> Vec<u32> {
        let nv = self.len();
        let vw = nv.div_ceil(64);
        let on = |k: usize| -> Vec<u64> {
            let mut set = vec![0u64; vw];
            for v in 0..nv {
                if self.bits(v)[k / 64] >> (k % 64) & 1 == 1 {
                    set[v / 64] |= 1 << (v % 64);
                }
            }
            set
        };
        let marked: Vec<Vec<u64>> = (0..self.rows).map(on).collect();
        let mut facets = Vec::new();
        for k in 0..self.rows {
            let mut own = marked[k].clone();
            if let Some((n, o)) = rows.get(self.labels[k] as usize) {
                for (v, x) in self.points().enumerate() {
                    if (dot(n, x) - o).abs() <= ON_TOLERANCE {
                        own[v / 64] |= 1 << (v % 64);
                    }
                }
            }
            if own.iter().all(|w| *w == 0) {
                continue;
            }
            let below_another = (0..self.rows).any(|j| {
                j != k && own.iter().zip(&marked[j]).all(|(a, b)| a & b == *a) && own != marked[j]
            });
            if !below_another {
                facets.push(self.labels[k]);
            }
        }
        facets.sort_unstable();
        facets.dedup();
        facets
    }

    fn bits(&self, k: usize) -> &[u64] {
        &self.tight[k * self.words..(k + 1) * self.words]
    }

    /// The two halves `{n·x ≤ o}` and `{n·x ≥ o}`, labelled `label` where the hyperplane cuts
    /// the polytope; `None` for a half that holds no vertex beyond [`ON_TOLERANCE`], the whole
    /// set (without the row) for the other one then. `Err` when a half would exceed
    /// [`MAX_VERTICES`]: the caller cannot continue exactly.
    #[allow(clippy::type_complexity)]
    pub fn split(&self, n: &[f64], o: f64, label: u32) -> Result<(Option<Self>, Option<Self>), ()> {
        let p = self.p;
        let nv = self.len();
        let d: Vec<f64> = self.points().map(|x| dot(n, x) - o).collect();
        let below: Vec<usize> = (0..nv).filter(|&k| d[k] < -ON_TOLERANCE).collect();
        let above: Vec<usize> = (0..nv).filter(|&k| d[k] > ON_TOLERANCE).collect();
        // A hyperplane that cuts nothing off one side leaves the polytope whole on the other,
        // without the new row: a row tight on a face only would make its vertices degenerate
        // (the slow edge test).
        if above.is_empty() {
            return Ok((Some(self.clone()), None));
        }
        if below.is_empty() {
            return Ok((None, Some(self.clone())));
        }
        let on: Vec<usize> = (0..nv).filter(|&k| d[k].abs() <= ON_TOLERANCE).collect();
        let rows = self.rows + 1;
        let words = rows.div_ceil(64);
        let new_bit = self.rows;
        let degree: Vec<u32> = (0..nv)
            .map(|k| self.bits(k).iter().map(|w| w.count_ones()).sum())
            .collect();
        // Crossing points of the cut edges, shared by both halves.
        let mut crossing_points: Vec<f64> = Vec::new();
        let mut crossing_tight: Vec<u64> = Vec::new();
        let mut shared = vec![0u64; self.words];
        for &i in &above {
            for &j in &below {
                let mut count = 0;
                for (s, (a, b)) in shared.iter_mut().zip(self.bits(i).iter().zip(self.bits(j))) {
                    *s = a & b;
                    count += s.count_ones();
                }
                if (count as usize) + 1 < p {
                    continue;
                }
                let simple = degree[i] as usize == p && degree[j] as usize == p;
                let edge = if simple {
                    count as usize == p - 1
                } else {
                    !(0..nv).any(|k| {
                        k != i
                            && k != j
                            && shared.iter().zip(self.bits(k)).all(|(s, t)| s & t == *s)
                    })
                };
                if !edge {
                    continue;
                }
                let t = d[i] / (d[i] - d[j]);
                let (xi, xj) = (
                    &self.points[i * p..(i + 1) * p],
                    &self.points[j * p..(j + 1) * p],
                );
                crossing_points.extend(xi.iter().zip(xj).map(|(a, b)| a + t * (b - a)));
                let start = crossing_tight.len();
                crossing_tight.extend_from_slice(&shared);
                crossing_tight.resize(start + words, 0);
                crossing_tight[start + new_bit / 64] |= 1 << (new_bit % 64);
                if (crossing_points.len() / p) + below.len().max(above.len()) + on.len()
                    > MAX_VERTICES
                {
                    return Err(());
                }
            }
        }
        let half = |side: &[usize]| -> Option<Self> {
            if side.is_empty() {
                return None;
            }
            let count = side.len() + on.len() + crossing_points.len() / p;
            let mut points = Vec::with_capacity(count * p);
            let mut tight = Vec::with_capacity(count * words);
            for (&k, is_on) in side
                .iter()
                .map(|k| (k, false))
                .chain(on.iter().map(|k| (k, true)))
            {
                points.extend_from_slice(&self.points[k * p..(k + 1) * p]);
                let start = tight.len();
                tight.extend_from_slice(self.bits(k));
                tight.resize(start + words, 0);
                if is_on {
                    tight[start + new_bit / 64] |= 1 << (new_bit % 64);
                }
            }
            points.extend_from_slice(&crossing_points);
            tight.extend_from_slice(&crossing_tight);
            let mut labels = self.labels.clone();
            labels.push(label);
            Some(Self {
                p,
                words,
                rows,
                labels,
                points,
                tight,
            })
        };
        Ok((half(&below), half(&above)))
    }

    /// The half `{n·x ≤ o}`: `Ok(None)` when empty, `Err` beyond [`MAX_VERTICES`].
    pub fn cut(&self, n: &[f64], o: f64, label: u32) -> Result<Option<Self>, ()> {
        Ok(self.split(n, o, label)?.0)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box(p: usize) -> VertexSet {
        VertexSet::from_box(&vec![-1.0; p], &vec![1.0; p]).unwrap()
    }

    fn sorted(v: &VertexSet) -> Vec<Vec<i64>> {
        let mut pts: Vec<Vec<i64>> = v
            .points()
            .map(|x| x.iter().map(|c| (c * 1e9).round() as i64).collect())
            .collect();
        pts.sort();
        pts
    }

    #[test]
    fn a_diagonal_cut_of_the_cube_keeps_the_right_vertices() {
        // x + y + z ≤ 0 cuts the cube [−1, 1]³ through a hexagon.
        let cube = unit_box(3);
        let (below, above) = cube.split(&[1.0, 1.0, 1.0], 0.0, 0).unwrap();
        let (below, above) = (below.unwrap(), above.unwrap());
        // 4 cube vertices (sum −3, −1 ×3) + 6 hexagon vertices below; the same above.
        assert_eq!(below.len(), 10);
        assert_eq!(above.len(), 10);
        let hexagon = [
            [1.0, -1.0, 0.0],
            [1.0, 0.0, -1.0],
            [-1.0, 1.0, 0.0],
            [0.0, 1.0, -1.0],
            [-1.0, 0.0, 1.0],
            [0.0, -1.0, 1.0],
        ];
        for h in hexagon {
            assert!(below
                .points()
                .any(|x| x.iter().zip(h).all(|(a, b)| (a - b).abs() < 1e-12)));
        }
        assert_eq!(below.range(&[1.0, 1.0, 1.0], 0.0).1.max(0.0), 0.0);
    }

    #[test]
    fn cuts_through_vertices_keep_them_on_both_sides() {
        // x ≤ y passes through the cube's vertices with x = y: no vertex is duplicated.
        let cube = unit_box(3);
        let (below, above) = cube.split(&[1.0, -1.0, 0.0], 0.0, 0).unwrap();
        let (below, above) = (below.unwrap(), above.unwrap());
        // Below: the 4 vertices with x = y, the 2 with x < y: a triangular prism.
        assert_eq!(below.len(), 6);
        assert_eq!(above.len(), 6);
        // Cutting the prism again by x ≥ y leaves only the flat face: no half.
        assert!(below.cut(&[-1.0, 1.0, 0.0], 0.0, 0).unwrap().is_none());
    }

    #[test]
    fn a_simplex_carved_from_the_box_has_its_vertices() {
        // x_i ≥ −1 (box), Σ x_i ≤ −p + 1: the simplex with vertices −1 and −1 + e_i.
        for p in 2..=6 {
            let mut v = unit_box(p);
            v = v.cut(&vec![1.0; p], -(p as f64) + 1.0, 0).unwrap().unwrap();
            assert_eq!(v.len(), p + 1, "p = {p}");
            let mut expected = vec![vec![-1_000_000_000i64; p]];
            for i in 0..p {
                let mut e = vec![-1_000_000_000i64; p];
                e[i] = 0;
                expected.push(e);
            }
            expected.sort();
            assert_eq!(sorted(&v), expected);
        }
    }

    #[test]
    fn facets_are_told_from_lower_faces_by_the_tight_sets() {
        // The square [−1, 1]² cut by x + y ≤ 1 (label 0, a facet), then by x ≤ 1 (label 1: a
        // face already, cuts nothing, not added) and by x + y ≤ 2 (label 2: redundant, touches
        // nothing) and x − y ≤ 2 (label 3: touches the corner (1, −1) only, a vertex).
        let rows = [
            (vec![1.0, 1.0], 1.0),
            (vec![1.0, 0.0], 1.0),
            (vec![1.0, 1.0], 2.0),
            (vec![1.0, -1.0], 2.0),
        ];
        let mut v = unit_box(2);
        for (label, (n, o)) in rows.iter().enumerate() {
            v = v.cut(n, *o, label as u32).unwrap().unwrap();
        }
        assert_eq!(v.len(), 5);
        // The box faces are labelled BOX_FACE; of the rows only the diagonal is a facet.
        assert_eq!(v.facet_labels(&rows), vec![0, BOX_FACE]);
        // A cut through the corner (1, −1) along x − y ≤ 2 − ε would make label 3 a facet.
        let w = v.cut(&[1.0, -1.0], 1.5, 3).unwrap().unwrap();
        assert_eq!(w.facet_labels(&rows), vec![0, 3, BOX_FACE]);
    }

    #[test]
    fn degenerate_vertices_are_cut_exactly() {
        // The pyramid over the square [−1, 1]² with apex (0, 0, 1): the apex has four tight
        // rows in R³. Cutting it by z ≤ 1/2 gives a frustum of 8 vertices.
        let mut v = unit_box(3);
        for (a, b) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
            // a·x + b·y + z/2 ≤ 1/2... the four slanted faces through the apex and a base edge.
            v = v.cut(&[a, b, 0.5], 0.5, 0).unwrap().unwrap();
        }
        assert_eq!(v.len(), 5, "square base and apex");
        let frustum = v.cut(&[0.0, 0.0, 1.0], 0.0, 1).unwrap().unwrap();
        assert_eq!(frustum.len(), 8);
        let top = frustum.points().filter(|x| x[2].abs() <= 1e-12).count();
        assert_eq!(top, 4);
    }
}
