//! One critical region from its active set, in the explorer's scaled coordinates.
//!
//! For an active set S with linearly independent rows (LICQ), the KKT conditions give
//! λ_S(θ̃) = Λθ̃ + λ₀ and w(θ̃) = Kθ̃ + k; the region is {λ_S ≥ 0, A_j w(θ̃) ≤ b_j + B_jθ̃ (j ∉ S),
//! θ̃ ∈ Θ}. [`candidate`] builds those rows (cheap linear algebra only); [`finish`] removes
//! redundant rows and finds the Chebyshev ball and every facet's in-plane Chebyshev ball (LPs).

use nalgebra::{DMatrix, DVector};

use crate::polytope::{dot, normalise_row_into, Polytope, UnitRow};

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

/// Counters of the LP work, for the artifact's statistics.
#[derive(Clone, Copy, Debug, Default)]
pub struct Work {
    pub lps: usize,
}

/// Redundancy removal and Chebyshev balls. `None` if the region is not full-dimensional.
pub fn finish(c: Candidate, tol: &Tolerances, work: &mut Work) -> Option<CriticalRegion> {
    let p = c.poly.dim;
    // Cheap filter first: rows implied by the unit box (Θ's first 2p rows) are redundant.
    let mut keep: Vec<usize> = Vec::new();
    for i in 0..c.poly.rows() {
        let is_box = matches!(c.kinds[i], RowKind::Theta) && i < 2 * p;
        let g = c.poly.row(i);
        if !is_box && g.iter().map(|v| v.abs()).sum::<f64>() <= c.poly.b[i] {
            continue;
        }
        keep.push(i);
    }
    let mut poly = Polytope::new(p);
    let mut kinds = Vec::new();
    for &i in &keep {
        poly.push(c.poly.row(i), c.poly.b[i]);
        kinds.push(c.kinds[i]);
    }
    work.lps += 1;
    let (center, radius) = poly.chebyshev(None, None)?;
    if radius < tol.min_radius {
        return None;
    }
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
        let support = poly.supports(&objectives, Some(&center));
        let hi: Vec<f64> = (0..p).map(|d| support[d].unwrap_or(1.0).min(1.0)).collect();
        let lo: Vec<f64> = (0..p)
            .map(|d| -support[p + d].unwrap_or(1.0).max(-1.0))
            .collect();
        let mut i = 0;
        while i < poly.rows() {
            let g = poly.row(i);
            let reach: f64 = (0..p)
                .map(|d| {
                    if g[d] > 0.0 {
                        g[d] * hi[d]
                    } else {
                        g[d] * lo[d]
                    }
                })
                .sum();
            if reach < poly.b[i] - tol.facet_radius {
                poly.a.drain(i * p..(i + 1) * p);
                poly.b.remove(i);
                kinds.remove(i);
            } else {
                i += 1;
            }
        }
    }
    // A row is a facet iff its hyperplane meets the polytope in a set of positive in-plane
    // radius; the others are redundant. Remove redundant rows one at a time so that two rows
    // through the same facet cannot both be dropped.
    let mut facets = Vec::new();
    let mut i = 0;
    while i < poly.rows() {
        // The region's centre projected onto the row's hyperplane often has in-plane room to
        // spare, which proves the row a facet without an LP. A row of Θ is never stepped
        // across (`Explorer::cover_facets`), so any room proves it; a row that is stepped
        // across needs room for the first step. Otherwise the LP decides (rows far from the
        // centre compared to the region are often redundant). The witness has checked every
        // other row at its point; the LP's answer is checked.
        let room = match kinds[i] {
            RowKind::Theta => tol.facet_radius,
            _ => (WITNESS_STEPS * tol.step).max(tol.facet_radius),
        };
        let (point, radius) = poly.facet_witness(i, &center);
        let facet = if radius > room {
            Some(FacetPoint {
                point,
                radius,
                centred: false,
            })
        } else {
            work.lps += 1;
            facet_centre(&poly, i, &center, tol).map(|(point, radius)| FacetPoint {
                point,
                radius,
                centred: true,
            })
        };
        match facet {
            Some(facet) => {
                facets.push(facet);
                i += 1;
            }
            None => {
                poly.a.drain(i * p..(i + 1) * p);
                poly.b.remove(i);
                kinds.remove(i);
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
        .all(|r| dot(poly.row(r), point) - poly.b[r] <= tol.contain.max(1e-7))
}
