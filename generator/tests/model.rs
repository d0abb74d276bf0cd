//! Check values of the quadrotor model builder (docs/quadrotor-model.md) and the
//! options' error messages.

use nalgebra::{DMatrix, DVector};
use tessera::model::quadrotor::*;
use tessera::problem::{parse_toml, ProblemKind};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn disc(rates: [f64; 3], ts: f64) -> (DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
    let p = Physical::default();
    let (a, b, c) = linearize(&p, rates, [0.0; 3]);
    discretize(&a, &b, &c, ts).unwrap()
}

#[test]
fn physical_constants() {
    let p = Physical::default();
    assert!(close(p.a1(), -0.78, 1e-12));
    assert!(close(p.a3(), 0.78, 1e-12));
    assert!(close(p.a5(), 0.0, 1e-15));
    assert!(close(p.arm / p.ixx, 42.0, 1e-12));
    assert!(close(1.0 / p.izz, 112.36, 5e-3));
    assert!(close(p.jr / p.ixx, 1.102e-2, 1e-6));
    assert!(close(p.omega_r_max(), 633.3, 0.05));
}

#[test]
fn check_values_hover_ts05() {
    let (ad, bd, fd) = disc([0.0; 3], 0.5);
    for blk in 0..3 {
        let i = 2 * blk;
        assert!(close(ad[(i, i)], 1.0, 1e-12));
        assert!(close(ad[(i, i + 1)], 0.5, 1e-12));
        assert!(close(ad[(i + 1, i)], 0.0, 1e-12));
        assert!(close(ad[(i + 1, i + 1)], 1.0, 1e-12));
    }
    assert!(close(bd[(0, 1)], 5.25, 1e-10));
    assert!(close(bd[(1, 1)], 21.0, 1e-10));
    assert!(close(bd[(4, 3)], 14.0449, 1e-4));
    assert!(close(bd[(5, 3)], 56.1798, 1e-4));
    // Dead columns: δU1 always, δΩr at hover.
    assert!(bd.column(0).amax() == 0.0 && bd.column(4).amax() == 0.0);
    assert!(fd.amax() == 0.0);
}

#[test]
fn check_values_hover_ts01() {
    let (_, bd, _) = disc([0.0; 3], 0.1);
    assert!(close(bd[(0, 1)], 0.21, 1e-12));
    assert!(close(bd[(1, 1)], 4.2, 1e-12));
    assert!(close(bd[(4, 3)], 0.561798, 1e-6));
    assert!(close(bd[(5, 3)], 11.235955, 1e-6));
}

#[test]
fn check_values_plus_003_mode() {
    let (ad, _, fd) = disc([0.03; 3], 0.5);
    assert!(close(ad[(1, 3)], -0.011700, 1e-6), "{}", ad[(1, 3)]);
    assert!(close(ad[(3, 1)], 0.011700, 1e-6), "{}", ad[(3, 1)]);
    let want = [8.809e-5, 3.530e-4, -8.741e-5, -3.489e-4, 0.0, 0.0];
    for (i, w) in want.iter().enumerate() {
        assert!(close(fd[i], *w, 1e-7), "fd[{i}] = {:e}, want {w:e}", fd[i]);
    }
}

#[test]
fn check_values_wind() {
    let o = QuadrotorOptions::default();
    let f = wind_force(&o);
    for (v, w) in f.iter().zip([0.0350, 0.2738, 0.0512]) {
        assert!(close(*v, w, 1e-4), "F = {f:?}");
    }
    let a = wind_acceleration(&o);
    assert!(close(a[0], -1.095, 1e-3) && close(a[1], 0.140, 1e-3) && a[2] == 0.0);
    let o = QuadrotorOptions {
        lever: 0.21,
        ..QuadrotorOptions::default()
    };
    let a = wind_acceleration(&o);
    assert!(
        close(a[0], -11.50, 1e-2) && close(a[1], 1.47, 1e-2),
        "{a:?}"
    );
}

fn load(o: &QuadrotorOptions) -> tessera::problem::Problem {
    let built = build(o, "test").unwrap();
    parse_toml(&built.to_toml().unwrap()).unwrap()
}

#[test]
fn files_load_and_match_the_builder() {
    let o = QuadrotorOptions {
        wind: Wind::WorstCase,
        ..QuadrotorOptions::default()
    };
    let p = load(&o);
    let ProblemKind::Cftoc(c) = &p.kind else {
        panic!("not a CFTOC")
    };
    assert_eq!(c.modes.len(), 3);
    assert_eq!(c.nu(), 5);
    let acc = wind_acceleration(&o);
    for (m, d) in c.modes.iter().zip(mode_defs(3, Scheduling::Paper)) {
        let (a, b, cc) = linearize(&o.physical, d.rates, acc);
        let (ad, bd, fd) = discretize(&a, &b, &cc, 0.5).unwrap();
        assert!((&m.system.a - ad).amax() < 1e-14);
        assert!((&m.system.b - bd).amax() < 1e-12);
        assert!((&m.system.c - fd).amax() < 1e-14);
        let g = m.guard.as_ref().unwrap();
        assert_eq!(g.k.len(), 22);
    }
    assert_eq!(c.horizon, 4);
    assert_eq!(
        c.constraints.terminal,
        tessera::problem::TerminalConstraint::Origin
    );
    assert_eq!(c.cost.q[(0, 0)], 1e6);
    assert_eq!(c.cost.r[(4, 4)], 100.0);
}

#[test]
fn yaw_rate_guards_cover_the_rate_space() {
    for m in [3, 5] {
        let defs = mode_defs(m, Scheduling::YawRate);
        let mut iv: Vec<(f64, f64)> = defs.iter().map(|d| d.intervals[2].unwrap()).collect();
        iv.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(iv[0].0, -1.0);
        assert_eq!(iv[m - 1].1, 1.0);
        assert!(iv.windows(2).all(|w| w[0].1 == w[1].0));
        assert!(defs
            .iter()
            .all(|d| d.intervals[0].is_none() && d.rates[0] == 0.0));
    }
}

#[test]
fn measured_wind_is_a_parameter() {
    let o = QuadrotorOptions {
        inputs: Inputs::Torques,
        scheduling: Scheduling::YawRate,
        wind: Wind::Measured,
        ..QuadrotorOptions::default()
    };
    let p = load(&o);
    let ProblemKind::Cftoc(c) = &p.kind else {
        panic!("not a CFTOC")
    };
    assert_eq!(c.nw(), 2);
    assert_eq!(c.theta_names()[6..], ["gust_phi", "gust_theta"]);
    assert!(close(c.parameters[0].max[0], 1.095, 1e-3));
    // E of the hover mode: ZOH of a unit acceleration on φ̇: (Ts²/2, Ts) on (φ, φ̇).
    let e = c.e_matrix(0);
    assert!(close(e[(0, 0)], 0.125, 1e-12) && close(e[(1, 0)], 0.5, 1e-12));
    assert!(c.modes.iter().all(|m| m.system.c.amax() == 0.0));
}

#[test]
fn rotor_polytope_contains_hover_and_matches_the_mixer() {
    let p = Physical::default();
    let (hu, k) = rotor_rows(&p, Inputs::Paper);
    assert_eq!(hu.len(), 8);
    // Hover (u = 0) is strictly inside.
    assert!(k.iter().all(|&v| v > 0.0));
    // Full thrust δU1 = U1max − U1° puts every rotor at Ωmax²: upper rows tight.
    let u = [p.u1_max - p.u1_hover, 0.0, 0.0, 0.0, 0.0];
    for i in 0..4 {
        let lhs: f64 = hu[2 * i].iter().zip(&u).map(|(a, b)| a * b).sum();
        assert!(close(lhs, k[2 * i], 1e-12));
    }
    // |U2| = 2.81 N is the largest roll torque at hover thrust (docs/quadrotor-model.md).
    let (hu, k) = rotor_rows(&p, Inputs::Torques);
    let u2 = (0..8)
        .filter(|&r| hu[r][0] > 0.0)
        .map(|r| k[r] / hu[r][0])
        .fold(f64::INFINITY, f64::min);
    assert!(close(u2, 2.8075, 1e-3), "{u2}");
}

#[test]
fn bad_options_are_named() {
    let bad = |o: QuadrotorOptions, opt: &str| {
        let e = build(&o, "x").unwrap_err();
        assert_eq!(e.option, opt, "{e}");
        assert!(e.message.contains("fix"), "{e}");
    };
    let d = QuadrotorOptions::default;
    bad(QuadrotorOptions { modes: 2, ..d() }, "--modes");
    bad(QuadrotorOptions { ts: 0.0, ..d() }, "--ts");
    bad(
        QuadrotorOptions {
            ts: f64::NAN,
            ..d()
        },
        "--ts",
    );
    bad(QuadrotorOptions { horizon: 0, ..d() }, "--horizon");
    bad(QuadrotorOptions { lever: -1.0, ..d() }, "--lever");
    bad(
        QuadrotorOptions {
            gust: [0.0, 0.0, 1.0],
            wind: Wind::Measured,
            ..d()
        },
        "--gust",
    );
}

#[test]
fn output_is_deterministic() {
    let o = QuadrotorOptions {
        modes: 5,
        actuators: Actuators::RotorPolytope,
        ..QuadrotorOptions::default()
    };
    let a = build(&o, "c").unwrap().to_toml().unwrap();
    let b = build(&o, "c").unwrap().to_toml().unwrap();
    assert_eq!(a, b);
    assert!(a.starts_with("# Generated by `c`"));
    load(&o);
}

/// Every checked-in quadrotor file is exactly what the command in its header produces.
#[test]
fn checked_in_files_are_reproducible() {
    use clap::Parser;
    #[derive(Parser)]
    struct Cli {
        #[command(subcommand)]
        model: tessera::model::ModelCommand,
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems");
    let mut checked = 0;
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    names.sort();
    for path in names {
        let text = std::fs::read_to_string(&path).unwrap();
        let Some(rest) = text.strip_prefix("# Generated by `tessera model ") else {
            continue;
        };
        let command = &rest[..rest.find('`').unwrap()];
        let argv = std::iter::once("tessera").chain(command.split_whitespace());
        let cli = Cli::try_parse_from(argv).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let tessera::model::ModelCommand::Quadrotor(args) = &cli.model;
        let (options, _) = args.to_options().unwrap();
        let built = build(&options, &args.command_line()).unwrap();
        assert_eq!(
            built.to_toml().unwrap(),
            text,
            "{} differs from its command's output; run sh problems/generate_quadrotor.sh",
            path.display()
        );
        checked += 1;
    }
    assert_eq!(
        checked, 16,
        "the 16 generated quadrotor files (problems/generate_quadrotor.sh)"
    );
}

/// The CLI: bad options exit with 2 and name the option; no panic.
#[test]
fn cli_bad_option_names_the_option() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_tessera"))
        .args(["model", "quadrotor", "--modes", "2", "-o"])
        .arg(std::env::temp_dir().join("tessera_model_bad.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--modes") && err.contains("fix"), "{err}");
}
