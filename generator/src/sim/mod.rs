//! Closed-loop simulation of the quadrotor attitude: the nonlinear plant
//! ([`plant`]), scenario files ([`scenario`]), metrics ([`metrics`]) and plots ([`plot`]).
//!
//! One run: every controller of the scenario flies the same plant from the same initial state
//! through the same gust; at each sample t_k = k·Ts the controller receives θ = x(t_k) (plus
//! sensor noise, if any) or θ = [x(t_k); w(t_k)] when the gust is a measured parameter, and its
//! output (deviations from hover, in the problem's input layout) is held over [t_k, t_k + Ts)
//! through the rotor mixer with saturation.
//!
//! **Steps without a feasible control** (θ outside every region, or outside the domain) are
//! counted per controller ([`metrics::Metrics::infeasible_steps`]), marked in the trajectory
//! (`status = 1`), and the scenario's [`scenario::Fallback`] is applied: by default the last
//! input the controller produced (hover at the first step), or zero deviation. They are never
//! dropped or hidden.
//!
//! **Generated controllers** (the hook for the compiled `include_controller!` code): register a
//! closure under a name in [`Generated`] and pass it to [`run_scenario`]; a scenario controller
//! with `evaluator = "generated"` and `generated = "NAME"` then calls it. For a module `quad`
//! produced by `tessera_macros::include_controller!("generated/quad.json", name = quad)`:
//!
//! ```text
//! let mut generated = tessera::sim::Generated::default();
//! generated.register("quad_m3", |theta: &[f64]| {
//!     let t: [f64; quad::NTHETA] = theta.try_into().map_err(|_| {
//!         tessera::sim::NoControl::Error(format!("θ has {} entries, quad wants {}", theta.len(), quad::NTHETA))
//!     })?;
//!     match quad::evaluate(&t) {
//!         Ok(u) => Ok(u.to_vec()),
//!         Err(quad::EvalError::Outside) => Err(tessera::sim::NoControl::Outside),
//!         Err(quad::EvalError::NonFinite) => Err(tessera::sim::NoControl::NonFinite),
//!     }
//! });
//! let report = tessera::sim::run_scenario(&scenario, &out_dir, &generated, &opts)?;
//! ```

pub mod metrics;
pub mod plant;
pub mod plot;
pub mod scenario;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use nalgebra::{DMatrix, DVector};

use crate::artifact::Artifact;
use crate::evaluate::Evaluation;
use crate::oracle::{Online, OracleResult};
use crate::problem::{Problem, ProblemKind};
use crate::rng::SplitMix64;
use crate::synth::{problem_identity, synthesize, SynthOptions};

use metrics::Metrics;
use plant::{wind_torque, Actuation, Plant, QuadrotorParams};
use scenario::{
    ControllerSpec, EvaluatorKind, Fallback, GustKnowledge, InputName, Scenario, ScenarioError,
};

/// Why a controller returned no input at θ.
#[derive(Clone, Debug, PartialEq)]
pub enum NoControl {
    /// θ lies outside the controller's feasible set (or its domain): counted, fallback applied.
    Outside,
    /// θ has a NaN or infinite entry: counted, fallback applied.
    NonFinite,
    /// The controller itself failed (corrupt tree, oracle numerical failure): the run stops.
    Error(String),
}

/// A controller in the loop: θ in, the first input u(0) (the problem's deviation inputs) out.
pub trait Controller {
    fn control(&mut self, theta: &[f64]) -> Result<Vec<f64>, NoControl>;
}

fn from_evaluation(e: Evaluation) -> Result<Vec<f64>, NoControl> {
    match e {
        Evaluation::Ok { output, .. } => Ok(output),
        Evaluation::Outside => Err(NoControl::Outside),
        Evaluation::NonFinite => Err(NoControl::NonFinite),
    }
}

/// The reference evaluator (sequential search over the artifact's regions).
pub struct ReferenceController(pub Artifact);

impl Controller for ReferenceController {
    fn control(&mut self, theta: &[f64]) -> Result<Vec<f64>, NoControl> {
        crate::evaluate::evaluate(&self.0, theta)
            .map_err(|e| NoControl::Error(e.to_string()))
            .and_then(from_evaluation)
    }
}

/// The artifact's search tree.
pub struct TreeController(pub Artifact);

impl Controller for TreeController {
    fn control(&mut self, theta: &[f64]) -> Result<Vec<f64>, NoControl> {
        let Some(tree) = &self.0.tree else {
            return Err(NoControl::Error(
                "the artifact has no search tree (re-synthesise it)".into(),
            ));
        };
        crate::tree::evaluate_tree(tree, &self.0.domain, theta)
            .map_err(|e| NoControl::Error(e.to_string()))
            .and_then(from_evaluation)
    }
}

/// The online oracle on the problem (a QP per step, or the PWA mode-sequence enumeration).
pub struct OracleController(Online);

impl OracleController {
    pub fn new(problem: &Problem) -> Result<Self, String> {
        Online::from_problem(problem)
            .map(Self)
            .map_err(|e| e.to_string())
    }
}

impl Controller for OracleController {
    fn control(&mut self, theta: &[f64]) -> Result<Vec<f64>, NoControl> {
        if theta.iter().any(|t| !t.is_finite()) {
            return Err(NoControl::NonFinite);
        }
        match self.0.solve_at(theta) {
            Ok(OracleResult::Optimal { u0, .. }) => Ok(u0),
            Ok(OracleResult::Infeasible | OracleResult::OutsideDomain) => Err(NoControl::Outside),
            Err(e) => Err(NoControl::Error(e.to_string())),
        }
    }
}

/// A boxed control function θ ↦ u.
pub type ControlFn = Box<dyn FnMut(&[f64]) -> Result<Vec<f64>, NoControl>>;

/// A closure as a controller: the hook for compiled generated controllers.
pub struct FnController(pub ControlFn);

impl Controller for FnController {
    fn control(&mut self, theta: &[f64]) -> Result<Vec<f64>, NoControl> {
        (self.0)(theta)
    }
}

type GeneratedFn = dyn Fn(&[f64]) -> Result<Vec<f64>, NoControl>;

/// Compiled generated controllers by name, for `evaluator = "generated"` (see the module docs).
#[derive(Default)]
pub struct Generated {
    map: BTreeMap<String, std::rc::Rc<GeneratedFn>>,
}

impl Generated {
    pub fn register(
        &mut self,
        name: &str,
        f: impl Fn(&[f64]) -> Result<Vec<f64>, NoControl> + 'static,
    ) {
        self.map.insert(name.to_string(), std::rc::Rc::new(f));
    }
    pub fn names(&self) -> Vec<String> {
        self.map.keys().cloned().collect()
    }
    fn get(&self, name: &str) -> Option<FnController> {
        let f = self.map.get(name)?.clone();
        Some(FnController(Box::new(move |t| f(t))))
    }
}

/// Options of [`run_scenario`].
#[derive(Clone, Debug, Default)]
pub struct SimOptions {
    /// Print progress to stderr (synthesis progress bars, one line per controller).
    pub progress: bool,
    /// Write the plots (SVG and PNG); tests turn this off to stay fast.
    pub plots: bool,
}

/// A simulation error: names the scenario field or file and the fix.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    #[error("controllers[{index}] ({label}): {message}")]
    Controller {
        index: usize,
        label: String,
        message: String,
    },
    #[error("{0}")]
    Io(String),
}

/// One logged plant state.
#[derive(Clone, Debug)]
pub struct Sample {
    pub t: f64,
    pub x: [f64; 6],
    /// The controller output held at this time (deviations, the problem's layout).
    pub u: Vec<f64>,
    /// The physical input actually produced (after saturation).
    pub applied: [f64; 4],
    pub omega_sq: [f64; 4],
    pub omega_r: f64,
    /// The wind's angular acceleration τw/I on (φ, θ, ψ), rad/s².
    pub wind_accel: [f64; 3],
    /// 0: the controller's input; 1: no feasible control, fallback applied.
    pub status: u8,
}

/// What one controller did.
#[derive(Clone, Debug)]
pub struct Run {
    pub label: String,
    pub problem: PathBuf,
    pub evaluator: EvaluatorKind,
    pub gust: GustKnowledge,
    pub inputs: Vec<InputName>,
    pub ts: f64,
    pub samples: Vec<Sample>,
    pub metrics: Metrics,
}

/// The scenario's result and the files written.
#[derive(Clone, Debug)]
pub struct Report {
    pub runs: Vec<Run>,
    pub files: Vec<PathBuf>,
    pub markdown: String,
}

/// A controller ready to fly: the evaluator, its input layout, Ts and how θ is formed.
struct Prepared {
    controller: Box<dyn Controller>,
    inputs: Vec<InputName>,
    ts: f64,
    /// (nw × 6) least-squares map from the plant's wind acceleration (as ẋ rows) to w; `None`
    /// when θ = x.
    wind_map: Option<DMatrix<f64>>,
    ntheta: usize,
}

/// Singular values of E below this (times its largest entry) count as zero in the
/// pseudo-inverse that measures w.
pub const WIND_MAP_RANK_TOLERANCE: f64 = 1e-12;

/// Largest relative residual accepted when expressing the plant's roll/pitch gust acceleration
/// through the problem's parameter columns E (continuous time): above it the parameter does not
/// model the gust the plant applies.
pub const WIND_MAP_RESIDUAL: f64 = 1e-6;

fn problem_ts(problem: &Problem) -> Option<f64> {
    let s = &problem.spec;
    s.system
        .as_ref()
        .and_then(|sys| sys.ts)
        .or_else(|| s.modes.as_ref().and_then(|m| m.first()).and_then(|m| m.ts))
}

fn problem_continuous(problem: &Problem) -> bool {
    let s = &problem.spec;
    s.system
        .as_ref()
        .and_then(|sys| sys.continuous)
        .or_else(|| {
            s.modes
                .as_ref()
                .and_then(|m| m.first())
                .and_then(|m| m.continuous)
        })
        .unwrap_or(false)
}

/// True if some mode's affine term (as written in the file) is non-zero on φ̇ or θ̇, where a
/// fixed gust acceleration enters.
fn has_rate_offset(problem: &Problem) -> bool {
    let s = &problem.spec;
    let mut cs: Vec<&Vec<f64>> = Vec::new();
    if let Some(c) = s.system.as_ref().and_then(|sys| sys.c.as_ref()) {
        cs.push(c);
    }
    for m in s.modes.iter().flatten() {
        if let Some(c) = &m.c {
            cs.push(c);
        }
    }
    cs.iter().any(|c| {
        [1usize, 3]
            .iter()
            .any(|&i| c.get(i).is_some_and(|v| *v != 0.0))
    })
}

/// The map w = E⁺ a (pseudo-inverse) from the wind acceleration a = [0, αφ, 0, αθ, 0, αψ]
/// (continuous time, the plant's τw/I) to the problem's measured parameter w, with E the
/// problem's continuous-time parameter columns: whatever units w has (acceleration, torque, a
/// force at a lever), as long as it enters linearly, ẋ = … + E w, it is measured exactly. Checks
/// that E can represent roll and pitch gusts.
fn wind_map(problem: &Problem) -> Result<DMatrix<f64>, String> {
    let params = problem.spec.parameters.as_deref().unwrap_or(&[]);
    if params.is_empty() {
        return Err("gust = \"measured\" but the problem has no [[parameters]]; use a problem with a measured wind parameter (e.g. *_wind.toml) or gust = \"fixed\"".into());
    }
    if !problem_continuous(problem) {
        return Err("gust = \"measured\" needs a continuous-time problem (its parameter E in ẋ units), this one is discrete".into());
    }
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for (k, p) in params.iter().enumerate() {
        let e =
            p.e.as_ref()
                .ok_or_else(|| format!("parameters[{k}] has no E"))?;
        if e.len() != 6 {
            return Err(format!(
                "parameters[{k}].E has {} rows, the plant has 6 states",
                e.len()
            ));
        }
        let width = e[0].len();
        for j in 0..width {
            cols.push(
                e.iter()
                    .map(|row| row.get(j).copied().unwrap_or(0.0))
                    .collect(),
            );
        }
    }
    let nw = cols.len();
    let e = DMatrix::from_fn(6, nw, |i, j| cols[j][i]);
    // Pseudo-inverse: entries of w that do not act on the dynamics (a zero column, e.g. a
    // vertical force) are measured as 0.
    let scale = e.iter().fold(0.0_f64, |m, v| m.max(v.abs())).max(1.0);
    let map = e
        .clone()
        .pseudo_inverse(WIND_MAP_RANK_TOLERANCE * scale)
        .map_err(|m| format!("cannot invert the parameter columns E: {m}"))?;
    for (axis, row) in [("roll", 1usize), ("pitch", 3usize)] {
        let mut a = DVector::zeros(6);
        a[row] = 1.0;
        let w = &map * &a;
        let residual = (&e * w - &a).norm();
        if residual > WIND_MAP_RESIDUAL {
            return Err(format!(
                "the measured parameter cannot represent a {axis} gust acceleration (residual {residual:.3e} of its E columns); give it a column on ẋ row {}",
                row + 1
            ));
        }
    }
    Ok(map)
}

/// Where [`run_scenario`] caches the artifact of `problem` (`cache_dir` is `OUT/artifacts`):
/// `<name>-<problem hash digits>.json`. A caller that has synthesised the artifact already (the
/// demo) writes it there so that the simulation does not synthesise it again.
pub fn cached_artifact_path(cache_dir: &Path, problem: &Problem) -> PathBuf {
    artifact_file(cache_dir, &problem.name, &problem_identity(problem).1)
}

fn artifact_file(cache_dir: &Path, name: &str, hash: &str) -> PathBuf {
    let digits = hash.trim_start_matches("fnv1a64:");
    // CBOR: the cache holds the PWA artifacts too, whose JSON is four times larger and slower.
    cache_dir.join(format!("{name}-{digits}.cbor"))
}

/// Loads (or synthesises and caches) the artifact of `problem` in `cache_dir`; with a search
/// tree when `need_tree` (the reference evaluator does without, and PWA trees take minutes).
fn artifact_for(
    problem: &Problem,
    cache_dir: &Path,
    memo: &mut BTreeMap<String, Artifact>,
    progress: bool,
    need_tree: bool,
) -> Result<Artifact, String> {
    let (_, hash) = problem_identity(problem);
    if let Some(a) = memo.get(&hash).filter(|a| a.tree.is_some() || !need_tree) {
        return Ok(a.clone());
    }
    let file = artifact_file(cache_dir, &problem.name, &hash);
    if let Ok(bytes) = std::fs::read(&file) {
        if let Ok(a) = Artifact::from_bytes(&bytes) {
            if a.problem_hash == hash && (a.tree.is_some() || !need_tree) {
                if progress {
                    eprintln!("  artifact {} (cached)", file.display());
                }
                memo.insert(hash, a.clone());
                return Ok(a);
            }
        }
    }
    if progress {
        eprintln!("  synthesising {} …", problem.name);
    }
    let started = Instant::now();
    let a = synthesize(
        problem,
        &SynthOptions {
            progress,
            skip_tree: !need_tree,
            ..Default::default()
        },
    )
    .map_err(|e| format!("synthesis failed: {e}"))?;
    if progress {
        eprintln!(
            "  {} regions in {:.1} s -> {}",
            a.regions.len(),
            started.elapsed().as_secs_f64(),
            file.display()
        );
    }
    std::fs::create_dir_all(cache_dir)
        .map_err(|e| format!("cannot create {}: {e}", cache_dir.display()))?;
    crate::output::write_file(&file, a.to_cbor()).map_err(|e| e.to_string())?;
    memo.insert(hash, a.clone());
    Ok(a)
}

fn prepare(
    scenario: &Scenario,
    spec: &ControllerSpec,
    cache_dir: &Path,
    memo: &mut BTreeMap<String, Artifact>,
    generated: &Generated,
    progress: bool,
) -> Result<Prepared, String> {
    let path = scenario.problem_path(spec);
    if !path.exists() {
        return Err(format!(
            "problem file {} not found (fix `problem`, relative to the scenario file; the quadrotor problems come from `tessera model quadrotor`)",
            path.display()
        ));
    }
    let problem = crate::problem::load(&path).map_err(|e| e.to_string())?;
    let ProblemKind::Cftoc(c) = &problem.kind else {
        return Err("the problem is a raw mpQP; a closed loop needs a CFTOC".into());
    };
    if c.nx() != 6 {
        return Err(format!(
            "the problem has {} states; the quadrotor plant has 6 [φ, φ̇, θ, θ̇, ψ, ψ̇]",
            c.nx()
        ));
    }
    let nu = c.nu();
    let inputs = match &spec.inputs {
        Some(v) if v.len() != nu => {
            return Err(format!(
                "inputs lists {} names, the problem has {nu} inputs",
                v.len()
            ))
        }
        Some(v) => v.clone(),
        None => InputName::infer(nu).ok_or_else(|| {
            format!("cannot infer the input layout of {nu} inputs; set inputs = [\"dU2\", …] (names dU1, dU2, dU3, dU4, dOmegar)")
        })?,
    };
    let ts = match (spec.ts, problem_ts(&problem)) {
        (Some(a), Some(b)) if (a - b).abs() > 1e-12 * b.max(1.0) => {
            return Err(format!(
                "ts = {a} but the problem says ts = {b}; remove ts from the scenario"
            ))
        }
        (Some(a), _) | (None, Some(a)) => a,
        (None, None) => {
            return Err(
                "the problem has no ts (a discrete system); set ts = … (s) in the controller"
                    .into(),
            )
        }
    };
    let wind_map = match spec.gust {
        GustKnowledge::Measured => Some(wind_map(&problem)?),
        GustKnowledge::None | GustKnowledge::Fixed => {
            if spec.gust == GustKnowledge::Fixed && !has_rate_offset(&problem) {
                return Err("gust = \"fixed\" but the problem's affine term c is zero on the roll and pitch rates: it carries no gust; use the `_gust` problem, or gust = \"none\"".into());
            }
            if c.nw() > 0 {
                return Err(format!(
                    "the problem has {} measured parameter entries; set gust = \"measured\"",
                    c.nw()
                ));
            }
            None
        }
    };
    let controller: Box<dyn Controller> = match spec.evaluator {
        EvaluatorKind::Reference => Box::new(ReferenceController(artifact_for(
            &problem, cache_dir, memo, progress, false,
        )?)),
        EvaluatorKind::Tree => Box::new(TreeController(artifact_for(
            &problem, cache_dir, memo, progress, true,
        )?)),
        EvaluatorKind::Oracle => Box::new(OracleController::new(&problem)?),
        EvaluatorKind::Generated => {
            let name = spec.generated.clone().unwrap_or_default();
            Box::new(generated.get(&name).ok_or_else(|| {
                format!(
                    "generated controller {name:?} is not compiled into this program (registered: {:?}); use evaluator = \"tree\", or register it (see tessera::sim docs)",
                    generated.names()
                )
            })?)
        }
    };
    Ok(Prepared {
        controller,
        inputs,
        ts,
        wind_map,
        ntheta: c.ntheta(),
    })
}

/// Deviation inputs (the problem's layout) to the physical command [U1, U2, U3, U4].
fn physical(inputs: &[InputName], u: &[f64], params: &QuadrotorParams) -> [f64; 4] {
    let mut cmd = [params.hover_thrust, 0.0, 0.0, 0.0];
    for (name, v) in inputs.iter().zip(u) {
        match name {
            InputName::DU1 => cmd[0] += v,
            InputName::DU2 => cmd[1] = *v,
            InputName::DU3 => cmd[2] = *v,
            InputName::DU4 => cmd[3] = *v,
            InputName::DOmegaR => {}
        }
    }
    cmd
}

fn wind_accel(scenario: &Scenario, t: f64) -> [f64; 3] {
    let Some(g) = &scenario.gust else {
        return [0.0; 3];
    };
    let tau = wind_torque(&g.velocity_at(t), g.lever());
    let p = &scenario.plant;
    [tau[0] / p.ixx, tau[1] / p.iyy, tau[2] / p.izz]
}

/// Simulates one prepared controller.
fn fly(scenario: &Scenario, prep: &mut Prepared) -> Result<(Vec<Sample>, metrics::Raw), String> {
    let params = scenario.plant.clone();
    let x0: [f64; 6] = std::array::from_fn(|i| scenario.initial_state[i]);
    let mut plant = Plant::new(params.clone(), x0);
    let ts = prep.ts;
    let steps = (scenario.duration / ts).round().max(1.0);
    let substeps = (ts / scenario.integration.max_step).ceil().max(1.0);
    // The scenario bounds duration / max_step; a controller's tiny Ts can still ask for more.
    if steps * substeps > scenario::MAX_INTEGRATION_STEPS {
        return Err(format!(
            "sampling time Ts = {ts:?} s over duration = {} s takes {:.3e} RK4 sub-steps, more than {:e} (MAX_INTEGRATION_STEPS); fix: a longer Ts or a shorter duration",
            scenario.duration,
            steps * substeps,
            scenario::MAX_INTEGRATION_STEPS
        ));
    }
    let (steps, substeps) = (steps as usize, substeps as usize);
    let dt = ts / substeps as f64;
    let log_every = ((scenario.integration.log_interval / dt).round() as usize).max(1);
    let mut noise = scenario
        .noise
        .as_ref()
        .map(|n| (SplitMix64::new(n.seed), n.std.clone()));
    let nu = prep.inputs.len();
    let mut last: Vec<f64> = vec![0.0; nu];
    let mut samples = Vec::new();
    let mut raw = metrics::Raw::new(params.omega_max_sq());
    raw.record_state(&plant.x);
    for k in 0..steps {
        let t = k as f64 * ts;
        let mut measured = plant.x;
        if let Some((rng, std)) = &mut noise {
            for (m, s) in measured.iter_mut().zip(std.iter()) {
                *m += s * rng.normal();
            }
        }
        let mut theta: Vec<f64> = measured.to_vec();
        if let Some(map) = &prep.wind_map {
            let a = wind_accel(scenario, t);
            let av = DVector::from_vec(vec![0.0, a[0], 0.0, a[1], 0.0, a[2]]);
            theta.extend((map * av).iter());
        }
        debug_assert_eq!(theta.len(), prep.ntheta);
        let started = Instant::now();
        let result = prep.controller.control(&theta);
        raw.eval_seconds.push(started.elapsed().as_secs_f64());
        let (u, status) = match result {
            Ok(u) if u.len() == nu => (u, 0u8),
            Ok(u) => {
                return Err(format!(
                    "controller returned {} inputs, the problem has {nu}",
                    u.len()
                ))
            }
            Err(NoControl::Outside | NoControl::NonFinite) => {
                raw.infeasible_steps += 1;
                raw.first_infeasible.get_or_insert(t);
                let u = match scenario.fallback {
                    Fallback::Hold => last.clone(),
                    Fallback::Zero => vec![0.0; nu],
                };
                (u, 1u8)
            }
            Err(NoControl::Error(e)) => return Err(format!("at t = {t} s: {e}")),
        };
        last = u.clone();
        let cmd = physical(&prep.inputs, &u, &params);
        let act: Actuation = params.actuate(&cmd);
        raw.record_input(&cmd, &act);
        for s in 0..substeps {
            let ts_sub = t + s as f64 * dt;
            let a = wind_accel(scenario, ts_sub);
            let tau = [a[0] * params.ixx, a[1] * params.iyy, a[2] * params.izz];
            if s % log_every == 0 {
                samples.push(Sample {
                    t: ts_sub,
                    x: plant.x,
                    u: u.clone(),
                    applied: act.applied,
                    omega_sq: act.omega_sq,
                    omega_r: act.omega_r,
                    wind_accel: a,
                    status,
                });
            }
            plant.rk4(dt, &act, &tau);
            raw.record_state(&plant.x);
            if plant.x.iter().any(|v| !v.is_finite()) {
                return Err(format!(
                    "the plant state diverged (non-finite) at t = {ts_sub} s"
                ));
            }
        }
    }
    // The final state.
    if let Some(last_sample) = samples.last().cloned() {
        samples.push(Sample {
            t: steps as f64 * ts,
            x: plant.x,
            wind_accel: wind_accel(scenario, steps as f64 * ts),
            ..last_sample
        });
    }
    Ok((samples, raw))
}

/// Runs every controller of the scenario and writes
/// `DIR/<name>_trajectory.csv`, `_metrics.json`, `_metrics.md` and (with `options.plots`)
/// `DIR/<name>.svg` and `.png`. Artifacts are cached in `DIR/artifacts/` by problem hash.
pub fn run_scenario(
    scenario: &Scenario,
    out_dir: &Path,
    generated: &Generated,
    options: &SimOptions,
) -> Result<Report, SimError> {
    std::fs::create_dir_all(out_dir)
        .map_err(|e| SimError::Io(format!("cannot create {}: {e}", out_dir.display())))?;
    let cache = out_dir.join("artifacts");
    let mut memo = BTreeMap::new();
    let mut runs = Vec::new();
    for (index, spec) in scenario.controllers.iter().enumerate() {
        let fail = |message: String| SimError::Controller {
            index,
            label: spec.label.clone(),
            message,
        };
        if options.progress {
            eprintln!(
                "[{}/{}] {}",
                index + 1,
                scenario.controllers.len(),
                spec.label
            );
        }
        let mut prep = prepare(
            scenario,
            spec,
            &cache,
            &mut memo,
            generated,
            options.progress,
        )
        .map_err(fail)?;
        let started = Instant::now();
        let (samples, raw) = fly(scenario, &mut prep).map_err(fail)?;
        let metrics = Metrics::compute(scenario, &samples, &raw, prep.ts);
        if options.progress {
            eprintln!(
                "  simulated {} s in {:.2} s ({} infeasible steps)",
                scenario.duration,
                started.elapsed().as_secs_f64(),
                metrics.infeasible_steps
            );
        }
        runs.push(Run {
            label: spec.label.clone(),
            problem: scenario.problem_path(spec),
            evaluator: spec.evaluator,
            gust: spec.gust,
            inputs: prep.inputs.clone(),
            ts: prep.ts,
            samples,
            metrics,
        });
    }
    // Every output staged (written to a temporary file and synced), then all renamed into
    // place: a failure leaves the previous run's files (crate::output).
    let mut files = Vec::new();
    let mut staged = crate::output::Staged::new();
    let io = |e: crate::output::WriteError| SimError::Io(e.to_string());
    let mut write =
        |name: String, text: String, files: &mut Vec<PathBuf>| -> Result<(), SimError> {
            let path = out_dir.join(name);
            staged.add(&path, text).map_err(io)?;
            files.push(path);
            Ok(())
        };
    write(
        format!("{}_trajectory.csv", scenario.name),
        metrics::trajectory_csv(&runs),
        &mut files,
    )?;
    write(
        format!("{}_metrics.json", scenario.name),
        metrics::metrics_json(scenario, &runs),
        &mut files,
    )?;
    let markdown = metrics::metrics_markdown(scenario, &runs);
    write(
        format!("{}_metrics.md", scenario.name),
        markdown.clone(),
        &mut files,
    )?;
    if options.plots {
        let svg = out_dir.join(format!("{}.svg", scenario.name));
        let png = out_dir.join(format!("{}.png", scenario.name));
        plot::plot(scenario, &runs, &svg, &png, &mut staged).map_err(io)?;
        files.push(svg);
        files.push(png);
    }
    staged.commit().map_err(io)?;
    Ok(Report {
        runs,
        files,
        markdown,
    })
}

/// `tessera simulate SCENARIO -o DIR`: loads the scenario, runs it with the generated
/// controllers the binary was built with (`generated`), prints the Markdown table and the files
/// written.
pub fn simulate_cli(
    scenario: &Path,
    out_dir: &Path,
    generated: &Generated,
    plots: bool,
    progress: bool,
) -> Result<Report, SimError> {
    let s = Scenario::load(scenario)?;
    let report = run_scenario(&s, out_dir, generated, &SimOptions { progress, plots })?;
    // write! rather than println!: a closed pipe (`| head`) is not a panic.
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{}", report.markdown);
    for f in &report.files {
        let _ = writeln!(out, "wrote {}", f.display());
    }
    Ok(report)
}
