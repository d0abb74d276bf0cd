//! Code generators: the search tree of an artifact as source code.
//!
//! Not behind the `synthesis` feature: `include_controller!` and build scripts use the emitters
//! with only the artifact types. [`rust`] (feature `emit-rust`) writes a `no_std` Rust module,
//! [`c`] (feature `emit-c`) a C99 header and source; both check the tree with the same
//! [`crate::tree::check_tree`] first.

#[cfg(feature = "emit-rust")]
pub mod rust;

#[cfg(feature = "emit-c")]
pub mod c;

use crate::artifact::{Artifact, SearchTree};

/// The precision of an emitter's tables.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// `f64` / `double`.
    F64,
    /// `f32` / `float`.
    F32,
}

/// A number that an emitter cannot write in the chosen precision. Both emitters check their
/// tables with [`check_representable`] and give this message.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Unrepresentable {
    #[error("artifact `{artifact}`: {what} = {value:e} does not fit in a float (f32, |x| ≤ {max:e}); fix: emit double precision instead (`tessera emit-c` without `--float`; `precision = f64` for Rust)", max = f32::MAX)]
    F32Overflow {
        artifact: String,
        what: &'static str,
        value: f64,
    },
    #[error("artifact `{artifact}`: {what} = {value} is not a finite number, which no generated code can hold; fix: regenerate the artifact with `tessera synth`")]
    NonFinite {
        artifact: String,
        what: &'static str,
        value: f64,
    },
}

/// Checks every number that the emitters write for `tree` (hyperplanes, laws, value functions,
/// the domain, the widened domain and root boxes, the tolerance) against `width`: finite, and
/// at most `f32::MAX` in magnitude for [`Width::F32`] (a larger one would become `inf`).
pub fn check_representable(
    artifact: &Artifact,
    tree: &SearchTree,
    width: Width,
) -> Result<(), Unrepresentable> {
    let max = match width {
        Width::F64 => f64::MAX,
        Width::F32 => f64::from(f32::MAX),
    };
    let check = |what: &'static str, xs: &mut dyn Iterator<Item = f64>| {
        for value in xs {
            let artifact = artifact.name.clone();
            if !value.is_finite() {
                return Err(Unrepresentable::NonFinite {
                    artifact,
                    what,
                    value,
                });
            }
            if value.abs() > max {
                return Err(Unrepresentable::F32Overflow {
                    artifact,
                    what,
                    value,
                });
            }
        }
        Ok(())
    };
    let hp = &tree.hyperplanes;
    check(
        "a hyperplane normal",
        &mut hp.iter().flat_map(|h| h.normal.iter().copied()),
    )?;
    check("a hyperplane offset", &mut hp.iter().map(|h| h.offset))?;
    let laws = &tree.laws;
    check(
        "a law gain",
        &mut laws.iter().flat_map(|l| l.gain.iter().flatten().copied()),
    )?;
    check(
        "a law offset",
        &mut laws.iter().flat_map(|l| l.offset.iter().copied()),
    )?;
    if artifact.overlapping {
        let v = &tree.values;
        check(
            "a value function coefficient",
            &mut v.iter().flat_map(crate::tree::packed_quadratic),
        )?;
        check(
            "a value function coefficient",
            &mut v.iter().flat_map(|v| v.linear.iter().copied()),
        )?;
        check(
            "a value function constant",
            &mut v.iter().map(|v| v.constant),
        )?;
    }
    let d = &artifact.domain;
    check("a domain bound", &mut d.min.iter().chain(&d.max).copied())?;
    let (low, high) = crate::tree::box_limits(d, tree.tolerance);
    check(
        "a domain bound widened by the tolerance",
        &mut low.into_iter().chain(high),
    )?;
    if !tree.root_boxes.is_empty() {
        let (low, high) = crate::tree::root_box_limits(tree);
        check("a root box bound", &mut low.into_iter().chain(high))?;
    }
    check("the tolerance", &mut std::iter::once(tree.tolerance))
}

/// An artifact name folded to identifier characters: ASCII letters lower-cased and digits kept,
/// everything else an underscore. Each emitter adds its language's rules on top.
pub(crate) fn identifier_chars(artifact_name: &str) -> String {
    artifact_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect()
}

/// The leaves' candidates as the flat index tables both emitters write (the order of
/// [`crate::tree::TableLayout`]): candidates `leaf_start[l]..leaf_start[l + 1]` belong to leaf
/// l; candidate c checks `checks[check_start[c]..reversed[c]]` as `≤` and
/// `checks[reversed[c]..check_start[c + 1]]` as `≥`.
#[cfg_attr(not(any(feature = "emit-rust", feature = "emit-c")), allow(dead_code))]
pub(crate) struct CandidateTables {
    pub leaf_start: Vec<usize>,
    pub law: Vec<usize>,
    /// 0 for a candidate without a value function (non-overlapping artifacts).
    pub value: Vec<usize>,
    pub check_start: Vec<usize>,
    /// Checks of each candidate that must hold as ≤; its reversed (≥) checks follow them.
    pub forward: Vec<usize>,
    pub checks: Vec<usize>,
}

#[cfg_attr(not(any(feature = "emit-rust", feature = "emit-c")), allow(dead_code))]
pub(crate) fn candidate_tables(tree: &SearchTree) -> CandidateTables {
    let mut t = CandidateTables {
        leaf_start: vec![0],
        law: Vec::new(),
        value: Vec::new(),
        check_start: vec![0],
        forward: Vec::new(),
        checks: Vec::new(),
    };
    for leaf in &tree.leaves {
        for cand in &leaf.candidates {
            t.law.push(cand.law as usize);
            t.value.push(cand.value.unwrap_or(0) as usize);
            t.checks.extend(cand.checks.iter().map(|h| *h as usize));
            t.forward.push(cand.checks.len());
            t.checks
                .extend(cand.checks_reversed.iter().map(|h| *h as usize));
            t.check_start.push(t.checks.len());
        }
        t.leaf_start.push(t.law.len());
    }
    t
}

/// The law tables as the emitters write them: the rows of the outputs that differ between laws,
/// law by law, and one row per output that every law shares ([`crate::tree::shared_outputs`]).
pub(crate) struct LawTables {
    /// Outputs whose rows `gains` and `offsets` hold, `varying.len()` per law.
    pub varying: Vec<usize>,
    pub gains: Vec<f64>,
    pub offsets: Vec<f64>,
    /// Outputs that every law computes alike, and their rows.
    pub shared: Vec<usize>,
    pub shared_gains: Vec<f64>,
    pub shared_offsets: Vec<f64>,
}

#[cfg_attr(not(any(feature = "emit-rust", feature = "emit-c")), allow(dead_code))]
pub(crate) fn law_tables(tree: &SearchTree, nout: usize) -> LawTables {
    let is_shared = crate::tree::shared_outputs(&tree.laws, nout);
    let (shared, varying): (Vec<usize>, Vec<usize>) = (0..nout).partition(|&i| is_shared[i]);
    let rows = |laws: &[crate::artifact::AffineLaw], outputs: &[usize]| {
        let gains = laws
            .iter()
            .flat_map(|l| outputs.iter().flat_map(|&i| l.gain[i].iter().copied()))
            .collect();
        let offsets = laws
            .iter()
            .flat_map(|l| outputs.iter().map(|&i| l.offset[i]))
            .collect();
        (gains, offsets)
    };
    let (gains, offsets) = rows(&tree.laws, &varying);
    let (shared_gains, shared_offsets) = rows(&tree.laws[..tree.laws.len().min(1)], &shared);
    LawTables {
        varying,
        gains,
        offsets,
        shared,
        shared_gains,
        shared_offsets,
    }
}
