//! The quadrotor attitude model of the paper, exactly as fixed by `docs/quadrotor-model.md`
//! (Draganfly Vti, section IV of the paper).
//!
//! State x = [φ, φ̇, θ, θ̇, ψ, ψ̇]; inputs u = [δU1, δU2, δU3, δU4, δΩr] (`--inputs paper`) or
//! [δU2, δU3, δU4] (`--inputs torques`). Each PWA mode j is the nonlinear attitude model
//! linearised at its operating point (angles 0, rates (φ̇°, θ̇°, ψ̇°), torques 0, Ωr° = 0) with
//! the symbolic Jacobians of docs/quadrotor-model.md:
//!
//! ```text
//! A(1,2) = A(3,4) = A(5,6) = 1
//! A(2,4) = a1 ψ̇°, A(2,6) = a1 θ̇°, A(4,2) = a3 ψ̇°, A(4,6) = a3 φ̇°, A(6,2) = a5 θ̇°, A(6,4) = a5 φ̇°
//! B(2,2) = l/Ixx, B(4,3) = l/Iyy, B(6,4) = 1/Izz, B(2,5) = sg Jr θ̇°/Ixx, B(4,5) = −sg Jr φ̇°/Iyy
//! c(2) = −a1 θ̇°ψ̇° + τwφ/Ixx, c(4) = −a3 φ̇°ψ̇° + τwθ/Iyy, c(6) = −a5 φ̇°θ̇° + τwψ/Izz
//! ```
//!
//! The problem file keeps the continuous-time (A, B, c) with `continuous = true` and `ts`, so the
//! loader discretises every mode (and a measured disturbance's E, per mode) by zero-order hold
//! through one augmented exponential ([`crate::linalg::discretize_zoh`]); [`discretize`] is
//! the same computation, used for the check values of docs/quadrotor-model.md.
//!
//! Modes (a *choice* of docs/quadrotor-model.md): the paper's rate intervals (−0.01, 0.01),
//! (0.01, 0.05), (−0.05, −0.01) for M = 3, plus (0.05, 0.09), (−0.09, −0.05) for M = 5, in this
//! order; a mode's operating point is its interval's midpoint (0, ±0.03, ±0.07).
//! * `--scheduling paper`: all three rates in the mode's interval; the guard has the paper's 22
//!   rows (6 angle bounds, 6 rate-interval bounds, 2 per input bound). The operating point has
//!   all three rates at the midpoint. These boxes do not cover the rate space (documented in
//!   docs/quadrotor-model.md).
//! * `--scheduling yaw-rate`: the mode is chosen by ψ̇ alone, intervals [−1, −0.01],
//!   [−0.01, 0.01], [0.01, 1] for M = 3 and breakpoints ±0.01, ±0.05 for M = 5, which cover
//!   |ψ̇| ≤ 1; the guard has the 2 rows of the ψ̇ interval. The operating point is
//!   (0, 0, ψ̇°) with ψ̇° the paper's midpoint of the same mode (the other rates are not
//!   scheduled, so they are linearised at 0, the centre of their range).
//!
//! With M = 1 the single mode covers the whole state box, so the file has a plain `[system]`.

use nalgebra::{DMatrix, DVector};

use super::{BuiltModel, ModelError};
use crate::problem::spec::{
    ConstraintsSpec, CostSpec, DomainSpec, GuardSpec, ModeSpec, ParameterKindSpec, ParameterSpec,
    ProblemSpec, SystemSpec, TerminalCostSpec, TerminalSpec,
};

/// Physical parameters of the Draganfly Vti (paper, section IV).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physical {
    /// Roll inertia Ixx (kg m²).
    pub ixx: f64,
    /// Pitch inertia Iyy (kg m²).
    pub iyy: f64,
    /// Yaw inertia Izz (kg m²).
    pub izz: f64,
    /// Arm length l (m).
    pub arm: f64,
    /// Rotor inertia Jr (kg m²).
    pub jr: f64,
    /// Thrust factor b.
    pub thrust_factor: f64,
    /// Drag factor d.
    pub drag_factor: f64,
    /// Largest total thrust U1 (N).
    pub u1_max: f64,
    /// Hover thrust U1° (N): the deviation δU1 lies in [−U1°, u1_max − U1°] (*choice*).
    pub u1_hover: f64,
    /// Largest |U2| and |U3| of the paper's box (N m).
    pub u23_max: f64,
    /// Largest |U4| of the paper's box (N m).
    pub u4_max: f64,
    /// Sign sg of the gyroscopic term (*choice*: +1).
    pub gyro_sign: f64,
}

impl Default for Physical {
    fn default() -> Self {
        Self {
            ixx: 5.0e-3,
            iyy: 5.0e-3,
            izz: 8.9e-3,
            arm: 0.21,
            jr: 5.51e-5,
            thrust_factor: 2.8e-5,
            drag_factor: 8e-7,
            u1_max: 11.23,
            u1_hover: 5.615,
            u23_max: 5.61,
            u4_max: 0.16,
            gyro_sign: 1.0,
        }
    }
}

impl Physical {
    /// a1 = (Iyy − Izz)/Ixx.
    pub fn a1(&self) -> f64 {
        (self.iyy - self.izz) / self.ixx
    }
    /// a3 = (Izz − Ixx)/Iyy.
    pub fn a3(&self) -> f64 {
        (self.izz - self.ixx) / self.iyy
    }
    /// a5 = (Ixx − Iyy)/Izz.
    pub fn a5(&self) -> f64 {
        (self.ixx - self.iyy) / self.izz
    }
    /// Ωmax² = U1max/(4b): every rotor at full speed gives the largest thrust.
    pub fn omega_max_sq(&self) -> f64 {
        self.u1_max / (4.0 * self.thrust_factor)
    }
    /// Bound of δΩr: 2·Ωmax (*choice*).
    pub fn omega_r_max(&self) -> f64 {
        2.0 * self.omega_max_sq().sqrt()
    }
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Inputs {
    /// The paper's five inputs [δU1, δU2, δU3, δU4, δΩr] (δU1 and, at hover, δΩr are dead).
    #[default]
    Paper,
    /// The three torques [δU2, δU3, δU4] (well conditioned).
    Torques,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Scheduling {
    /// All three rates in the mode's interval, 22 guard rows (does not cover the rate space).
    #[default]
    Paper,
    /// ψ̇ alone, intervals that cover |ψ̇| ≤ 1.
    YawRate,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Wind {
    /// No gust.
    #[default]
    None,
    /// The gust's angular acceleration fixed in the affine term c (the paper).
    WorstCase,
    /// The gust's angular accelerations (roll, pitch) as measured parameters w of the explicit
    /// law, θ = [x; w], each in ±(its worst-case value).
    Measured,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum Actuators {
    /// The paper's box on each input.
    #[default]
    Box,
    /// The paper's box and the exact actuator set 0 ≤ Ωi² ≤ Ωmax² through the mixer.
    RotorPolytope,
}

/// Options of the quadrotor builder. Defaults (`QuadrotorOptions::default()`): the paper's M = 3
/// at Ts = 0.5 s, five inputs, paper scheduling, no wind, box actuators, N = 4, x(N) = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct QuadrotorOptions {
    /// Problem name (default `"quadrotor"`; the CLI uses the output file's stem).
    pub name: String,
    /// Number of PWA modes: 1, 3 or 5 (default 3).
    pub modes: usize,
    /// Sampling time Ts in seconds (default 0.5).
    pub ts: f64,
    /// Default [`Inputs::Paper`].
    pub inputs: Inputs,
    /// Default [`Scheduling::Paper`].
    pub scheduling: Scheduling,
    /// Default [`Wind::None`].
    pub wind: Wind,
    /// Gust speed vector v (m/s), default the paper's (1.38, 3.86, 1.67).
    pub gust: [f64; 3],
    /// Lever h (m) of the drag force above the centre of mass, default 0.02.
    pub lever: f64,
    /// Air density ρ (kg/m³), default 1.225.
    pub air_density: f64,
    /// Drag area Cd·A (m²), default 0.03.
    pub drag_area: f64,
    /// Default [`Actuators::Box`].
    pub actuators: Actuators,
    /// Horizon N, default 4.
    pub horizon: usize,
    /// Terminal constraint x(N) = 0, default true.
    pub terminal_origin: bool,
    /// Physical parameters (default the paper's).
    pub physical: Physical,
}

impl Default for QuadrotorOptions {
    fn default() -> Self {
        Self {
            name: "quadrotor".into(),
            modes: 3,
            ts: 0.5,
            inputs: Inputs::Paper,
            scheduling: Scheduling::Paper,
            wind: Wind::None,
            gust: DEFAULT_GUST,
            lever: DEFAULT_LEVER,
            air_density: DEFAULT_AIR_DENSITY,
            drag_area: DEFAULT_DRAG_AREA,
            actuators: Actuators::Box,
            horizon: 4,
            terminal_origin: true,
            physical: Physical::default(),
        }
    }
}

/// The paper's gust (m/s).
pub const DEFAULT_GUST: [f64; 3] = [1.38, 3.86, 1.67];
/// Lever of the drag force (m).
pub const DEFAULT_LEVER: f64 = 0.02;
/// Air density ρ (kg/m³).
pub const DEFAULT_AIR_DENSITY: f64 = 1.225;
/// Drag area Cd·A (m²).
pub const DEFAULT_DRAG_AREA: f64 = 0.03;
/// Weight of every state in Q (paper).
pub const STATE_WEIGHT: f64 = 1e6;
/// Weight of every input in R (paper).
pub const INPUT_WEIGHT: f64 = 100.0;
/// Bound on every angular rate (rad/s).
pub const RATE_MAX: f64 = 1.0;
/// Largest horizon the builder accepts (the format's own limit is 1000; PWA enumeration is
/// M^N, so larger horizons are impractical anyway).
pub const MAX_HORIZON: usize = 50;

/// Drag force of the gust, F = ½ ρ CdA v|v| per axis (N).
pub fn wind_force(o: &QuadrotorOptions) -> [f64; 3] {
    o.gust
        .map(|v| 0.5 * o.air_density * o.drag_area * v * v.abs())
}

/// Torque of the gust, τw = (−h Fy, h Fx, 0) (N m).
pub fn wind_torque(o: &QuadrotorOptions) -> [f64; 3] {
    let f = wind_force(o);
    [-o.lever * f[1], o.lever * f[0], 0.0]
}

/// Angular acceleration of the gust, (τwφ/Ixx, τwθ/Iyy, τwψ/Izz) (rad/s²).
pub fn wind_acceleration(o: &QuadrotorOptions) -> [f64; 3] {
    let t = wind_torque(o);
    let p = &o.physical;
    [t[0] / p.ixx, t[1] / p.iyy, t[2] / p.izz]
}

/// One PWA mode: operating-point rates and the guard's rate intervals (per rate, `None` =
/// not scheduled on that rate).
#[derive(Clone, Debug, PartialEq)]
pub struct ModeDef {
    pub rates: [f64; 3],
    pub intervals: [Option<(f64, f64)>; 3],
}

/// The paper's rate intervals for M modes with their midpoints (written exactly), in the order
/// hover, +, −, ++, −−.
fn paper_intervals(m: usize) -> Vec<(f64, f64, f64)> {
    let all = [
        (-0.01, 0.01, 0.0),
        (0.01, 0.05, 0.03),
        (-0.05, -0.01, -0.03),
        (0.05, 0.09, 0.07),
        (-0.09, -0.05, -0.07),
    ];
    all[..m.min(all.len())].to_vec()
}

/// The modes of a configuration (M = 1: hover, no interval).
pub fn mode_defs(modes: usize, scheduling: Scheduling) -> Vec<ModeDef> {
    if modes == 1 {
        return vec![ModeDef {
            rates: [0.0; 3],
            intervals: [None; 3],
        }];
    }
    let paper = paper_intervals(modes);
    paper
        .iter()
        .map(|&(lo, hi, mid)| {
            match scheduling {
                Scheduling::Paper => ModeDef {
                    rates: [mid; 3],
                    intervals: [Some((lo, hi)); 3],
                },
                Scheduling::YawRate => {
                    // Outermost intervals extend to the rate bound so the guards cover |ψ̇| ≤ 1.
                    let outer = paper.iter().map(|p| p.1).fold(f64::MIN, f64::max);
                    let lo = if lo <= -outer + 1e-12 { -RATE_MAX } else { lo };
                    let hi = if hi >= outer - 1e-12 { RATE_MAX } else { hi };
                    ModeDef {
                        rates: [0.0, 0.0, mid],
                        intervals: [None, None, Some((lo, hi))],
                    }
                }
            }
        })
        .collect()
}

/// Continuous-time linearisation (A, B, c) at the operating-point `rates` = (φ̇°, θ̇°, ψ̇°),
/// five-input form; `accel` is the gust's angular acceleration added to c (zeros for none).
pub fn linearize(
    p: &Physical,
    rates: [f64; 3],
    accel: [f64; 3],
) -> (DMatrix<f64>, DMatrix<f64>, DVector<f64>) {
    let [pd, td, yd] = rates;
    let (a1, a3, a5) = (p.a1(), p.a3(), p.a5());
    let mut a = DMatrix::zeros(6, 6);
    a[(0, 1)] = 1.0;
    a[(2, 3)] = 1.0;
    a[(4, 5)] = 1.0;
    a[(1, 3)] = a1 * yd;
    a[(1, 5)] = a1 * td;
    a[(3, 1)] = a3 * yd;
    a[(3, 5)] = a3 * pd;
    a[(5, 1)] = a5 * td;
    a[(5, 3)] = a5 * pd;
    let mut b = DMatrix::zeros(6, 5);
    b[(1, 1)] = p.arm / p.ixx;
    b[(3, 2)] = p.arm / p.iyy;
    b[(5, 3)] = 1.0 / p.izz;
    b[(1, 4)] = p.gyro_sign * p.jr * td / p.ixx;
    b[(3, 4)] = -p.gyro_sign * p.jr * pd / p.iyy;
    let mut c = DVector::zeros(6);
    c[1] = -a1 * td * yd + accel[0];
    c[3] = -a3 * pd * yd + accel[1];
    c[5] = -a5 * pd * td + accel[2];
    (a, b, c)
}

/// Columns of the five-input B kept by an input choice.
pub fn input_columns(inputs: Inputs) -> &'static [usize] {
    match inputs {
        Inputs::Paper => &[0, 1, 2, 3, 4],
        Inputs::Torques => &[1, 2, 3],
    }
}

/// Zero-order hold through one augmented exponential: (Ad, Bd, fd).
pub fn discretize(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DVector<f64>,
    ts: f64,
) -> Result<crate::linalg::Discrete, ModelError> {
    crate::linalg::discretize_zoh(a, b, c, ts)
        .map_err(|e| ModelError::new("--ts", format!("zero-order hold failed: {e}")))
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().map(|&v| clean(v)).collect())
        .collect()
}

/// −0 written as 0, so files are stable.
fn clean(v: f64) -> f64 {
    if v == 0.0 {
        0.0
    } else {
        v
    }
}

fn select_columns(b: &DMatrix<f64>, cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(b.nrows(), cols.len(), |i, j| b[(i, cols[j])])
}

/// Input bounds (u_min, u_max) for an input choice.
pub fn input_bounds(p: &Physical, inputs: Inputs) -> (Vec<f64>, Vec<f64>) {
    let lo = [
        -p.u1_hover,
        -p.u23_max,
        -p.u23_max,
        -p.u4_max,
        -p.omega_r_max(),
    ];
    let hi = [
        p.u1_max - p.u1_hover,
        p.u23_max,
        p.u23_max,
        p.u4_max,
        p.omega_r_max(),
    ];
    let cols = input_columns(inputs);
    (
        cols.iter().map(|&i| lo[i]).collect(),
        cols.iter().map(|&i| hi[i]).collect(),
    )
}

/// State bounds: |φ|, |θ| ≤ π/2, |ψ| ≤ π, |rates| ≤ 1.
pub fn state_bounds() -> (Vec<f64>, Vec<f64>) {
    use std::f64::consts::{FRAC_PI_2, PI};
    let hi = vec![FRAC_PI_2, RATE_MAX, FRAC_PI_2, RATE_MAX, PI, RATE_MAX];
    (hi.iter().map(|v| -v).collect(), hi)
}

/// Rotor polytope 0 ≤ Ωi² ≤ Ωmax² in the inputs, rows Hu u ≤ k scaled by 1/Ωmax²
/// (so k is 1 − Ωi°²/Ωmax² and Ωi°²/Ωmax²), rotor 1 upper, rotor 1 lower, … .
pub fn rotor_rows(p: &Physical, inputs: Inputs) -> (Vec<Vec<f64>>, Vec<f64>) {
    let (b4, b2, d4) = (
        1.0 / (4.0 * p.thrust_factor),
        1.0 / (2.0 * p.thrust_factor),
        1.0 / (4.0 * p.drag_factor),
    );
    // Ωi² = U1/4b + (±U2 or ±U3)/2b ± U4/4d, coefficients on [U1, U2, U3, U4, Ωr].
    let mixer = [
        [b4, 0.0, b2, -d4, 0.0],
        [b4, -b2, 0.0, d4, 0.0],
        [b4, 0.0, -b2, -d4, 0.0],
        [b4, b2, 0.0, d4, 0.0],
    ];
    let s = p.omega_max_sq();
    let hover = p.u1_hover * b4; // Ωi°² at hover (torques 0)
    let cols = input_columns(inputs);
    let mut hu = Vec::new();
    let mut k = Vec::new();
    for m in &mixer {
        let row: Vec<f64> = cols.iter().map(|&c| m[c] / s).collect();
        hu.push(row.clone());
        k.push((s - hover) / s);
        hu.push(row.iter().map(|v| clean(-v)).collect());
        k.push(hover / s);
    }
    (hu, k)
}

/// The guard rows of a mode (paper: 22 rows for five inputs; yaw-rate: the ψ̇ interval).
fn guard(def: &ModeDef, o: &QuadrotorOptions) -> GuardSpec {
    let nu = input_columns(o.inputs).len();
    let mut hx = Vec::new();
    let mut hu = Vec::new();
    let mut k = Vec::new();
    let mut push = |xrow: Vec<f64>, urow: Vec<f64>, rhs: f64| {
        hx.push(xrow);
        hu.push(urow);
        k.push(clean(rhs));
    };
    let unit = |i: usize, s: f64, n: usize| {
        let mut v = vec![0.0; n];
        v[i] = s;
        v
    };
    let (xlo, xhi) = state_bounds();
    if o.scheduling == Scheduling::Paper {
        for i in [0, 2, 4] {
            push(unit(i, 1.0, 6), vec![0.0; nu], xhi[i]);
            push(unit(i, -1.0, 6), vec![0.0; nu], -xlo[i]);
        }
    }
    for (r, iv) in def.intervals.iter().enumerate() {
        if let Some((lo, hi)) = iv {
            let i = 2 * r + 1;
            push(unit(i, 1.0, 6), vec![0.0; nu], *hi);
            push(unit(i, -1.0, 6), vec![0.0; nu], -lo);
        }
    }
    if o.scheduling == Scheduling::Paper {
        let (ulo, uhi) = input_bounds(&o.physical, o.inputs);
        for j in 0..nu {
            push(vec![0.0; 6], unit(j, 1.0, nu), uhi[j]);
            push(vec![0.0; 6], unit(j, -1.0, nu), -ulo[j]);
        }
    }
    GuardSpec {
        hx: Some(hx),
        hu: Some(hu),
        k: Some(k),
    }
}

fn check(o: &QuadrotorOptions) -> Result<(), ModelError> {
    if ![1, 3, 5].contains(&o.modes) {
        return Err(ModelError::new(
            "--modes",
            format!("expected 1, 3 or 5 (the paper's configurations), found {}; fix: pass --modes 1, 3 or 5", o.modes),
        ));
    }
    if !(o.ts.is_finite() && o.ts > 0.0 && o.ts <= 10.0) {
        return Err(ModelError::new(
            "--ts",
            format!(
                "expected a sampling time in (0, 10] seconds, found {}; fix: e.g. --ts 0.5",
                o.ts
            ),
        ));
    }
    if o.horizon == 0 || o.horizon > MAX_HORIZON {
        return Err(ModelError::new(
            "--horizon",
            format!(
                "expected 1 ≤ N ≤ {MAX_HORIZON}, found {}; fix: e.g. --horizon 4",
                o.horizon
            ),
        ));
    }
    // The problem name becomes the artifact's file name (`tessera synth` writes <name>.json).
    crate::output::check_name("--name", &o.name)
        .map_err(|e| ModelError::new("--name", e.detail()))?;
    if o.gust.iter().any(|v| !v.is_finite() || v.abs() > 100.0) {
        return Err(ModelError::new(
            "--gust",
            format!("expected three finite speeds of at most 100 m/s, found {:?}; fix: e.g. --gust 1.38,3.86,1.67", o.gust),
        ));
    }
    for (opt, v) in [
        ("--lever", o.lever),
        ("--air-density", o.air_density),
        ("--drag-area", o.drag_area),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(ModelError::new(
                opt,
                format!("expected a positive finite number, found {v}; fix: give a positive value"),
            ));
        }
    }
    if o.wind == Wind::Measured {
        let acc = wind_acceleration(o);
        for (i, axis) in [
            (0, "roll (from the gust's y speed)"),
            (1, "pitch (from the gust's x speed)"),
        ] {
            if acc[i].abs() < 1e-12 {
                return Err(ModelError::new(
                    "--gust",
                    format!(
                        "--wind measured: the gust gives no {axis} acceleration, so that parameter would have an empty range; fix: give nonzero x and y gust speeds"
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn fmt_ts(ts: f64) -> String {
    format!("{ts}")
}

/// Builds the problem. `command` is recorded in the header (the command that generated it).
pub fn build(o: &QuadrotorOptions, command: &str) -> Result<BuiltModel, ModelError> {
    check(o)?;
    let p = &o.physical;
    let cols = input_columns(o.inputs);
    let nu = cols.len();
    let accel = match o.wind {
        Wind::WorstCase => wind_acceleration(o),
        _ => [0.0; 3],
    };
    let defs = mode_defs(o.modes, o.scheduling);
    let continuous: Vec<_> = defs
        .iter()
        .map(|d| {
            let (a, b, c) = linearize(p, d.rates, accel);
            (a, select_columns(&b, cols), c)
        })
        .collect();
    // Discretise here too, to fail early with a named option and for the header.
    let mut worst_ad_dev: f64 = 0.0;
    let (ad0, _, _) = discretize(&continuous[0].0, &continuous[0].1, &continuous[0].2, o.ts)?;
    for (a, b, c) in &continuous {
        let (ad, _, _) = discretize(a, b, c, o.ts)?;
        worst_ad_dev = worst_ad_dev.max((&ad - &ad0).amax());
    }
    let ts = Some(o.ts);
    let (system, modes) = if defs.len() == 1 {
        let (a, b, c) = &continuous[0];
        (
            Some(SystemSpec {
                a: Some(rows(a)),
                b: Some(rows(b)),
                c: Some(c.iter().map(|&v| clean(v)).collect()),
                continuous: Some(true),
                ts,
            }),
            None,
        )
    } else {
        let modes = defs
            .iter()
            .zip(&continuous)
            .map(|(d, (a, b, c))| ModeSpec {
                a: Some(rows(a)),
                b: Some(rows(b)),
                c: Some(c.iter().map(|&v| clean(v)).collect()),
                continuous: Some(true),
                ts,
                guard: Some(guard(d, o)),
            })
            .collect();
        (None, Some(modes))
    };
    let (xlo, xhi) = state_bounds();
    let (ulo, uhi) = input_bounds(p, o.inputs);
    let (hu, kk) = match o.actuators {
        Actuators::Box => (None, None),
        Actuators::RotorPolytope => {
            let (hu, k) = rotor_rows(p, o.inputs);
            (Some(hu), Some(k))
        }
    };
    let parameters = (o.wind == Wind::Measured).then(|| {
        let acc = wind_acceleration(o);
        [("gust_phi", 1usize, acc[0]), ("gust_theta", 3usize, acc[1])]
            .into_iter()
            .map(|(name, row, a)| ParameterSpec {
                name: Some(name.into()),
                kind: Some(ParameterKindSpec::Disturbance),
                e: Some(
                    (0..6)
                        .map(|i| vec![if i == row { 1.0 } else { 0.0 }])
                        .collect(),
                ),
                min: Some(vec![-a.abs()]),
                max: Some(vec![a.abs()]),
            })
            .collect()
    });
    let spec = ProblemSpec {
        name: Some(o.name.clone()),
        horizon: Some(o.horizon as i64),
        system,
        modes,
        cost: Some(CostSpec {
            q: Some(vec![STATE_WEIGHT; 6]),
            r: Some(vec![INPUT_WEIGHT; nu]),
            terminal_cost: Some(TerminalCostSpec::Q),
            ..CostSpec::default()
        }),
        constraints: Some(ConstraintsSpec {
            x_min: Some(xlo.clone()),
            x_max: Some(xhi.clone()),
            u_min: Some(ulo),
            u_max: Some(uhi),
            hu,
            k: kk,
            terminal: Some(if o.terminal_origin {
                TerminalSpec::Origin
            } else {
                TerminalSpec::None
            }),
            ..ConstraintsSpec::default()
        }),
        domain: Some(DomainSpec {
            x_min: Some(xlo),
            x_max: Some(xhi),
        }),
        parameters,
        ..ProblemSpec::default()
    };
    let header = header(o, command, &defs, worst_ad_dev);
    Ok(BuiltModel { spec, header })
}

fn header(o: &QuadrotorOptions, command: &str, defs: &[ModeDef], dev: f64) -> Vec<String> {
    let p = &o.physical;
    let mut h = vec![
        format!("Generated by `{command}`; do not edit by hand (re-run the command)."),
        "Quadrotor attitude model (Draganfly Vti) of docs/quadrotor-model.md, linearised per mode,"
            .into(),
        format!(
            "continuous-time (A, B, c) discretised on load by zero-order hold at ts = {} s.",
            fmt_ts(o.ts)
        ),
        "State x = [phi, phi_dot, theta, theta_dot, psi, psi_dot]; inputs ".to_string()
            + match o.inputs {
                Inputs::Paper => "u = [dU1, dU2, dU3, dU4, dOmega_r] (paper).",
                Inputs::Torques => "u = [dU2, dU3, dU4] (torques).",
            },
        format!(
            "a1 = {:.4}, a3 = {:.4}, a5 = {:.4}, l/Ixx = {}, l/Iyy = {}, 1/Izz = {}, Jr/Ixx = {:.4e}, sg = {}.",
            p.a1(),
            p.a3(),
            p.a5(),
            p.arm / p.ixx,
            p.arm / p.iyy,
            1.0 / p.izz,
            p.jr / p.ixx,
            p.gyro_sign
        ),
    ];
    let sched = match o.scheduling {
        Scheduling::Paper => {
            "paper (all three rates in the interval; 6 angle, 6 rate, 2 per input guard rows)"
        }
        Scheduling::YawRate => "yaw-rate (psi_dot alone; the intervals cover |psi_dot| <= 1)",
    };
    if defs.len() == 1 {
        h.push("M = 1: hover (all rates 0), one mode over the whole state box.".into());
    } else {
        h.push(format!("M = {}, scheduling {sched}:", defs.len()));
        for (j, d) in defs.iter().enumerate() {
            let iv: Vec<String> = d
                .intervals
                .iter()
                .zip(["phi_dot", "theta_dot", "psi_dot"])
                .filter_map(|(iv, n)| iv.map(|(lo, hi)| format!("{n} in [{lo}, {hi}]")))
                .collect();
            h.push(format!(
                "  mode {j}: operating rates {:?}, {}",
                d.rates,
                iv.join(", ")
            ));
        }
        h.push(format!(
            "The modes' discrete A differ by at most {dev:.3e} (entrywise)."
        ));
    }
    match o.wind {
        Wind::None => h.push("Wind: none.".into()),
        Wind::WorstCase | Wind::Measured => {
            let f = wind_force(o);
            let a = wind_acceleration(o);
            h.push(format!(
                "Gust v = {:?} m/s, F = 1/2 rho CdA v|v| = ({:.4}, {:.4}, {:.4}) N (rho = {}, CdA = {}), lever h = {} m,",
                o.gust, f[0], f[1], f[2], o.air_density, o.drag_area, o.lever
            ));
            h.push(format!(
                "angular acceleration (tau_phi/Ixx, tau_theta/Iyy, tau_psi/Izz) = ({:.4}, {:.4}, {:.4}) rad/s^2.",
                a[0], a[1], a[2]
            ));
            h.push(match o.wind {
                Wind::WorstCase => "Wind: worst case, fixed in the affine term c.".into(),
                _ => "Wind: measured parameters gust_phi, gust_theta (rad/s^2, ranges +-the worst case), theta = [x; w]."
                    .into(),
            });
        }
    }
    h.push(format!(
        "Cost Q = {STATE_WEIGHT:e} I6, R = {INPUT_WEIGHT} I{}, P = Q; N = {}; terminal {}.",
        input_columns(o.inputs).len(),
        o.horizon,
        if o.terminal_origin {
            "x(N) = 0"
        } else {
            "free"
        }
    ));
    h.push(format!(
        "Actuators: {} (dU1 in [-{}, {}], |U2|,|U3| <= {}, |U4| <= {}, |dOmega_r| <= 2 Omega_max = {:.4}).",
        match o.actuators {
            Actuators::Box => "paper box",
            Actuators::RotorPolytope => "paper box and rotor polytope 0 <= Omega_i^2 <= Omega_max^2 (rows scaled by 1/Omega_max^2)",
        },
        p.u1_hover,
        p.u1_max - p.u1_hover,
        p.u23_max,
        p.u4_max,
        p.omega_r_max()
    ));
    h
}

/// `tessera model quadrotor` options (defaults as [`QuadrotorOptions::default`]).
#[derive(Clone, Debug, clap::Args)]
pub struct QuadrotorArgs {
    /// Output problem file (.toml).
    #[arg(short = 'o', long = "output")]
    pub output: std::path::PathBuf,
    /// Problem name (default: the output file's stem).
    #[arg(long)]
    pub name: Option<String>,
    /// Number of PWA modes: 1, 3 or 5.
    #[arg(long, default_value_t = 3)]
    pub modes: usize,
    /// Sampling time (s).
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub ts: f64,
    #[arg(long, value_enum, default_value_t = Inputs::Paper)]
    pub inputs: Inputs,
    #[arg(long, value_enum, default_value_t = Scheduling::Paper)]
    pub scheduling: Scheduling,
    #[arg(long, value_enum, default_value_t = Wind::None)]
    pub wind: Wind,
    /// Gust speed vector vx,vy,vz (m/s).
    #[arg(long, value_delimiter = ',', num_args = 3, allow_negative_numbers = true,
          default_values_t = DEFAULT_GUST.to_vec())]
    pub gust: Vec<f64>,
    /// Lever of the drag force above the centre of mass (m).
    #[arg(long, default_value_t = DEFAULT_LEVER, allow_negative_numbers = true)]
    pub lever: f64,
    /// Air density (kg/m³).
    #[arg(long, default_value_t = DEFAULT_AIR_DENSITY, allow_negative_numbers = true)]
    pub air_density: f64,
    /// Drag area Cd·A (m²).
    #[arg(long, default_value_t = DEFAULT_DRAG_AREA, allow_negative_numbers = true)]
    pub drag_area: f64,
    #[arg(long, value_enum, default_value_t = Actuators::Box)]
    pub actuators: Actuators,
    /// Horizon N.
    #[arg(long, default_value_t = 4)]
    pub horizon: usize,
    /// Leave x(N) free instead of x(N) = 0.
    #[arg(long)]
    pub free_terminal: bool,
}

impl QuadrotorArgs {
    /// The builder options and the output path.
    pub fn to_options(&self) -> Result<(QuadrotorOptions, std::path::PathBuf), ModelError> {
        let name = match &self.name {
            Some(n) => n.clone(),
            None => self
                .output
                .file_stem()
                .and_then(|s| s.to_str())
                .map(str::to_string)
                .ok_or_else(|| {
                    ModelError::new(
                        "-o",
                        format!(
                            "cannot take a problem name from `{}`; fix: pass --name NAME or an output file name",
                            self.output.display()
                        ),
                    )
                })?,
        };
        let field = if self.name.is_some() {
            "--name"
        } else {
            "-o (the problem name is the file's stem unless --name is given)"
        };
        crate::output::check_name(field, &name).map_err(|e| ModelError::new(field, e.detail()))?;
        let gust: [f64; 3] = self.gust.clone().try_into().map_err(|g: Vec<f64>| {
            ModelError::new(
                "--gust",
                format!(
                    "expected 3 speeds vx,vy,vz, found {}; fix: e.g. --gust 1.38,3.86,1.67",
                    g.len()
                ),
            )
        })?;
        Ok((
            QuadrotorOptions {
                name,
                modes: self.modes,
                ts: self.ts,
                inputs: self.inputs,
                scheduling: self.scheduling,
                wind: self.wind,
                gust,
                lever: self.lever,
                air_density: self.air_density,
                drag_area: self.drag_area,
                actuators: self.actuators,
                horizon: self.horizon,
                terminal_origin: !self.free_terminal,
                physical: Physical::default(),
            },
            self.output.clone(),
        ))
    }

    /// The command line that reproduces this file (options in a fixed order, defaults left out
    /// except --modes, --ts, --inputs, --scheduling, which every file states).
    pub fn command_line(&self) -> String {
        use clap::ValueEnum;
        let v = |e: &dyn Fn() -> Option<clap::builder::PossibleValue>| {
            e().map(|p| p.get_name().to_string()).unwrap_or_default()
        };
        let mut s = format!(
            "tessera model quadrotor --modes {} --ts {} --inputs {} --scheduling {}",
            self.modes,
            fmt_ts(self.ts),
            v(&|| self.inputs.to_possible_value()),
            v(&|| self.scheduling.to_possible_value()),
        );
        if self.wind != Wind::None {
            s += &format!(" --wind {}", v(&|| self.wind.to_possible_value()));
        }
        if self.gust != DEFAULT_GUST.to_vec() {
            let g: Vec<String> = self.gust.iter().map(|x| x.to_string()).collect();
            s += &format!(" --gust {}", g.join(","));
        }
        for (opt, val, def) in [
            ("--lever", self.lever, DEFAULT_LEVER),
            ("--air-density", self.air_density, DEFAULT_AIR_DENSITY),
            ("--drag-area", self.drag_area, DEFAULT_DRAG_AREA),
        ] {
            if val != def {
                s += &format!(" {opt} {val}");
            }
        }
        if self.actuators != Actuators::Box {
            s += &format!(" --actuators {}", v(&|| self.actuators.to_possible_value()));
        }
        if self.horizon != 4 {
            s += &format!(" --horizon {}", self.horizon);
        }
        if self.free_terminal {
            s += " --free-terminal";
        }
        if let Some(n) = &self.name {
            s += &format!(" --name {n}");
        }
        s += &format!(" -o {}", self.output.display());
        s
    }
}
