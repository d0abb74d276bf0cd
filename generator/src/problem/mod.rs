//! Problem descriptions: the file format (`spec`, serde types that mirror the TOML/JSON keys) and
//! the validated model (`Problem`), which every later stage consumes. Validation turns every
//! mistake into a [`ProblemError`] that names the field, what was expected and what was found.

pub mod spec;
pub mod validate;

use nalgebra::{DMatrix, DVector};

pub use crate::mpqp::MpQp;
pub use spec::ProblemSpec;
pub use validate::ProblemError;
pub use validate::{
    mpqp_to_json, mpqp_to_json_named, mpqp_to_spec, parse_json, parse_toml, validate,
};

/// A validated problem, ready for condensing or for the solver.
#[derive(Clone, Debug)]
pub struct Problem {
    pub name: String,
    pub kind: ProblemKind,
    /// The specification as parsed (with defaults filled in): embedded in the artifact and hashed.
    pub spec: ProblemSpec,
}

#[derive(Clone, Debug)]
pub enum ProblemKind {
    /// A constrained finite-time optimal control problem; θ = x(0).
    Cftoc(Cftoc),
    /// A raw multi-parametric QP (`kind = "mpqp"`).
    MpQp(MpQp),
}

/// Discrete-time affine dynamics x⁺ = A x + B u + c (already discretised if the file said
/// `continuous = true`).
#[derive(Clone, Debug, PartialEq)]
pub struct AffineSystem {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DVector<f64>,
}

impl AffineSystem {
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }
    pub fn nu(&self) -> usize {
        self.b.ncols()
    }
}

/// One dynamics mode. A linear problem has exactly one mode with `guard: None`; PWA problems
/// (a later issue) have several, each valid where `hx x + hu u <= k`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    pub system: AffineSystem,
    pub guard: Option<Guard>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Guard {
    pub hx: DMatrix<f64>,
    pub hu: DMatrix<f64>,
    pub k: DVector<f64>,
}

/// Stage cost Σ x(k)ᵀQx(k) + u(k)ᵀRu(k) for k = 0..N−1 plus x(N)ᵀPx(N), with P resolved from
/// `terminal_cost` (DARE solved, Q copied, or zero).
#[derive(Clone, Debug, PartialEq)]
pub struct Cost {
    pub q: DMatrix<f64>,
    pub r: DMatrix<f64>,
    pub p: DMatrix<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TerminalConstraint {
    None,
    /// x(N) = 0, kept as equalities all the way into the solver.
    Origin,
}

/// Hard constraints. Box bounds use ±∞ for omitted entries. State bounds apply to x(1)..x(N)
/// (x(0) is the parameter and lies in the domain); the general rows `hx x(k) + hu u(k) <= k`
/// apply at k = 0..N−1; input bounds at k = 0..N−1.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraints {
    pub x_min: DVector<f64>,
    pub x_max: DVector<f64>,
    pub u_min: DVector<f64>,
    pub u_max: DVector<f64>,
    pub hx: DMatrix<f64>,
    pub hu: DMatrix<f64>,
    pub k: DVector<f64>,
    pub terminal: TerminalConstraint,
}

/// The parameter box that is partitioned; finite in every entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Domain {
    pub min: DVector<f64>,
    pub max: DVector<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParameterKind {
    /// A measured disturbance w: x(k+1) = A x(k) + B u(k) + c + E w, w constant over the horizon.
    Disturbance,
}

/// A measured parameter (`[[parameters]]`): part of θ = [x(0); w₁; w₂; …] in declaration order.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub kind: ParameterKind,
    /// Bounds (finite, min < max): the parameter's part of the domain box.
    pub min: DVector<f64>,
    pub max: DVector<f64>,
    /// The discrete-time E (nx × size) of each mode, in mode order. Discrete systems use the
    /// file's E as is; continuous ones discretise it by zero-order hold with their own A and ts.
    pub e: Vec<DMatrix<f64>>,
}

impl Parameter {
    pub fn size(&self) -> usize {
        self.min.len()
    }
    /// The names of this parameter's entries in θ: `name` if it is a scalar, else
    /// `name_1 … name_k`.
    pub fn entry_names(&self) -> Vec<String> {
        if self.size() == 1 {
            vec![self.name.clone()]
        } else {
            (1..=self.size())
                .map(|i| format!("{}_{i}", self.name))
                .collect()
        }
    }
}

#[derive(Clone, Debug)]
pub struct Cftoc {
    pub horizon: usize,
    pub modes: Vec<Mode>,
    pub cost: Cost,
    pub constraints: Constraints,
    /// The box of x(0) (the first nx entries of θ; see [`Cftoc::theta_min`]).
    pub domain: Domain,
    /// Measured parameters, θ = [x(0); w]; empty for a plain CFTOC (θ = x(0)).
    pub parameters: Vec<Parameter>,
}

impl Cftoc {
    pub fn nx(&self) -> usize {
        self.modes[0].system.nx()
    }
    pub fn nu(&self) -> usize {
        self.modes[0].system.nu()
    }
    /// Total size nw of the measured parameters w.
    pub fn nw(&self) -> usize {
        self.parameters.iter().map(Parameter::size).sum()
    }
    /// Size of θ = [x(0); w]: nx + nw.
    pub fn ntheta(&self) -> usize {
        self.nx() + self.nw()
    }
    /// The nx × nw matrix E of mode `mode` (all parameters side by side); nx × 0 without
    /// parameters, and mode 0's if `mode` is out of range.
    pub fn e_matrix(&self, mode: usize) -> DMatrix<f64> {
        let nx = self.nx();
        let mut e = DMatrix::zeros(nx, self.nw());
        let mut col = 0;
        for p in &self.parameters {
            if let Some(m) = p.e.get(mode).or(p.e.first()) {
                if m.nrows() == nx && m.ncols() == p.size() {
                    e.view_mut((0, col), (nx, p.size())).copy_from(m);
                }
            }
            col += p.size();
        }
        e
    }
    /// Lower corner of the θ box: [domain.min; parameter minima].
    pub fn theta_min(&self) -> DVector<f64> {
        let mut v: Vec<f64> = self.domain.min.iter().copied().collect();
        for p in &self.parameters {
            v.extend(p.min.iter());
        }
        DVector::from_vec(v)
    }
    /// Upper corner of the θ box: [domain.max; parameter maxima].
    pub fn theta_max(&self) -> DVector<f64> {
        let mut v: Vec<f64> = self.domain.max.iter().copied().collect();
        for p in &self.parameters {
            v.extend(p.max.iter());
        }
        DVector::from_vec(v)
    }
    /// Names of the entries of θ: `x1 … xn`, then each parameter's
    /// [`Parameter::entry_names`].
    pub fn theta_names(&self) -> Vec<String> {
        let mut v: Vec<String> = (1..=self.nx()).map(|i| format!("x{i}")).collect();
        for p in &self.parameters {
            v.extend(p.entry_names());
        }
        v
    }
    /// True if the problem has a single mode without guard (a linear/affine CFTOC).
    pub fn is_linear(&self) -> bool {
        self.modes.len() == 1 && self.modes[0].guard.is_none()
    }
}

impl Problem {
    /// The specification (defaults filled in) as deterministic compact JSON: what artifacts
    /// embed and hash. Non-finite numbers are written as "inf"/"-inf".
    pub fn spec_json(&self) -> String {
        self.spec.to_json()
    }
    /// Names of the entries of θ, as artifacts should list them: for a CFTOC `x1 … xn` then the
    /// measured parameters' names (see [`Cftoc::theta_names`]); for a raw mpQP `theta1 … thetap`.
    pub fn theta_names(&self) -> Vec<String> {
        match &self.kind {
            ProblemKind::Cftoc(c) => c.theta_names(),
            ProblemKind::MpQp(m) => (1..=m.p()).map(|i| format!("theta{i}")).collect(),
        }
    }
}

/// Reads and validates a problem file (`.toml` or `.json`, by extension).
pub fn load(path: &std::path::Path) -> Result<Problem, ProblemError> {
    validate::load(path)
}
