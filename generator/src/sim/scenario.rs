//! Scenario files (`scenarios/*.toml`): what to simulate and which controllers to overlay.
//!
//! ```toml
//! name = "fig6_gust"                    # output file prefix (crate::output::check_name)
//! title = "Figure 6: ..."               # plot title (optional)
//! duration = 150.0                      # s
//! initial_state = [0.3, 0, -0.2, 0, 0.5, 0]   # [φ, φ̇, θ, θ̇, ψ, ψ̇] in rad, rad/s
//! settling_band = 0.01                  # rad (optional, default SETTLING_BAND)
//! fallback = "hold"                     # "hold" (last input) or "zero" (hover); default "hold"
//!
//! [gust]                                # optional; no table = no wind
//! velocity = [1.38, 3.86, 1.67]         # m/s
//! start = 25.0                          # s
//! end = 125.0                           # s
//! lever = 0.02                          # m (optional, default plant::DEFAULT_LEVER)
//!
//! [noise]                               # optional sensor noise on the measured state
//! seed = 1
//! std = [1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3]
//!
//! [plant]                               # optional, QuadrotorParams (defaults: the paper's)
//! sg = 1.0
//!
//! [integration]                         # optional
//! max_step = 0.005                      # s, RK4 sub-step bound (default MAX_SUBSTEP)
//! log_interval = 0.05                   # s (default LOG_INTERVAL)
//!
//! [[controllers]]
//! label = "M = 3"
//! problem = "../problems/quadrotor_m3_paper_ts05_gust.toml"   # relative to this file
//! evaluator = "tree"                    # "reference", "tree", "oracle" or "generated"
//! gust = "fixed"                        # "none", "fixed" (in the affine term) or "measured"
//! inputs = ["dU2", "dU3", "dU4"]        # optional: inferred from the input count
//! ts = 0.5                              # optional: read from the problem
//! generated = "quad_m3"                 # only with evaluator = "generated"
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::plant::QuadrotorParams;

/// Default settling band (rad): a run has settled once every angle stays within it.
pub const SETTLING_BAND: f64 = 0.01;
/// Default RK4 sub-step bound (s); the sub-step is Ts / ceil(Ts / max_step).
pub const MAX_SUBSTEP: f64 = 0.005;
/// Default interval (s) between logged plant states (rounded to a whole number of sub-steps).
pub const LOG_INTERVAL: f64 = 0.05;
/// Longest simulated time accepted (s), so that a typo cannot fill the disk.
pub const MAX_DURATION: f64 = 3600.0;
/// Most RK4 sub-steps one controller's run may take (duration / sub-step): about 14 times what
/// [`MAX_DURATION`] takes at the default [`MAX_SUBSTEP`], seconds of work; a `max_step` (or a
/// controller's Ts) so small that a run needs more is a typo that would hang, not a request.
pub const MAX_INTEGRATION_STEPS: f64 = 1e7;
/// Most logged plant states of one controller's run (duration / log interval): what the
/// trajectory CSV and the plots hold.
pub const MAX_LOGGED_STATES: f64 = 1e6;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    #[serde(default)]
    pub title: Option<String>,
    pub duration: f64,
    pub initial_state: Vec<f64>,
    #[serde(default)]
    pub settling_band: Option<f64>,
    #[serde(default)]
    pub fallback: Fallback,
    #[serde(default)]
    pub gust: Option<Gust>,
    #[serde(default)]
    pub noise: Option<Noise>,
    #[serde(default)]
    pub plant: QuadrotorParams,
    #[serde(default)]
    pub integration: Integration,
    pub controllers: Vec<ControllerSpec>,
    /// Directory that relative problem paths are resolved against (the scenario file's).
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// What a step without a feasible control applies (the step is counted either way).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fallback {
    /// The last input that the controller produced (zero deviation if there is none yet).
    #[default]
    Hold,
    /// Zero deviation: hover thrust, no torque.
    Zero,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gust {
    pub velocity: [f64; 3],
    pub start: f64,
    pub end: f64,
    #[serde(default)]
    pub lever: Option<f64>,
}

impl Gust {
    /// Wind velocity (m/s) at time t: `velocity` on [start, end), zero elsewhere.
    pub fn velocity_at(&self, t: f64) -> [f64; 3] {
        if t >= self.start && t < self.end {
            self.velocity
        } else {
            [0.0; 3]
        }
    }
    pub fn lever(&self) -> f64 {
        self.lever.unwrap_or(super::plant::DEFAULT_LEVER)
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Noise {
    pub seed: u64,
    /// Standard deviation per state entry (rad, rad/s).
    pub std: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Integration {
    pub max_step: f64,
    pub log_interval: f64,
}

impl Default for Integration {
    fn default() -> Self {
        Self {
            max_step: MAX_SUBSTEP,
            log_interval: LOG_INTERVAL,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EvaluatorKind {
    /// `tessera::evaluate::evaluate` (sequential search over the regions).
    Reference,
    /// `tessera::tree::evaluate_tree` (the artifact's search tree).
    Tree,
    /// The online oracle on the problem (a QP, or the PWA enumeration, per step).
    Oracle,
    /// A compiled generated controller registered with [`super::Generated`].
    Generated,
}

/// How the controller knows the gust.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GustKnowledge {
    /// Not at all (nominal problem).
    None,
    /// Fixed in the problem's affine term (the paper): θ = x.
    Fixed,
    /// As a measured parameter: θ = [x; w], w from the gust model (see `super::wind_parameter`).
    Measured,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    pub label: String,
    pub problem: PathBuf,
    pub evaluator: EvaluatorKind,
    pub gust: GustKnowledge,
    #[serde(default)]
    pub inputs: Option<Vec<InputName>>,
    #[serde(default)]
    pub ts: Option<f64>,
    #[serde(default)]
    pub generated: Option<String>,
}

/// What one entry of the controller's output u is (deviations from hover).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, serde::Serialize)]
pub enum InputName {
    #[serde(rename = "dU1")]
    DU1,
    #[serde(rename = "dU2")]
    DU2,
    #[serde(rename = "dU3")]
    DU3,
    #[serde(rename = "dU4")]
    DU4,
    /// The paper's δΩr: logged, but the plant's Ωr comes from the actual rotor speeds.
    #[serde(rename = "dOmegar")]
    DOmegaR,
}

impl InputName {
    pub fn label(self) -> &'static str {
        match self {
            Self::DU1 => "dU1",
            Self::DU2 => "dU2",
            Self::DU3 => "dU3",
            Self::DU4 => "dU4",
            Self::DOmegaR => "dOmegar",
        }
    }
    /// The layout inferred from the input count: 5 = the paper's [δU1, δU2, δU3, δU4, δΩr],
    /// 4 = [δU1 … δU4], 3 = the torques [δU2, δU3, δU4].
    pub fn infer(nu: usize) -> Option<Vec<InputName>> {
        use InputName::*;
        match nu {
            5 => Some(vec![DU1, DU2, DU3, DU4, DOmegaR]),
            4 => Some(vec![DU1, DU2, DU3, DU4]),
            3 => Some(vec![DU2, DU3, DU4]),
            _ => None,
        }
    }
}

/// A scenario file error, naming the field and the fix.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ScenarioError {
    pub path: String,
    pub message: String,
}

impl Scenario {
    /// Reads, parses and checks a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let err = |message: String| ScenarioError {
            path: path.display().to_string(),
            message,
        };
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(format!("cannot read the scenario file: {e}")))?;
        let mut s = Self::parse(&text).map_err(err)?;
        s.base_dir = path
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(|| PathBuf::from("."));
        Ok(s)
    }

    /// Parses and checks scenario text (relative problem paths resolve against the current
    /// directory unless `base_dir` is set afterwards).
    pub fn parse(text: &str) -> Result<Self, String> {
        let s: Scenario = toml::from_str(text).map_err(|e| format!("invalid scenario: {e}"))?;
        s.check()?;
        Ok(s)
    }

    fn check(&self) -> Result<(), String> {
        // It prefixes the output files.
        crate::output::check_name("name", &self.name).map_err(|e| e.to_string())?;
        if !(self.duration.is_finite() && self.duration > 0.0 && self.duration <= MAX_DURATION) {
            return Err(format!(
                "duration = {}: must be a number of seconds in (0, {MAX_DURATION}]",
                self.duration
            ));
        }
        if self.initial_state.len() != 6 || self.initial_state.iter().any(|v| !v.is_finite()) {
            return Err(format!(
                "initial_state = {:?}: must be 6 finite numbers [φ, φ̇, θ, θ̇, ψ, ψ̇] (rad, rad/s)",
                self.initial_state
            ));
        }
        if let Some(b) = self.settling_band {
            if !(b.is_finite() && b > 0.0) {
                return Err(format!(
                    "settling_band = {b}: must be a number of radians > 0"
                ));
            }
        }
        if let Some(g) = &self.gust {
            if g.velocity.iter().any(|v| !v.is_finite()) {
                return Err(format!(
                    "gust.velocity = {:?}: must be finite (m/s)",
                    g.velocity
                ));
            }
            if !(g.start.is_finite() && g.end.is_finite() && g.start >= 0.0 && g.end > g.start) {
                return Err(format!(
                    "gust.start = {}, gust.end = {}: need 0 ≤ start < end (s)",
                    g.start, g.end
                ));
            }
            if let Some(h) = g.lever {
                if !(h.is_finite() && h >= 0.0) {
                    return Err(format!("gust.lever = {h}: must be a length ≥ 0 (m)"));
                }
            }
        }
        if let Some(n) = &self.noise {
            if n.std.len() != 6 || n.std.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
                return Err(format!(
                    "noise.std = {:?}: must be 6 finite standard deviations ≥ 0, one per state",
                    n.std
                ));
            }
        }
        self.plant.validate()?;
        let i = &self.integration;
        if !(i.max_step.is_finite() && i.max_step > 0.0) {
            return Err(format!(
                "integration.max_step = {}: must be a step in seconds > 0",
                i.max_step
            ));
        }
        if !(i.log_interval.is_finite() && i.log_interval > 0.0) {
            return Err(format!(
                "integration.log_interval = {}: must be an interval in seconds > 0",
                i.log_interval
            ));
        }
        if self.duration / i.max_step > MAX_INTEGRATION_STEPS {
            return Err(format!(
                "integration.max_step = {:?}: the run would take duration / max_step = {:.3e} RK4 \
                 sub-steps, more than {MAX_INTEGRATION_STEPS:e}; fix: max_step ≥ {:.3e} s (duration \
                 / {MAX_INTEGRATION_STEPS:e}), or the default {MAX_SUBSTEP}",
                i.max_step,
                self.duration / i.max_step,
                self.duration / MAX_INTEGRATION_STEPS
            ));
        }
        if self.duration / i.log_interval > MAX_LOGGED_STATES {
            return Err(format!(
                "integration.log_interval = {:?}: the run would log duration / log_interval = \
                 {:.3e} states, more than {MAX_LOGGED_STATES:e}; fix: log_interval ≥ {:.3e} s, or \
                 the default {LOG_INTERVAL}",
                i.log_interval,
                self.duration / i.log_interval,
                self.duration / MAX_LOGGED_STATES
            ));
        }
        if self.controllers.is_empty() {
            return Err(
                "no [[controllers]]: add at least one (label, problem, evaluator, gust)".into(),
            );
        }
        let mut labels = std::collections::BTreeSet::new();
        for (k, c) in self.controllers.iter().enumerate() {
            if c.label.trim().is_empty() || !labels.insert(c.label.clone()) {
                return Err(format!(
                    "controllers[{k}].label = {:?}: labels must be non-empty and distinct",
                    c.label
                ));
            }
            if let Some(ts) = c.ts {
                if !(ts.is_finite() && ts > 0.0) {
                    return Err(format!("controllers[{k}].ts = {ts}: must be seconds > 0"));
                }
            }
            match (c.evaluator, &c.generated) {
                (EvaluatorKind::Generated, None) => {
                    return Err(format!(
                        "controllers[{k}]: evaluator = \"generated\" needs generated = \"NAME\" (the registered controller)"
                    ))
                }
                (e, Some(_)) if e != EvaluatorKind::Generated => {
                    return Err(format!(
                        "controllers[{k}].generated: only meaningful with evaluator = \"generated\""
                    ))
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// The controller's problem path, resolved against the scenario's directory.
    pub fn problem_path(&self, c: &ControllerSpec) -> PathBuf {
        if c.problem.is_absolute() {
            c.problem.clone()
        } else {
            self.base_dir.join(&c.problem)
        }
    }

    pub fn band(&self) -> f64 {
        self.settling_band.unwrap_or(SETTLING_BAND)
    }
}
