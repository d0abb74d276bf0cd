//! Closed-loop tests: the nonlinear quadrotor plant flown by the explicit controllers. Each test
//! asserts a physical property that a wrong controller, plant or wiring would break.

use std::path::PathBuf;

use tessera::sim::{run_scenario, scenario::Scenario, Generated, Report, SimOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn problem(name: &str) -> String {
    root()
        .join("problems")
        .join(name)
        .display()
        .to_string()
        .replace('\\', "/")
}

fn out_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tessera-sim-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(text: &str, test: &str) -> Report {
    let s = Scenario::parse(text).unwrap_or_else(|e| panic!("scenario: {e}"));
    run_scenario(
        &s,
        &out_dir(test),
        &Generated::default(),
        &SimOptions::default(),
    )
    .unwrap_or_else(|e| panic!("simulation: {e}"))
}

/// A scenario without wind flown by one controller (`evaluator` as in scenario files).
fn one_controller(
    name: &str,
    duration: f64,
    initial_state: &str,
    problem_file: &str,
    evaluator: &str,
) -> String {
    format!(
        r#"
name = "{name}"
duration = {duration:?}
initial_state = {initial_state}
[[controllers]]
label = "{evaluator}"
problem = "{}"
evaluator = "{evaluator}"
gust = "none"
"#,
        problem(problem_file)
    )
}

/// Slack on the plant's state constraints: the controller enforces them on its linear model at
/// the samples; the nonlinear plant between samples may exceed them by this much.
const STATE_SLACK: f64 = 1e-3;

#[test]
fn torque_inputs_ts01_respect_the_constraints_and_settle() {
    let text = one_controller(
        "t01",
        4.0,
        "[0.2, 0.0, -0.2, 0.0, 0.2, 0.0]",
        "quadrotor_m1_torques_ts01_n4_xN0.toml",
        "tree",
    );
    let r = run(&text, "t01");
    let m = &r.runs[0].metrics;
    assert_eq!(m.infeasible_steps, 0, "{m:?}");
    assert_eq!(r.runs[0].ts, 0.1, "Ts is read from the problem");
    for a in 0..3 {
        assert!(m.max_abs_rate[a] <= 1.0 + STATE_SLACK, "rate {a}: {m:?}");
    }
    // Monotone approach: no overshoot beyond the initial offset.
    assert!(m.max_angle_error.iter().all(|e| *e <= 0.2 + 1e-9), "{m:?}");
    assert!(m.omega_sq_range[0] >= 0.0 && m.omega_sq_range[1] <= m.omega_max_sq);
    // x(N) = 0 with N = 4 at Ts = 0.1 s: the linear model is at rest after 0.4 s; the nonlinear
    // plant (gyroscopic and Euler coupling) needs a few more samples to enter the 0.01 rad band.
    let settle = m.settling_time.expect("settles");
    assert!(settle <= 1.0, "settling time {settle} s > 1 s");
    assert!(m.steady_state_error < 1e-4, "{m:?}");
}

#[test]
fn evaluators_agree_in_the_loop_and_rotor_limits_hold() {
    // The paper's five-input problem at Ts = 0.5 s: |U2| <= 5.61 in the box but the rotors only
    // give U1°/2 = 2.81 N at hover thrust; whatever is commanded, the applied input must stay
    // inside what the rotors can produce. (The mixer's clipping itself is unit-tested in
    // sim::plant; these controllers never command that much from feasible states.)
    let text = format!(
        r#"
name = "agree"
duration = 6.0
initial_state = [0.4, 0.0, -0.3, 0.0, 0.5, 0.0]
[[controllers]]
label = "reference"
problem = "{p}"
evaluator = "reference"
gust = "none"
[[controllers]]
label = "tree"
problem = "{p}"
evaluator = "tree"
gust = "none"
[[controllers]]
label = "oracle"
problem = "{p}"
evaluator = "oracle"
gust = "none"
"#,
        p = problem("quadrotor_m1_paper_ts05_n4_xN0.toml")
    );
    let r = run(&text, "agree");
    assert_eq!(r.runs[0].inputs.len(), 5, "paper layout inferred");
    for run in &r.runs {
        assert_eq!(run.metrics.infeasible_steps, 0, "{}", run.label);
        let p = &run.metrics.peak_input;
        assert!(
            p[0] <= 5.615 / 2.0 + 1e-9 && p[1] <= 5.615 / 2.0 + 1e-9,
            "{p:?}"
        );
        assert!(run.metrics.omega_sq_range[1] <= run.metrics.omega_max_sq);
    }
    // Same explicit law: identical trajectories for reference and tree; the oracle within its
    // solver tolerance.
    let diff = |a: usize, b: usize| {
        r.runs[a]
            .samples
            .iter()
            .zip(&r.runs[b].samples)
            .flat_map(|(x, y)| x.x.iter().zip(&y.x).map(|(p, q)| (p - q).abs()))
            .fold(0.0, f64::max)
    };
    assert!(diff(0, 1) < 1e-9, "reference vs tree {}", diff(0, 1));
    assert!(diff(0, 2) < 1e-4, "reference vs oracle {}", diff(0, 2));
}

/// The torque problem at Ts = 0.1 s with the roll/pitch wind acceleration as a measured
/// parameter w (rad/s²), entering ẋ through E.
fn wind_problem(dir: &std::path::Path) -> PathBuf {
    let base =
        std::fs::read_to_string(root().join("problems/quadrotor_m1_torques_ts01_n4_xN0.toml"))
            .unwrap()
            .replace(
                "name = \"quadrotor_m1_torques_ts01_n4_xN0\"",
                "name = \"test_wind\"",
            );
    let text = format!(
        "{base}\n[[parameters]]\nname = \"wind\"\nE = [[0, 0], [1, 0], [0, 0], [0, 1], [0, 0], [0, 0]]\nmin = [-1.5, -1.5]\nmax = [1.5, 1.5]\n"
    );
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join("test_wind.toml");
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn measured_gust_is_held_offset_free_and_never_infeasible() {
    let dir = out_dir("wind-problem");
    let wind = wind_problem(&dir);
    let text = format!(
        r#"
name = "wind"
duration = 6.0
initial_state = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
[gust]
velocity = [1.38, 3.86, 1.67]
start = 1.0
end = 4.0
[[controllers]]
label = "measured"
problem = "{}"
evaluator = "tree"
gust = "measured"
[[controllers]]
label = "unaware"
problem = "{}"
evaluator = "tree"
gust = "none"
"#,
        wind.display().to_string().replace('\\', "/"),
        problem("quadrotor_m1_torques_ts01_n4_xN0.toml")
    );
    let r = run(&text, "wind");
    let measured = &r.runs[0].metrics;
    let unaware = &r.runs[1].metrics;
    // The gust (−1.095, +0.140) rad/s² lies inside the parameter box ±1.5: always feasible.
    assert_eq!(measured.infeasible_steps, 0, "{measured:?}");
    // Offset-free: the measured gust is cancelled (mean |angle| over the gust's last quarter,
    // [3.25, 4] s here).
    let hold = measured.gust_hold_error.unwrap();
    let offset = unaware.gust_hold_error.unwrap();
    assert!(hold < 1e-6, "measured gust: hold error {hold}");
    assert!(
        offset > 3.0 * hold,
        "unaware controller should show an offset: {offset} vs {hold}"
    );
    // Its last second inside the gust is at rest to 1e-6 rad.
    let last = r.runs[0]
        .samples
        .iter()
        .filter(|s| s.t > 3.0 && s.t < 4.0)
        .map(|s| s.x[0].abs().max(s.x[2].abs()))
        .fold(0.0, f64::max);
    assert!(
        last < 1e-6,
        "roll/pitch during the gust's last second: {last}"
    );
}

#[test]
fn infeasible_states_are_counted_and_fall_back() {
    // 0.8 rad roll cannot reach x(N) = 0 in 0.4 s with |rate| <= 1: outside the feasible set.
    let text = format!(
        r#"
name = "outside"
duration = 1.0
initial_state = [0.8, 0.0, 0.0, 0.0, 0.0, 0.0]
fallback = "zero"
[[controllers]]
label = "tree"
problem = "{}"
evaluator = "tree"
gust = "none"
"#,
        problem("quadrotor_m1_torques_ts01_n4_xN0.toml")
    );
    let r = run(&text, "outside");
    let m = &r.runs[0].metrics;
    assert_eq!(m.infeasible_steps, m.steps, "{m:?}");
    assert_eq!(m.first_infeasible_time, Some(0.0));
    assert!(r.runs[0].samples.iter().all(|s| s.status == 1));
    // Zero-deviation fallback: no torque, the angle stays.
    assert!((r.runs[0].samples.last().unwrap().x[0] - 0.8).abs() < 1e-12);
}

#[test]
fn noisy_runs_are_deterministic() {
    let text = format!(
        r#"
name = "noise"
duration = 2.0
initial_state = [0.1, 0.0, 0.1, 0.0, 0.1, 0.0]
[noise]
seed = 7
std = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3]
[[controllers]]
label = "tree"
problem = "{}"
evaluator = "tree"
gust = "none"
"#,
        problem("quadrotor_m1_torques_ts01_n4_xN0.toml")
    );
    let a = run(&text, "noise-a");
    let b = run(&text, "noise-b");
    let xa: Vec<[f64; 6]> = a.runs[0].samples.iter().map(|s| s.x).collect();
    let xb: Vec<[f64; 6]> = b.runs[0].samples.iter().map(|s| s.x).collect();
    assert_eq!(xa, xb);
    let clean = run(&text.replace("seed = 7", "seed = 8"), "noise-c");
    assert_ne!(
        xa,
        clean.runs[0]
            .samples
            .iter()
            .map(|s| s.x)
            .collect::<Vec<_>>()
    );
}

#[test]
fn bad_scenarios_are_clear_errors() {
    let cases = [
        ("name = \"x\"\nduration = 1\ninitial_state = [0,0,0,0,0,0]\nbogus = 1\n[[controllers]]\nlabel = \"a\"\nproblem = \"p.toml\"\nevaluator = \"tree\"\ngust = \"none\"\n", "bogus"),
        ("name = \"x\"\nduration = 1\ninitial_state = [0,0,0]\n[[controllers]]\nlabel = \"a\"\nproblem = \"p.toml\"\nevaluator = \"tree\"\ngust = \"none\"\n", "initial_state"),
        ("name = \"x\"\nduration = -1\ninitial_state = [0,0,0,0,0,0]\n[[controllers]]\nlabel = \"a\"\nproblem = \"p.toml\"\nevaluator = \"tree\"\ngust = \"none\"\n", "duration"),
        ("name = \"x\"\nduration = 1\ninitial_state = [0,0,0,0,0,0]\n[[controllers]]\nlabel = \"a\"\nproblem = \"p.toml\"\nevaluator = \"fast\"\ngust = \"none\"\n", "evaluator"),
        ("name = \"x\"\nduration = 1\ninitial_state = [0,0,0,0,0,0]\n[gust]\nvelocity = [1,2,3]\nstart = 5\nend = 2\n[[controllers]]\nlabel = \"a\"\nproblem = \"p.toml\"\nevaluator = \"tree\"\ngust = \"none\"\n", "gust.start"),
        ("name = \"x\"\nduration = 1\ninitial_state = [0,0,0,0,0,0]\ncontrollers = []\n", "controllers"),
    ];
    for (text, field) in cases {
        let e = Scenario::parse(text).expect_err(field);
        assert!(e.contains(field), "error for {field}: {e}");
    }
    // A missing problem file names the file.
    let s = Scenario::parse("name = \"x\"\nduration = 1\ninitial_state = [0,0,0,0,0,0]\n[[controllers]]\nlabel = \"a\"\nproblem = \"/nonexistent/p.toml\"\nevaluator = \"tree\"\ngust = \"none\"\n").unwrap();
    let e = run_scenario(
        &s,
        &out_dir("bad"),
        &Generated::default(),
        &SimOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("/nonexistent/p.toml") && e.contains("controllers[0]"),
        "{e}"
    );
    // gust = "measured" on a problem without parameters.
    let s = Scenario::parse(&format!("name = \"x\"\nduration = 1\ninitial_state = [0,0,0,0,0,0]\n[[controllers]]\nlabel = \"a\"\nproblem = \"{}\"\nevaluator = \"oracle\"\ngust = \"measured\"\n", problem("quadrotor_m1_torques_ts01_n4_xN0.toml"))).unwrap();
    let e = run_scenario(
        &s,
        &out_dir("bad2"),
        &Generated::default(),
        &SimOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("parameters"), "{e}");
}

#[test]
fn scenario_files_parse_and_start_feasible() {
    let dir = root().join("scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        n += 1;
        let s = Scenario::load(&path).unwrap_or_else(|e| panic!("{e}"));
        for c in &s.controllers {
            let p = s.problem_path(c);
            if !p.exists() {
                // Problems of `tessera model quadrotor` not yet on this branch.
                eprintln!(
                    "{}: {} not present, feasibility not checked",
                    path.display(),
                    p.display()
                );
                continue;
            }
            let problem = tessera::problem::load(&p).unwrap();
            let mut theta = s.initial_state.clone();
            if let tessera::problem::ProblemKind::Cftoc(cf) = &problem.kind {
                theta.resize(cf.ntheta(), 0.0);
            }
            let r = tessera::oracle::solve_at(&problem, &theta).unwrap();
            assert!(
                matches!(r, tessera::oracle::OracleResult::Optimal { .. }),
                "{}: initial state infeasible for {}",
                path.display(),
                c.label
            );
        }
    }
    assert!(n >= 6, "expected the figure scenarios in scenarios/");
}

#[test]
fn simulate_command_writes_csv_metrics_and_plots_and_caches_artifacts() {
    let dir = out_dir("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("cli.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"cli\"\ntitle = \"CLI test\"\nduration = 2.0\ninitial_state = [0.1, 0, 0, 0, 0, 0]\n[gust]\nvelocity = [0, 1, 0]\nstart = 0.5\nend = 1.5\n[[controllers]]\nlabel = \"tree\"\nproblem = \"{}\"\nevaluator = \"tree\"\ngust = \"none\"\n",
            problem("quadrotor_m1_torques_ts01_n4_xN0.toml")
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let bin = env!("CARGO_BIN_EXE_tessera");
    let run = || {
        std::process::Command::new(bin)
            .args([
                "simulate",
                scenario.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    let first = run();
    let stderr = String::from_utf8_lossy(&first.stderr).to_string();
    assert!(first.status.success(), "{stderr}");
    assert!(String::from_utf8_lossy(&first.stdout).contains("| controller |"));
    let csv = std::fs::read_to_string(out.join("cli_trajectory.csv")).unwrap();
    assert!(csv.starts_with("controller,t,phi,dphi"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("cli_metrics.json")).unwrap())
            .unwrap();
    assert_eq!(json["runs"][0]["metrics"]["infeasible_steps"], 0);
    assert!(std::fs::read_to_string(out.join("cli.svg"))
        .unwrap()
        .contains("<svg"));
    assert!(std::fs::read(out.join("cli.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
    let second = run();
    assert!(second.status.success());
    assert!(
        String::from_utf8_lossy(&second.stderr).contains("(cached)"),
        "second run re-synthesised"
    );
    // A bad scenario: exit code 2 and the field named.
    std::fs::write(
        &scenario,
        "name = \"cli\"\nduration = 2.0\ninitial_state = [0.1]\n",
    )
    .unwrap();
    let bad = run();
    assert_eq!(bad.status.code(), Some(2));
    let e = String::from_utf8_lossy(&bad.stderr).to_string();
    assert!(e.contains("error:") && e.contains("controllers"), "{e}");
}

#[test]
fn fixed_gust_on_a_problem_without_one_is_an_error() {
    let s = Scenario::parse(&format!("name = \"x\"\nduration = 1\ninitial_state = [0,0,0,0,0,0]\n[[controllers]]\nlabel = \"a\"\nproblem = \"{}\"\nevaluator = \"oracle\"\ngust = \"fixed\"\n", problem("quadrotor_m1_torques_ts01_n4_xN0.toml"))).unwrap();
    let e = run_scenario(
        &s,
        &out_dir("fixed"),
        &Generated::default(),
        &SimOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("affine term") && e.contains("_gust"), "{e}");
}
