//! The nonlinear attitude plant of `docs/quadrotor-model.md`: rigid-body attitude dynamics with
//! the gyroscopic rotor term, the rotor mixer with saturation 0 ≤ Ωi² ≤ Ωmax², the wind-gust
//! torque model, integrated by fixed-step RK4 with the inputs held over each sample (ZOH).
//!
//! State x = [φ, φ̇, θ, θ̇, ψ, ψ̇] (rad, rad/s). Physical inputs U = [U1, U2, U3, U4]
//! (U1–U3 in N, U4 in N·m):
//!
//! ```text
//! φ̈ = a1 θ̇ψ̇ + sg (Jr/Ixx) θ̇ Ωr + (l/Ixx) U2 + τwφ/Ixx
//! θ̈ = a3 φ̇ψ̇ − sg (Jr/Iyy) φ̇ Ωr + (l/Iyy) U3 + τwθ/Iyy
//! ψ̈ = a5 φ̇θ̇ + U4/Izz + τwψ/Izz
//! ```
//!
//! with Ωr = −Ω1 + Ω2 − Ω3 + Ω4 computed from the rotor speeds that the mixer actually produces
//! (after saturation), not from any commanded δΩr.

use serde::{Deserialize, Serialize};

/// Physical parameters (paper, section IV) and the modelling choices of docs/quadrotor-model.md.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuadrotorParams {
    /// Roll inertia, kg m².
    pub ixx: f64,
    /// Pitch inertia, kg m².
    pub iyy: f64,
    /// Yaw inertia, kg m².
    pub izz: f64,
    /// Arm length, m.
    pub l: f64,
    /// Rotor inertia, kg m².
    pub jr: f64,
    /// Thrust factor b (N s²).
    pub b: f64,
    /// Drag factor d (N m s²).
    pub d: f64,
    /// Sign of the gyroscopic term (*choice*, +1).
    pub sg: f64,
    /// Hover thrust U1° (N); the thrust applied when the controller has no δU1 input.
    pub hover_thrust: f64,
    /// Largest total thrust (N); Ωmax² = max_thrust / (4 b).
    pub max_thrust: f64,
}

impl Default for QuadrotorParams {
    fn default() -> Self {
        Self {
            ixx: 5.0e-3,
            iyy: 5.0e-3,
            izz: 8.9e-3,
            l: 0.21,
            jr: 5.51e-5,
            b: 2.8e-5,
            d: 8e-7,
            sg: 1.0,
            hover_thrust: 5.615,
            max_thrust: 11.23,
        }
    }
}

impl QuadrotorParams {
    /// Ωmax² (rad²/s²).
    pub fn omega_max_sq(&self) -> f64 {
        self.max_thrust / (4.0 * self.b)
    }

    /// Checks that every parameter is finite and physically meaningful.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("ixx", self.ixx),
            ("iyy", self.iyy),
            ("izz", self.izz),
            ("l", self.l),
            ("b", self.b),
            ("d", self.d),
            ("max_thrust", self.max_thrust),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("plant.{name} = {v}: must be a finite number > 0"));
            }
        }
        for (name, v) in [
            ("jr", self.jr),
            ("sg", self.sg),
            ("hover_thrust", self.hover_thrust),
        ] {
            if !v.is_finite() {
                return Err(format!("plant.{name} = {v}: must be a finite number"));
            }
        }
        if self.jr < 0.0 {
            return Err(format!("plant.jr = {}: must be ≥ 0", self.jr));
        }
        if !(0.0..=self.max_thrust).contains(&self.hover_thrust) {
            return Err(format!(
                "plant.hover_thrust = {}: must lie in [0, max_thrust = {}]",
                self.hover_thrust, self.max_thrust
            ));
        }
        Ok(())
    }

    /// Squared rotor speeds Ωi² (unsaturated) that realise U = [U1, U2, U3, U4] exactly.
    pub fn mix(&self, u: &[f64; 4]) -> [f64; 4] {
        let (b, d) = (self.b, self.d);
        let [u1, u2, u3, u4] = *u;
        [
            u1 / (4.0 * b) + u3 / (2.0 * b) - u4 / (4.0 * d),
            u1 / (4.0 * b) - u2 / (2.0 * b) + u4 / (4.0 * d),
            u1 / (4.0 * b) - u3 / (2.0 * b) - u4 / (4.0 * d),
            u1 / (4.0 * b) + u2 / (2.0 * b) + u4 / (4.0 * d),
        ]
    }

    /// U = [U1, U2, U3, U4] produced by the squared rotor speeds `w2`.
    pub fn unmix(&self, w2: &[f64; 4]) -> [f64; 4] {
        let (b, d) = (self.b, self.d);
        [
            b * (w2[0] + w2[1] + w2[2] + w2[3]),
            b * (-w2[1] + w2[3]),
            b * (w2[0] - w2[2]),
            d * (-w2[0] + w2[1] - w2[2] + w2[3]),
        ]
    }

    /// The actuator: commanded U through the mixer, each Ωi² clipped to [0, Ωmax²].
    pub fn actuate(&self, commanded: &[f64; 4]) -> Actuation {
        let max = self.omega_max_sq();
        let raw = self.mix(commanded);
        let mut w2 = raw;
        let mut saturated = false;
        for v in &mut w2 {
            let c = v.clamp(0.0, max);
            // Relative threshold so that exact limits (a commanded U at its bound) do not count.
            if (c - *v).abs() > SATURATION_REPORT_TOLERANCE * max {
                saturated = true;
            }
            *v = c;
        }
        let omega = w2.map(f64::sqrt);
        Actuation {
            applied: self.unmix(&w2),
            omega_sq: w2,
            omega_r: -omega[0] + omega[1] - omega[2] + omega[3],
            saturated,
        }
    }
}

/// A rotor counts as saturated when clipping moved its Ωi² by more than this fraction of Ωmax².
pub const SATURATION_REPORT_TOLERANCE: f64 = 1e-9;

/// What the rotors do for one held command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation {
    /// U actually produced (after saturation).
    pub applied: [f64; 4],
    /// Ωi² after saturation, in [0, Ωmax²].
    pub omega_sq: [f64; 4],
    /// Ωr = −Ω1 + Ω2 − Ω3 + Ω4 of the actual rotor speeds.
    pub omega_r: f64,
    /// Some rotor was clipped.
    pub saturated: bool,
}

/// Air density ρ (kg/m³) of the gust model.
pub const AIR_DENSITY: f64 = 1.225;
/// Drag area Cd·A (m²) of the gust model.
pub const DRAG_AREA: f64 = 0.03;
/// Default lever h (m) above the centre of mass at which the drag force acts.
pub const DEFAULT_LEVER: f64 = 0.02;

/// Wind torque τw = (−h Fy, h Fx, 0) N·m from the wind velocity v (m/s) with the drag force
/// F = ½ ρ CdA v|v| per axis (docs/quadrotor-model.md, "Wind gusts").
pub fn wind_torque(v: &[f64; 3], lever: f64) -> [f64; 3] {
    let f = v.map(|vi| 0.5 * AIR_DENSITY * DRAG_AREA * vi * vi.abs());
    [-lever * f[1], lever * f[0], 0.0]
}

/// The plant: parameters, current state, the RK4 sub-step count per sample.
#[derive(Clone, Debug)]
pub struct Plant {
    pub params: QuadrotorParams,
    pub x: [f64; 6],
}

impl Plant {
    pub fn new(params: QuadrotorParams, x0: [f64; 6]) -> Self {
        Self { params, x: x0 }
    }

    /// ẋ at state x with the held actuation and wind torque τw.
    pub fn derivative(&self, x: &[f64; 6], act: &Actuation, tau_w: &[f64; 3]) -> [f64; 6] {
        let p = &self.params;
        let a1 = (p.iyy - p.izz) / p.ixx;
        let a3 = (p.izz - p.ixx) / p.iyy;
        let a5 = (p.ixx - p.iyy) / p.izz;
        let [_, dphi, _, dth, _, dpsi] = *x;
        let u = &act.applied;
        [
            dphi,
            a1 * dth * dpsi
                + p.sg * (p.jr / p.ixx) * dth * act.omega_r
                + (p.l / p.ixx) * u[1]
                + tau_w[0] / p.ixx,
            dth,
            a3 * dphi * dpsi - p.sg * (p.jr / p.iyy) * dphi * act.omega_r
                + (p.l / p.iyy) * u[2]
                + tau_w[1] / p.iyy,
            dpsi,
            a5 * dphi * dth + u[3] / p.izz + tau_w[2] / p.izz,
        ]
    }

    /// One classical RK4 step of length `dt` with actuation and wind held.
    pub fn rk4(&mut self, dt: f64, act: &Actuation, tau_w: &[f64; 3]) {
        let x = self.x;
        let add = |a: &[f64; 6], k: &[f64; 6], h: f64| -> [f64; 6] {
            std::array::from_fn(|i| a[i] + h * k[i])
        };
        let k1 = self.derivative(&x, act, tau_w);
        let k2 = self.derivative(&add(&x, &k1, dt / 2.0), act, tau_w);
        let k3 = self.derivative(&add(&x, &k2, dt / 2.0), act, tau_w);
        let k4 = self.derivative(&add(&x, &k3, dt), act, tau_w);
        self.x =
            std::array::from_fn(|i| x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_exact_on_the_decoupled_double_integrator_and_has_the_gyroscopic_term() {
        let p = QuadrotorParams::default();
        // Constant roll torque from rest: φ = ½ (l/Ixx) U2 t², RK4 exact on a polynomial of
        // degree 2. Without rotor inertia: a roll command makes Ωr ≠ 0 (Ω2 + Ω4 ≠ Ω1 + Ω3), and
        // the gyroscopic term then couples roll into pitch (≈ 7e-9 rad here).
        let no_jr = QuadrotorParams {
            jr: 0.0,
            ..p.clone()
        };
        let mut plant = Plant::new(no_jr.clone(), [0.0; 6]);
        let act = no_jr.actuate(&[p.hover_thrust, 0.1, 0.0, 0.0]);
        for _ in 0..100 {
            plant.rk4(0.005, &act, &[0.0; 3]);
        }
        let expect = 0.5 * 42.0 * 0.1 * 0.5f64.powi(2);
        assert!(
            (plant.x[0] - expect).abs() < 1e-12,
            "{} vs {expect}",
            plant.x[0]
        );
        // Gyroscopic coupling: pitch rate and a yaw command (Ωr ≠ 0) accelerate roll by
        // sg (Jr/Ixx) θ̇ Ωr.
        let act = p.actuate(&[p.hover_thrust, 0.0, 0.0, 0.1]);
        assert!(act.omega_r.abs() > 1.0);
        let plant = Plant::new(p.clone(), [0.0, 0.0, 0.0, 0.5, 0.0, 0.0]);
        let d = plant.derivative(&plant.x, &act, &[0.0; 3]);
        let expect = p.sg * p.jr / p.ixx * 0.5 * act.omega_r;
        assert!(
            (d[1] - expect).abs() < 1e-12 && expect.abs() > 1e-3,
            "{d:?}"
        );
    }

    #[test]
    fn mixer_inverts_and_gust_matches_the_model_page() {
        let p = QuadrotorParams::default();
        let u = [5.615, 0.3, -0.2, 0.05];
        let back = p.unmix(&p.mix(&u));
        for i in 0..4 {
            assert!((back[i] - u[i]).abs() < 1e-12);
        }
        let tau = wind_torque(&[1.38, 3.86, 1.67], DEFAULT_LEVER);
        assert!((tau[0] / p.ixx + 1.095).abs() < 1e-3, "{tau:?}");
        assert!((tau[1] / p.iyy - 0.140).abs() < 1e-3, "{tau:?}");
        // Saturation: |U2| above U1/2 cannot be realised at hover thrust.
        let a = p.actuate(&[5.615, 5.0, 0.0, 0.0]);
        assert!(a.saturated);
        assert!((a.applied[1] - 5.615 / 2.0).abs() < 1e-9, "{:?}", a.applied);
        let hover = p.actuate(&[5.615, 0.0, 0.0, 0.0]);
        assert!(!hover.saturated && hover.omega_r.abs() < 1e-9);
    }
}
