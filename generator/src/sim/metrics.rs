//! Closed-loop metrics and the CSV / JSON / Markdown writers.
//!
//! Definitions (angles' reference is 0, so the angle error is the angle):
//! - `max_angle_error`: max |φ|, |θ|, |ψ| over every RK4 sub-step of the run (rad).
//! - `rms_angle_error`: RMS of each angle over the logged states (uniform in time, rad).
//! - `settling_time`: from t = 0, the first logged time after which all three angles stay within
//!   the settling band until the gust starts (or the run ends without a gust); `None` if never.
//! - `recovery_time`: with a gust, the time after the gust ends until all angles stay within the
//!   band to the end of the run; `None` if never.
//! - `gust_hold_error`: with a gust, max over the axes of the mean |angle| over the last
//!   window of the gust (the offset while the gust blows); the window is [`HOLD_WINDOW`] s or a
//!   quarter of the gust's length, whichever is shorter.
//! - `steady_state_error`: max over the axes of the mean |angle| over the last
//!   min([`HOLD_WINDOW`], duration / 4) s of the run.
//! - `peak_input`: max |U2|, |U3| (N) and |U4| (N·m) actually applied (after saturation).
//! - `saturated_steps`: samples where the mixer clipped some Ωi² to [0, Ωmax²].
//! - `infeasible_steps`: samples where the controller had no feasible control (fallback used).
//! - `eval_time_mean_us`, `eval_time_median_us`, `eval_time_max_us`: wall-clock time of one
//!   control evaluation (θ → u, nothing else); the only non-deterministic numbers. The Markdown
//!   table shows median / max (the mean is skewed by scheduler hiccups on a loaded machine).

use std::fmt::Write as _;

use serde_json::json;

use super::plant::Actuation;
use super::scenario::Scenario;
use super::Run;
use super::Sample;

/// Longest window (s) over which the hold and steady-state errors are averaged; shorter runs
/// and gusts use a quarter of their length (see the module docs).
pub const HOLD_WINDOW: f64 = 10.0;

fn window(length: f64) -> f64 {
    HOLD_WINDOW.min(length / 4.0)
}

/// Accumulated during the simulation, at every RK4 sub-step.
#[derive(Clone, Debug)]
pub struct Raw {
    pub omega_max_sq: f64,
    pub eval_seconds: Vec<f64>,
    pub infeasible_steps: usize,
    pub first_infeasible: Option<f64>,
    pub max_abs_angle: [f64; 3],
    pub max_abs_rate: [f64; 3],
    pub peak_applied: [f64; 3],
    pub peak_commanded: [f64; 3],
    pub min_omega_sq: f64,
    pub max_omega_sq: f64,
    pub saturated_steps: usize,
}

impl Raw {
    pub fn new(omega_max_sq: f64) -> Self {
        Self {
            omega_max_sq,
            eval_seconds: Vec::new(),
            infeasible_steps: 0,
            first_infeasible: None,
            max_abs_angle: [0.0; 3],
            max_abs_rate: [0.0; 3],
            peak_applied: [0.0; 3],
            peak_commanded: [0.0; 3],
            min_omega_sq: f64::INFINITY,
            max_omega_sq: f64::NEG_INFINITY,
            saturated_steps: 0,
        }
    }
    pub fn record_state(&mut self, x: &[f64; 6]) {
        for a in 0..3 {
            self.max_abs_angle[a] = self.max_abs_angle[a].max(x[2 * a].abs());
            self.max_abs_rate[a] = self.max_abs_rate[a].max(x[2 * a + 1].abs());
        }
    }
    pub fn record_input(&mut self, cmd: &[f64; 4], act: &Actuation) {
        for a in 0..3 {
            self.peak_applied[a] = self.peak_applied[a].max(act.applied[a + 1].abs());
            self.peak_commanded[a] = self.peak_commanded[a].max(cmd[a + 1].abs());
        }
        for w in act.omega_sq {
            self.min_omega_sq = self.min_omega_sq.min(w);
            self.max_omega_sq = self.max_omega_sq.max(w);
        }
        if act.saturated {
            self.saturated_steps += 1;
        }
    }
}

#[derive(Clone, Debug, serde::Serialize)]
pub struct Metrics {
    pub max_angle_error: [f64; 3],
    pub rms_angle_error: [f64; 3],
    pub max_abs_rate: [f64; 3],
    pub settling_band: f64,
    pub settling_time: Option<f64>,
    pub recovery_time: Option<f64>,
    pub gust_hold_error: Option<f64>,
    pub steady_state_error: f64,
    pub peak_input: [f64; 3],
    pub peak_commanded_input: [f64; 3],
    /// Ωi² range actually applied (rad²/s²) and Ωmax².
    pub omega_sq_range: [f64; 2],
    pub omega_max_sq: f64,
    pub saturated_steps: usize,
    pub steps: usize,
    pub infeasible_steps: usize,
    pub first_infeasible_time: Option<f64>,
    pub eval_time_mean_us: f64,
    pub eval_time_median_us: f64,
    pub eval_time_max_us: f64,
}

fn within(s: &Sample, band: f64) -> bool {
    (0..3).all(|a| s.x[2 * a].abs() <= band)
}

/// First time in `samples` (restricted to [from, to)) after which every sample stays in band.
fn settle(samples: &[Sample], band: f64, from: f64, to: f64) -> Option<f64> {
    let window: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.t >= from - 1e-9 && s.t < to - 1e-9)
        .collect();
    let last_out = window.iter().rposition(|s| !within(s, band));
    match last_out {
        None => window.first().map(|s| s.t - from),
        Some(i) if i + 1 < window.len() => Some(window[i + 1].t - from),
        Some(_) => None,
    }
}

fn mean_abs_max(samples: &[Sample], from: f64, to: f64) -> f64 {
    let w: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.t >= from - 1e-9 && s.t <= to + 1e-9)
        .collect();
    if w.is_empty() {
        return 0.0;
    }
    (0..3)
        .map(|a| w.iter().map(|s| s.x[2 * a].abs()).sum::<f64>() / w.len() as f64)
        .fold(0.0, f64::max)
}

fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

impl Metrics {
    pub fn compute(scenario: &Scenario, samples: &[Sample], raw: &Raw, _ts: f64) -> Self {
        let band = scenario.band();
        let n = samples.len().max(1) as f64;
        let rms = std::array::from_fn(|a| {
            (samples.iter().map(|s| s.x[2 * a].powi(2)).sum::<f64>() / n).sqrt()
        });
        let end = scenario.duration;
        let (settling_time, recovery_time, gust_hold_error) = match &scenario.gust {
            Some(g) => (
                settle(samples, band, 0.0, g.start.min(end)),
                (g.end < end)
                    .then(|| settle(samples, band, g.end, end + 1.0))
                    .flatten(),
                Some(mean_abs_max(
                    samples,
                    g.end.min(end) - window(g.end.min(end) - g.start),
                    g.end.min(end),
                )),
            ),
            None => (settle(samples, band, 0.0, end + 1.0), None, None),
        };
        let evals = &raw.eval_seconds;
        Metrics {
            max_angle_error: raw.max_abs_angle,
            rms_angle_error: rms,
            max_abs_rate: raw.max_abs_rate,
            settling_band: band,
            settling_time,
            recovery_time,
            gust_hold_error,
            steady_state_error: mean_abs_max(samples, end - window(end), end),
            peak_input: raw.peak_applied,
            peak_commanded_input: raw.peak_commanded,
            omega_sq_range: [raw.min_omega_sq, raw.max_omega_sq],
            omega_max_sq: raw.omega_max_sq,
            saturated_steps: raw.saturated_steps,
            steps: evals.len(),
            infeasible_steps: raw.infeasible_steps,
            first_infeasible_time: raw.first_infeasible,
            eval_time_mean_us: 1e6 * evals.iter().sum::<f64>() / evals.len().max(1) as f64,
            eval_time_median_us: 1e6 * median(evals),
            eval_time_max_us: 1e6 * evals.iter().copied().fold(0.0, f64::max),
        }
    }
}

/// One row per logged state and controller.
pub fn trajectory_csv(runs: &[Run]) -> String {
    let nu = runs.iter().map(|r| r.inputs.len()).max().unwrap_or(0);
    let mut s = String::from(
        "controller,t,phi,dphi,theta,dtheta,psi,dpsi,U1,U2,U3,U4,Omega1_sq,Omega2_sq,Omega3_sq,Omega4_sq,Omega_r,wind_accel_phi,wind_accel_theta,wind_accel_psi,status",
    );
    for i in 1..=nu {
        let _ = write!(s, ",u{i}");
    }
    s.push('\n');
    for r in runs {
        let label = r.label.replace(['"', ','], " ");
        for m in &r.samples {
            let _ = write!(s, "{label},{}", m.t);
            for v in m.x.iter().chain(&m.applied).chain(&m.omega_sq) {
                let _ = write!(s, ",{v}");
            }
            let _ = write!(s, ",{}", m.omega_r);
            for v in &m.wind_accel {
                let _ = write!(s, ",{v}");
            }
            let _ = write!(s, ",{}", m.status);
            for i in 0..nu {
                match m.u.get(i) {
                    Some(v) => {
                        let _ = write!(s, ",{v}");
                    }
                    None => s.push(','),
                }
            }
            s.push('\n');
        }
    }
    s
}

pub fn metrics_json(scenario: &Scenario, runs: &[Run]) -> String {
    let v = json!({
        "scenario": scenario.name,
        "title": scenario.title,
        "duration_s": scenario.duration,
        "initial_state": scenario.initial_state,
        "gust": scenario.gust.as_ref().map(|g| json!({
            "velocity_m_s": g.velocity, "start_s": g.start, "end_s": g.end, "lever_m": g.lever(),
        })),
        "units": {
            "angles": "rad", "rates": "rad/s", "times": "s", "peak_input": "[N, N, N m] for [U2, U3, U4]",
            "omega_sq": "rad^2/s^2", "eval_time": "microseconds (wall clock, not deterministic)",
        },
        "runs": runs.iter().map(|r| json!({
            "label": r.label,
            "problem": r.problem.display().to_string(),
            "evaluator": format!("{:?}", r.evaluator).to_lowercase(),
            "gust_knowledge": format!("{:?}", r.gust).to_lowercase(),
            "inputs": r.inputs.iter().map(|i| i.label()).collect::<Vec<_>>(),
            "ts_s": r.ts,
            "metrics": r.metrics,
        })).collect::<Vec<_>>(),
    });
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

fn opt(v: Option<f64>, unit: &str) -> String {
    match v {
        Some(x) => format!("{x:.2} {unit}"),
        None => "never".into(),
    }
}

fn triple(v: &[f64; 3], digits: usize) -> String {
    format!("{:.d$} / {:.d$} / {:.d$}", v[0], v[1], v[2], d = digits)
}

pub fn metrics_markdown(scenario: &Scenario, runs: &[Run]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "### {}\n",
        scenario
            .title
            .clone()
            .unwrap_or_else(|| scenario.name.clone())
    );
    let _ = writeln!(
        s,
        "Initial state {:?}, {} s{}. Angles φ / θ / ψ in rad; settling band ±{} rad; peak input U2 / U3 (N) / U4 (N m) applied after rotor saturation; steady-state error: mean |angle| over the last {} s{}; evaluation times are wall clock.\n",
        scenario.initial_state,
        scenario.duration,
        match &scenario.gust {
            Some(g) => format!(
                ", gust ({}, {}, {}) m/s from {} s to {} s (lever {} m)",
                g.velocity[0], g.velocity[1], g.velocity[2], g.start, g.end, g.lever()
            ),
            None => ", no wind".into(),
        },
        scenario.band(),
        window(scenario.duration),
        match &scenario.gust {
            Some(g) => format!(
                ", error in gust: over the gust's last {} s",
                window(g.end.min(scenario.duration) - g.start)
            ),
            None => String::new(),
        }
    );
    let gust = scenario.gust.is_some();
    let _ = write!(
        s,
        "| controller | Ts (s) | max angle error | RMS angle error | settling time | steady-state error |"
    );
    if gust {
        s.push_str(" error in gust | recovery after gust |");
    }
    s.push_str(
        " peak input | saturated steps | infeasible steps | eval time median / max (µs) |\n|",
    );
    let cols = if gust { 12 } else { 10 };
    for _ in 0..cols {
        s.push_str("---|");
    }
    s.push('\n');
    for r in runs {
        let m = &r.metrics;
        let _ = write!(
            s,
            "| {} ({}, {}) | {} | {} | {} | {} | {:.2e} |",
            r.label,
            format!("{:?}", r.evaluator).to_lowercase(),
            format!("{:?}", r.gust).to_lowercase(),
            r.ts,
            triple(&m.max_angle_error, 3),
            triple(&m.rms_angle_error, 4),
            opt(m.settling_time, "s"),
            m.steady_state_error
        );
        if gust {
            let _ = write!(
                s,
                " {:.2e} | {} |",
                m.gust_hold_error.unwrap_or(0.0),
                opt(m.recovery_time, "s")
            );
        }
        let _ = writeln!(
            s,
            " {} | {} | {} / {} | {:.1} / {:.1} |",
            triple(&m.peak_input, 3),
            m.saturated_steps,
            m.infeasible_steps,
            m.steps,
            m.eval_time_median_us,
            m.eval_time_max_us
        );
    }
    s
}
