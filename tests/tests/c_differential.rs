//! Differential and compile tests of the generated C (`tessera::emit::c`).
//!
//! Controllers: the fixtures in `tests/fixtures/`, every controller checked in under
//! `generated/`, and an artifact synthesised here from `problems/pwa_two_mode_n3.toml`
//! (overlapping PWA). Each is emitted in double and in float, compiled by the system C compiler
//! (`$CC`, default `cc`) into a shared library with `-std=c99 -O2`, loaded with `dlopen` and
//! called through FFI. On 100 000 random states (the domain widened by 10 %), on states ±δ off
//! every region facet and domain face, on non-finite states and on finite states so large that
//! sums overflow, the C must give the same status as the reference evaluator
//! (`tessera::evaluate::evaluate`, sequential search over regions) and the tree evaluator
//! (`tessera::tree::evaluate_tree`) everywhere, and an input within the tolerances below (and
//! leave `u` untouched unless the status is OK). Other tests compile every emitted file with
//! `gcc -std=c99 -Wall -Wextra -Werror -pedantic -c` (and clang where present, with a printed
//! note where not), check determinism and table sizes, the errors on bad input, and that the
//! call site in `docs/codegen.md` compiles.
#![cfg(unix)]

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use tessera::artifact::Artifact;
use tessera::emit::c::{emit_c, write_c, COptions, CReal};
use tessera::evaluate::{evaluate, Evaluation};
use tessera::tree::evaluate_tree;
use tessera_tests::{facet_states, fixtures_dir, random_states};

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

/// Every controller under test: (label, artifact).
fn artifacts() -> &'static [(String, Artifact)] {
    static ARTIFACTS: OnceLock<Vec<(String, Artifact)>> = OnceLock::new();
    ARTIFACTS.get_or_init(|| {
        let mut out = Vec::new();
        // The fixtures, and every controller checked in under generated/ (what ships).
        let generated = Path::new(env!("CARGO_MANIFEST_DIR")).join("../generated");
        for (kind, dir) in [("fixture", fixtures_dir()), ("generated", generated)] {
            let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|e| e == "json"))
                .collect();
            files.sort();
            for f in files {
                let a = Artifact::from_json(&std::fs::read_to_string(&f).unwrap()).unwrap();
                out.push((format!("{kind} {}", f.display()), a));
            }
        }
        for name in ["pwa_two_mode_n3"] {
            let path = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../problems")
                .join(format!("{name}.toml"));
            let p = tessera::problem::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
            let a = tessera::synth::synthesize(&p, &Default::default())
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            out.push((format!("synthesised {name}"), a));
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
/// run in parallel); returns the name and the `.c`.
fn emit(test: &str, artifact: &Artifact, real: CReal) -> (String, PathBuf) {
    let name = format!(
        "{}_{}",
        tessera::emit::c::c_name(&artifact.name),
        real_name(real)
    );
    let dir = out_dir().join(test).join(&name);
    let options = COptions {
        real,
        name: Some(name.clone()),
    };
    let (_, c) = write_c(artifact, &options, &dir).unwrap();
    (name, c)
}

fn compiler() -> String {
    std::env::var("CC").unwrap_or_else(|_| "cc".into())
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

extern "C" {
    fn dlopen(filename: *const c_char, flag: c_int) -> *mut c_void;
    fn dlsym(handle: *mut c_void, symbol: *const c_char) -> *mut c_void;
    fn dlerror() -> *const c_char;
}
const RTLD_NOW: c_int = 2;

/// Compiles `c` into a shared library and returns the address of `<name>_evaluate`.
fn load(name: &str, c: &Path) -> *mut c_void {
    let so = c.with_extension("so");
    run(Command::new(compiler())
        .args(["-std=c99", "-O2", "-fPIC", "-shared", "-o"])
        .arg(&so)
        .arg(c));
    let path = CString::new(so.to_str().unwrap()).unwrap();
    let symbol = CString::new(format!("{name}_evaluate")).unwrap();
    // SAFETY: plain dlopen/dlsym on a library we just built; errors are checked.
    unsafe {
        let handle = dlopen(path.as_ptr(), RTLD_NOW);
        assert!(!handle.is_null(), "dlopen {}: {:?}", so.display(), {
            let e = dlerror();
            (!e.is_null()).then(|| CStr::from_ptr(e).to_string_lossy().into_owned())
        });
        let f = dlsym(handle, symbol.as_ptr());
        assert!(
            !f.is_null(),
            "{name}_evaluate not found in {}",
            so.display()
        );
        f
    }
}

type EvalF64 = unsafe extern "C" fn(*const f64, *mut f64) -> c_int;
type EvalF32 = unsafe extern "C" fn(*const f32, *mut f32) -> c_int;

fn status(code: c_int, u: Vec<f64>, sentinel_kept: bool) -> Status {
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

fn call_f64(f: EvalF64, theta: &[f64], nu: usize) -> Status {
    let mut u = vec![-12345.0f64; nu];
    // SAFETY: theta has NTHETA entries and u NU, as the generated signature requires.
    let code = unsafe { f(theta.as_ptr(), u.as_mut_ptr()) };
    let kept = u.iter().all(|x| *x == -12345.0);
    status(code, u, kept)
}

fn call_f32(f: EvalF32, theta: &[f32], nu: usize) -> Status {
    let mut u = vec![-12345.0f32; nu];
    // SAFETY: as above.
    let code = unsafe { f(theta.as_ptr(), u.as_mut_ptr()) };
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
    for (label, artifact) in artifacts() {
        let n = artifact.dimensions.ntheta;
        let nu = artifact.dimensions.nout;
        let tree = artifact.tree.as_ref().expect("artifact has a tree");
        let (name64, c64) = emit("ffi", artifact, CReal::Double);
        let (name32, c32) = emit("ffi", artifact, CReal::Float);
        // SAFETY: the symbols have the generated signatures.
        let f64_eval: EvalF64 = unsafe { std::mem::transmute(load(&name64, &c64)) };
        let f32_eval: EvalF32 = unsafe { std::mem::transmute(load(&name32, &c32)) };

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
            let by_tree = from_evaluation(evaluate_tree(tree, n, theta).unwrap());
            let got = call_f64(f64_eval, theta, nu);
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
        for theta in random.iter().chain(&facets_f32).chain(&special) {
            let theta32: Vec<f32> = theta.iter().map(|x| *x as f32).collect();
            let rounded: Vec<f64> = theta32.iter().map(|x| f64::from(*x)).collect();
            let want = from_evaluation(evaluate(artifact, &rounded).unwrap());
            let got = call_f32(f32_eval, &theta32, nu);
            assert!(
                close(&got, &want, 0.0, FLOAT_VS_REFERENCE_REL),
                "{label}: C float {got:?} vs reference {want:?} at {rounded:?}"
            );
        }
        // The comparison means something only if every status occurs.
        assert!(
            counts.iter().all(|k| *k > 0),
            "{label}: statuses {counts:?}"
        );
        eprintln!(
            "{label}: {} double states (ok, outside, non-finite = {counts:?}, {} at facets), {} float states",
            counts.iter().sum::<usize>(),
            facets.len(),
            random.len() + facets_f32.len() + special.len()
        );
    }
}

const WARNINGS: [&str; 6] = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c"];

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
            let (_, c) = emit("warnings", artifact, real);
            for cc in &compilers {
                for opt in ["-O0", "-O2", "-Os"] {
                    run(Command::new(cc)
                        .args(WARNINGS)
                        .arg(opt)
                        .arg("-o")
                        .arg(c.with_extension(format!("{cc}{opt}.o")))
                        .arg(&c));
                }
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
            if label.starts_with("synthesised") {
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
