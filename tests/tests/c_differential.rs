//! Differential and compile tests of the generated C (`tessera::emit::c`).
//!
//! Controllers: the fixtures in `tests/fixtures/` and every controller checked in under
//! `generated/` (what ships); the overlapping PWA controller is the fixture
//! `tests/fixtures/pwa_two_mode_n3.json`, which `tests/tests/fixtures.rs`
//! (`pwa_fixture_is_the_current_synthesis`) keeps equal to the synthesis of
//! `problems/pwa_two_mode_n3.toml` as it stands.
//!
//! Differential test: `tests/build.rs` compiles each controller's C in double (for `generated/`
//! the checked-in `generated/<c_name>.c`, for the fixtures emitted by `tessera::emit::c`) and in
//! float (emitted, prefix `<c_name>_f32`) with the `cc` crate, `-std=c99 -O2`, into a static
//! library linked into `tessera_tests`; the test calls the entry points through FFI from the
//! table `tessera_tests::evalbench::C_CONTROLLERS`, checks that the table covers exactly the
//! JSON files of both directories (`CONTROLLERS` of them) and compares against the artifact
//! JSON the C came from. On 100 000 random states (the domain widened by 10 %), on states ±δ
//! off every region facet and domain face, on non-finite states and on finite states so large
//! that sums overflow, the C must give the same status as the reference evaluator
//! (`tessera::evaluate::evaluate`, sequential search over regions) and the tree evaluator
//! (`tessera::tree::evaluate_tree`) everywhere, and an input within the tolerances below (and
//! leave `u` untouched unless the status is OK). Other tests emit every controller afresh and
//! compile it with `gcc -std=c99 -Wall -Wextra -Wunused-macros -Werror -pedantic -c` (and clang where present,
//! with a printed note where not; also with `-U__SSE__ -U__SSE2__`, the scalar dot product),
//! check determinism and table sizes, the errors on bad input, and that the call site in
//! `docs/codegen.md` compiles.
#![cfg(unix)]

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use tessera::artifact::Artifact;
use tessera::emit::c::{emit_c, write_c, COptions, CReal};
use tessera::evaluate::{evaluate, Evaluation};
use tessera::tree::evaluate_tree;
use tessera_tests::evalbench::{CController, Source, C_CONTROLLERS};
use tessera_tests::{facet_states, fixtures_dir, float_status_flip, random_states};

/// |u_C − u_tree| ≤ this·(1 + max(1, |u|)) in double: same leaf and law; the tree evaluator
/// sums the law's terms in the same order, but the compiler may still order them differently.
const DOUBLE_VS_TREE: f64 = 1e-12;
/// |u_C − u_reference| in double (the issue's bound): the reference evaluator may pick another
/// region with the same law up to the artifact's law tolerance.
const DOUBLE_VS_REFERENCE_ABS: f64 = 1e-9;
/// |u_C − u_reference| / max(1, |u|) in float (the issue's bound).
const FLOAT_VS_REFERENCE_REL: f64 = 1e-4;
/// Facet states lie this far (along the unit normal) inside and outside each facet in double.
const FACET_DELTA_DOUBLE: f64 = 1e-6;
/// In float, relative to the largest |bound| of the domain (float cannot resolve 1e-6 next to
/// |θ| ≈ 10).
const FACET_DELTA_FLOAT_REL: f64 = 1e-5;
/// Random states per controller.
const RANDOM_STATES: usize = 100_000;

#[derive(Clone, Debug, PartialEq)]
enum Status {
    Ok(Vec<f64>),
    Outside,
    NonFinite,
}

/// Controllers under test: 5 fixtures and 8 in `generated/`. Adding one means raising this.
const CONTROLLERS: usize = 13;

/// The fixture that is the synthesis of `problems/pwa_two_mode_n3.toml` as it stands (with its
/// search forest and stored statistics, not a stand-in tree).
const SYNTHESISED: &str = "fixtures/pwa_two_mode_n3.json";

/// `"<source> <file>"`, `file` relative to `tests/` as in `C_CONTROLLERS`.
fn label(source: Source, file: &str) -> String {
    format!("{source:?} {file}")
}

/// Every controller under test: (label, artifact), the JSON files of `tests/fixtures/` and
/// `generated/`.
fn artifacts() -> &'static [(String, Artifact)] {
    static ARTIFACTS: OnceLock<Vec<(String, Artifact)>> = OnceLock::new();
    ARTIFACTS.get_or_init(|| {
        let mut out = Vec::new();
        let generated = Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated");
        for (source, dir, relative) in [
            (Source::Fixture, fixtures_dir(), "fixtures"),
            (Source::Generated, generated, "../generated"),
        ] {
            let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e == "json"))
                .collect();
            files.sort();
            for f in files {
                let a = Artifact::from_json(&std::fs::read_to_string(&f).unwrap()).unwrap();
                let file = format!("{relative}/{}", f.file_name().unwrap().to_str().unwrap());
                out.push((label(source, &file), a));
            }
        }
        out
    })
}

fn out_dir() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("c_differential")
}

fn real_name(real: CReal) -> &'static str {
    match real {
        CReal::Double => "f64",
        CReal::Float => "f32",
    }
}

/// Emits `artifact` as `<c_name>_<f64|f32>.{h,c}` into its own directory under `test` (tests
/// run in parallel); returns the `.c`.
fn emit(test: &str, artifact: &Artifact, real: CReal) -> PathBuf {
    let name = format!(
        "{}_{}",
        tessera::emit::c::c_name(&artifact.name),
        real_name(real)
    );
    let dir = out_dir().join(test).join(&name);
    let options = COptions {
        real,
        name: Some(name),
    };
    write_c(artifact, &options, &dir).unwrap().1
}

fn run(cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn status(code: i32, u: Vec<f64>, sentinel_kept: bool) -> Status {
    match code {
        0 => Status::Ok(u),
        1 | 2 => {
            assert!(sentinel_kept, "u was written although the status is {code}");
            if code == 1 {
                Status::Outside
            } else {
                Status::NonFinite
            }
        }
        other => panic!("unknown status {other}"),
    }
}

fn call_f64(c: &CController, theta: &[f64]) -> Status {
    let mut u = vec![-12345.0f64; c.nu];
    let code = c.eval_double(theta, &mut u);
    let kept = u.iter().all(|x| *x == -12345.0);
    status(code, u, kept)
}

fn call_f32(c: &CController, theta: &[f32]) -> Status {
    let mut u = vec![-12345.0f32; c.nu];
    let code = c.eval_float(theta, &mut u);
    let kept = u.iter().all(|x| *x == -12345.0);
    status(code, u.iter().map(|x| f64::from(*x)).collect(), kept)
}

fn from_evaluation(e: Evaluation) -> Status {
    match e {
        Evaluation::Ok { output, .. } => Status::Ok(output),
        Evaluation::Outside => Status::Outside,
        Evaluation::NonFinite => Status::NonFinite,
    }
}

fn close(a: &Status, b: &Status, abs: f64, rel: f64) -> bool {
    match (a, b) {
        (Status::Ok(u), Status::Ok(v)) => u
            .iter()
            .zip(v)
            .all(|(x, y)| (x - y).abs() <= abs + rel * x.abs().max(y.abs()).max(1.0)),
        _ => a == b,
    }
}

fn non_finite_states(n: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for bad in [f64::NAN, -f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..n {
            let mut theta = vec![0.5; n];
            theta[i] = bad;
            out.push(theta);
        }
    }
    out.push(vec![f64::NAN; n]);
    out
}

/// Finite but extreme states (far outside every domain): sums of products may overflow to ±Inf
/// inside the C; the answer must still be "outside", as the reference evaluator says.
fn extreme_states(n: usize) -> Vec<Vec<f64>> {
    let mut out = Vec::new();
    for big in [f64::MAX, -f64::MAX, 1e300, -1e300, 3.4e38, -3.4e38] {
        out.push(vec![big; n]);
        for i in 0..n {
            let mut theta = vec![0.0; n];
            theta[i] = big;
            out.push(theta.clone());
            theta[(i + 1) % n] = -big;
            out.push(theta);
        }
    }
    out
}

#[test]
fn generated_c_agrees_with_the_reference_evaluators() {
    // build.rs compiled exactly the controllers on disk (none skipped, none missing).
    let compiled: BTreeSet<String> = C_CONTROLLERS
        .iter()
        .map(|c| label(c.source, c.file))
        .collect();
    let on_disk: BTreeSet<String> = artifacts().iter().map(|(l, _)| l.clone()).collect();
    assert_eq!(compiled, on_disk, "C_CONTROLLERS vs the JSON files");
    assert_eq!(
        C_CONTROLLERS.len(),
        CONTROLLERS,
        "C_CONTROLLERS has {} entries, expected {CONTROLLERS}",
        C_CONTROLLERS.len()
    );
    let mut tested = 0;
    for c in C_CONTROLLERS {
        let label = label(c.source, c.file);
        let artifact = &c.load_artifact();
        assert_eq!(artifact.name, c.artifact, "{label}");
        let n = artifact.dimensions.ntheta;
        assert_eq!((c.ntheta, c.nu), (n, artifact.dimensions.nout), "{label}");
        let tree = artifact.tree.as_ref().expect("artifact has a tree");

        let scale = artifact
            .domain
            .min
            .iter()
            .chain(&artifact.domain.max)
            .fold(1.0_f64, |m, v| m.max(v.abs()));
        let random = random_states(artifact, RANDOM_STATES, 7);
        let facets = facet_states(artifact, FACET_DELTA_DOUBLE, 11);
        let facets_f32 = facet_states(artifact, FACET_DELTA_FLOAT_REL * scale, 13);
        let mut special = non_finite_states(n);
        special.extend(extreme_states(n));
        let mut counts = [0usize; 3];

        for theta in random.iter().chain(&facets).chain(&special) {
            let want = from_evaluation(evaluate(artifact, theta).unwrap());
            let by_tree = from_evaluation(evaluate_tree(tree, &artifact.domain, theta).unwrap());
            let got = call_f64(c, theta);
            assert!(
                close(&got, &by_tree, DOUBLE_VS_TREE, DOUBLE_VS_TREE),
                "{label}: C double {got:?} vs tree evaluator {by_tree:?} at {theta:?}"
            );
            assert!(
                close(&got, &want, DOUBLE_VS_REFERENCE_ABS, 0.0),
                "{label}: C double {got:?} vs reference {want:?} at {theta:?}"
            );
            counts[match want {
                Status::Ok(_) => 0,
                Status::Outside => 1,
                Status::NonFinite => 2,
            }] += 1;
        }
        let mut float_boundary = 0;
        let float_states = random.len() + facets_f32.len() + special.len();
        for theta in random.iter().chain(&facets_f32).chain(&special) {
            let theta32: Vec<f32> = theta.iter().map(|x| *x as f32).collect();
            let rounded: Vec<f64> = theta32.iter().map(|x| f64::from(*x)).collect();
            let want = from_evaluation(evaluate(artifact, &rounded).unwrap());
            let got = call_f32(c, &theta32);
            if close(&got, &want, 0.0, FLOAT_VS_REFERENCE_REL) {
                continue;
            }
            // Within float rounding of a boundary either status is right (CReal::Float).
            let ok_vs_outside = matches!(
                (&got, &want),
                (Status::Ok(_), Status::Outside) | (Status::Outside, Status::Ok(_))
            );
            assert!(
                float_status_flip(artifact, &rounded, ok_vs_outside, scale).is_some(),
                "{label}: C float {got:?} vs reference {want:?} at {rounded:?}"
            );
            float_boundary += 1;
        }
        assert!(
            float_boundary * 1000 <= float_states,
            "{label}: {float_boundary} of {float_states} float states at a boundary"
        );
        // The comparison means something only if every status occurs.
        assert!(
            counts.iter().all(|k| *k > 0),
            "{label}: statuses {counts:?}"
        );
        eprintln!(
            "{label}: {} double states (ok, outside, non-finite = {counts:?}, {} at facets), \
             {float_states} float states ({float_boundary} within float rounding of a boundary)",
            counts.iter().sum::<usize>(),
            facets.len(),
        );
        tested += 1;
    }
    assert_eq!(tested, CONTROLLERS, "controllers tested");
    eprintln!("{tested} controllers tested in double and float");
}

/// `-Wunused-macros` too (part of clang's `-Weverything`, not of `-Wall -Wextra`): the tables'
/// defines are all used (an unused `…_NNODES` once tripped it).
const WARNINGS: [&str; 7] = [
    "-std=c99",
    "-Wall",
    "-Wextra",
    "-Wunused-macros",
    "-Werror",
    "-pedantic",
    "-c",
];

fn present(tool: &str) -> bool {
    Command::new(tool)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

#[test]
fn generated_c_compiles_without_warnings() {
    let mut compilers = vec!["gcc"];
    assert!(present("gcc"), "gcc is required for this test");
    if present("clang") {
        compilers.push("clang");
    } else {
        eprintln!("NOTE: clang not found; the generated C was checked with gcc only");
    }
    for (label, artifact) in artifacts() {
        for real in [CReal::Double, CReal::Float] {
            let c = emit("warnings", artifact, real);
            for cc in &compilers {
                for opt in ["-O0", "-O2", "-Os"] {
                    run(Command::new(cc)
                        .args(WARNINGS)
                        .arg(opt)
                        .arg("-o")
                        .arg(c.with_extension(format!("{cc}{opt}.o")))
                        .arg(&c));
                }
                // The scalar dot as well, which x86 compilers skip for the SIMD one.
                run(Command::new(cc)
                    .args(WARNINGS)
                    .args(["-O2", "-U__SSE__", "-U__SSE2__", "-o"])
                    .arg(c.with_extension(format!("{cc}-scalar.o")))
                    .arg(&c));
            }
            // The header is C++-clean too (extern "C" guards).
            if present("g++") {
                let h = c.with_extension("h");
                run(Command::new("g++")
                    .args(["-std=c++11", "-Wall", "-Wextra", "-Werror", "-pedantic"])
                    .args(["-fsyntax-only", "-x", "c++"])
                    .arg(&h));
            }
            eprintln!("{label} ({}): compiles cleanly", real_name(real));
        }
    }
}

#[test]
fn emitted_c_is_deterministic_and_sized_as_reported() {
    for (label, artifact) in artifacts() {
        for real in [CReal::Double, CReal::Float] {
            let options = COptions { real, name: None };
            let a = emit_c(artifact, &options).unwrap();
            let b = emit_c(&artifact.clone(), &options).unwrap();
            assert_eq!(a, b, "{label}: two emissions differ");
            // Placeholders aside (C has no empty arrays), the tables are exactly what the tree
            // statistics count.
            let stats = tessera::tree::compute_stats(
                artifact.tree.as_ref().unwrap(),
                artifact.dimensions.ntheta,
                artifact.dimensions.nout,
            );
            let reported = match real {
                CReal::Double => stats.bytes_f64,
                CReal::Float => stats.bytes_f32,
            };
            assert!(
                a.table_bytes >= reported && a.table_bytes <= reported + 32,
                "{label}: tables {} bytes, stats say {reported}",
                a.table_bytes
            );
            if label.ends_with(SYNTHESISED) {
                assert_eq!(a.table_bytes, reported, "{label}");
                assert_eq!(
                    artifact.tree.as_ref().unwrap().stats,
                    stats,
                    "{label}: stored stats"
                );
            }
            assert!(a.header.contains(&artifact.problem_hash));
            assert!(a
                .header
                .contains(&format!("tessera {}", env!("CARGO_PKG_VERSION"))));
            for banned in ["malloc", "printf", "<stdio.h>", "<math.h>", "isfinite"] {
                assert!(!a.source.contains(banned), "{label}: uses {banned}");
                assert!(!a.header.contains(banned), "{label}: uses {banned}");
            }
        }
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let (_, artifact) = &artifacts()[0];
    let name = |n: &str| COptions {
        real: CReal::Double,
        name: Some(n.into()),
    };
    for bad in ["1abc", "_x", "a-b", "float", ""] {
        let e = emit_c(artifact, &name(bad)).unwrap_err().to_string();
        assert!(e.contains("not a usable C identifier"), "{bad}: {e}");
    }
    let mut no_tree = artifact.clone();
    no_tree.tree = None;
    let e = emit_c(&no_tree, &COptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no search tree") && e.contains("tessera synth"),
        "{e}"
    );

    let mut corrupt = artifact.clone();
    let tree = corrupt.tree.as_mut().unwrap();
    tree.leaves[0].candidates[0].law = 999;
    let e = emit_c(&corrupt, &COptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("corrupt"), "{e}");

    let mut huge = artifact.clone();
    huge.tree.as_mut().unwrap().laws[0].offset[0] = 1e300;
    let float = COptions {
        real: CReal::Float,
        name: None,
    };
    let e = emit_c(&huge, &float).unwrap_err().to_string();
    assert!(e.contains("does not fit in a float"), "{e}");
    assert!(emit_c(&huge, &COptions::default()).is_ok());
}

#[test]
fn call_site_in_docs_compiles() {
    // The snippet of docs/codegen.md ("Call site"), against the double integrator as `di10`.
    let docs =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/codegen.md"))
            .unwrap();
    let start = docs
        .find("```c\n#include \"di10.h\"")
        .expect("docs/codegen.md has the call-site snippet");
    let body = &docs[start + 5..];
    let snippet = &body[..body.find("```").unwrap()];
    let (_, artifact) = artifacts()
        .iter()
        .find(|(label, _)| label.ends_with("double_integrator_n10.json"))
        .unwrap();
    let dir = out_dir().join("docs");
    let options = COptions {
        real: CReal::Float,
        name: Some("di10".into()),
    };
    write_c(artifact, &options, &dir).unwrap();
    let main = dir.join("main.c");
    std::fs::write(&main, snippet).unwrap();
    for file in [&main, &dir.join("di10.c")] {
        run(Command::new("gcc")
            .args(WARNINGS)
            .arg("-o")
            .arg(file.with_extension("o"))
            .arg(file));
    }
}
