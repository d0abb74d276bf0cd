//! Integration tests of the `tessera` binary on hand-made artifacts.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use tessera::artifact::*;

const BIN: &str = env!("CARGO_BIN_EXE_tessera");

/// A fresh directory under the target's temp dir, unique per test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tessera-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn region(lo: f64, hi: f64, gain: f64, offset: f64) -> Region {
    let (g, o) = (gain, offset);
    Region {
        a: vec![vec![1.0], vec![-1.0]],
        b: vec![hi, -lo],
        center: vec![0.5 * (lo + hi)],
        radius: 0.5 * (hi - lo),
        law: AffineLaw {
            gain: vec![vec![g]],
            offset: vec![o],
        },
        z_law: None,
        value: QuadraticValue {
            quadratic: vec![vec![0.5 * g * g + g]],
            linear: vec![g * o + o],
            constant: 0.5 * o * o,
        },
        active_set: vec![],
        mode_sequence: vec![],
    }
}

/// min ½z² + θz s.t. −1 ≤ z ≤ 1, θ ∈ [−2, 2], with its feasible set cut to θ ≤ 1.5 so that
/// `outside` can be tested: z = 1 on [−2, −1], −θ on [−1, 1], −1 on [1, 1.5].
fn tiny_artifact() -> Artifact {
    let spec = serde_json::json!({});
    Artifact {
        schema_version: SCHEMA_VERSION,
        tool_version: "test".into(),
        problem_hash: tessera::verify::problem_hash(&spec),
        content_hash: Default::default(),
        name: "tiny".into(),
        kind: ArtifactKind::Mpqp,
        problem: spec,
        dimensions: Dimensions {
            ntheta: 1,
            nout: 1,
            nz: 1,
            theta_names: vec!["t1".into()],
            output_names: vec!["z1".into()],
        },
        domain: BoxDomain {
            min: vec![-2.0],
            max: vec![2.0],
        },
        regions: vec![
            region(-2.0, -1.0, 0.0, 1.0),
            region(-1.0, 1.0, -1.0, 0.0),
            region(1.0, 1.5, 0.0, -1.0),
        ],
        overlapping: false,
        solver: SolverReport::default(),
        tree: None,
    }
}

fn write_artifact(dir: &Path, artifact: &Artifact) -> PathBuf {
    let path = dir.join("tiny.json");
    std::fs::write(&path, artifact.to_json()).unwrap();
    path
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn eval_single_point() {
    let dir = temp_dir("eval1");
    let art = write_artifact(&dir, &tiny_artifact());
    let art = art.to_str().unwrap();
    let o = run(&["eval", art, "0.3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), "ok,-0.3\n");
    let o = run(&["eval", art, "-1.5"]);
    assert_eq!(stdout(&o), "ok,1.0\n");
    let o = run(&["eval", art, "1.75"]);
    assert!(o.status.success());
    assert_eq!(stdout(&o), "outside,\n");
    let o = run(&["eval", art, "0.1", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v[0]["status"], "ok");
    assert_eq!(v[0]["region"], 1);
    assert_eq!(v[0]["output"][0], -0.1);
}

#[test]
fn eval_csv_rows() {
    let dir = temp_dir("evalcsv");
    let art = write_artifact(&dir, &tiny_artifact());
    let csv = dir.join("points.csv");
    std::fs::write(
        &csv,
        "t1\n0.25\n-1.5\n1.9\nnan\n0.1000000000000000055511151231257827\n\n",
    )
    .unwrap();
    let o = run(&[
        "eval",
        art.to_str().unwrap(),
        "--points",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        stdout(&o),
        "status,z1\nok,-0.25\nok,1.0\noutside,\nnonfinite,\nok,-0.1\n",
        "one output row per input row, the header's included"
    );
    // Without a header line the first row is data.
    std::fs::write(&csv, "0.5\n").unwrap();
    let o = run(&[
        "eval",
        art.to_str().unwrap(),
        "--points",
        csv.to_str().unwrap(),
    ]);
    assert_eq!(stdout(&o), "ok,-0.5\n");
}

#[test]
fn eval_wrong_dimension_names_row_expected_and_found() {
    let dir = temp_dir("evaldim");
    let art = write_artifact(&dir, &tiny_artifact());
    let art = art.to_str().unwrap();
    let o = run(&["eval", art, "0.1", "0.2"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.starts_with("error: "), "{e}");
    assert!(e.contains("2 entries, expected 1"), "{e}");
    assert!(e.contains("t1"), "{e}");

    let csv = dir.join("bad.csv");
    std::fs::write(&csv, "t1\n0.1\n0.2,0.3\n").unwrap();
    let o = run(&["eval", art, "--points", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("row 3: 2 entries, expected 1"), "{e}");
    assert!(o.stdout.is_empty(), "no partial output on error");

    std::fs::write(&csv, "t1\n0.1\nabc\n").unwrap();
    let o = run(&["eval", art, "--points", csv.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("row 3, column 1: `abc` is not a number"),
        "{}",
        stderr(&o)
    );

    let o = run(&["eval", art]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no state given"), "{}", stderr(&o));
}

#[test]
fn corrupt_and_missing_artifacts_are_clear_errors() {
    let dir = temp_dir("corrupt");
    let path = dir.join("broken.json");
    std::fs::write(&path, "{\"schema_version\": 1, \"name\": ").unwrap();
    let o = run(&["eval", path.to_str().unwrap(), "0"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.starts_with("error: ") && e.contains("not valid JSON"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");

    // Structurally wrong: a region's law has the wrong length.
    let mut a = tiny_artifact();
    a.regions[1].law.offset.push(0.0);
    std::fs::write(&path, a.to_json()).unwrap();
    let o = run(&["info", path.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("regions[1].law.offset"),
        "{}",
        stderr(&o)
    );

    let o = run(&["info", dir.join("nope.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("cannot read artifact"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn wrong_schema_version_says_regenerate() {
    let dir = temp_dir("schema");
    let mut a = tiny_artifact();
    a.schema_version = SCHEMA_VERSION + 1;
    let path = write_artifact(&dir, &a);
    let o = run(&["eval", path.to_str().unwrap(), "0"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains(&format!("schema_version {}", SCHEMA_VERSION + 1)) && e.contains("regenerate"),
        "{e}"
    );
}

#[test]
fn info_text_and_json() {
    let dir = temp_dir("info");
    let mut a = tiny_artifact();
    // Two regions with the same law (z = 1) count as one distinct law.
    a.regions.push(region(1.5, 1.75, 0.0, 1.0 + 1e-12));
    a.regions[2].law.offset[0] = 1.0;
    let path = write_artifact(&dir, &a);
    let o = run(&["info", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    assert!(s.contains("regions:       4"), "{s}");
    assert!(s.contains("distinct laws: 2"), "{s}");
    assert!(
        s.contains("8 total, per region min 2 / mean 2.00 / max 2"),
        "{s}"
    );
    let o = run(&["info", path.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["regions"], 4);
    assert_eq!(v["distinct_laws"], 2);
    assert_eq!(v["halfspaces_total"], 8);
    assert_eq!(v["domain_min"][0], -2.0);
}

#[test]
fn usage_errors_exit_2() {
    let o = run(&["eval"]);
    assert_eq!(o.status.code(), Some(2));
    let o = run(&["synth", "/nonexistent/problem.toml", "-o", "/tmp/x"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    let o = run(&["frobnicate"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn verify_without_a_usable_problem_is_an_input_error() {
    // The embedded spec `{}` is not a complete problem, so the problem cannot be rebuilt.
    let dir = temp_dir("verify");
    let path = write_artifact(&dir, &tiny_artifact());
    let o = run(&["verify", path.to_str().unwrap(), "--samples", "10"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).starts_with("error: "), "{}", stderr(&o));
    let o = run(&["verify", path.to_str().unwrap(), "--tolerance", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--tolerance"), "{}", stderr(&o));
}

fn repo_file(rel: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn synth_info_eval_verify_on_a_problem_file() {
    let dir = temp_dir("pipeline");
    let out = dir.to_string_lossy().into_owned();
    let o = run(&[
        "synth",
        &repo_file("problems/double_integrator_n5.toml"),
        "-o",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let artifact = dir.join("double_integrator_n5.json");
    let artifact = artifact.to_string_lossy().into_owned();

    let o = run(&["info", &artifact, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let info: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(info["regions"], 39, "{info}");

    // x = (0, 0) is inside with u = 0; x = (10, 10) cannot be stopped: outside.
    let o = run(&["eval", &artifact, "0", "0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).starts_with("ok,"), "{}", stdout(&o));
    let o = run(&["eval", &artifact, "10,10"]);
    assert!(stdout(&o).starts_with("outside"), "{}", stdout(&o));

    let o = run(&["verify", &artifact, "--samples", "500", "--json"]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let report: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(report["passed"], true);
    assert_eq!(report["holes"], 0);
    assert!(report["max_input_error"].as_f64().unwrap() <= 1e-6);

    // A run in two parts tests the same states: the tested counts add up.
    let tested = |part: &str| {
        let o = run(&[
            "verify",
            &artifact,
            "--samples",
            "500",
            "--part",
            part,
            "--json",
        ]);
        assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
        let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
        assert_eq!(r["passed"], true, "{r}");
        r["samples_tested"].as_u64().unwrap()
    };
    assert_eq!(
        tested("0/2") + tested("1/2"),
        report["samples_tested"].as_u64().unwrap()
    );
    for bad in ["2/2", "1", "a/3"] {
        let o = run(&["verify", &artifact, "--part", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(stderr(&o).contains("K/N"), "{bad}: {}", stderr(&o));
    }
}

#[test]
fn verify_fails_with_exit_1_on_a_tampered_law() {
    let dir = temp_dir("tampered");
    let out = dir.to_string_lossy().into_owned();
    let o = run(&[
        "synth",
        &repo_file("problems/double_integrator_n2.toml"),
        "-o",
        &out,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let path = dir.join("double_integrator_n2.json");
    let mut a = Artifact::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap();
    a.regions[0].law.offset[0] += 1e-3;
    std::fs::write(&path, a.to_json()).unwrap();
    let o = run(&["verify", &path.to_string_lossy(), "--samples", "300"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("FAILED"), "{}", stdout(&o));
}

#[test]
fn mpqp_export_round_trips_through_synth() {
    let dir = temp_dir("mpqp");
    let json = dir.join("di2_mpqp.json");
    let o = run(&[
        "mpqp",
        &repo_file("problems/double_integrator_n2.toml"),
        "-o",
        &json.to_string_lossy(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = dir.to_string_lossy().into_owned();
    let o = run(&["synth", &json.to_string_lossy(), "-o", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The raw mpQP has the same 9 critical regions as the CFTOC it came from.
    let produced: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "json") && *p != json)
        .collect();
    assert_eq!(produced.len(), 1, "{produced:?}");
    let a = Artifact::from_json(&std::fs::read_to_string(&produced[0]).unwrap()).unwrap();
    assert_eq!(a.kind, ArtifactKind::Mpqp);
    assert_eq!(a.regions.len(), 9);
}

#[test]
fn bad_problem_files_are_input_errors_that_name_the_field() {
    let dir = temp_dir("badproblem");
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(repo_file("problems/double_integrator_n2.toml"))
        .unwrap()
        .replace("horizon = 2", "horizon = 2\nhorizn = 3");
    std::fs::write(&bad, text).unwrap();
    let o = run(&[
        "synth",
        &bad.to_string_lossy(),
        "-o",
        &dir.to_string_lossy(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("horizn"), "{}", stderr(&o));
}

#[test]
fn the_demo_flies_the_shipped_generated_code() {
    let dir = temp_dir("demo");
    let o = run(&["demo", "-o", &dir.to_string_lossy()]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    let out = stdout(&o);
    assert_eq!(
        out.matches("byte-identical to generated/").count(),
        2,
        "{out}"
    );
    assert_eq!(
        out.matches("verified against the online QP: PASSED")
            .count(),
        2,
        "{out}"
    );
    assert!(
        out.contains("(generated, fixed)") && out.contains("(generated, measured)"),
        "{out}"
    );
    // The paper's PWA M = 3 with the gust measured: all 81 sequences and a forest of 81 trees,
    // verified against the online PWA optimum, emitted, and flown in the figure-6 gust through
    // its forest without an infeasible step.
    assert!(
        out.contains("81 of 81 sequences feasible")
            && out.contains("forest of 81 trees")
            && out.contains("verified against the online PWA optimum (81 QPs per state): PASSED"),
        "{out}"
    );
    assert!(
        out.lines()
            .any(|l| l.starts_with("| M = 3, gust measured (tree, measured)")
                && l.contains("| 0 / 300 |")),
        "{out}"
    );
    for f in [
        "demo_fig6_gust.png",
        "demo_fig6_gust_metrics.md",
        "c/quadrotor_m1_paper_ts05_gust.c",
        "c/quadrotor_m3_paper_ts05_wind.c",
        "c/quadrotor_m3_paper_ts05_wind.h",
        "quadrotor_m3_paper_ts05_wind.rs",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn synth_takes_a_tree_budget_and_names_it_when_exceeded() {
    let dir = temp_dir("tree-budget");
    let problem = repo_file("problems/double_integrator_n5.toml");
    let synth = |bytes: &str| {
        let o = run(&[
            "synth",
            &problem,
            "-o",
            &dir.to_string_lossy(),
            "--tree-max-bytes",
            bytes,
        ]);
        (o.status.success(), stderr(&o))
    };
    let (ok, e) = synth("100");
    assert!(!ok);
    assert!(
        e.contains("`max_bytes` = 100") && e.contains("--tree-max-bytes"),
        "{e}"
    );
    let (ok, e) = synth("100000000");
    assert!(ok, "{e}");
}

#[test]
fn cbor_artifacts_synthesise_load_and_convert_back_byte_for_byte() {
    let dir = temp_dir("cbor");
    let out = dir.to_string_lossy().into_owned();
    let problem = repo_file("problems/pwa_two_mode_n3.toml");
    for format in ["json", "cbor"] {
        let o = run(&["synth", &problem, "-o", &out, "--format", format, "--quiet"]);
        assert!(o.status.success(), "{format}: {}", stderr(&o));
    }
    let (json, cbor) = (
        dir.join("pwa_two_mode_n3.json"),
        dir.join("pwa_two_mode_n3.cbor"),
    );
    let (json_bytes, cbor_bytes) = (std::fs::read(&json).unwrap(), std::fs::read(&cbor).unwrap());
    assert!(
        cbor_bytes.len() * 2 < json_bytes.len(),
        "CBOR {} B, JSON {} B",
        cbor_bytes.len(),
        json_bytes.len()
    );
    // The same artifact in both encodings, and every command reads either.
    assert_eq!(
        Artifact::from_bytes(&cbor_bytes).unwrap(),
        Artifact::from_json(std::str::from_utf8(&json_bytes).unwrap()).unwrap()
    );
    let (json, cbor) = (json.to_string_lossy(), cbor.to_string_lossy());
    for args in [vec!["info", "--json"], vec!["eval", "0.1", "0.05"]] {
        let answer = |path: &str| {
            let mut a = args.clone();
            a.insert(1, path);
            let o = run(&a);
            assert!(o.status.success(), "{a:?}: {}", stderr(&o));
            stdout(&o)
        };
        assert_eq!(answer(&json), answer(&cbor), "{args:?}");
    }
    // convert: CBOR back to JSON is the JSON synth wrote, and JSON to CBOR the CBOR.
    let back = dir.join("back.json");
    let o = run(&["convert", &cbor, "-o", &back.to_string_lossy()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&back).unwrap(), json_bytes);
    let again = dir.join("again.cbor");
    let o = run(&["convert", &json, "-o", &again.to_string_lossy()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&again).unwrap(), cbor_bytes);
    // The output's extension picks the encoding; another one is refused before anything is read.
    let o = run(&["convert", &cbor, "-o", &dir.join("x.txt").to_string_lossy()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(".json` or `.cbor"), "{}", stderr(&o));
    assert!(!dir.join("x.txt").exists());
    let o = run(&["synth", &problem, "-o", &out, "--format", "yaml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("`json` or `cbor`"), "{}", stderr(&o));
}

#[test]
fn truncated_or_foreign_cbor_is_a_clear_error() {
    let dir = temp_dir("cbor-bad");
    let good = tiny_artifact().to_cbor();
    let cases: [(&str, Vec<u8>, &str); 3] = [
        (
            "truncated",
            good[..good.len() / 2].to_vec(),
            "not valid CBOR",
        ),
        (
            "text",
            b"hello".to_vec(),
            "neither with `{` (JSON) nor with a CBOR map",
        ),
        (
            "array",
            vec![0x80],
            "neither with `{` (JSON) nor with a CBOR map",
        ),
    ];
    for (name, bytes, expected) in cases {
        let path = dir.join(format!("{name}.cbor"));
        std::fs::write(&path, bytes).unwrap();
        let o = run(&["info", &path.to_string_lossy()]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(expected), "{name}: {}", stderr(&o));
    }
    // A newer schema is reported as such, in CBOR as in JSON.
    let mut newer = tiny_artifact();
    newer.schema_version = SCHEMA_VERSION + 1;
    let path = dir.join("newer.cbor");
    std::fs::write(&path, newer.to_cbor()).unwrap();
    let o = run(&["info", &path.to_string_lossy()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("schema_version"), "{}", stderr(&o));
}
