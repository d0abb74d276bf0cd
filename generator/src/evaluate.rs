//! The reference evaluator: the explicit law by sequential search over the artifact's regions.
//! Slow and obviously correct; the search tree and the generated code are tested against it.

use crate::artifact::Artifact;

/// A state is inside a region when every half-space holds to within
/// `CONTAINMENT_TOLERANCE · max(1, largest |domain bound|)`. Rows are unit-normalised, so this is
/// a distance in θ's units, scaled with the domain so that it means the same for any units.
pub const CONTAINMENT_TOLERANCE: f64 = 1e-9;

#[derive(Clone, Debug, PartialEq)]
pub enum Evaluation {
    /// The law of region `region` at θ.
    Ok { region: usize, output: Vec<f64> },
    /// θ lies in no region: outside the feasible set (or outside the domain).
    Outside,
    /// θ has a NaN or infinite entry.
    NonFinite,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("state has {found} entries, the artifact's parameter θ has {expected} ({names})")]
pub struct DimensionMismatch {
    pub found: usize,
    pub expected: usize,
    pub names: String,
}

/// Absolute containment tolerance for this artifact.
pub fn containment_tolerance(artifact: &Artifact) -> f64 {
    let scale = artifact
        .domain
        .min
        .iter()
        .chain(&artifact.domain.max)
        .fold(1.0_f64, |m, v| m.max(v.abs()));
    CONTAINMENT_TOLERANCE * scale
}

/// Evaluates the explicit law at θ. With overlapping regions (PWA), the region of lowest value
/// among those that contain θ wins; ties go to the lower index, so the result is deterministic.
pub fn evaluate(artifact: &Artifact, theta: &[f64]) -> Result<Evaluation, DimensionMismatch> {
    let d = &artifact.dimensions;
    if theta.len() != d.ntheta {
        return Err(DimensionMismatch {
            found: theta.len(),
            expected: d.ntheta,
            names: d.theta_names.join(", "),
        });
    }
    if theta.iter().any(|t| !t.is_finite()) {
        return Ok(Evaluation::NonFinite);
    }
    let tol = containment_tolerance(artifact);
    let in_domain = theta
        .iter()
        .zip(artifact.domain.min.iter().zip(&artifact.domain.max))
        .all(|(t, (lo, hi))| *t >= lo - tol && *t <= hi + tol);
    if !in_domain {
        return Ok(Evaluation::Outside);
    }
    let mut best: Option<(usize, f64)> = None;
    for (index, region) in artifact.regions.iter().enumerate() {
        if region.violation(theta) > tol {
            continue;
        }
        if !artifact.overlapping {
            best = Some((index, 0.0));
            break;
        }
        let value = region.value.at(theta);
        if best.is_none_or(|(_, v)| value < v) {
            best = Some((index, value));
        }
    }
    Ok(match best {
        Some((region, _)) => Evaluation::Ok {
            region,
            output: artifact.regions[region].law.apply(theta),
        },
        None => Evaluation::Outside,
    })
}
