//! Hostile input and faults (docs/reliability.md): names that would escape the output
//! directory, writes that fail half way or race, numbers an emitter cannot represent, and
//! points files in every shape a spreadsheet writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use tessera::artifact::Artifact;

const BIN: &str = env!("CARGO_BIN_EXE_tessera");

/// A fresh directory under the temp dir, unique per test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tessera-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The double integrator with horizon `n` under the problem name `name` (a TOML string).
fn problem_text(name: &str, horizon: usize) -> String {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems/double_integrator_n2.toml"),
    )
    .unwrap();
    text.replace(
        "name = \"double_integrator_n2\"",
        &format!("name = {}", toml_string(name)),
    )
    .replace("horizon = 2", &format!("horizon = {horizon}"))
}

fn toml_string(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('\n', "\\n"))
}

fn write_problem(dir: &Path, file: &str, name: &str, horizon: usize) -> String {
    let path = dir.join(file);
    std::fs::write(&path, problem_text(name, horizon)).unwrap();
    path.to_string_lossy().into_owned()
}

/// Every file under `dir`, relative, sorted.
fn files_under(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap().to_string_lossy().into_owned());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn no_temporary_files(dir: &Path) {
    let left: Vec<String> = files_under(dir)
        .into_iter()
        .filter(|f| f.contains("tessera-tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

// ---- 1. names and paths ---------------------------------------------------------------

#[test]
fn synth_refuses_problem_names_that_escape_or_are_not_file_names() {
    let base = temp_dir("names");
    let out = base.join("a/b/out");
    std::fs::create_dir_all(&out).unwrap();
    let outside = base.join("outside");
    std::fs::create_dir_all(&outside).unwrap();
    let abs = format!("{}/evil", outside.display());
    let long = "n".repeat(65);
    let cases: [(&str, &str); 7] = [
        ("/abs/evil", "path separator"),
        (&abs, "path separator"),
        ("../../escaped", "path separator"),
        (".", "starts with `.`"),
        ("..", "starts with `.`"),
        ("line\nbreak", "control character"),
        (&long, "65 characters, more than 64"),
    ];
    for (i, (name, says)) in cases.iter().enumerate() {
        let problem = write_problem(&base, &format!("p{i}.toml"), name, 2);
        let before = files_under(&base);
        let o = run(&["synth", &problem, "-o", out.to_str().unwrap(), "--quiet"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name:?}: {e}");
        assert!(e.contains("name: ") && e.contains(says), "{name:?}: {e}");
        assert!(
            e.contains("letters, digits, `_`, `-` and `.`") && e.contains("at most 64"),
            "{name:?}: {e}"
        );
        assert_eq!(files_under(&base), before, "{name:?}: a file was written");
    }
    assert!(!Path::new("/abs/evil.json").exists());
    // A name within the rule is accepted, dots included.
    let problem = write_problem(&base, "ok.toml", "di.v2-final", 2);
    let o = run(&["synth", &problem, "-o", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("di.v2-final.json").is_file());
}

#[test]
fn model_and_emit_c_refuse_names_that_are_not_file_names() {
    let base = temp_dir("model-names");
    let q = base.join("sub/q.toml");
    for name in ["../../evil", "/abs/evil", ".", "a\nb", &"q".repeat(65)] {
        let o = run(&[
            "model",
            "quadrotor",
            "--name",
            name,
            "-o",
            q.to_str().unwrap(),
        ]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name:?}: {e}");
        assert!(
            e.contains("--name") && e.contains("at most 64"),
            "{name:?}: {e}"
        );
        assert!(
            files_under(&base).is_empty(),
            "{name:?}: {:?}",
            files_under(&base)
        );
    }
    // Without --name the file's stem is the name: the error says where it came from.
    let o = run(&[
        "model",
        "quadrotor",
        "-o",
        base.join("my model.toml").to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("-o (the problem name is the file's stem"), "{e}");
    assert!(files_under(&base).is_empty());

    // emit-c --name: a C identifier, and at most 64 characters.
    let problem = write_problem(&base, "di.toml", "di", 2);
    let o = run(&["synth", &problem, "-o", base.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c_dir = base.join("c");
    for (name, says) in [
        (&"c".repeat(65) as &str, "65 characters"),
        ("../x", "not a usable C identifier"),
    ] {
        let o = run(&[
            "emit-c",
            base.join("di.json").to_str().unwrap(),
            "-o",
            c_dir.to_str().unwrap(),
            "--name",
            name,
        ]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{name}: {}", stderr(&o));
        assert!(!c_dir.exists() || files_under(&c_dir).is_empty());
    }
}

// ---- 2. atomic, durable outputs ---------------------------------------------------------

/// Runs `tessera ARGS` with a file size limit of `blocks` (the shell's `ulimit -f` unit) and
/// SIGXFSZ ignored, so that a write past the limit fails with EFBIG as on a full disk.
fn run_with_file_size_limit(blocks: u32, args: &[&str]) -> Output {
    let mut script = format!("trap '' XFSZ; ulimit -f {blocks}; exec '{BIN}'");
    for a in args {
        script.push_str(&format!(" '{a}'"));
    }
    Command::new("sh").arg("-c").arg(script).output().unwrap()
}

#[test]
fn a_synth_whose_write_fails_leaves_the_previous_artifact_intact() {
    let dir = temp_dir("write-fails");
    let small = write_problem(&dir, "small.toml", "di", 2);
    let large = write_problem(&dir, "large.toml", "di", 4);
    let out = dir.join("out");
    let o = run(&["synth", &small, "-o", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let artifact = out.join("di.json");
    let before = std::fs::read(&artifact).unwrap();
    // A limit far below the new artifact's size (and above nothing the binary needs to write).
    let o = run_with_file_size_limit(2, &["synth", &large, "-o", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("cannot write") && e.contains("di.json"), "{e}");
    assert!(
        std::fs::read(&artifact).unwrap() == before,
        "the old artifact changed"
    );
    assert!(Artifact::from_bytes(&before).is_ok());
    assert_eq!(files_under(&out), ["di.json"]);

    // Without the limit the new artifact replaces the old one, with a note on stderr.
    let o = run(&["synth", &large, "-o", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("note: replaced")
            && stderr(&o).contains("its previous content differed"),
        "{}",
        stderr(&o)
    );
    // The same content again: no note.
    let o = run(&["synth", &large, "-o", out.to_str().unwrap(), "--quiet"]);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
}

#[test]
fn emit_c_never_leaves_a_new_header_beside_an_old_source() {
    let dir = temp_dir("emit-pair");
    let problem = write_problem(&dir, "di.toml", "di", 2);
    let o = run(&["synth", &problem, "-o", dir.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let art = dir.join("di.json");
    let c_dir = dir.join("c");
    std::fs::create_dir_all(&c_dir).unwrap();
    // An old header, and a directory where the source goes: the write of the pair must fail
    // before the header is replaced.
    std::fs::write(c_dir.join("di.h"), "old header\n").unwrap();
    std::fs::create_dir(c_dir.join("di.c")).unwrap();
    let o = run(&[
        "emit-c",
        art.to_str().unwrap(),
        "-o",
        c_dir.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("di.c") && e.contains("directory is in the way"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(c_dir.join("di.h")).unwrap(),
        "old header\n"
    );
    no_temporary_files(&c_dir);
    // A source over the file size limit: neither file changes.
    std::fs::remove_dir(c_dir.join("di.c")).unwrap();
    std::fs::write(c_dir.join("di.c"), "old source\n").unwrap();
    let o = run_with_file_size_limit(
        2,
        &[
            "emit-c",
            art.to_str().unwrap(),
            "-o",
            c_dir.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(c_dir.join("di.h")).unwrap(),
        "old header\n"
    );
    assert_eq!(
        std::fs::read_to_string(c_dir.join("di.c")).unwrap(),
        "old source\n"
    );
    no_temporary_files(&c_dir);
    let o = run(&[
        "emit-c",
        art.to_str().unwrap(),
        "-o",
        c_dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(c_dir.join("di.c"))
        .unwrap()
        .contains("di_evaluate"));
}

/// Unmounts on drop.
struct Mount(PathBuf);

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn a_full_disk_leaves_the_previous_artifact_intact() {
    let dir = temp_dir("disk-full");
    let small = write_problem(&dir, "small.toml", "di", 2);
    let large = write_problem(&dir, "large.toml", "di", 4);
    let disk = dir.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
        .arg(&disk)
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!(
            "a_full_disk_leaves_the_previous_artifact_intact: SKIPPED, cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN); the file size limit test covers the same path"
        );
        return;
    }
    let _mount = Mount(disk.clone());
    let o = run(&["synth", &small, "-o", disk.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let artifact = disk.join("di.json");
    let before = std::fs::read(&artifact).unwrap();
    // Fill the disk.
    {
        use std::io::Write as _;
        let mut f = std::fs::File::create(disk.join("filler")).unwrap();
        let block = [0u8; 4096];
        while f.write_all(&block).is_ok() {}
        let _ = f.write_all(&block[..1]);
    }
    let o = run(&["synth", &large, "-o", disk.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("cannot write") && e.contains("No space left"),
        "{e}"
    );
    assert!(
        std::fs::read(&artifact).unwrap() == before,
        "the old artifact changed"
    );
    let o = run(&["info", artifact.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(files_under(&disk), ["di.json", "filler"]);
}

#[test]
fn concurrent_synths_into_one_directory_always_leave_a_valid_artifact() {
    // 4 writers of the same problem per trial, 100 trials or as many as fit in 20 s; a reader
    // checks every version of the file it sees while they run.
    const WRITERS: usize = 4;
    const TRIALS: usize = 100;
    const BUDGET: Duration = Duration::from_secs(20);
    let dir = temp_dir("concurrent");
    let problem = write_problem(&dir, "di.toml", "di", 2);
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let artifact = out.join("di.json");
    let started = Instant::now();
    let mut trials = 0;
    let mut seen = 0usize;
    while trials < TRIALS && started.elapsed() < BUDGET {
        if trials % 2 == 0 {
            let _ = std::fs::remove_file(&artifact);
        }
        let mut children: Vec<_> = (0..WRITERS)
            .map(|_| {
                Command::new(BIN)
                    .args(["synth", &problem, "-o", out.to_str().unwrap(), "--quiet"])
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        // Read while they write: every version seen must be a complete artifact.
        while children.iter_mut().any(|c| c.try_wait().unwrap().is_none()) {
            if let Ok(bytes) = std::fs::read(&artifact) {
                seen += 1;
                if let Err(e) = Artifact::from_bytes(&bytes) {
                    panic!(
                        "trial {trials}: a reader saw an invalid artifact ({} bytes): {e}",
                        bytes.len()
                    );
                }
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        for c in children {
            let o = c.wait_with_output().unwrap();
            assert!(o.status.success(), "trial {trials}: {}", stderr(&o));
        }
        let bytes = std::fs::read(&artifact).unwrap();
        if let Err(e) = Artifact::from_bytes(&bytes) {
            panic!("trial {trials}: invalid artifact after the run: {e}");
        }
        assert_eq!(files_under(&out), ["di.json"], "trial {trials}");
        trials += 1;
    }
    eprintln!(
        "{trials} trials of {WRITERS} concurrent writers in {:.1} s, {seen} reads during the writes: every artifact valid",
        started.elapsed().as_secs_f64()
    );
    assert!(trials >= 20, "only {trials} trials fitted in {BUDGET:?}");
}

// ---- 4. emitters refuse what they cannot represent ------------------------------------

#[test]
fn both_emitters_refuse_a_law_of_1e308_in_f32_with_the_same_message() {
    use tessera::emit::c::{emit_c, COptions, CReal};
    use tessera::emit::rust::{emit_rust_file, Precision, RustOptions};
    let problem = tessera::problem::parse_toml(&problem_text("di", 2)).unwrap();
    let mut a = tessera::synth::synthesize(&problem, &Default::default()).unwrap();
    a.tree.as_mut().unwrap().laws[0].gain[0][0] = 1e308;
    let f32_rust = RustOptions {
        precision: Precision::F32,
        ..Default::default()
    };
    let f32_c = COptions {
        real: CReal::Float,
        name: None,
    };
    let rust = emit_rust_file(&a, &f32_rust).unwrap_err().to_string();
    let c = emit_c(&a, &f32_c).unwrap_err().to_string();
    assert_eq!(rust, c);
    assert!(
        rust.contains("a law gain = 1e308 does not fit in a float (f32")
            && rust.contains("precision = f64")
            && rust.contains("without `--float`"),
        "{rust}"
    );
    // In double both emit it.
    assert!(emit_rust_file(&a, &RustOptions::default()).is_ok());
    assert!(emit_c(&a, &COptions::default()).is_ok());
    // A value just beyond f32 in the domain (widened box) and in a value function too.
    let mut b = a.clone();
    b.tree.as_mut().unwrap().laws[0].gain[0][0] = 0.5;
    b.domain.max[0] = 1e39;
    let e = emit_rust_file(&b, &f32_rust).unwrap_err().to_string();
    assert!(e.contains("a domain bound = 1e39"), "{e}");
    assert_eq!(e, emit_c(&b, &f32_c).unwrap_err().to_string());

    // The CLI, on the artifact file.
    let dir = temp_dir("emit-1e308");
    let path = dir.join("di.json");
    std::fs::write(&path, a.to_json()).unwrap();
    let o = run(&[
        "emit-c",
        path.to_str().unwrap(),
        "-o",
        dir.join("c").to_str().unwrap(),
        "--float",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(&c), "{}", stderr(&o));
    assert!(!dir.join("c/di.c").exists());
}

// ---- 5. points files --------------------------------------------------------------------

/// The double integrator (θ = x1, x2; u = u1), synthesised once per call.
fn di_artifact(dir: &Path) -> String {
    let problem = write_problem(dir, "di.toml", "di", 2);
    let o = run(&["synth", &problem, "-o", dir.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    dir.join("di.json").to_string_lossy().into_owned()
}

fn eval_points(art: &str, dir: &Path, text: &str, extra: &[&str]) -> Output {
    let csv = dir.join("points.csv");
    std::fs::write(&csv, text).unwrap();
    let mut args = vec!["eval", art, "--points", csv.to_str().unwrap()];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn points_files_give_one_output_row_per_input_row_in_every_accepted_shape() {
    let dir = temp_dir("points");
    let art = di_artifact(&dir);
    let reference = {
        let o = eval_points(&art, &dir, "0.5,-0.25\n1,1\n20,0\n", &[]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    assert_eq!(reference.lines().count(), 3, "{reference}");
    assert!(
        reference.lines().nth(2).unwrap().starts_with("outside"),
        "{reference}"
    );
    for text in [
        "\u{feff}0.5,-0.25\n1,1\n20,0\n", // a byte-order mark, 3 rows
        "\"0.5\",\"-0.25\"\n\"1\",1\n20,\"0\"\n", // quoted numbers
        "0.5;-0.25\n1;1\n20;0\n",         // `;`
        "0.5 -0.25\n1\t1\n  20   0\n",    // spaces and tabs
        "0.5, -0.25\r\n1, 1\r\n20, 0\r\n\r\n", // CRLF, a trailing blank row
    ] {
        let o = eval_points(&art, &dir, text, &[]);
        assert!(o.status.success(), "{text:?}: {}", stderr(&o));
        assert_eq!(stdout(&o), reference, "{text:?}");
    }
    // A header (every entry text, or declared): echoed as the output's first row.
    let with_header = format!("status,u1\n{reference}");
    for (text, extra) in [
        ("\u{feff}x1,x2\n0.5,-0.25\n1,1\n20,0\n", &[][..]),
        ("\"x1\";\"x2\"\n0.5;-0.25\n1;1\n20;0\n", &[][..]),
        ("1,2\n0.5,-0.25\n1,1\n20,0\n", &["--header"][..]),
    ] {
        let o = eval_points(&art, &dir, text, extra);
        assert!(o.status.success(), "{text:?}: {}", stderr(&o));
        assert_eq!(stdout(&o), with_header, "{text:?}");
    }
}

#[test]
fn points_files_that_cannot_be_read_exactly_are_errors_naming_row_and_column() {
    let dir = temp_dir("points-bad");
    let art = di_artifact(&dir);
    for (text, says) in [
        // A first row that does not parse is not taken for a header.
        (
            "0.5,abc\n1,1\n",
            "row 1, column 2: `abc` is not a number, but other entries",
        ),
        ("0.5,-0.25\n1,x\n", "row 2, column 2: `x` is not a number"),
        ("0,0\n\n1,1\n", "row 2: the row is empty"),
        (
            "0;0\n1,5;1\n",
            "row 2, column 1: `1,5` is not a number (a decimal comma",
        ),
        (
            "0 0\n1,1\n",
            "row 2, column 1: `1,1` is not a number (this file is not separated by `,`",
        ),
        (
            "0,0\n\"1,1\n",
            "row 2, column 1: a quote that is not closed",
        ),
        ("0,0\n1\n", "row 2: 1 entries, expected 2"),
        (
            "a,b,c\n0,0\n",
            "row 1: the header has 3 entries, expected 2",
        ),
        ("", "row 1: the file has no rows"),
    ] {
        let o = eval_points(&art, &dir, text, &[]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{text:?}: {e}");
        assert!(
            e.contains("points.csv ") && e.contains(says),
            "{text:?}: {e}"
        );
        assert!(o.stdout.is_empty(), "{text:?}: no partial output");
    }
    // --header needs --points.
    let o = run(&["eval", &art, "0", "0", "--header"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--header describes the points file"),
        "{}",
        stderr(&o)
    );
}

// ---- 3. artifacts that prove what they are ----------------------------------------------

/// One edit of a synthesised artifact, and the part the refusal must name.
struct Edit {
    what: &'static str,
    edit: fn(&mut serde_json::Value),
    says: &'static str,
}

const EDITS: [Edit; 7] = [
    Edit {
        what: "domain",
        edit: |d| d["domain"]["min"] = serde_json::json!([9.0, 9.0]),
        says: "`domain` changed",
    },
    Edit {
        what: "law",
        edit: |d| d["tree"]["laws"][0]["offset"][0] = 0.5.into(),
        says: "`tree` changed",
    },
    Edit {
        what: "region-law",
        edit: |d| d["regions"][0]["law"]["gain"][0][0] = 1e308.into(),
        says: "`regions` changed",
    },
    Edit {
        what: "region-deleted",
        edit: |d| {
            d["regions"].as_array_mut().unwrap().pop();
        },
        says: "`regions` changed",
    },
    Edit {
        what: "content-hash",
        edit: |d| d["content_hash"]["tree"] = "fnv1a64:0000000000000000".into(),
        says: "`tree` changed",
    },
    Edit {
        what: "problem",
        edit: |d| d["problem"]["horizon"] = 3.into(),
        says: "`problem` changed",
    },
    Edit {
        what: "problem-hash",
        edit: |d| d["problem_hash"] = "fnv1a64:0000000000000000".into(),
        says: "`problem` changed",
    },
];

/// Every consumer — `info`, `eval`, `verify`, `emit-c`, `convert`, `plot` and the build-script
/// builder (the macro: `tessera-macros`' `an_edited_artifact_is_a_compile_error_naming_what_changed`)
/// — refuses an artifact edited after synthesis, JSON or CBOR, with exit 2 and a message
/// naming the part that changed; nothing is written. Before the content hash, `eval` and
/// `verify` trusted an edited domain (verify PASSED with 0 states compared) and `emit-c`
/// emitted an edited law.
#[test]
fn an_edited_artifact_is_refused_by_every_consumer_naming_what_changed() {
    let dir = temp_dir("edited");
    let good = di_artifact(&dir);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    // The untouched file passes every consumer, so the refusals below are the edits'.
    for args in [
        vec!["info", good.as_str()],
        vec!["eval", good.as_str(), "0.5", "-0.5"],
    ] {
        let o = run(&args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    for Edit { what, edit, says } in EDITS {
        let mut edited = doc.clone();
        edit(&mut edited);
        let json = dir.join(format!("{what}.json"));
        std::fs::write(&json, serde_json::to_string_pretty(&edited).unwrap()).unwrap();
        let mut bytes = Vec::new();
        ciborium::into_writer(&edited, &mut bytes).unwrap();
        let cbor = dir.join(format!("{what}.cbor"));
        std::fs::write(&cbor, bytes).unwrap();
        for file in [json, cbor] {
            let f = file.to_str().unwrap();
            let out = dir.join(format!("out-{what}"));
            let o_dir = out.to_str().unwrap();
            let o_json = out.join("x.json");
            let o_svg = out.join("x.svg");
            for args in [
                vec!["info", f],
                vec!["eval", f, "5", "-1"],
                vec!["verify", f, "--samples", "20"],
                vec!["emit-c", f, "-o", o_dir],
                vec!["convert", f, "-o", o_json.to_str().unwrap()],
                vec!["plot", f, "-o", o_svg.to_str().unwrap()],
            ] {
                let o = run(&args);
                let e = stderr(&o);
                assert_eq!(o.status.code(), Some(2), "{what}: {args:?}: {e}");
                assert!(
                    e.contains(
                        "artifact content hash mismatch: the file was edited after synthesis"
                    ) && e.contains(says)
                        && e.contains("re-run `tessera synth`"),
                    "{what}: {args:?}: {e}"
                );
                assert!(stdout(&o).is_empty(), "{what}: {args:?}: {}", stdout(&o));
            }
            assert!(!out.exists(), "{what}: a consumer wrote {}", out.display());
            let e = tessera::emit::rust::Builder::new()
                .artifact(&file)
                .out_dir(dir.join("builder"))
                .emit_rerun_if_changed(false)
                .compile()
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("content hash mismatch") && e.contains(says),
                "{what}: {e}"
            );
            assert!(!dir.join("builder").exists());
        }
    }
}

/// A load names every part that changed, and the content hash is the same for the JSON and the
/// CBOR of one artifact (it is over the numbers, not the text), so `convert` keeps it valid.
#[test]
fn the_content_hash_names_every_changed_part_and_does_not_depend_on_the_encoding() {
    let problem = tessera::problem::parse_toml(&problem_text("di", 2)).unwrap();
    let a = tessera::synth::synthesize(&problem, &Default::default()).unwrap();
    assert_eq!(a.content_hash, a.compute_content_hash(), "synth seals");
    let json = a.to_json();
    let cbor = a.to_cbor();
    assert_eq!(Artifact::from_json(&json).unwrap(), a);
    assert_eq!(Artifact::from_cbor(&cbor).unwrap(), a);
    // Byte-identical on every run.
    let again = tessera::synth::synthesize(&problem, &Default::default()).unwrap();
    assert_eq!(again.to_json(), json);

    let mut doc: serde_json::Value = serde_json::from_str(&json).unwrap();
    doc["domain"]["max"][0] = 11.0.into();
    doc["solver"]["tolerances"]["contain"] = 1.0.into();
    let e = Artifact::from_json(&doc.to_string()).unwrap_err();
    match &e {
        tessera::artifact::ArtifactError::ContentHash { parts, .. } => {
            assert_eq!(parts, &["domain".to_string(), "solver".to_string()], "{e}")
        }
        other => panic!("{other}"),
    }
    let e = e.to_string();
    assert!(
        e.contains("`domain` changed") && e.contains("`solver` changed"),
        "{e}"
    );
}

/// `verify` recomputes the domain from the problem: an artifact whose domain was changed and
/// whose hashes were then recomputed (so every load accepts it) still fails verification, with
/// both boxes named. Before, `verify` PASSED such an artifact with 30 (or 0) states compared.
#[test]
fn verify_fails_when_the_domain_is_not_the_problems_box_even_with_a_valid_hash() {
    let dir = temp_dir("verify-domain");
    let problem = tessera::problem::parse_toml(&problem_text("di", 2)).unwrap();
    let a = tessera::synth::synthesize(&problem, &Default::default()).unwrap();
    for (what, min, max) in [
        ("shrunk", [-1.0, -1.0], [1.0, 1.0]),
        ("moved", [9.0, 9.0], [10.0, 10.0]),
        ("flat", [10.0, 10.0], [10.0, 10.0]),
    ] {
        let mut b = a.clone();
        b.domain.min = min.to_vec();
        b.domain.max = max.to_vec();
        let path = dir.join(format!("{what}.json"));
        // `to_json` seals: the file proves this (edited) content.
        std::fs::write(&path, b.to_json()).unwrap();
        let f = path.to_str().unwrap();
        assert!(
            run(&["info", f]).status.success(),
            "{what}: the hash is valid"
        );
        let o = run(&["verify", f, "--samples", "50"]);
        let (out, e) = (stdout(&o), stderr(&o));
        assert_eq!(o.status.code(), Some(1), "{what}: {out}{e}");
        assert!(
            e.contains("verification failed: the artifact's domain")
                && e.contains(
                    "is not the problem's parameter box (min [-10.0, -10.0], max [10.0, 10.0])"
                )
                && e.contains(&format!("{min:?}")),
            "{what}: {out}{e}"
        );
    }
}

// ---- 8. messages that are right -----------------------------------------------------------

/// Synthesises problem text `text` (written as `file`) and returns the error line.
fn synth_error(dir: &Path, file: &str, text: &str) -> String {
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    let o = run(&[
        "synth",
        path.to_str().unwrap(),
        "-o",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{file}: {}", stderr(&o));
    assert!(!dir.join("out").exists(), "{file}: an artifact was written");
    stderr(&o)
}

/// q or r = 1e308 and bounds of ±1e308 are refused at the field, before any eigenvalue or box
/// width is computed, with the number in short form. Before: "smallest eigenvalue NaN", and
/// "leave no room" with two 309-digit integers.
#[test]
fn overflowing_numbers_are_refused_at_their_field_in_short_form() {
    let dir = temp_dir("overflow");
    let base = problem_text("di", 2);
    for (file, from, to, field, number) in [
        (
            "q.toml",
            "q = [1, 1]",
            "q = [1e308, 1]",
            "cost.q[0]",
            "1e308",
        ),
        ("r.toml", "r = [1]", "r = [1e308]", "cost.r[0]", "1e308"),
        (
            "xmin.toml",
            "x_min = [-10, -10]\nx_max = [10, 10]\nu_min",
            "x_min = [-1e308, -1e308]\nx_max = [1e308, 1e308]\nu_min",
            "constraints.x_min[0]",
            "-1e308",
        ),
        (
            "domain.toml",
            "[domain]\nx_min = [-10, -10]\nx_max = [10, 10]",
            "[domain]\nx_min = [-1e308, -10]\nx_max = [1e308, 10]",
            "domain.x_min[0]",
            "-1e308",
        ),
    ] {
        let text = base.replace(from, to);
        assert_ne!(text, base, "{file}: the edit applies");
        let e = synth_error(&dir, file, &text);
        assert!(
            e.contains(&format!("{field}: {number} is too large"))
                && e.contains("at most 1e150")
                && e.contains("fix:"),
            "{file}: {e}"
        );
        assert!(
            !e.contains("NaN") && !e.contains("0000000000"),
            "{file}: {e}"
        );
    }
}

/// JSON problem files: the error at the full path of the offending value (`system.A[0][1]`,
/// not `A`), a duplicate key at that key (not at the key read before it), a top-level array or
/// string named as such, and a byte-order mark skipped (as in TOML files).
#[test]
fn json_problem_errors_name_the_full_path_and_the_real_cause() {
    let dir = temp_dir("json-messages");
    let good = problem_text("di", 2);
    let spec: serde_json::Value = {
        let p = tessera::problem::parse_toml(&good).unwrap();
        serde_json::to_value(&p.spec).unwrap()
    };
    let text = serde_json::to_string_pretty(&spec).unwrap();
    assert!(
        text.contains("\"A\": [\n      [\n        1.0,\n        1.0"),
        "{text}"
    );

    let bad_a = text.replacen(
        "        1.0,\n        1.0",
        "        1.0,\n        \"one\"",
        1,
    );
    let e = synth_error(&dir, "a.json", &bad_a);
    assert!(
        e.contains("a.json: system.A[0][1]: JSON error at line"),
        "{e}"
    );

    // `horizon` twice, the second after a nested table: before, reported at that table's last
    // key (`u_max`).
    let dup = r#"{"name": "di", "kind": "cftoc", "horizon": 2,
"constraints": {"u_min": [-1], "u_max": [1]}, "horizon": 3}"#;
    let e = synth_error(&dir, "dup.json", dup);
    assert!(
        e.contains("dup.json: horizon: JSON error at line 2")
            && e.contains("duplicate field `horizon`")
            && e.contains("fix: give the key once"),
        "{e}"
    );
    let nested = text.replacen("\"q\": [", "\"r\": [1.0],\n    \"q\": [", 1);
    let e = synth_error(&dir, "dup-nested.json", &nested);
    assert!(
        e.contains("cost.r: JSON error") && e.contains("duplicate field `r`"),
        "{e}"
    );

    for (file, body, found) in [
        (
            "array.json",
            format!("[{text}]"),
            "found an array at the top level",
        ),
        (
            "string.json",
            "\"di\"".to_string(),
            "found a string at the top level",
        ),
        (
            "number.json",
            "3".to_string(),
            "found a number at the top level",
        ),
    ] {
        let e = synth_error(&dir, file, &body);
        assert!(
            e.contains(&format!(
                "{file}: (file): a problem file is one JSON object"
            )) && e.contains(found),
            "{file}: {e}"
        );
    }

    // A byte-order mark is skipped: the same artifact as without.
    let plain = dir.join("di.json");
    std::fs::write(&plain, &text).unwrap();
    let bom = dir.join("bom").join("di.json");
    std::fs::create_dir_all(bom.parent().unwrap()).unwrap();
    std::fs::write(&bom, format!("\u{feff}{text}")).unwrap();
    for (file, out) in [(&plain, dir.join("o1")), (&bom, dir.join("o2"))] {
        let o = run(&[
            "synth",
            file.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(
        std::fs::read(dir.join("o1/di.json")).unwrap(),
        std::fs::read(dir.join("o2/di.json")).unwrap()
    );
}

// ---- 6. bounded work with feedback ---------------------------------------------------------

/// A CFTOC with 50 states, 2 inputs and horizon 30: its first region alone (3 120 constraint
/// rows, an LP each) takes minutes.
fn large_problem(dir: &Path) -> String {
    let n = 50;
    let rows = |f: &dyn Fn(usize, usize) -> f64, r: usize, c: usize| -> String {
        let rows: Vec<String> = (0..r)
            .map(|i| {
                let row: Vec<String> = (0..c).map(|j| format!("{:?}", f(i, j))).collect();
                format!("[{}]", row.join(", "))
            })
            .collect();
        format!("[{}]", rows.join(", "))
    };
    let a = rows(
        &|i, j| match j {
            _ if j == i => 0.95,
            _ if j == i + 1 => 0.05,
            _ => 0.0,
        },
        n,
        n,
    );
    let b = rows(&|i, j| ((i * 7 + j * 3) % 11) as f64 / 10.0 - 0.5, n, 2);
    let ones = |k: usize, v: f64| format!("[{}]", vec![format!("{v:?}"); k].join(", "));
    let text = format!(
        "name = \"large\"\nhorizon = 30\n[system]\nA = {a}\nB = {b}\n[cost]\nq = {}\nr = {}\n\
         [constraints]\nx_min = {}\nx_max = {}\nu_min = {}\nu_max = {}\n",
        ones(n, 1.0),
        ones(2, 1.0),
        ones(n, -10.0),
        ones(n, 10.0),
        ones(2, -1.0),
        ones(2, 1.0),
    );
    let path = dir.join("large.toml");
    std::fs::write(&path, text).unwrap();
    path.to_string_lossy().into_owned()
}

/// A long synthesis reports progress on stderr although stderr is a pipe here (plain lines,
/// the first once the run has taken a second), saying what it is doing. Before, nothing was
/// printed for 200 s unless stdout was a terminal. The test reads lines until the first
/// progress line, then stops the run; it does not time anything (the 120 s is a safety net).
#[test]
fn a_long_synthesis_reports_progress_on_a_pipe() {
    use std::io::BufRead;
    let dir = temp_dir("progress");
    let problem = large_problem(&dir);
    let mut child = Command::new(BIN)
        .args(["synth", &problem, "-o", dir.join("out").to_str().unwrap()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (send, receive) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stderr).lines() {
            if send.send(line.unwrap_or_default()).is_err() {
                break;
            }
        }
    });
    let first = receive.recv_timeout(Duration::from_secs(120));
    child.kill().ok();
    child.wait().ok();
    let first = first.expect("no progress line within 120 s");
    assert!(
        first.starts_with("progress: ")
            && first.contains(" s: first region: classifying its 3120 constraint rows"),
        "{first}"
    );
}

/// `--region-limit` stops the run as soon as one region more than the limit is known, also in
/// the middle of a wave: with limit 1 at the second region. Before, only after the whole wave
/// (5 regions for the double integrators).
#[test]
fn the_region_limit_stops_at_the_first_region_beyond_it() {
    let dir = temp_dir("region-limit");
    for horizon in [2, 10] {
        let problem = write_problem(&dir, &format!("di{horizon}.toml"), "di", horizon);
        let o = run(&[
            "synth",
            &problem,
            "-o",
            dir.join("out").to_str().unwrap(),
            "--region-limit",
            "1",
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(
                "region limit 1 reached (2 regions found so far); raise it with --region-limit"
            ),
            "{}",
            stderr(&o)
        );
    }
}

/// Integration steps and logged states are bounded with the field and the fix named:
/// `max_step = 1e-12` hung; so would a 1e-12 `log_interval`.
#[test]
fn simulation_step_counts_are_bounded() {
    let dir = temp_dir("sim-steps");
    let problem = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../problems/quadrotor_m1_paper_ts05.toml")
        .to_string_lossy()
        .replace('\\', "/");
    for (integration, says) in [
        (
            "max_step = 1e-12",
            "integration.max_step = 1e-12: the run would take duration / max_step = 1.500e14 RK4 sub-steps, more than 1e7; fix: max_step ≥ 1.500e-5 s",
        ),
        (
            "log_interval = 1e-12",
            "integration.log_interval = 1e-12: the run would log duration / log_interval = 1.500e14 states, more than 1e6; fix: log_interval ≥ 1.500e-4 s",
        ),
    ] {
        let text = format!(
            "name = \"steps\"\nduration = 150.0\ninitial_state = [0.1, 0, 0, 0, 0, 0]\n\
             [integration]\n{integration}\n[[controllers]]\nlabel = \"tree\"\nproblem = \"{problem}\"\n\
             evaluator = \"tree\"\ngust = \"none\"\n"
        );
        let path = dir.join("steps.toml");
        std::fs::write(&path, text).unwrap();
        let o = run(&["simulate", path.to_str().unwrap(), "-o", dir.join("out").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{integration}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{integration}: {}", stderr(&o));
    }
}

/// `verify --samples` and `--near-regions` beyond `verify::MAX_SAMPLES` are usage errors (exit
/// 2) before anything is sampled; before, they ran without bound.
#[test]
fn verification_sample_counts_are_bounded() {
    let dir = temp_dir("verify-samples");
    let art = di_artifact(&dir);
    for flag in ["--samples", "--near-regions"] {
        let o = run(&["verify", &art, flag, "1000000000000"]);
        assert_eq!(o.status.code(), Some(2), "{flag}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(&format!(
                "{flag} 1000000000000: more than 10000000 states in one run"
            )) && stderr(&o).contains("--part K/N"),
            "{flag}: {}",
            stderr(&o)
        );
    }
}

/// `--time-limit` holds also inside one long step of the solver (the large problem's first
/// region, where the solver's own clock checks are not reached): exit 2 with the limit named.
/// Before, only the solver's checks between facets enforced it. (The 120 s is a safety net,
/// not a measured bound.)
#[test]
fn the_time_limit_holds_inside_the_first_region() {
    let dir = temp_dir("time-limit");
    let problem = large_problem(&dir);
    let mut child = Command::new(BIN)
        .args(["synth", &problem, "-o", dir.join("out").to_str().unwrap()])
        .args(["--time-limit", "1", "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(120) {
            child.kill().ok();
            panic!("synth --time-limit 1 still running after 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("time limit of 1 s reached") && stderr(&o).contains("--time-limit"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.join("out/large.json").exists());
}
