//! Condensing a CFTOC into an mpQP with θ = [x(0); w].
//!
//! Decision variables z = [u(0); …; u(N−1)] (nu·N), parameter θ = [x(0); w] (nx + nw; w are the
//! measured parameters, absent for most problems). Along a mode sequence σ,
//! x(k) = Φ_k θ + Γ_k z + g_k with Φ_0 = [I 0], Γ_0 = 0, g_0 = 0 and
//! Φ_{k+1} = A_σk Φ_k + [0 E_σk], Γ_{k+1} = A_σk Γ_k + B_σk S_k, g_{k+1} = A_σk g_k + c_σk
//! (S_k selects u(k) from z, E_σk is the mode's disturbance matrix).
//!
//! The cost J = Σ_{k<N} x(k)ᵀQx(k) + u(k)ᵀRu(k) + x(N)ᵀPx(N) (no ½) is written exactly as
//! ½zᵀHz + (f + Fθ)ᵀz + ½θᵀYθ + cᵀθ + c0, so `MpQp::objective` equals J.
//!
//! Constraint rows, in this order, for each step k = 0..N−1:
//! 1. input bounds on u(k): u_max rows then u_min rows (finite entries only);
//! 2. general rows Hx x(k) + Hu u(k) ≤ k (x(0) = θ, so at k = 0 a row with Hu = 0 has A-row 0
//!    and only restricts θ; it is kept);
//! 3. the guard rows of the mode σ_k, if it has a guard;
//! 4. state bounds on x(k+1): x_max rows then x_min rows (finite entries only).
//!
//! Then, if `terminal = "origin"`, nx rows Γ_N z = −g_N − Φ_N θ listed in `equalities`.

use nalgebra::{DMatrix, DVector};

use crate::mpqp::MpQp;
use crate::problem::{Cftoc, Problem, ProblemKind, TerminalConstraint};

struct RowBuilder {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    bt: Vec<Vec<f64>>,
    eq: Vec<usize>,
}

impl RowBuilder {
    fn push(&mut self, a: Vec<f64>, b: f64, bt: Vec<f64>, equality: bool) {
        if equality {
            self.eq.push(self.b.len());
        }
        self.a.push(a);
        self.b.push(b);
        self.bt.push(bt);
    }
}

/// Condenses `problem` along the mode `sequence` (one mode index per step, length N; a linear
/// problem uses `[0; N]`). Out-of-range mode indices fall back to mode 0 and a sequence shorter
/// than N is padded with its last entry (or 0), so the function never panics; callers that
/// need strictness should check the sequence first.
pub fn condense(problem: &Cftoc, sequence: &[usize]) -> MpQp {
    let n_steps = problem.horizon;
    let nx = problem.nx();
    let nu = problem.nu();
    let nz = nu * n_steps;
    let nw = problem.nw();
    let np = nx + nw;
    let mode_at = |k: usize| -> usize {
        let s = sequence.get(k).or(sequence.last()).copied().unwrap_or(0);
        if s < problem.modes.len() {
            s
        } else {
            0
        }
    };
    let q = &problem.cost.q;
    let r = &problem.cost.r;
    let p = &problem.cost.p;
    let cons = &problem.constraints;

    let mut phi = DMatrix::<f64>::identity(nx, np);
    let mut gamma = DMatrix::<f64>::zeros(nx, nz);
    let mut g = DVector::<f64>::zeros(nx);

    let mut h = DMatrix::<f64>::zeros(nz, nz);
    let mut f = DVector::<f64>::zeros(nz);
    let mut f_theta = DMatrix::<f64>::zeros(nz, np);
    let mut y = DMatrix::<f64>::zeros(np, np);
    let mut c = DVector::<f64>::zeros(np);
    let mut c0 = 0.0;

    let mut add_state_cost = |w: &DMatrix<f64>,
                              phi: &DMatrix<f64>,
                              gamma: &DMatrix<f64>,
                              g: &DVector<f64>,
                              h: &mut DMatrix<f64>| {
        let gw = gamma.transpose() * w;
        *h += &gw * gamma * 2.0;
        f += &gw * g * 2.0;
        f_theta += &gw * phi * 2.0;
        let pw = phi.transpose() * w;
        y += &pw * phi * 2.0;
        c += &pw * g * 2.0;
        c0 += g.dot(&(w * g));
    };

    let mut rows = RowBuilder {
        a: Vec::new(),
        b: Vec::new(),
        bt: Vec::new(),
        eq: Vec::new(),
    };
    let zero_theta = vec![0.0; np];

    for k in 0..n_steps {
        // Stage cost of x(k) and u(k).
        add_state_cost(q, &phi, &gamma, &g, &mut h);
        for i in 0..nu {
            for j in 0..nu {
                h[(k * nu + i, k * nu + j)] += 2.0 * r[(i, j)];
            }
        }
        // 1. Input bounds on u(k).
        for i in 0..nu {
            let mut e = vec![0.0; nz];
            e[k * nu + i] = 1.0;
            if cons.u_max[i].is_finite() {
                rows.push(e.clone(), cons.u_max[i], zero_theta.clone(), false);
            }
            if cons.u_min[i].is_finite() {
                let neg: Vec<f64> = e.iter().map(|v| -v).collect();
                rows.push(neg, -cons.u_min[i], zero_theta.clone(), false);
            }
        }
        // 2./3. General rows and the mode's guard: Hx x(k) + Hu u(k) ≤ k.
        let mode = &problem.modes[mode_at(k)];
        let mut general = |hx: &DMatrix<f64>, hu: &DMatrix<f64>, kk: &DVector<f64>| {
            let ax = hx * &gamma;
            let bx = hx * &g;
            let tx = hx * &phi;
            for row in 0..kk.len() {
                let mut a: Vec<f64> = ax.row(row).iter().copied().collect();
                for j in 0..nu {
                    a[k * nu + j] += hu[(row, j)];
                }
                let bt: Vec<f64> = tx.row(row).iter().map(|v| -v).collect();
                rows.push(a, kk[row] - bx[row], bt, false);
            }
        };
        general(&cons.hx, &cons.hu, &cons.k);
        if let Some(gd) = &mode.guard {
            general(&gd.hx, &gd.hu, &gd.k);
        }
        // Propagate to x(k+1).
        let sys = &mode.system;
        let mut new_phi = &sys.a * &phi;
        if nw > 0 {
            let e = problem.e_matrix(mode_at(k));
            let mut cols = new_phi.view_mut((0, nx), (nx, nw));
            cols += e;
        }
        let mut new_gamma = &sys.a * &gamma;
        for i in 0..nx {
            for j in 0..nu {
                new_gamma[(i, k * nu + j)] += sys.b[(i, j)];
            }
        }
        let new_g = &sys.a * &g + &sys.c;
        phi = new_phi;
        gamma = new_gamma;
        g = new_g;
        // 4. State bounds on x(k+1).
        for i in 0..nx {
            let grow: Vec<f64> = gamma.row(i).iter().copied().collect();
            let prow: Vec<f64> = phi.row(i).iter().copied().collect();
            if cons.x_max[i].is_finite() {
                rows.push(
                    grow.clone(),
                    cons.x_max[i] - g[i],
                    prow.iter().map(|v| -v).collect(),
                    false,
                );
            }
            if cons.x_min[i].is_finite() {
                rows.push(
                    grow.iter().map(|v| -v).collect(),
                    -cons.x_min[i] + g[i],
                    prow.clone(),
                    false,
                );
            }
        }
    }
    // Terminal cost.
    add_state_cost(p, &phi, &gamma, &g, &mut h);
    // Terminal equality x(N) = 0.
    if cons.terminal == TerminalConstraint::Origin {
        for i in 0..nx {
            rows.push(
                gamma.row(i).iter().copied().collect(),
                -g[i],
                phi.row(i).iter().map(|v| -v).collect(),
                true,
            );
        }
    }

    let m = rows.b.len();
    let a = DMatrix::from_fn(m, nz, |i, j| rows.a[i][j]);
    let b_theta = DMatrix::from_fn(m, np, |i, j| rows.bt[i][j]);
    let h = (&h + h.transpose()) * 0.5;
    let y = (&y + y.transpose()) * 0.5;
    MpQp {
        h,
        f,
        f_theta,
        a,
        b: DVector::from_vec(rows.b),
        b_theta,
        equalities: rows.eq,
        theta_min: problem.theta_min(),
        theta_max: problem.theta_max(),
        y,
        c,
        c0,
    }
}

/// The mpQP of a validated problem: the raw mpQP for `kind = "mpqp"`, otherwise the CFTOC
/// condensed along the mode sequence [0; N] (for a PWA problem with several modes that is the
/// all-mode-0 sequence only; use [`condense`] with explicit sequences there).
pub fn condense_problem(problem: &Problem) -> MpQp {
    match &problem.kind {
        ProblemKind::MpQp(m) => m.clone(),
        ProblemKind::Cftoc(c) => condense(c, &vec![0; c.horizon]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::parse_toml;

    fn di(n: usize, extra: &str) -> Cftoc {
        let text = format!(
            r#"
name = "di"
horizon = {n}
[system]
A = [[1, 1], [0, 1]]
B = [[0], [1]]
[cost]
q = [1, 1]
r = [1]
terminal_cost = "dare"
[constraints]
x_min = [-10, -10]
x_max = [10, 10]
u_min = [-1]
u_max = [1]
{extra}
"#
        );
        match parse_toml(&text).unwrap().kind {
            ProblemKind::Cftoc(c) => c,
            _ => panic!("not a cftoc"),
        }
    }

    #[test]
    fn double_integrator_n2_by_hand() {
        let c = di(2, "");
        let m = condense(&c, &[0, 0]);
        assert_eq!(m.h.shape(), (2, 2));
        assert_eq!(m.f_theta.shape(), (2, 2));
        assert_eq!(m.y.shape(), (2, 2));
        let p = &c.cost.p;
        // x1 = A x0 + B u0, x2 = A² x0 + AB u0 + B u1; AB = [1, 1]ᵀ, B = [0, 1]ᵀ.
        // H = 2(R I + Γ1ᵀQΓ1 + Γ2ᵀPΓ2), Γ1 = [B 0], Γ2 = [AB B].
        let ab = [1.0, 1.0];
        let bb = [0.0, 1.0];
        let quad = |x: &[f64; 2], y: &[f64; 2]| {
            (0..2)
                .map(|i| (0..2).map(|j| x[i] * p[(i, j)] * y[j]).sum::<f64>())
                .sum::<f64>()
        };
        let h00 = 2.0 * (1.0 + 1.0 + quad(&ab, &ab)); // R + BᵀQB (=1) + (AB)ᵀP(AB)
        let h01 = 2.0 * quad(&ab, &bb);
        let h11 = 2.0 * (1.0 + quad(&bb, &bb));
        assert!((m.h[(0, 0)] - h00).abs() < 1e-10, "{}", m.h);
        assert!((m.h[(0, 1)] - h01).abs() < 1e-10);
        assert!((m.h[(1, 0)] - h01).abs() < 1e-10);
        assert!((m.h[(1, 1)] - h11).abs() < 1e-10);
        // F = 2(Γ1ᵀQA + Γ2ᵀPA²); A = [[1,1],[0,1]], A² = [[1,2],[0,1]].
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
        let a2 = &a * &a;
        let b = DVector::from_vec(vec![0.0, 1.0]);
        let abv = &a * &b;
        let f0 = (b.transpose() * &a + abv.transpose() * p * &a2) * 2.0;
        let f1 = (b.transpose() * p * &a2) * 2.0;
        for j in 0..2 {
            assert!((m.f_theta[(0, j)] - f0[j]).abs() < 1e-10, "{}", m.f_theta);
            assert!((m.f_theta[(1, j)] - f1[j]).abs() < 1e-10);
        }
        assert!(m.f.norm() == 0.0 && m.c.norm() == 0.0 && m.c0 == 0.0);
        // Rows: per step 2 input rows + 4 state rows.
        assert_eq!(m.a.shape(), (12, 2));
        assert_eq!(m.b_theta.shape(), (12, 2));
        assert!(m.equalities.is_empty());
        assert_eq!(m.theta_min.as_slice(), &[-10.0, -10.0]);
        // First row: u0 ≤ 1.
        assert_eq!(
            m.a.row(0).iter().copied().collect::<Vec<_>>(),
            vec![1.0, 0.0]
        );
        assert_eq!(m.b[0], 1.0);
        // Row 2: x1[0] ≤ 10 ⇒ 0·u ≤ 10 − (x0 + v0): B row = −[1, 1].
        assert_eq!(
            m.b_theta.row(2).iter().copied().collect::<Vec<_>>(),
            vec![-1.0, -1.0]
        );
    }

    fn simulate_cost(c: &Cftoc, seq: &[usize], z: &DVector<f64>, x0: &DVector<f64>) -> f64 {
        let nu = c.nu();
        let mut x = x0.clone();
        let mut j = 0.0;
        for (k, &mode) in seq.iter().enumerate().take(c.horizon) {
            let u = z.rows(k * nu, nu).into_owned();
            j += x.dot(&(&c.cost.q * &x)) + u.dot(&(&c.cost.r * &u));
            let s = &c.modes[mode].system;
            x = &s.a * &x + &s.b * &u + &s.c;
        }
        j + x.dot(&(&c.cost.p * &x))
    }

    fn simulate_final(c: &Cftoc, z: &DVector<f64>, x0: &DVector<f64>) -> Vec<DVector<f64>> {
        let nu = c.nu();
        let mut xs = vec![x0.clone()];
        for k in 0..c.horizon {
            let u = z.rows(k * nu, nu).into_owned();
            let s = &c.modes[0].system;
            let x = &s.a * xs.last().unwrap() + &s.b * &u + &s.c;
            xs.push(x);
        }
        xs
    }

    #[test]
    fn cost_identity_by_simulation_n5_affine() {
        let mut c = di(5, "");
        c.modes[0].system.c = DVector::from_vec(vec![0.3, -0.2]);
        let m = condense(&c, &[0; 5]);
        let mut rng = crate::rng::SplitMix64::new(7);
        for _ in 0..20 {
            let z = DVector::from_fn(5, |_, _| rng.range(-2.0, 2.0));
            let x0 = DVector::from_fn(2, |_, _| rng.range(-5.0, 5.0));
            let j = simulate_cost(&c, &[0; 5], &z, &x0);
            let o = m.objective(&z, &x0);
            assert!((j - o).abs() <= 1e-9 * j.abs().max(1.0), "{j} vs {o}");
            // Constraint rows agree with the simulated trajectory: the slack of each state row
            // equals the bound minus the simulated state.
            let xs = simulate_final(&c, &z, &x0);
            let slack = &m.b + &m.b_theta * &x0 - &m.a * &z;
            // Step 0: rows 0,1 input; rows 2..6 state x(1): x_max[0], x_min[0], x_max[1], x_min[1].
            assert!((slack[2] - (10.0 - xs[1][0])).abs() < 1e-9);
            assert!((slack[3] - (xs[1][0] + 10.0)).abs() < 1e-9);
            assert!((slack[5] - (xs[1][1] + 10.0)).abs() < 1e-9);
            let last = m.m() - 4;
            assert!((slack[last] - (10.0 - xs[5][0])).abs() < 1e-9);
        }
    }

    #[test]
    fn terminal_rows_are_equalities() {
        let c = di(3, "terminal = \"origin\"");
        let m = condense(&c, &[0; 3]);
        assert_eq!(m.m(), 3 * 6 + 2);
        assert_eq!(m.equalities, vec![18, 19]);
        assert!(m.is_equality(19) && !m.is_equality(17));
        // x(3) = Φ3 θ + Γ3 z: the equality residual is exactly x(3).
        let z = DVector::from_vec(vec![0.5, -0.25, 0.1]);
        let x0 = DVector::from_vec(vec![1.0, -2.0]);
        let xs = simulate_final(&c, &z, &x0);
        let lhs = &m.a * &z - &m.b - &m.b_theta * &x0;
        assert!((lhs[18] - xs[3][0]).abs() < 1e-12 && (lhs[19] - xs[3][1]).abs() < 1e-12);
    }

    #[test]
    fn general_rows_and_guards_and_infinite_bounds() {
        let text = r#"
name = "pwa"
horizon = 2
[[modes]]
A = [[1, 1], [0, 1]]
B = [[0], [1]]
guard = { Hx = [[1, 0]], k = [0] }
[[modes]]
A = [[1, 0.5], [0, 1]]
B = [[0], [1]]
c = [0.1, 0]
guard = { Hx = [[-1, 0]], k = [0] }
[cost]
q = [1, 1]
r = [1]
[constraints]
u_max = [1]
Hx = [[0, 1]]
Hu = [[1]]
k = [2]
[domain]
x_min = [-1, -1]
x_max = [1, 1]
"#;
        let c = match parse_toml(text).unwrap().kind {
            ProblemKind::Cftoc(c) => c,
            _ => unreachable!(),
        };
        let seq = [0, 1];
        let m = condense(&c, &seq);
        // Per step: 1 input row (u_max only), 1 general, 1 guard; no state rows (unbounded).
        assert_eq!(m.m(), 6);
        let z = DVector::from_vec(vec![0.3, -0.7]);
        let x0 = DVector::from_vec(vec![0.2, 0.4]);
        let slack = &m.b + &m.b_theta * &x0 - &m.a * &z;
        // General at k = 0: 2 − (x0[1] + u0).
        assert!((slack[1] - (2.0 - 0.4 - 0.3)).abs() < 1e-12);
        // Guard of mode 0 at k = 0: 0 − x0[0].
        assert!((slack[2] + 0.2).abs() < 1e-12);
        // Guard of mode 1 at k = 1: 0 + x1[0], x1 = A0 x0 + B0 u0 = [0.6, 0.7].
        assert!((slack[5] - 0.6).abs() < 1e-12);
        let j = simulate_cost(&c, &seq, &z, &x0);
        assert!((j - m.objective(&z, &x0)).abs() < 1e-12);
    }

    #[test]
    fn condense_problem_passes_raw_mpqp_through() {
        let text = r#"
name = "raw"
kind = "mpqp"
H = [[2]]
theta_min = [-1]
theta_max = [1]
"#;
        let pr = parse_toml(text).unwrap();
        let m = condense_problem(&pr);
        assert_eq!(m.n(), 1);
        assert_eq!(m.m(), 0);
    }
}

#[cfg(test)]
mod parameter_tests {
    use super::*;
    use crate::problem::parse_toml;

    /// Double integrator with a measured disturbance w (2 entries) entering as E w, affine c.
    const DI_W: &str = r#"
name = "di_w"
horizon = 4
[system]
A = [[1, 1], [0, 1]]
B = [[0.5], [1]]
c = [0.05, -0.1]
[cost]
q = [1, 2]
r = [0.5]
terminal_cost = "dare"
[constraints]
x_min = [-6, -3]
x_max = [6, 3]
u_min = [-1]
u_max = [1]
[[parameters]]
name = "w"
E = [[0.2, 0], [1, 0.5]]
min = [-0.5, -0.3]
max = [0.5, 0.4]
"#;

    fn cftoc_of(text: &str) -> (crate::problem::Problem, Cftoc) {
        let p = parse_toml(text).unwrap();
        let c = match &p.kind {
            ProblemKind::Cftoc(c) => c.clone(),
            _ => panic!("not a cftoc"),
        };
        (p, c)
    }

    #[test]
    fn measured_disturbance_cost_and_rows_by_simulation() {
        let (p, c) = cftoc_of(DI_W);
        assert_eq!((c.nx(), c.nw(), c.ntheta()), (2, 2, 4));
        assert_eq!(p.theta_names(), vec!["x1", "x2", "w_1", "w_2"]);
        let m = condense(&c, &[0; 4]);
        assert_eq!(m.p(), 4);
        assert_eq!(m.theta_min.as_slice(), &[-6.0, -3.0, -0.5, -0.3]);
        assert_eq!(m.theta_max.as_slice(), &[6.0, 3.0, 0.5, 0.4]);
        let e = c.e_matrix(0);
        let s = &c.modes[0].system;
        let mut rng = crate::rng::SplitMix64::new(11);
        for _ in 0..30 {
            let z = DVector::from_fn(4, |_, _| rng.range(-2.0, 2.0));
            let theta = DVector::from_fn(4, |i, _| rng.range(m.theta_min[i], m.theta_max[i]));
            let w = theta.rows(2, 2).into_owned();
            assert!(w.norm() > 0.0);
            let mut x = theta.rows(0, 2).into_owned();
            let mut j = 0.0;
            let mut xs = vec![x.clone()];
            for k in 0..4 {
                let u = z.rows(k, 1).into_owned();
                j += x.dot(&(&c.cost.q * &x)) + u.dot(&(&c.cost.r * &u));
                x = &s.a * &x + &s.b * &u + &s.c + &e * &w;
                xs.push(x.clone());
            }
            j += x.dot(&(&c.cost.p * &x));
            let o = m.objective(&z, &theta);
            assert!((j - o).abs() <= 1e-9 * j.abs().max(1.0), "{j} vs {o}");
            // Rows per step: u_max, u_min, then x(k+1) bounds x_max[0], x_min[0], x_max[1], x_min[1].
            let slack = &m.b + &m.b_theta * &theta - &m.a * &z;
            for k in 0..4 {
                let r = k * 6 + 2;
                assert!((slack[r] - (6.0 - xs[k + 1][0])).abs() < 1e-9);
                assert!((slack[r + 1] - (xs[k + 1][0] + 6.0)).abs() < 1e-9);
                assert!((slack[r + 3] - (xs[k + 1][1] + 3.0)).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn measured_disturbance_oracle_agrees_with_condensed_qp() {
        for extra in ["", "terminal = \"origin\"\n"] {
            let text = DI_W.replace("u_max = [1]\n", &format!("u_max = [1]\n{extra}"));
            let (p, c) = cftoc_of(&text);
            let m = condense(&c, &[0; 4]);
            let mut rng = crate::rng::SplitMix64::new(5);
            let (mut optimal, mut infeasible) = (0, 0);
            for _ in 0..200 {
                let theta = DVector::from_fn(4, |i, _| {
                    let (lo, hi) = (m.theta_min[i], m.theta_max[i]);
                    // Sample the state part near the origin so that many points are feasible.
                    if i < 2 {
                        rng.range(lo, hi) * 0.5
                    } else {
                        rng.range(lo, hi)
                    }
                });
                let sol = m.solve_dense_at(&theta).unwrap();
                let th: Vec<f64> = theta.iter().copied().collect();
                match (sol.status, crate::oracle::solve_at(&p, &th).unwrap()) {
                    (
                        crate::qp::QpStatus::Optimal,
                        crate::oracle::OracleResult::Optimal { u0, cost, .. },
                    ) => {
                        optimal += 1;
                        assert!(
                            (u0[0] - sol.x[0]).abs() < 1e-6,
                            "θ = {th:?}: {u0:?} vs {}",
                            sol.x[0]
                        );
                        let j = m.objective(&sol.x, &theta);
                        assert!((cost - j).abs() < 1e-6 * j.abs().max(1.0), "{cost} vs {j}");
                    }
                    (crate::qp::QpStatus::Infeasible, crate::oracle::OracleResult::Infeasible) => {
                        infeasible += 1
                    }
                    (s, o) => panic!("θ = {th:?}: dense {s:?}, oracle {o:?}"),
                }
            }
            assert!(
                optimal > 50,
                "{extra}: only {optimal} optimal ({infeasible} infeasible)"
            );
        }
    }

    #[test]
    fn continuous_e_is_discretised_with_the_system() {
        // ẋ = [[0, 1], [0, 0]] x + [0, 1]ᵀ u + [0, 1]ᵀ w: the ZOH of E equals that of B.
        let text = r#"
name = "ct"
horizon = 2
[system]
A = [[0, 1], [0, 0]]
B = [[0], [1]]
continuous = true
ts = 0.5
[cost]
q = [1, 1]
r = [1]
[domain]
x_min = [-1, -1]
x_max = [1, 1]
[[parameters]]
name = "a_w"
E = [[0], [1]]
min = [-1]
max = [1]
"#;
        let (p, c) = cftoc_of(text);
        let e = c.e_matrix(0);
        assert!((e[(0, 0)] - 0.125).abs() < 1e-15 && (e[(1, 0)] - 0.5).abs() < 1e-15);
        assert_eq!(e, c.modes[0].system.b);
        assert_eq!(p.theta_names(), vec!["x1", "x2", "a_w"]);
        // The filled-in spec keeps the continuous E and the kind.
        let ps = p.spec.parameters.as_ref().unwrap();
        assert_eq!(
            ps[0].kind,
            Some(crate::problem::spec::ParameterKindSpec::Disturbance)
        );
        assert_eq!(ps[0].e, Some(vec![vec![0.0], vec![1.0]]));
    }
}

#[cfg(test)]
mod quadrotor_tests {
    use super::*;
    use crate::linalg::condition_number_spd;

    #[test]
    fn quadrotor_hessian_conditioning_matches_model_notes() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems");
        let paper = crate::problem::load(&dir.join("quadrotor_m1_paper_ts05_n4_xN0.toml")).unwrap();
        let m = condense_problem(&paper);
        assert_eq!(m.n(), 20);
        assert_eq!(m.equalities.len(), 6);
        let k = condition_number_spd(&m.h);
        assert!(k > 1e8 && k < 1e9, "paper inputs: cond(H) = {k:e}");
        // The same with the three torque inputs at Ts = 0.5: about 4e2.
        let text = std::fs::read_to_string(dir.join("quadrotor_m1_torques_ts01_n4_xN0.toml"))
            .unwrap()
            .replace("ts = 0.1", "ts = 0.5");
        let torques = crate::problem::parse_toml(&text).unwrap();
        let k = condition_number_spd(&condense_problem(&torques).h);
        assert!(k > 1e2 && k < 1e3, "torque inputs: cond(H) = {k:e}");
    }
}
