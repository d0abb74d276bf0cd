//! Finding "the first earlier law within tol" without scanning every earlier law.
//!
//! Law snapping (`synth`) and the tree's law merge (`tree::build`) both keep a list of
//! representative laws and give each region the first representative whose outputs differ from
//! its own by at most `tol · max(1, |offset_k|)` everywhere in a box |θ_i| ≤ `bound_i`
//! ([`AffineLaw::within`]). A scan over all representatives is quadratic: 10 minutes on one core
//! for the 90 990 regions of the paper's M = 5. The index orders the representatives by a
//! scalar key, a weighted sum of the outputs at one fixed point θ* inside every box queried:
//! two laws within tol differ there by at most tol·Σ_k α_k·max(1, |offset_k|) (up to a factor
//! 1/(1 − tol) for whose offset the tolerance is taken), so every law that `within` accepts
//! lies in the key window searched, and the answer, the lowest index that `within` accepts, is
//! the one the scan gives.
//!
//! [`count_distinct`] is the same idea for `tessera info`'s coefficient-wise count: the key is a
//! weighted sum of all coefficients, and laws equal to tol lie within a key window.

use std::borrow::Borrow;
use std::collections::BTreeMap;

use crate::artifact::AffineLaw;

/// The representatives, owned (`AffineLaw`) or borrowed (`&AffineLaw`, when they stay where
/// they are and only their indices are wanted).
pub struct LawIndex<L = AffineLaw> {
    point: Vec<f64>,
    laws: Vec<L>,
    by_key: BTreeMap<LawKey, Vec<usize>>,
}

/// f64 with a total order, for the index.
#[derive(Clone, Copy, PartialEq)]
struct LawKey(f64);
impl Eq for LawKey {}
impl PartialOrd for LawKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for LawKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// Relative bound on the rounding error of a key: a key sums at most a few hundred products
/// (≈ n·ε·size ≤ 1e-13·size), and every tolerance it is compared with is far larger. A window
/// widened by it only looks at more candidates; the exact comparison decides.
const KEY_ROUNDING: f64 = 1e-12;

/// Output weight α_k of the key: positive and distinct, so that laws differing in any output
/// get different keys (generically).
fn output_weight(k: usize) -> f64 {
    1.0 + ((k + 1) as f64 * 0.754_877_666_246_692_7).fract()
}

/// θ* for [`LawIndex::new`] spread over the box |θ_i| ≤ `bound_i` by the golden-ratio
/// sequence, away from its centre and faces (the key then separates laws by their gains too).
pub fn spread_point(bound: &[f64]) -> Vec<f64> {
    bound
        .iter()
        .enumerate()
        .map(|(i, m)| m * (2.0 * (0.5 + (i + 1) as f64 * 0.618_033_988_749_894_9).fract() - 1.0))
        .collect()
}

impl<L: Borrow<AffineLaw>> LawIndex<L> {
    /// `point` (θ*) must lie in every box later queried.
    pub fn new(point: &[f64]) -> Self {
        Self {
            point: point.to_vec(),
            laws: Vec::new(),
            by_key: BTreeMap::new(),
        }
    }

    /// The key of `law`.
    fn key(&self, law: &AffineLaw) -> f64 {
        law.apply(&self.point)
            .iter()
            .enumerate()
            .map(|(k, u)| output_weight(k) * u)
            .sum()
    }

    /// A bound on the rounding error of the key of laws of `law`'s size in the box `bound`.
    fn rounding(law: &AffineLaw, bound: &[f64]) -> f64 {
        let size: f64 = law
            .gain
            .iter()
            .zip(&law.offset)
            .enumerate()
            .map(|(k, (gain, offset))| {
                output_weight(k)
                    * (offset.abs()
                        + gain
                            .iter()
                            .zip(bound)
                            .map(|(g, m)| (g * m).abs())
                            .sum::<f64>())
            })
            .sum();
        KEY_ROUNDING * (1.0 + size)
    }

    /// Index of the first representative `l` with `l.within(law, bound, tol)` (tol ≤ 1/2).
    pub fn position_within(&self, law: &AffineLaw, bound: &[f64], tol: f64) -> Option<usize> {
        let key = self.key(law);
        // The factor 2 covers max(1, |l.offset_k|) ≤ max(1, |offset_k|)/(1 − tol).
        let window: f64 = 2.0
            * tol
            * law
                .offset
                .iter()
                .enumerate()
                .map(|(k, o)| output_weight(k) * o.abs().max(1.0))
                .sum::<f64>()
            + 2.0 * Self::rounding(law, bound);
        self.by_key
            .range(LawKey(key - window)..=LawKey(key + window))
            .flat_map(|(_, indices)| indices.iter().copied())
            .filter(|&i| self.laws[i].borrow().within(law, bound, tol))
            .min()
    }

    /// Adds a representative; returns its index.
    pub fn push(&mut self, law: L) -> usize {
        let key = self.key(law.borrow());
        self.by_key
            .entry(LawKey(key))
            .or_default()
            .push(self.laws.len());
        self.laws.push(law);
        self.laws.len() - 1
    }

    pub fn into_laws(self) -> Vec<L> {
        self.laws
    }
}

/// Are `a` and `b` equal coefficient by coefficient, |a_j − b_j| ≤ tol·max(1, |a_j|) (gains
/// and offsets)? `a` is the representative whose size sets the tolerance.
pub fn coefficients_close(a: &AffineLaw, b: &AffineLaw, tol: f64) -> bool {
    let close = |x: &f64, y: &f64| (x - y).abs() <= tol * x.abs().max(1.0);
    a.offset.len() == b.offset.len()
        && a.gain.iter().map(Vec::len).eq(b.gain.iter().map(Vec::len))
        && a.offset.iter().zip(&b.offset).all(|(x, y)| close(x, y))
        && a.gain
            .iter()
            .flatten()
            .zip(b.gain.iter().flatten())
            .all(|(x, y)| close(x, y))
}

/// How many representatives the scan "keep a law unless an earlier representative is
/// [`coefficients_close`] to it" keeps (tol ≤ 1/2), without comparing every pair: a
/// representative x close to y has |key(x) − key(y)| ≤ Σ_j w_j·tol·max(1, |x_j|)
/// ≤ 2·tol·Σ_j w_j·max(1, |y_j|), so only that key window is searched.
pub fn count_distinct<'a>(laws: impl IntoIterator<Item = &'a AffineLaw>, tol: f64) -> usize {
    let coefficients = |l: &'a AffineLaw| l.offset.iter().chain(l.gain.iter().flatten());
    let mut by_key: BTreeMap<LawKey, Vec<&AffineLaw>> = BTreeMap::new();
    let mut count = 0;
    for law in laws {
        let (mut key, mut size) = (0.0, 0.0);
        for (j, c) in coefficients(law).enumerate() {
            key += output_weight(j) * c;
            size += output_weight(j) * c.abs().max(1.0);
        }
        // Both keys are rounded: twice the bound, with room for y's size up to 2× x's.
        let window = 2.0 * tol * size + 4.0 * KEY_ROUNDING * (1.0 + size);
        let known = by_key
            .range(LawKey(key - window)..=LawKey(key + window))
            .flat_map(|(_, reps)| reps.iter())
            .any(|r| coefficients_close(r, law, tol));
        if !known {
            by_key.entry(LawKey(key)).or_default().push(law);
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::SplitMix64;

    /// Laws of the shapes the quadrotor has (offsets 0, saturated or in between), each repeated
    /// with perturbations below, near and above 1e-8, and some equal in the first output only.
    fn laws(rng: &mut SplitMix64) -> Vec<AffineLaw> {
        let base: Vec<AffineLaw> = (0..40)
            .map(|_| AffineLaw {
                gain: (0..2)
                    .map(|_| (0..3).map(|_| rng.range(-2.0, 2.0)).collect())
                    .collect(),
                offset: (0..2)
                    .map(|_| [0.0, 5.0, -5.0, rng.range(-50.0, 50.0)][rng.below(4)])
                    .collect(),
            })
            .collect();
        (0..2000)
            .map(|_| {
                let mut law = base[rng.below(base.len())].clone();
                let size = [0.0, 1e-10, 0.3e-8, 1e-8, 3e-8, 1e-3][rng.below(6)];
                for k in 0..2 {
                    for g in &mut law.gain[k] {
                        *g += size * rng.range(-1.0, 1.0) / 3.0;
                    }
                    law.offset[k] += size * rng.range(-1.0, 1.0) / 3.0;
                }
                if rng.below(5) == 0 {
                    law.gain[1][0] += 0.5;
                }
                law
            })
            .collect()
    }

    /// Representative index per law: by the index and by the scan it replaces.
    fn both(
        laws: &[AffineLaw],
        point: &[f64],
        bounds: &[Vec<f64>],
        tol: f64,
    ) -> (Vec<usize>, Vec<usize>) {
        let mut index = LawIndex::new(point);
        let by_index = laws
            .iter()
            .zip(bounds)
            .map(|(l, b)| {
                index
                    .position_within(l, b, tol)
                    .unwrap_or_else(|| index.push(l.clone()))
            })
            .collect();
        let mut scan: Vec<&AffineLaw> = Vec::new();
        let by_scan = laws
            .iter()
            .zip(bounds)
            .map(
                |(l, b)| match scan.iter().position(|r| r.within(l, b, tol)) {
                    Some(i) => i,
                    None => {
                        scan.push(l);
                        scan.len() - 1
                    }
                },
            )
            .collect();
        (by_index, by_scan)
    }

    fn distinct(v: &[usize]) -> usize {
        v.iter().copied().max().map_or(0, |m| m + 1)
    }

    #[test]
    fn same_representatives_as_the_scan_in_one_box() {
        let mut rng = SplitMix64::new(7);
        let laws = laws(&mut rng);
        let bound = vec![1.5, 1.0, 3.0];
        let bounds = vec![bound.clone(); laws.len()];
        let (by_index, by_scan) = both(&laws, &spread_point(&bound), &bounds, 1e-8);
        assert_eq!(by_index, by_scan);
        // The test means something: some laws merged, some did not.
        let n = distinct(&by_scan);
        assert!(n > 40 && n < 1500, "{n} distinct laws");
    }

    #[test]
    fn same_representatives_as_the_scan_with_a_box_per_law() {
        // The tree's law merge: each region its own bounding box, θ* = 0.
        let mut rng = SplitMix64::new(11);
        let laws = laws(&mut rng);
        let bounds: Vec<Vec<f64>> = laws
            .iter()
            .map(|_| (0..3).map(|_| rng.range(1e-4, 2.0)).collect())
            .collect();
        let (by_index, by_scan) = both(&laws, &[0.0; 3], &bounds, 1e-10);
        assert_eq!(by_index, by_scan);
        let n = distinct(&by_scan);
        assert!(n > 40 && n < 1800, "{n} distinct laws");
    }

    #[test]
    fn distinct_count_is_the_scans() {
        let mut rng = SplitMix64::new(21);
        let laws = laws(&mut rng);
        for tol in [1e-9, 1e-8, 1e-3] {
            let mut reps: Vec<&AffineLaw> = Vec::new();
            for l in &laws {
                if !reps.iter().any(|r| coefficients_close(r, l, tol)) {
                    reps.push(l);
                }
            }
            assert_eq!(count_distinct(&laws, tol), reps.len(), "tol {tol}");
            assert!(reps.len() > 40 && reps.len() < laws.len(), "{}", reps.len());
        }
    }
}
