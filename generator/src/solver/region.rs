//! One critical region from its active set, in the explorer's scaled coordinates.
//!
//! For an active set S with linearly independent rows (LICQ), the KKT conditions give
//! λ_S(θ̃) = Λθ̃ + λ₀ and w(θ̃) = Kθ̃ + k; the region is {λ_S ≥ 0, A_j w(θ̃) ≤ b_j + B_jθ̃ (j ∉ S),
//! θ̃ ∈ Θ}. [`candidate`] builds those rows (cheap linear algebra only); [`finish`] removes
//! redundant rows and finds the Chebyshev ball and every facet's in-plane Chebyshev ball (LPs).

use nalgebra::{DMatrix, DVector};

use crate::polytope::{dot, normalise_row_into, project_onto, Polytope, UnitRow};

use super::prepare::Prepared;
use super::Tolerances;

/// Where a region row comes from; tells the explorer which neighbour to try first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RowKind {
    /// Inactive constraint j reaching its bound: the neighbour adds j.
    Primal(usize),
    /// Multiplier of active constraint i reaching zero: the neighbour drops i.
    Dual(usize),
    /// A row of the parameter set Θ (domain box or θ-only constraint): boundary.
    Theta,
}

/// Solver-side data shared by every region: H⁻¹ and the unconstrained optimiser's pieces.
#[derive(Clone, Debug)]
pub struct Kkt {
    pub hinv: DMatrix<f64>,
    /// H⁻¹ f and H⁻¹ F.
    pub u0: DVector<f64>,
    pub uu: DMatrix<f64>,
}

impl Kkt {
    pub fn new(prep: &Prepared) -> Self {
        let nw = prep.nw;
        let hinv = if nw == 0 {
            DMatrix::zeros(0, 0)
        } else {
            let chol = nalgebra::Cholesky::new(prep.h.clone()).expect("checked in prepare");
            chol.inverse()
        };
        let u0 = &hinv * &prep.f;
        let uu = &hinv * &prep.f_theta;
        Self { hinv, u0, uu }
    }
}

/// Rows of a candidate region before redundancy removal.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub active: Vec<usize>,
    pub poly: Polytope,
    pub kinds: Vec<RowKind>,
    pub w_gain: DMatrix<f64>,
    pub w_offset: DVector<f64>,
}

/// A finished full-dimensional critical region.
#[derive(Clone, Debug)]
pub struct CriticalRegion {
    pub active: Vec<usize>,
    /// Irredundant unit rows in θ̃.
    pub poly: Polytope,
    pub kinds: Vec<RowKind>,
    /// A point of each row's facet and the in-plane radius of a ball about it inside the facet.
    pub facets: Vec<FacetPoint>,
    pub center: Vec<f64>,
    pub radius: f64,
    pub w_gain: DMatrix<f64>,
    pub w_offset: DVector<f64>,
}

/// Whether the rows S are linearly independent in the H-metric (LICQ), judged by the singular
/// values of L⁻¹A_Sᵀ.
pub fn licq(prep: &Prepared, active: &[usize], tol: &Tolerances) -> bool {
    let k = active.len();
    if k == 0 {
        return true;
    }
    if k > prep.nw {
        return false;
    }
    let a_s = DMatrix::from_fn(k, prep.nw, |r, c| prep.a[(active[r], c)]);
    let v = match prep.l.solve_lower_triangular(&a_s.transpose()) {
        Some(v) => v,
        None => return false,
    };
    let sv = v.singular_values();
    let (lo, hi) = (sv.min(), sv.max());
    hi > 0.0 && lo >= tol.licq * hi
}

/// The rows of CR_S, or `None` if S violates LICQ or a row is empty everywhere.
pub fn candidate(
    prep: &Prepared,
    kkt: &Kkt,
    active: &[usize],
    tol: &Tolerances,
) -> Option<Candidate> {
    let p = prep.p;
    let k = active.len();
    if !licq(prep, active, tol) {
        return None;
    }
    let (w_gain, w_offset, lam_gain, lam_offset) = if k == 0 {
        (
            -kkt.uu.clone(),
            -kkt.u0.clone(),
            DMatrix::zeros(0, p),
            DVector::zeros(0),
        )
    } else {
        let a_s = DMatrix::from_fn(k, prep.nw, |r, c| prep.a[(active[r], c)]);
        let b_s = DVector::from_fn(k, |r, _| prep.b[active[r]]);
        let bt_s = DMatrix::from_fn(k, p, |r, c| prep.b_theta[(active[r], c)]);
        let hinv_at = &kkt.hinv * a_s.transpose();
        let m = &a_s * &hinv_at;
        let m = (&m + m.transpose()) * 0.5;
        let chol = nalgebra::Cholesky::new(m)?;
        let lam_gain = -chol.solve(&(&bt_s + &a_s * &kkt.uu));
        let lam_offset = -chol.solve(&(&b_s + &a_s * &kkt.u0));
        let w_gain = -&kkt.uu - &hinv_at * &lam_gain;
        let w_offset = -&kkt.u0 - &hinv_at * &lam_offset;
        (w_gain, w_offset, lam_gain, lam_offset)
    };
    let mut poly = Polytope::new(p);
    let mut kinds = Vec::new();
    // One buffer for the row being built and one for its unit normal: a candidate has m + 2p
    // rows and the explorer builds thousands of candidates.
    let mut unit = Vec::with_capacity(p);
    let mut g = Vec::with_capacity(p);
    let mut push = |g: &[f64], h: f64, kind: RowKind, poly: &mut Polytope| -> bool {
        match normalise_row_into(g, h, tol.feasibility, &mut unit) {
            UnitRow::Offset(h) => {
                if poly.find_row(&unit, h).is_none() {
                    poly.push(&unit, h);
                    kinds.push(kind);
                }
                true
            }
            UnitRow::AlwaysTrue => true,
            UnitRow::Empty => false,
        }
    };
    for i in 0..prep.theta_set.rows() {
        push(
            prep.theta_set.row(i),
            prep.theta_set.b[i],
            RowKind::Theta,
            &mut poly,
        );
    }
    for (r, &i) in active.iter().enumerate() {
        // −λ_i(θ̃) ≤ 0.
        g.clear();
        g.extend(lam_gain.row(r).iter().map(|v| -v));
        if !push(&g, lam_offset[r], RowKind::Dual(i), &mut poly) {
            return None;
        }
    }
    let mut next = 0;
    for j in 0..prep.m() {
        if next < k && active[next] == j {
            next += 1;
            continue;
        }
        // A_j (Kθ̃ + k) ≤ b_j + B_j θ̃.
        let aj = prep.a.row(j);
        g.clear();
        g.extend((0..p).map(|c| (aj * w_gain.column(c))[0] - prep.b_theta[(j, c)]));
        let h = prep.b[j] - (aj * &w_offset)[0];
        if !push(&g, h, RowKind::Primal(j), &mut poly) {
            return None;
        }
    }
    Some(Candidate {
        active: active.to_vec(),
        poly,
        kinds,
        w_gain,
        w_offset,
    })
}

/// A point of a facet (on the row's hyperplane) and the radius of an in-plane ball about it
/// that satisfies every other row.
#[derive(Clone, Debug)]
pub struct FacetPoint {
    pub point: Vec<f64>,
    pub radius: f64,
    /// The facet's in-plane Chebyshev centre (an LP). Otherwise a witness
    /// ([`Polytope::facet_witness`]): enough to prove the row a facet and to step across it,
    /// with [`WITNESS_STEPS`] first steps of room; the explorer computes the centre when the
    /// one-constraint neighbour does not cover the facet from there.
    pub centred: bool,
}

/// In-plane room, in first outward steps ([`Tolerances::step`]), a witness of a facet that is
/// stepped across must have: the first step from a point is min(step, ½·radius), so with two
/// steps of room the witness is stepped from as far as the centre would be.
pub const WITNESS_STEPS: f64 = 2.0;

/// The in-plane room a witness must have to prove a row a facet: a row of Θ is never stepped
/// across (`Explorer::cover_facets`), so any room proves it; a row that is stepped across needs
/// room for the first step.
fn witness_room(kind: RowKind, tol: &Tolerances) -> f64 {
    match kind {
        RowKind::Theta => tol.facet_radius,
        _ => (WITNESS_STEPS * tol.step).max(tol.facet_radius),
    }
}

/// Row `i`'s facet witness from `anchor` ([`Polytope::facet_witness`]) if it has the room the
/// row needs.
fn witness(
    poly: &Polytope,
    i: usize,
    kind: RowKind,
    anchor: &[f64],
    tol: &Tolerances,
) -> Option<FacetPoint> {
    let (point, radius) = poly.facet_witness(i, anchor);
    (radius > witness_room(kind, tol)).then_some(FacetPoint {
        point,
        radius,
        centred: false,
    })
}

/// How far beyond the other rows a facet LP's point may lie and still be accepted
/// ([`support_ok`]; the clarabel fallback's points are that loose).
pub const FACET_POINT_SLACK: f64 = 1e-7;

/// A row whose hyperplane lies farther than this beyond the polytope of all the region's rows
/// (its support LP; unit rows, unit-scaled θ) is redundant without a facet LP: ten times
/// [`FACET_POINT_SLACK`], so the facet LP on that hyperplane could not have accepted a point
/// there either (on the thin regions of the paper's quadrotor a gap of 1e-8 did cut rows that
/// the facet LP keeps).
pub const SUPPORT_GAP: f64 = 10.0 * FACET_POINT_SLACK;

/// The support LPs run when at least this many rows lack a witness: for a single row, a
/// support LP is spent in vain whenever the row touches the region (its facet LP follows), so
/// that row goes to the facet LP directly. (2 is a choice, not measured against 1 or 3.)
pub const SUPPORT_SEQUENCE_MIN_ROWS: usize = 2;

/// The active set of the region across a row of `kind` of the region of `active` under the
/// one-constraint rule (`None` for a row of Θ): `active` ∪ {j} across a primal row of j,
/// `active` \ {i} across a dual row of i, sorted; and the kind of the same facet's row there.
pub fn one_constraint_neighbour(active: &[usize], kind: RowKind) -> Option<(Vec<usize>, RowKind)> {
    match kind {
        RowKind::Primal(j) => {
            let mut s = active.to_vec();
            s.push(j);
            s.sort_unstable();
            Some((s, RowKind::Dual(j)))
        }
        RowKind::Dual(i) => Some((
            active.iter().copied().filter(|&a| a != i).collect(),
            RowKind::Primal(i),
        )),
        RowKind::Theta => None,
    }
}

/// Counters of the LP work, for the artifact's statistics.
#[derive(Clone, Copy, Debug, Default)]
pub struct Work {
    pub lps: usize,
}

/// Redundancy removal and Chebyshev balls. `None` if the region is not full-dimensional.
/// `shared(kind)`: a point of the facet across a row of `kind` known from a region found
/// before (the one-constraint neighbour's point of the same facet), if there is one.
pub fn finish(
    c: Candidate,
    tol: &Tolerances,
    work: &mut Work,
    shared: &dyn Fn(RowKind) -> Option<Vec<f64>>,
) -> Option<CriticalRegion> {
    let p = c.poly.dim;
    let (mut poly, mut kinds) = (c.poly, c.kinds);
    // Cheap filter first: rows implied by the unit box (Θ's first 2p rows) are redundant.
    retain_rows(&mut poly, &mut kinds, |i, kind, g, h| {
        (kind == RowKind::Theta && i < 2 * p) || g.iter().map(|v| v.abs()).sum::<f64>() > h
    });
    work.lps += 1;
    let (center, radius) = poly.chebyshev(None, None)?;
    if radius < tol.min_radius {
        return None;
    }
    // Rows that no vertex of a simplex containing the region reaches (the simplex of the rows
    // the Chebyshev ball touches, so no LP) are redundant.
    if let Some(simplex) = poly.enclosing_simplex(&center) {
        retain_rows(&mut poly, &mut kinds, |_, _, g, h| {
            simplex.iter().any(|v| dot(g, v) >= h - SUPPORT_GAP)
        });
    }
    // Points of the region where the box LPs ended (vertices, mostly): a row through one of
    // them touches the region.
    let mut vertices: Vec<Vec<f64>> = Vec::new();
    // Second filter, when it pays: rows implied by the region's bounding box (2p LPs).
    if poly.rows() > 4 * p {
        // +e₁ … +e_p, then −e₁ … −e_p: each LP starts at the vertex of the one before, which
        // is a few pivots from its own optimum (one long crossing in the middle).
        let mut directions = vec![0.0; 2 * p * p];
        for d in 0..p {
            directions[d * p + d] = 1.0;
            directions[(p + d) * p + d] = -1.0;
        }
        let objectives: Vec<&[f64]> = directions.chunks_exact(p).collect();
        work.lps += 2 * p;
        let support = poly.supports_at(&objectives, Some(&center));
        let hi: Vec<f64> = (0..p)
            .map(|d| support[d].as_ref().map_or(1.0, |s| s.0).min(1.0))
            .collect();
        let lo: Vec<f64> = (0..p)
            .map(|d| -support[p + d].as_ref().map_or(1.0, |s| s.0).max(-1.0))
            .collect();
        vertices.extend(support.into_iter().flatten().map(|(_, x)| x));
        retain_rows(&mut poly, &mut kinds, |_, _, g, h| {
            let reach: f64 = (0..p)
                .map(|d| {
                    if g[d] > 0.0 {
                        g[d] * hi[d]
                    } else {
                        g[d] * lo[d]
                    }
                })
                .sum();
            reach >= h - tol.facet_radius
        });
    }
    // A row is a facet iff its hyperplane meets the polytope in a set of positive in-plane
    // radius; the others are redundant. Three proofs, cheapest first:
    // - a witness: the region's centre projected onto the row's hyperplane often has in-plane
    //   room to spare (it checks every other row at its point; removing rows only adds room),
    //   and so does the point of the same facet that a known neighbour holds;
    // - for the rows without one that pass through none of the box LPs' vertices, a sequence of
    //   support LPs along their own normals (each started where the one before ended): a
    //   hyperplane the polytope does not reach is redundant;
    // - the facet LP for the rest, whose answer is checked.
    // Rows are decided in order and a redundant one is removed before the next is decided, so
    // that two rows through the same facet cannot both be dropped; the facet LP of a row sees
    // the rows it would see without the first two proofs, which therefore change no decision.
    let radii = poly.facet_witness_radii(&center);
    let mut witnesses: Vec<Option<FacetPoint>> = (0..poly.rows())
        .map(|i| {
            if radii[i] > witness_room(kinds[i], tol) {
                let mut point = center.clone();
                project_onto(&mut point, poly.row(i), poly.b[i]);
                return Some(FacetPoint {
                    point,
                    radius: radii[i],
                    centred: false,
                });
            }
            shared(kinds[i]).and_then(|point| witness(&poly, i, kinds[i], &point, tol))
        })
        .collect();
    let unproven: Vec<usize> = (0..poly.rows())
        .filter(|&i| witnesses[i].is_none())
        .filter(|&i| {
            let (g, h) = (poly.row(i), poly.b[i]);
            !vertices.iter().any(|v| dot(g, v) >= h - SUPPORT_GAP)
        })
        .collect();
    let mut apart = vec![false; poly.rows()];
    if unproven.len() >= SUPPORT_SEQUENCE_MIN_ROWS {
        let objectives: Vec<&[f64]> = unproven.iter().map(|&i| poly.row(i)).collect();
        work.lps += unproven.len();
        let support = poly.supports(&objectives, Some(&center));
        for (&i, s) in unproven.iter().zip(&support) {
            apart[i] = s.is_some_and(|s| s < poly.b[i] - SUPPORT_GAP);
        }
    }
    let mut facets = Vec::new();
    let mut i = 0;
    while i < poly.rows() {
        let facet = if apart[i] {
            None
        } else {
            witnesses[i]
                .take()
                .or_else(|| witness(&poly, i, kinds[i], &center, tol))
                .or_else(|| facet_point(&poly, i, kinds[i], &center, tol, work))
        };
        match facet {
            Some(facet) => {
                facets.push(facet);
                i += 1;
            }
            None => {
                poly.remove_row(i);
                kinds.remove(i);
                witnesses.remove(i);
                apart.remove(i);
            }
        }
    }
    Some(CriticalRegion {
        active: c.active,
        poly,
        kinds,
        facets,
        center,
        radius,
        w_gain: c.w_gain,
        w_offset: c.w_offset,
    })
}

/// Keeps the rows i of `poly` (and their kinds) for which `keep(i, kind, g_i, h_i)` holds; a
/// filter whose test of a row does not depend on the rows removed before it.
fn retain_rows(
    poly: &mut Polytope,
    kinds: &mut Vec<RowKind>,
    mut keep: impl FnMut(usize, RowKind, &[f64], f64) -> bool,
) {
    let kept = poly.retain_rows(|i, g, h| keep(i, kinds[i], g, h));
    let mut kept = kept.into_iter();
    kinds.retain(|_| kept.next() == Some(true));
}

/// The facet LP stops once its in-plane ball is this many times the room the row needs
/// ([`witness_room`]; at least [`SUPPORT_GAP`]), so that the witness recomputed at that point
/// from the rows themselves keeps the room despite the LP's tolerances.
pub const FACET_STOP_ROOM_FACTOR: f64 = 2.0;

/// A point of row `row`'s facet for [`finish`], or `None` if the row is redundant. For a row of
/// Θ the facet LP (from `anchor`) stops at the first point with [`FACET_STOP_ROOM_FACTOR`]
/// times the room the row needs, a witness once [`witness`] confirms that room: the decision
/// is the facet LP's (its optimum has at least that radius), and no one steps across a row of
/// Θ from that point. Every other row gets the LP's optimum, the facet's in-plane centre, as
/// [`facet_centre`] gives it: the explorer steps across from it, and stepping from the first
/// good-enough point instead (near the facet's boundary) changed what the paper-literal M = 3
/// found (14 of 16 021 regions fewer before pruning, 17 % more QPs).
fn facet_point(
    poly: &Polytope,
    row: usize,
    kind: RowKind,
    anchor: &[f64],
    tol: &Tolerances,
    work: &mut Work,
) -> Option<FacetPoint> {
    work.lps += 1;
    if kind != RowKind::Theta {
        return facet_centre(poly, row, anchor, tol).map(centred);
    }
    let plane = (poly.row(row), poly.b[row]);
    let target = (FACET_STOP_ROOM_FACTOR * witness_room(kind, tol)).max(SUPPORT_GAP);
    let (point, radius, stopped) =
        poly.chebyshev_until(Some(plane), Some(row), Some(anchor), target)?;
    if !stopped {
        return (radius > tol.facet_radius && support_ok(poly, row, &point, tol))
            .then(|| centred((point, radius)));
    }
    witness(poly, row, kind, &point, tol).or_else(|| {
        // The rows themselves leave less room at that point than the LP saw: the whole LP.
        work.lps += 1;
        facet_centre(poly, row, anchor, tol).map(centred)
    })
}

/// A facet's in-plane Chebyshev centre and radius ([`facet_centre`]) as its facet point.
fn centred((point, radius): (Vec<f64>, f64)) -> FacetPoint {
    FacetPoint {
        point,
        radius,
        centred: true,
    }
}

/// The in-plane Chebyshev centre and radius of row `row`'s facet (the LP started from `anchor`),
/// or `None` if the row is redundant (radius at most `facet_radius`) or the LP failed.
pub fn facet_centre(
    poly: &Polytope,
    row: usize,
    anchor: &[f64],
    tol: &Tolerances,
) -> Option<(Vec<f64>, f64)> {
    let plane = (poly.row(row), poly.b[row]);
    poly.chebyshev_with(Some(plane), Some(row), &[], Some(anchor))
        .filter(|(fc, fr)| *fr > tol.facet_radius && support_ok(poly, row, fc, tol))
}

/// The in-plane centre must satisfy every other row (it does by construction; this guards
/// against a numerically failed LP reporting a point outside).
fn support_ok(poly: &Polytope, skip: usize, point: &[f64], tol: &Tolerances) -> bool {
    (0..poly.rows())
        .filter(|&r| r != skip)
        .all(|r| dot(poly.row(r), point) - poly.b[r] <= tol.contain.max(FACET_POINT_SLACK))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// The box [−1, 1]⁴ (rows of Θ) cut by `cuts` random unit rows (primal rows), a part of
    /// them redundant, as a candidate region.
    fn random_candidate(rng: &mut SplitMix64, cuts: usize) -> Candidate {
        let p = 4;
        let mut poly = Polytope::from_box(&[-1.0; 4], &[1.0; 4]);
        let mut kinds = vec![RowKind::Theta; 2 * p];
        for j in 0..cuts {
            let g: Vec<f64> = (0..p).map(|_| rng.range(-1.0, 1.0)).collect();
            let norm = dot(&g, &g).sqrt();
            let g: Vec<f64> = g.iter().map(|v| v / norm).collect();
            poly.push(&g, rng.range(0.05, 1.2));
            kinds.push(RowKind::Primal(j));
        }
        Candidate {
            active: Vec::new(),
            poly,
            kinds,
            w_gain: DMatrix::zeros(0, p),
            w_offset: DVector::zeros(0),
        }
    }

    /// The rows whose facet LP on the whole candidate finds a facet: the irredundant rows.
    fn facet_rows(c: &Candidate, tol: &Tolerances) -> Vec<(Vec<f64>, f64)> {
        let (center, _) = c
            .poly
            .chebyshev(None, None)
            .expect("the centre region is not empty");
        (0..c.poly.rows())
            .filter(|&i| facet_centre(&c.poly, i, &center, tol).is_some())
            .map(|i| (c.poly.row(i).to_vec(), c.poly.b[i]))
            .collect()
    }

    fn rows(region: &CriticalRegion) -> Vec<(Vec<f64>, f64)> {
        (0..region.poly.rows())
            .map(|i| (region.poly.row(i).to_vec(), region.poly.b[i]))
            .collect()
    }

    /// The witnesses (of the centre and of a neighbour's point) and the support LPs only skip
    /// facet LPs: `finish` keeps exactly the rows whose facet LP finds a facet, with fewer LPs
    /// than rows.
    #[test]
    fn finish_keeps_exactly_the_rows_the_facet_lps_keep() {
        let tol = Tolerances::default();
        let mut rng = SplitMix64::new(0xf1a15);
        let (mut lps, mut candidate_rows, mut witnessed, mut facets) = (0, 0, 0, 0);
        for _ in 0..100 {
            let c = random_candidate(&mut rng, 30);
            let expected = facet_rows(&c, &tol);
            candidate_rows += c.poly.rows();
            let mut work = Work::default();
            let region = finish(c.clone(), &tol, &mut work, &|_| None).expect("full-dimensional");
            assert_eq!(rows(&region), expected);
            lps += work.lps;
            // A neighbour's point of a facet (here the facet's own centre) proves it as well.
            let center = region.center.clone();
            let shared = |kind: RowKind| {
                let i = c.kinds.iter().position(|k| *k == kind)?;
                facet_centre(&c.poly, i, &center, &tol).map(|(point, _)| point)
            };
            let mut work = Work::default();
            let region = finish(c.clone(), &tol, &mut work, &shared).expect("full-dimensional");
            assert_eq!(rows(&region), expected);
            for (facet, kind) in region.facets.iter().zip(&region.kinds) {
                assert!(facet.radius > witness_room(*kind, &tol).min(tol.facet_radius));
                witnessed += usize::from(!facet.centred);
            }
            facets += region.facets.len();
        }
        // The shortcuts are taken: most facets need no facet LP, and the LPs (region, box,
        // support and facet LPs) are fewer than the rows.
        assert!(
            2 * witnessed > facets,
            "{witnessed} of {facets} facets witnessed"
        );
        assert!(lps < candidate_rows, "{lps} LPs for {candidate_rows} rows");
    }

    /// A hyperplane the polytope misses by more than SUPPORT_GAP has no facet LP point either.
    #[test]
    fn a_row_beyond_the_support_gap_has_no_facet() {
        let tol = Tolerances::default();
        let mut poly = Polytope::from_box(&[-1.0; 3], &[1.0; 3]);
        let g = [1.0 / 3f64.sqrt(); 3];
        // The box reaches g·θ = √3; the row sits just beyond the gap.
        poly.push(&g, 3f64.sqrt() + 2.0 * SUPPORT_GAP);
        let row = poly.rows() - 1;
        let support = poly.supports(&[&g], Some(&[0.0; 3]))[0].unwrap();
        assert!(support < poly.b[row] - SUPPORT_GAP);
        assert!(facet_centre(&poly, row, &[0.0; 3], &tol).is_none());
    }

    #[test]
    fn one_constraint_neighbours_add_a_primal_row_and_drop_a_dual_row() {
        assert_eq!(
            one_constraint_neighbour(&[1, 5], RowKind::Primal(3)),
            Some((vec![1, 3, 5], RowKind::Dual(3)))
        );
        assert_eq!(
            one_constraint_neighbour(&[1, 3, 5], RowKind::Dual(3)),
            Some((vec![1, 5], RowKind::Primal(3)))
        );
        assert_eq!(one_constraint_neighbour(&[1], RowKind::Theta), None);
    }
}
