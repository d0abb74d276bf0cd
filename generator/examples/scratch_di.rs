use nalgebra::{DMatrix, DVector};
use tessera::mpqp::MpQp;
fn dare(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    let mut p = q.clone();
    for _ in 0..10000 {
        let bt_p = b.transpose() * &p;
        let k = (r + &bt_p * b).try_inverse().unwrap() * (&bt_p * a);
        p = q + a.transpose() * &p * a - a.transpose() * &p * b * k;
    }
    p
}
fn di(n_h: usize, terminal_eq: bool) -> MpQp {
    let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::identity(1, 1);
    let p = dare(&a, &b, &q, &r);
    let (nx, nu) = (2, 1);
    let nz = nu * n_h;
    // x(k) = Phi_k x0 + Gam_k z
    let mut phis = vec![DMatrix::identity(nx, nx)];
    let mut gams = vec![DMatrix::zeros(nx, nz)];
    for k in 0..n_h {
        let phi = &a * &phis[k];
        let mut gam = &a * &gams[k];
        gam.view_mut((0, k * nu), (nx, nu)).copy_from(&b);
        phis.push(phi);
        gams.push(gam);
    }
    let mut h = DMatrix::zeros(nz, nz);
    let mut f_theta = DMatrix::zeros(nz, nx);
    let mut y = DMatrix::zeros(nx, nx);
    for k in 0..=n_h {
        let w = if k == n_h { &p } else { &q };
        h += gams[k].transpose() * w * &gams[k] * 2.0;
        f_theta += gams[k].transpose() * w * &phis[k] * 2.0;
        y += phis[k].transpose() * w * &phis[k] * 2.0;
    }
    h += DMatrix::identity(nz, nz) * 2.0;
    let mut rows: Vec<(Vec<f64>, f64, Vec<f64>)> = vec![];
    for k in 0..n_h {
        let mut e = vec![0.0; nz];
        e[k] = 1.0;
        rows.push((e.clone(), 1.0, vec![0.0; nx]));
        e[k] = -1.0;
        rows.push((e, 1.0, vec![0.0; nx]));
    }
    for k in 1..=n_h {
        for i in 0..nx {
            let g: Vec<f64> = gams[k].row(i).iter().copied().collect();
            let ph: Vec<f64> = phis[k].row(i).iter().copied().collect();
            rows.push((g.clone(), 10.0, ph.iter().map(|v| -v).collect()));
            rows.push((g.iter().map(|v| -v).collect(), 10.0, ph.clone()));
        }
    }
    let mut eqs = vec![];
    if terminal_eq {
        for i in 0..nx {
            eqs.push(rows.len());
            let g: Vec<f64> = gams[n_h].row(i).iter().copied().collect();
            let ph: Vec<f64> = phis[n_h].row(i).iter().map(|v| -v).collect();
            rows.push((g, 0.0, ph));
        }
    }
    let m = rows.len();
    MpQp {
        h,
        f: DVector::zeros(nz),
        f_theta,
        a: DMatrix::from_fn(m, nz, |i, j| rows[i].0[j]),
        b: DVector::from_fn(m, |i, _| rows[i].1),
        b_theta: DMatrix::from_fn(m, nx, |i, j| rows[i].2[j]),
        equalities: eqs,
        theta_min: DVector::from_element(nx, -10.0),
        theta_max: DVector::from_element(nx, 10.0),
        y,
        c: DVector::zeros(nx),
        c0: 0.0,
    }
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let eq = args.get(2).map(|s| s == "eq").unwrap_or(false);
    for nh in args[1].split(',').map(|s| s.parse::<usize>().unwrap()) {
        let qp = di(nh, eq);
        let t = std::time::Instant::now();
        let sol = tessera::solver::solve(&qp, &Default::default());
        match sol {
            Ok(s) => println!(
                "N={nh}: {} regions in {:.3}s; counters {:?}",
                s.regions.len(),
                t.elapsed().as_secs_f64(),
                s.counters
            ),
            Err(e) => println!("N={nh}: error {e}"),
        }
    }
}
