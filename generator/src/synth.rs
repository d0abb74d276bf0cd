//! From a validated problem to an artifact: condense, solve, package.

use crate::artifact::Artifact;
use crate::problem::Problem;

/// Options of one synthesis run. Defaults: progress bar on a terminal, no limits.
#[derive(Clone, Debug, Default)]
pub struct SynthOptions {
    /// Show a progress bar when the run takes longer than a second.
    pub progress: bool,
    /// Stop with an error after this many seconds.
    pub time_limit_seconds: Option<f64>,
    /// Stop with an error after this many regions.
    pub region_limit: Option<usize>,
    /// Keep the full optimiser z(θ) per region, not only the first input.
    pub keep_full_sequence: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    #[error("{0}")]
    Problem(#[from] crate::problem::ProblemError),
    #[error("{0}")]
    Solver(String),
}

pub fn synthesize(problem: &Problem, options: &SynthOptions) -> Result<Artifact, SynthError> {
    let _ = (problem, options);
    Err(SynthError::Solver("synthesis not built yet".into()))
}
