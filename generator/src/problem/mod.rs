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

#[derive(Clone, Debug)]
pub struct Cftoc {
    pub horizon: usize,
    pub modes: Vec<Mode>,
    pub cost: Cost,
    pub constraints: Constraints,
    pub domain: Domain,
}

impl Cftoc {
    pub fn nx(&self) -> usize {
        self.modes[0].system.nx()
    }
    pub fn nu(&self) -> usize {
        self.modes[0].system.nu()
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
}

/// Reads and validates a problem file (`.toml` or `.json`, by extension).
pub fn load(path: &std::path::Path) -> Result<Problem, ProblemError> {
    validate::load(path)
}
