//! The reference evaluator: the explicit law by sequential search over the artifact's regions.
//! Slow and obviously correct; the search tree and the generated code are tested against it.

use crate::artifact::{dot, Artifact};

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

/// A region row is the domain box's face when it is ±e_i with its offset within this of the
/// bound (relative to max(1, |bound|)): the tree builder's `SAME_HYPERPLANE_TOLERANCE`, which
/// merges such a row with the face and leaves it to the box test before the descent.
pub const BOX_FACE_TOLERANCE: f64 = 1e-10;

/// The entry i when `a·θ ≤ b` (a unit row) is a face of `domain`: a within
/// [`BOX_FACE_TOLERANCE`] of ±e_i entry by entry, b of the bound, as the tree builder's
/// dictionary compares rows.
pub fn box_face_of(a: &[f64], b: f64, domain: &crate::artifact::BoxDomain) -> Option<usize> {
    let i = (0..a.len()).max_by(|&x, &y| a[x].abs().total_cmp(&a[y].abs()))?;
    let axis = a.iter().enumerate().all(|(j, v)| {
        let target = if j == i { a[i].signum() } else { 0.0 };
        (v - target).abs() <= BOX_FACE_TOLERANCE
    });
    let bound = if a[i] > 0.0 {
        *domain.max.get(i)?
    } else {
        -*domain.min.get(i)?
    };
    (axis && (b - bound).abs() <= BOX_FACE_TOLERANCE * bound.abs().max(1.0)).then_some(i)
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
/// For many states of a large artifact, a [`SequentialSearch`] built once is faster.
pub fn evaluate(artifact: &Artifact, theta: &[f64]) -> Result<Evaluation, DimensionMismatch> {
    let tol = containment_tolerance(artifact);
    search(artifact, theta, tol, |index| {
        let region = &artifact.regions[index];
        region
            .a
            .iter()
            .zip(&region.b)
            .filter(|(row, b)| box_face_of(row, **b, &artifact.domain).is_none())
            .all(|(row, b)| dot(row, theta) - b <= tol)
    })
}

/// The sequential search, given the artifact's containment tolerance and "does region i contain
/// θ (every row within `tol`)", row by row the arithmetic of [`Region::contains`](crate::artifact::Region::contains),
/// except that the rows which are faces of the domain box ([`box_face_of`]) are left to the box
/// test before it, as the search tree and the generated code leave them: so that every evaluator
/// gives one status at the box's edge, where the two roundings (θ − b ≤ tol against θ ≤ b + tol)
/// differ.
fn search(
    artifact: &Artifact,
    theta: &[f64],
    tol: f64,
    contains: impl Fn(usize) -> bool,
) -> Result<Evaluation, DimensionMismatch> {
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
    if !crate::tree::in_widened_box(theta, &artifact.domain, tol) {
        return Ok(Evaluation::Outside);
    }
    let mut best: Option<(usize, f64)> = None;
    for (index, region) in artifact.regions.iter().enumerate() {
        if !contains(index) {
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

/// [`evaluate`] with the artifact's half-spaces packed into one flat array, region after
/// region, built once for many states: a scan then streams memory instead of following one
/// heap allocation per row (the M = 5 quadrotor has 2 million rows; `tessera verify` there
/// became 4× faster). Same answers as [`evaluate`].
pub struct SequentialSearch<'a> {
    artifact: &'a Artifact,
    tol: f64,
    /// a_i of every row, `ntheta` entries each.
    a: Vec<f64>,
    b: Vec<f64>,
    /// The rows of region r are `starts[r]..starts[r + 1]`.
    starts: Vec<usize>,
}

impl<'a> SequentialSearch<'a> {
    pub fn new(artifact: &'a Artifact) -> Self {
        let rows: usize = artifact.regions.iter().map(|r| r.b.len()).sum();
        let mut a = Vec::with_capacity(rows * artifact.dimensions.ntheta);
        let mut b = Vec::with_capacity(rows);
        let mut starts = Vec::with_capacity(artifact.regions.len() + 1);
        starts.push(0);
        for region in &artifact.regions {
            for (row, rhs) in region.a.iter().zip(&region.b) {
                // The box test before the search covers the domain's faces, with its rounding.
                if box_face_of(row, *rhs, &artifact.domain).is_some() {
                    continue;
                }
                a.extend_from_slice(row);
                b.push(*rhs);
            }
            starts.push(b.len());
        }
        Self {
            artifact,
            tol: containment_tolerance(artifact),
            a,
            b,
            starts,
        }
    }

    pub fn artifact(&self) -> &'a Artifact {
        self.artifact
    }

    /// As [`evaluate`].
    pub fn evaluate(&self, theta: &[f64]) -> Result<Evaluation, DimensionMismatch> {
        let p = theta.len();
        search(self.artifact, theta, self.tol, |index| {
            let rows = self.starts[index]..self.starts[index + 1];
            self.a[rows.start * p..rows.end * p]
                .chunks_exact(p)
                .zip(&self.b[rows])
                .all(|(row, b)| dot(row, theta) - b <= self.tol)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::artifact::Artifact;

    /// The scan as it was written before the packing: every region's largest violation.
    fn by_largest_violation(a: &Artifact, theta: &[f64]) -> Option<usize> {
        let tol = containment_tolerance(a);
        let mut best: Option<(usize, f64)> = None;
        for (i, r) in a.regions.iter().enumerate() {
            if r.violation(theta) > tol {
                continue;
            }
            let v = r.value.at(theta);
            if best.is_none_or(|(_, b)| v < b) {
                best = Some((i, v));
            }
        }
        best.map(|(i, _)| i)
    }

    #[test]
    fn both_searches_answer_as_the_largest_violation() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../tests/fixtures/pwa_two_mode_n3.json");
        let a = Artifact::from_json(&std::fs::read_to_string(path).unwrap()).unwrap();
        assert!(a.overlapping);
        let search = SequentialSearch::new(&a);
        let mut rng = crate::rng::SplitMix64::new(5);
        let mut inside = 0;
        for i in 0..3000 {
            // Random states, and states on the hyperplane of a region's row, straight out from
            // its Chebyshev centre (a facet, or where the row is redundant, outside).
            let theta: Vec<f64> = if i % 2 == 0 {
                vec![rng.range(-10.5, 10.5), rng.range(-10.5, 10.5)]
            } else {
                let r = &a.regions[rng.below(a.regions.len())];
                let row = rng.below(r.b.len());
                let gap = r.b[row] - dot(&r.a[row], &r.center);
                r.center
                    .iter()
                    .zip(&r.a[row])
                    .map(|(c, n)| c + n * gap)
                    .collect()
            };
            let expected = by_largest_violation(&a, &theta);
            let answer = search.evaluate(&theta).unwrap();
            assert_eq!(answer, evaluate(&a, &theta).unwrap());
            match answer {
                Evaluation::Ok { region, output } => {
                    inside += 1;
                    assert_eq!(Some(region), expected, "{theta:?}");
                    assert_eq!(output, a.regions[region].law.apply(&theta));
                }
                Evaluation::Outside => assert_eq!(expected, None, "{theta:?}"),
                Evaluation::NonFinite => panic!("finite θ"),
            }
        }
        assert!(inside > 1000, "{inside}");
        assert_eq!(
            search.evaluate(&[f64::NAN, 0.0]).unwrap(),
            Evaluation::NonFinite
        );
        assert!(search.evaluate(&[0.0]).is_err());
    }
}

#[cfg(all(test, feature = "synthesis"))]
mod box_edge_tests {
    use super::*;
    use crate::tree::{box_limits, evaluate_tree};

    /// States exactly on the widened box (the limits the emitters write, and one step of
    /// rounding either side) where a region touches the domain's face: the sequential search and
    /// the tree (which the generated code mirrors in double) give the same status and output.
    #[test]
    fn at_the_widened_box_the_sequential_search_and_the_tree_agree() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated");
        let mut compared = 0;
        let mut names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .collect();
        names.sort();
        for path in names {
            let a = Artifact::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
            let tree = a.tree.as_ref().unwrap();
            let (low, high) = box_limits(&a.domain, tree.tolerance);
            let search = SequentialSearch::new(&a);
            for region in &a.regions {
                for (row, b) in region.a.iter().zip(&region.b) {
                    let Some(i) = box_face_of(row, *b, &a.domain) else {
                        continue;
                    };
                    let limit = if row[i] > 0.0 { high[i] } else { low[i] };
                    for x in [limit.next_down(), limit, limit.next_up()] {
                        let mut theta = region.center.clone();
                        theta[i] = x;
                        let by_tree = evaluate_tree(tree, &a.domain, &theta).unwrap();
                        let sequential = evaluate(&a, &theta).unwrap();
                        assert_eq!(
                            search.evaluate(&theta).unwrap(),
                            sequential,
                            "{}: both sequential searches at {theta:?}",
                            path.display()
                        );
                        let output = |e: &Evaluation| match e {
                            Evaluation::Ok { output, .. } => Some(output.clone()),
                            _ => None,
                        };
                        let (t, s) = (output(&by_tree), output(&sequential));
                        assert_eq!(
                            t.is_some(),
                            s.is_some(),
                            "{}: at {theta:?} the tree says {by_tree:?}, the sequential search {sequential:?}",
                            path.display()
                        );
                        if let (Some(t), Some(s)) = (t, s) {
                            assert!(t.iter().zip(&s).all(|(x, y)| (x - y).abs() <= 1e-9));
                        }
                        compared += 1;
                    }
                }
            }
        }
        assert!(compared > 100, "{compared} states compared");
    }
}
