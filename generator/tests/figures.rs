//! The paper's figures 4–8, each flown from its scenario file under `scenarios/` exactly as
//! `tessera simulate FILE` flies it (the shipped generated controllers are compiled into the
//! `tessera` binary only; here their artifacts go through the search tree, which walks the same
//! tables). Every other scenario file runs too, with the plant's limits checked. One test, so
//! that the artifacts (M = 5: 90 k regions, two minutes each) are synthesised once and shared in
//! a fixed order; every failed property is collected and reported together.

use std::path::{Path, PathBuf};

use tessera::oracle::OracleResult;
use tessera::sim::scenario::{EvaluatorKind, GustKnowledge, Scenario};
use tessera::sim::{run_scenario, Generated, Report, Run, SimOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Slack on the plant's state constraints: the controller enforces them on its linear model at
/// the samples; the nonlinear plant between samples may exceed them by this much.
const STATE_SLACK: f64 = 1e-3;
/// An angle "held": the measured gust is cancelled to rounding (the plant's gust is the model's
/// and starts on a sample instant).
const HELD: f64 = 1e-6;
/// Infeasible steps of a run that expects them whose state the online PWA optimum re-checks.
const ORACLE_RECHECKS: usize = 4;

/// Failed properties, reported together at the end.
#[derive(Default)]
struct Findings(Vec<String>);

impl Findings {
    fn check(&mut self, ok: bool, what: impl FnOnce() -> String) {
        if !ok {
            self.0.push(what());
        }
    }
}

fn fly(file: &str, cache: &Path) -> (Scenario, Report) {
    let path = root().join("scenarios").join(file);
    let mut s = Scenario::load(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    for c in &mut s.controllers {
        if c.evaluator == EvaluatorKind::Generated {
            c.evaluator = EvaluatorKind::Tree;
            c.generated = None;
        }
    }
    let started = std::time::Instant::now();
    // One output directory for all: the files are named by scenario, and the artifacts that
    // scenarios share are synthesised once (its `artifacts/` cache).
    let r = run_scenario(&s, cache, &Generated::default(), &SimOptions::default())
        .unwrap_or_else(|e| panic!("{file}: {e}"));
    eprintln!("{file}: {:.1} s", started.elapsed().as_secs_f64());
    (s, r)
}

fn run<'a>(r: &'a Report, label: &str) -> &'a Run {
    r.runs
        .iter()
        .find(|run| run.label == label)
        .unwrap_or_else(|| panic!("no controller labelled {label:?}"))
}

/// The limits every run must keep unless it expects infeasible steps: |rate| <= 1 rad/s on the
/// plant, rotor speeds within [0, Ωmax²], and no step without a feasible control when the
/// controller knows the gust it meets (or meets none).
fn limits(f: &mut Findings, s: &Scenario, run: &Run) {
    let m = &run.metrics;
    let what = format!("{} / {}", s.name, run.label);
    let gust_unknown = s.gust.is_some() && run.gust == GustKnowledge::None;
    if !gust_unknown {
        f.check(m.infeasible_steps == 0, || {
            format!("{what}: {} infeasible steps", m.infeasible_steps)
        });
    }
    f.check(
        m.max_abs_rate.iter().all(|r| *r <= 1.0 + STATE_SLACK),
        || format!("{what}: rates {:?} beyond 1 rad/s", m.max_abs_rate),
    );
    f.check(
        m.omega_sq_range[0] >= 0.0 && m.omega_sq_range[1] <= m.omega_max_sq,
        || format!("{what}: rotor speeds² {:?}", m.omega_sq_range),
    );
}

/// A run that leaves the feasible set: each of its first infeasible control instants is
/// infeasible for the online PWA optimum too (the explicit law has no hole there).
fn infeasible_confirmed_online(f: &mut Findings, s: &Scenario, run: &Run) {
    let what = format!("{} / {}", s.name, run.label);
    let spec = s.controllers.iter().find(|c| c.label == run.label).unwrap();
    let problem = tessera::problem::load(&s.problem_path(spec)).unwrap();
    let at_instants = run
        .samples
        .iter()
        .filter(|x| x.status == 1 && ((x.t / run.ts).round() * run.ts - x.t).abs() < 1e-9);
    let mut checked = 0;
    for sample in at_instants.take(ORACLE_RECHECKS) {
        let r = tessera::oracle::solve_at(&problem, &sample.x).unwrap();
        f.check(!matches!(r, OracleResult::Optimal { .. }), || {
            format!(
                "{what}: no control at t = {} s but the online optimum exists at {:?}",
                sample.t, sample.x
            )
        });
        checked += 1;
    }
    f.check(checked > 0, || {
        format!("{what}: expected infeasible steps, found none")
    });
}

/// Runs with the gust measured: held to [`HELD`] while it blows and after it.
fn offset_free(f: &mut Findings, figure: &str, r: &Report, labels: &[&str]) {
    for label in labels {
        let m = &run(r, label).metrics;
        f.check(
            m.gust_hold_error.is_some_and(|e| e < HELD) && m.steady_state_error < HELD,
            || format!("{figure} / {label}: not offset-free: {m:?}"),
        );
    }
}

/// Largest state difference between two runs over the logged samples.
fn max_state_difference(a: &Run, b: &Run) -> f64 {
    a.samples
        .iter()
        .zip(&b.samples)
        .flat_map(|(p, q)| p.x.iter().zip(&q.x).map(|(u, v)| (u - v).abs()))
        .fold(0.0, f64::max)
}

fn figure_4(f: &mut Findings, cache: &Path) {
    let (s, r) = fly("fig4_m3.toml", cache);
    for run in &r.runs {
        limits(f, &s, run);
        let m = &run.metrics;
        let what = format!("fig 4 / {}", run.label);
        // From 0.01 rad: no overshoot beyond the offset, regulated to zero.
        f.check(m.max_angle_error.iter().all(|e| *e <= 0.01 + 1e-9), || {
            format!("{what}: max angle error {:?}", m.max_angle_error)
        });
        f.check(m.steady_state_error < HELD, || {
            format!("{what}: steady-state error {}", m.steady_state_error)
        });
    }
    // The paper-literal guards: the rates stay inside the outermost mode (|rate| < 0.05).
    let m = &run(&r, "M = 3, paper inputs").metrics;
    f.check(
        m.max_abs_rate.iter().all(|r| *r <= 0.05 + STATE_SLACK),
        || format!("fig 4 / paper M = 3: rates {:?}", m.max_abs_rate),
    );
}

fn figure_5(f: &mut Findings, cache: &Path) {
    let (s, r) = fly("fig5_m135.toml", cache);
    for run in &r.runs {
        limits(f, &s, run);
    }
    // The rates never leave the hover mode's guard (−0.01, 0.01), so M = 3 and M = 5 choose the
    // hover sequence throughout and fly M = 1's trajectory (docs/paper-reproduction.md).
    let m1 = run(&r, "M = 1");
    f.check(m1.metrics.max_abs_rate.iter().all(|r| *r < 0.01), || {
        format!("fig 5 / M = 1: rates {:?}", m1.metrics.max_abs_rate)
    });
    for label in ["M = 3", "M = 5"] {
        let d = max_state_difference(m1, run(&r, label));
        f.check(d <= 1e-9, || {
            format!("fig 5: {label} differs from M = 1 by {d}")
        });
    }
    f.check(m1.metrics.steady_state_error < HELD, || {
        format!(
            "fig 5 / M = 1: steady state {}",
            m1.metrics.steady_state_error
        )
    });

    let (s, r) = fly("fig5_m135_torques.toml", cache);
    for run in &r.runs {
        limits(f, &s, run);
        let m = &run.metrics;
        f.check(m.steady_state_error < HELD, || {
            format!(
                "fig 5 torques / {}: steady state {}",
                run.label, m.steady_state_error
            )
        });
    }
}

fn figure_6(f: &mut Findings, cache: &Path) {
    let (s, r) = fly("fig6_m135_gust.toml", cache);
    // The paper-literal M = 3 and M = 5 with the worst-case gust fixed in the affine term
    // counter-steer before the gust starts and leave their guards (|rate| <= 0.05).
    let expect_infeasible = ["M = 3, gust fixed", "M = 5, gust fixed"];
    for run in &r.runs {
        if expect_infeasible.contains(&run.label.as_str()) {
            infeasible_confirmed_online(f, &s, run);
        } else {
            limits(f, &s, run);
        }
    }
    // The fixed gust is exact while it blows.
    let m = &run(&r, "M = 1, gust fixed").metrics;
    f.check(m.gust_hold_error.is_some_and(|e| e < HELD), || {
        format!(
            "fig 6 / M = 1 fixed: error in the gust {:?}",
            m.gust_hold_error
        )
    });
    // Measured: offset-free in and after the gust, and (paper M = 3 and M = 5) inside the hover
    // guard.
    offset_free(
        f,
        "fig 6",
        &r,
        &[
            "M = 1, gust measured",
            "M = 3, gust measured",
            "M = 5, gust measured",
            "M = 3 torques, gust measured",
        ],
    );
    for label in ["M = 3, gust measured", "M = 5, gust measured"] {
        let m = &run(&r, label).metrics;
        f.check(m.max_abs_rate.iter().all(|r| *r < 0.01), || {
            format!("fig 6 / paper {label}: rates {:?}", m.max_abs_rate)
        });
    }
}

fn figure_7(f: &mut Findings, cache: &Path) {
    let (s, r) = fly("fig7_m1_ts.toml", cache);
    for run in &r.runs {
        limits(f, &s, run);
    }
    // From 0.2 rad into ±0.01 rad within a stated time (measured 2.95 s and 0.85 s), and the
    // faster sampling faster (the paper's alternative to more modes).
    let slow = run(&r, "M = 1, Ts = 0.5 s").metrics.settling_time;
    let fast = run(&r, "M = 1, Ts = 0.1 s").metrics.settling_time;
    f.check(
        matches!((slow, fast), (Some(a), Some(b)) if b < a && a <= 3.5 && b <= 1.0),
        || format!("fig 7: settling Ts = 0.5 s {slow:?} (<= 3.5 s), Ts = 0.1 s {fast:?} (<= 1 s)"),
    );
}

fn figure_8(f: &mut Findings, cache: &Path) {
    let (s, r) = fly("fig8_m1_ts_gust.toml", cache);
    for run in &r.runs {
        limits(f, &s, run);
    }
    // Gust fixed: exact while it blows, an offset when it does not (after 125 s).
    for label in [
        "M = 1, Ts = 0.5 s, gust fixed",
        "M = 1, Ts = 0.1 s, gust fixed",
    ] {
        let m = &run(&r, label).metrics;
        f.check(
            m.gust_hold_error.is_some_and(|e| e < HELD) && m.steady_state_error > 0.01,
            || format!("fig 8 / {label}: {m:?}"),
        );
    }
    offset_free(
        f,
        "fig 8",
        &r,
        &[
            "M = 1, Ts = 0.5 s, gust measured",
            "M = 1, Ts = 0.1 s, gust measured",
            "M = 3 torques, Ts = 0.5 s, gust measured",
        ],
    );
}

/// Scenario files with a figure function above.
const FIGURES: &[&str] = &[
    "fig4_m3.toml",
    "fig5_m135.toml",
    "fig5_m135_torques.toml",
    "fig6_m135_gust.toml",
    "fig7_m1_ts.toml",
    "fig8_m1_ts_gust.toml",
];

#[test]
fn paper_figures_and_every_scenario_file_fly() {
    // Fresh for every run, so that the current code synthesises every artifact; the tables,
    // trajectories and plots stay for a reader (the artifacts, up to 500 MB each, go).
    let cache = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("figures");
    let _ = std::fs::remove_dir_all(&cache);
    eprintln!("figures: tables and plots in {}", cache.display());
    let mut f = Findings::default();
    figure_4(&mut f, &cache);
    figure_5(&mut f, &cache);
    figure_6(&mut f, &cache);
    figure_7(&mut f, &cache);
    figure_8(&mut f, &cache);
    // Every other scenario file (the demo's, the M = 1 comparison, the preliminary ones).
    let mut others = 0;
    for dir in ["scenarios", "scenarios/preliminary"] {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("toml"))
            .collect();
        paths.sort();
        for path in paths {
            let file = path.file_name().unwrap().to_str().unwrap().to_string();
            if dir == "scenarios" && FIGURES.contains(&file.as_str()) {
                continue;
            }
            if Scenario::load(&path).is_err() {
                continue; // problem files in scenarios/preliminary
            }
            let relative = match dir.strip_prefix("scenarios/") {
                Some(sub) => format!("{sub}/{file}"),
                None => file,
            };
            let (s, r) = fly(&relative, &cache);
            for run in &r.runs {
                limits(&mut f, &s, run);
            }
            others += 1;
        }
    }
    f.check(others >= 3, || {
        format!(
            "expected the demo, the M = 1 comparison and the preliminary scenarios; ran {others}"
        )
    });
    let _ = std::fs::remove_dir_all(cache.join("artifacts"));
    assert!(
        f.0.is_empty(),
        "{} failed properties:\n{}",
        f.0.len(),
        f.0.join("\n")
    );
}
