//! Bad input never panics: random structural mutations of valid artifacts and problem files
//! (one to three of: a number changed to an extreme or an out-of-range index, an array entry
//! removed or duplicated, a key dropped, a type changed) are either refused with a message or accepted,
//! and what is accepted can be evaluated, its tree walked and its code emitted, all without a
//! panic. Deterministic: a fixed seed of the in-house generator.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use tessera::artifact::Artifact;
use tessera::rng::SplitMix64;

/// Mutations per input file.
const MUTATIONS: usize = 400;

fn repo(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
}

/// A replacement number: extremes, signs, integers that are out of range as indices.
fn odd_number(rng: &mut SplitMix64, old: f64) -> f64 {
    match rng.below(9) {
        0 => 0.0,
        1 => -1.0,
        2 => 1e308,
        3 => -1e308,
        4 => 4_294_967_296.0,
        5 => old + 1.0,
        6 => -old,
        7 => old * (1.0 + 1e-3),
        _ => rng.below(1000) as f64,
    }
}

fn json_number(x: f64) -> serde_json::Value {
    if x.fract() == 0.0 && x.abs() < 9e15 {
        serde_json::Value::from(x as i64)
    } else {
        serde_json::Value::from(x)
    }
}

/// Every node of a JSON document, as a list of child indices from the root.
fn json_paths(v: &serde_json::Value, at: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    out.push(at.clone());
    let children: Vec<&serde_json::Value> = match v {
        serde_json::Value::Array(a) => a.iter().collect(),
        serde_json::Value::Object(o) => o.values().collect(),
        _ => return,
    };
    for (i, c) in children.into_iter().enumerate() {
        at.push(i);
        json_paths(c, at, out);
        at.pop();
    }
}

fn json_node<'a>(v: &'a mut serde_json::Value, path: &[usize]) -> &'a mut serde_json::Value {
    let Some((&first, rest)) = path.split_first() else {
        return v;
    };
    let child = match v {
        serde_json::Value::Array(a) => &mut a[first],
        serde_json::Value::Object(o) => o.values_mut().nth(first).unwrap(),
        _ => unreachable!("paths only lead through containers"),
    };
    json_node(child, rest)
}

fn mutate_json(doc: &serde_json::Value, rng: &mut SplitMix64) -> serde_json::Value {
    let mut doc = doc.clone();
    let mut paths = Vec::new();
    json_paths(&doc, &mut Vec::new(), &mut paths);
    let path = &paths[rng.below(paths.len())];
    let node = json_node(&mut doc, path);
    match node {
        serde_json::Value::Number(n) => {
            *node = json_number(odd_number(rng, n.as_f64().unwrap_or(0.0)))
        }
        serde_json::Value::Array(a) if !a.is_empty() => match rng.below(3) {
            0 => {
                a.remove(rng.below(a.len()));
            }
            1 => a.push(a[0].clone()),
            _ => a.clear(),
        },
        serde_json::Value::Object(o) if !o.is_empty() => {
            let key = o.keys().nth(rng.below(o.len())).unwrap().clone();
            o.remove(&key);
        }
        serde_json::Value::Bool(b) => *b = !*b,
        serde_json::Value::String(s) => *s = ["", "x", "mpqp"][rng.below(3)].to_string(),
        other => *other = serde_json::Value::from("nonsense"),
    }
    doc
}

/// Whatever a downstream user does with a loaded artifact: evaluate it (sequential search and
/// tree) inside and around its domain, and emit C and Rust from it.
fn exercise(a: &Artifact, rng: &mut SplitMix64) {
    let n = a.dimensions.ntheta;
    for _ in 0..20 {
        let theta: Vec<f64> = (0..n)
            .map(|i| {
                let (lo, hi) = (a.domain.min[i], a.domain.max[i]);
                let w = (hi - lo).max(1.0);
                rng.range(lo - 0.1 * w, hi + 0.1 * w)
            })
            .collect();
        let _ = tessera::evaluate::evaluate(a, &theta);
        if let Some(tree) = &a.tree {
            let _ = tessera::tree::evaluate_tree(tree, &a.domain, &theta);
        }
    }
    let _ = tessera::emit::c::emit_c(a, &Default::default());
    let _ = tessera::emit::rust::emit_rust(a, &Default::default());
}

/// Counts of refused and accepted mutated inputs.
#[derive(Default)]
struct Tally {
    refused: usize,
    accepted: usize,
}

impl Tally {
    /// `MUTATIONS` times: one to three mutations of `doc`, written out by `write` (skipped when
    /// it gives `None`), then `load` (`Ok` = accepted; a refusal must carry a message) inside
    /// `catch_unwind`: a panic fails the test with the input that caused it.
    fn run(
        &mut self,
        name: &str,
        doc: &serde_json::Value,
        rng: &mut SplitMix64,
        write: impl Fn(serde_json::Value) -> Option<String>,
        mut load: impl FnMut(&str) -> Result<(), String>,
    ) {
        for k in 0..MUTATIONS {
            let mut m = mutate_json(doc, rng);
            for _ in 0..rng.below(3) {
                m = mutate_json(&m, rng);
            }
            let Some(text) = write(m) else {
                continue;
            };
            match catch_unwind(AssertUnwindSafe(|| load(&text))) {
                Ok(Ok(())) => self.accepted += 1,
                Ok(Err(message)) => {
                    assert!(!message.is_empty(), "{name}: empty error for\n{text}");
                    self.refused += 1;
                }
                Err(_) => panic!("{name}: mutation {k} panicked:\n{text}"),
            }
        }
    }

    /// Both outcomes occur, so the mutations reach past the parser and into the checks.
    fn assert_both(&self) {
        let Tally { refused, accepted } = *self;
        assert!(
            refused > 100 && accepted > 100,
            "{refused} refused, {accepted} accepted"
        );
    }
}

#[test]
fn mutated_artifacts_are_refused_or_safe() {
    let mut rng = SplitMix64::new(2026);
    let mut states = SplitMix64::new(7);
    let mut tally = Tally::default();
    for fixture in [
        "double_integrator_n2",
        "pwa_two_mode_n3",
        "scalar_clip",
        "scalar_overlap",
    ] {
        let text =
            std::fs::read_to_string(repo(&format!("tests/fixtures/{fixture}.json"))).unwrap();
        let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
        // Sealed again after the mutation (as a writer with a bug would leave it), so that the
        // mutations get past the content hash, which refuses them all, into the structural
        // checks and the evaluators; `reliability.rs` tests the hash itself.
        let write = |m: serde_json::Value| match serde_json::from_value::<Artifact>(m.clone()) {
            Ok(mut a) => {
                a.problem_hash = tessera::hash::problem_hash(&a.problem);
                Some(a.to_json())
            }
            Err(_) => serde_json::to_string(&m).ok(),
        };
        tally.run(fixture, &doc, &mut rng, write, |text| {
            let a = Artifact::from_json(text).map_err(|e| e.to_string())?;
            exercise(&a, &mut states);
            Ok(())
        });
    }
    tally.assert_both();
}

/// The mutated document as the problem file it came from: TOML (`None` if the mutation made it
/// unrepresentable there), or JSON.
fn problem_text(doc: serde_json::Value, toml_file: bool) -> Option<String> {
    if toml_file {
        let t = serde_json::from_value::<toml::Value>(doc).ok()?;
        toml::to_string(&t).ok()
    } else {
        serde_json::to_string(&doc).ok()
    }
}

#[test]
fn mutated_problem_files_are_refused_or_valid() {
    let mut rng = SplitMix64::new(17);
    let mut tally = Tally::default();
    for file in [
        "double_integrator_n5.toml",
        "pwa_two_mode_n3.toml",
        "quadrotor_m3_paper_ts05_wind.toml",
        "small_mpqp.toml",
        "small_mpqp.json",
    ] {
        let text = std::fs::read_to_string(repo(&format!("problems/{file}"))).unwrap();
        let toml_file = file.ends_with(".toml");
        // TOML is mutated as JSON (the same mutations) and written back as TOML.
        let doc = if toml_file {
            serde_json::to_value(toml::from_str::<toml::Value>(&text).unwrap()).unwrap()
        } else {
            serde_json::from_str(&text).unwrap()
        };
        let write = |m| problem_text(m, toml_file);
        tally.run(file, &doc, &mut rng, write, |text| {
            let parsed = if toml_file {
                tessera::problem::parse_toml(text)
            } else {
                tessera::problem::parse_json(text)
            };
            parsed.map(|_| ()).map_err(|e| e.to_string())
        });
    }
    tally.assert_both();
}
