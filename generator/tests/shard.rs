//! Sharded synthesis (`tessera synth --shard K/N`, `tessera merge`) of PWA and linear problems:
//! the merged artifact is the single run's, byte for byte, whichever way the shards ran; a
//! merge refuses parts that do not make one run, naming what is wrong; a rerun skips the parts
//! that are there.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_tessera");

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

fn tessera(args: &[&str]) -> std::process::Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = tessera(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A fresh scratch directory for `name`.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tessera-shard-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The parts of `problem` split `n` ways in `dir` (one process after the other).
fn shards(problem: &Path, n: usize, dir: &Path) -> Vec<PathBuf> {
    (0..n)
        .map(|k| {
            ok(&[
                "synth",
                s(problem),
                "--shard",
                &format!("{k}/{n}"),
                "-o",
                s(dir),
                "--quiet",
            ]);
            let name = problem.file_stem().unwrap().to_str().unwrap();
            dir.join(format!("{name}.shard-{k}-of-{n}.cbor"))
        })
        .collect()
}

/// `tessera merge PARTS -o OUT_DIR` fails with exit code 2 and a message containing `says`,
/// writing nothing; returns the message.
fn merge_refuses(parts: &[&PathBuf], says: &str, out_dir: &Path) -> String {
    let mut args = vec!["merge", "-o", s(out_dir)];
    args.extend(parts.iter().map(|p| s(p)));
    let out = tessera(&args);
    assert_eq!(out.status.code(), Some(2), "{says}");
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(err.contains(says), "{says}: {err}");
    assert!(!out_dir.exists() || std::fs::read_dir(out_dir).unwrap().next().is_none());
    err
}

#[test]
fn merged_shards_are_the_single_run_byte_for_byte() {
    let dir = scratch("same");
    for (rel, n) in [
        ("problems/pwa_two_mode_n3.toml", 3),
        ("problems/pwa_two_mode_n4.toml", 5),
    ] {
        let problem = repo(rel);
        let name = problem.file_stem().unwrap().to_str().unwrap().to_string();
        let one = dir.join("one");
        ok(&["synth", s(&problem), "-o", s(&one), "--quiet"]);
        let parts_dir = dir.join(format!("parts-{name}"));
        let parts = shards(&problem, n, &parts_dir);
        let merged = dir.join("merged");
        let mut args = vec!["merge", "-o", s(&merged), "--quiet"];
        // In any order.
        args.extend(parts.iter().rev().map(|p| s(p)));
        ok(&args);
        let a = std::fs::read(one.join(format!("{name}.json"))).unwrap();
        let b = std::fs::read(merged.join(format!("{name}.json"))).unwrap();
        assert!(
            a == b,
            "{name}: the merged artifact differs from the single run's"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shards_run_with_xargs_as_docs_scale_says() {
    // docs/scale.md's one-machine recipe: `seq 0 3 | xargs -P 2 -I{} tessera synth P --shard {}/4 -o DIR`.
    let dir = scratch("xargs");
    let problem = repo("problems/pwa_two_mode_n4.toml");
    let parts = dir.join("parts");
    let status = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "seq 0 3 | xargs -P 2 -I{{}} '{BIN}' synth '{}' --shard {{}}/4 -o '{}' --quiet",
            s(&problem),
            s(&parts)
        ))
        .status()
        .unwrap();
    assert!(status.success());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&parts)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert_eq!(files.len(), 4, "{files:?}");
    let mut args = vec!["merge", "-o", s(&dir), "--quiet", "--format", "cbor"];
    args.extend(files.iter().map(|p| s(p)));
    ok(&args);
    ok(&[
        "synth",
        s(&problem),
        "-o",
        s(&dir.join("one")),
        "--quiet",
        "--format",
        "cbor",
    ]);
    assert!(
        std::fs::read(dir.join("pwa_two_mode_n4.cbor")).unwrap()
            == std::fs::read(dir.join("one/pwa_two_mode_n4.cbor")).unwrap()
    );
    // A rerun redoes nothing that is there: every part is skipped.
    let out = ok(&["synth", s(&problem), "--shard", "2/4", "-o", s(&parts)]);
    assert!(out.contains("done already, skipped"), "{out}");
    // ... unless it ran with other options.
    let out = ok(&[
        "synth",
        s(&problem),
        "--shard",
        "2/4",
        "-o",
        s(&parts),
        "--region-limit",
        "100000",
    ]);
    assert!(out.contains("shard 2/4"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn merge_refuses_parts_that_do_not_make_one_run() {
    let dir = scratch("refuse");
    let n3 = shards(&repo("problems/pwa_two_mode_n3.toml"), 3, &dir.join("a"));
    let n4 = shards(&repo("problems/pwa_two_mode_n4.toml"), 3, &dir.join("b"));
    let two_way = shards(&repo("problems/pwa_two_mode_n3.toml"), 2, &dir.join("c"));
    let limited = dir.join("d");
    ok(&[
        "synth",
        s(&repo("problems/pwa_two_mode_n3.toml")),
        "--shard",
        "2/3",
        "-o",
        s(&limited),
        "--quiet",
        "--time-limit",
        "500",
    ]);
    let limited = limited.join("pwa_two_mode_n3.shard-2-of-3.cbor");
    let junk = dir.join("junk.cbor");
    std::fs::write(&junk, b"not a part").unwrap();
    let out_dir = dir.join("out");
    for (parts, says) in [
        (vec![&n3[0], &n3[1]], "shard(s) 2/3 missing"),
        (
            vec![&n3[0], &n3[1], &n3[1], &n3[2]],
            "shard 1/3 is given twice",
        ),
        (
            vec![&n3[0], &n3[1], &n4[2]],
            "every part must come from the same problem",
        ),
        (vec![&n3[0], &n3[1], &two_way[1]], "split 2 ways"),
        (vec![&n3[0], &n3[1], &limited], "other solver options"),
        (vec![&n3[0], &junk], "not a shard part file"),
    ] {
        merge_refuses(&parts, says, &out_dir);
    }
    for bad in ["3/3", "1", "a/b", "0/0"] {
        let out = tessera(&[
            "synth",
            s(&repo("problems/pwa_two_mode_n3.toml")),
            "--shard",
            bad,
            "-o",
            s(&dir),
        ]);
        assert_eq!(out.status.code(), Some(2), "{bad}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("expected K/N"),
            "{bad}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shards_run_as_tasks_of_a_local_dask_cluster() {
    // docs/recipes/dask_shards.py on a cluster it starts on 127.0.0.1 (`.ci/run` installs
    // dask and distributed with pip).
    let has_dask = Command::new("python3")
        .args(["-c", "import dask.distributed"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !has_dask {
        eprintln!(
            "SKIPPED: python3 with dask.distributed is not installed (`pip install dask \
             distributed`; .ci/run installs them)"
        );
        return;
    }
    let dir = scratch("dask");
    let problem = repo("problems/pwa_two_mode_n4.toml");
    let out = Command::new("python3")
        .arg(repo("docs/recipes/dask_shards.py"))
        .args([
            s(&problem),
            "--shards",
            "4",
            "--dir",
            s(&dir),
            "--workers",
            "2",
        ])
        .args(["--tessera", BIN, "--merge-args", "--quiet"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("4 shards done"));
    ok(&["synth", s(&problem), "-o", s(&dir.join("one")), "--quiet"]);
    assert!(
        std::fs::read(dir.join("pwa_two_mode_n4.json")).unwrap()
            == std::fs::read(dir.join("one/pwa_two_mode_n4.json")).unwrap(),
        "the Dask run's artifact differs from the single run's"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_papers_m3_merged_from_shards_is_the_single_run() {
    // The paper's M = 3 with the gust measured (81 mode sequences, 14 971 regions), without
    // the search forest, which depends on the regions alone (the same code builds it).
    let dir = scratch("m3");
    let problem = repo("problems/quadrotor_m3_paper_ts05_wind.toml");
    let one = dir.join("one");
    ok(&[
        "synth",
        s(&problem),
        "-o",
        s(&one),
        "--quiet",
        "--no-tree",
        "--format",
        "cbor",
    ]);
    let parts = shards(&problem, 2, &dir.join("parts"));
    let mut args = vec![
        "merge",
        "-o",
        s(&dir),
        "--quiet",
        "--no-tree",
        "--format",
        "cbor",
    ];
    args.extend(parts.iter().map(|p| s(p)));
    ok(&args);
    let name = "quadrotor_m3_paper_ts05_wind.cbor";
    assert!(
        std::fs::read(one.join(name)).unwrap() == std::fs::read(dir.join(name)).unwrap(),
        "the merged M = 3 differs from the single run's"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_killed_shard_leaves_no_part() {
    // Parts are written to a temporary file and renamed into place when complete, so a shard
    // killed while it solves (or writes) leaves nothing under a part's name.
    let dir = scratch("killed");
    let problem = repo("problems/quadrotor_m3_paper_ts05_wind.toml");
    let mut child = Command::new(BIN)
        .args([
            "synth",
            s(&problem),
            "--shard",
            "0/2",
            "-o",
            s(&dir),
            "--quiet",
        ])
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(2));
    let _ = child.kill();
    let _ = child.wait();
    let parts: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.to_string_lossy().ends_with(".cbor"))
        .collect();
    assert!(parts.is_empty(), "a killed shard left {parts:?}");
    let out = tessera(&[
        "merge",
        s(&dir.join("quadrotor_m3_paper_ts05_wind.shard-0-of-2.cbor")),
        "-o",
        s(&dir),
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read part"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A random mpQP (θ ∈ R⁴, 626 regions) written as a raw mpQP JSON problem file in `dir`.
fn random_problem(dir: &Path) -> PathBuf {
    let (seed, ntheta, n, m) = (2, 4, 10, 30);
    let name = tessera::random_mpqp::random_name(seed, ntheta, n, m);
    let mpqp = tessera::random_mpqp::random_mpqp(seed, ntheta, n, m);
    let path = dir.join(format!("{name}.json"));
    std::fs::write(
        &path,
        serde_json::to_string(&tessera::random_mpqp::to_raw_json(&name, &mpqp)).unwrap(),
    )
    .unwrap();
    path
}

/// Regions in a part file.
fn part_regions(path: &Path) -> usize {
    tessera::shard::read_part(path).unwrap().1.regions()
}

/// Splits `problem` 1 … `max_n` ways, merges, and asserts that every merge is the single run
/// byte for byte; also that the shards split the work (some hold less than the whole, and the
/// parts' regions add up to at least the whole, the cuts' regions counted twice).
fn assert_linear_merges_are_the_single_run(
    problem: &Path,
    max_n: usize,
    extra: &[&str],
    dir: &Path,
) {
    let name = problem.file_stem().unwrap().to_str().unwrap().to_string();
    let one = dir.join(format!("one-{name}"));
    let mut args = vec!["synth", s(problem), "-o", s(&one), "--quiet"];
    args.extend_from_slice(extra);
    ok(&args);
    let single = std::fs::read(one.join(format!("{name}.json"))).unwrap();
    let total = serde_json::from_slice::<serde_json::Value>(&single).unwrap()["regions"]
        .as_array()
        .unwrap()
        .len();
    assert!(total > 20, "{name}: {total} regions, too few to split");
    for n in 1..=max_n {
        let parts = shards(problem, n, &dir.join(format!("parts-{name}-{n}")));
        let counts: Vec<usize> = parts.iter().map(|p| part_regions(p)).collect();
        assert!(
            counts.iter().sum::<usize>() >= total,
            "{name} N = {n}: {counts:?} of {total}"
        );
        // A shard may meet every region (the double integrator's regions fan out from the
        // origin, so the middle slab meets them all), but not every shard does.
        if n > 1 {
            assert!(
                counts.iter().all(|&c| c > 0) && counts.iter().any(|&c| c < total),
                "{name} N = {n}: the shards do not split the {total} regions: {counts:?}"
            );
        }
        let merged = dir.join(format!("merged-{name}-{n}"));
        let mut args = vec!["merge", "-o", s(&merged), "--quiet"];
        args.extend_from_slice(extra);
        args.extend(parts.iter().rev().map(|p| s(p)));
        ok(&args);
        let got = std::fs::read(merged.join(format!("{name}.json"))).unwrap();
        assert!(
            got == single,
            "{name}: the merge of {n} shards differs from the single run's"
        );
    }
}

#[test]
fn merged_linear_shards_are_the_single_run_byte_for_byte() {
    let dir = scratch("linear");
    // With the search tree: a CFTOC of one mode (the double integrator, 2 parameters).
    assert_linear_merges_are_the_single_run(
        &repo("problems/double_integrator_n5.toml"),
        4,
        &[],
        &dir,
    );
    // A random mpQP of 626 regions in R⁴, without the tree (built from the regions alone by
    // the same code; its checks take seconds per merge here).
    let random = random_problem(&dir);
    assert_linear_merges_are_the_single_run(&random, 4, &["--no-tree"], &dir);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn merge_refuses_linear_parts_that_do_not_make_one_run() {
    let dir = scratch("linear-refuse");
    let di = shards(
        &repo("problems/double_integrator_n5.toml"),
        3,
        &dir.join("a"),
    );
    let other = shards(
        &repo("problems/double_integrator_n2.toml"),
        3,
        &dir.join("b"),
    );
    let two_way = shards(
        &repo("problems/double_integrator_n5.toml"),
        2,
        &dir.join("c"),
    );
    let pwa = shards(&repo("problems/pwa_two_mode_n3.toml"), 3, &dir.join("d"));
    let out_dir = dir.join("out");
    for (parts, says) in [
        (vec![&di[0], &di[2]], "shard(s) 1/3 missing"),
        (
            vec![&di[0], &di[1], &di[1], &di[2]],
            "shard 1/3 is given twice",
        ),
        (
            vec![&di[0], &di[1], &other[2]],
            "every part must come from the same problem",
        ),
        (
            vec![&di[0], &di[1], &pwa[2]],
            "every part must come from the same problem",
        ),
        (vec![&di[0], &di[1], &two_way[1]], "split 2 ways"),
    ] {
        let err = merge_refuses(&parts, says, &out_dir);
        // The error names the offending part (or the missing shard).
        let named = parts.iter().any(|p| err.contains(s(p))) || err.contains("missing");
        assert!(named, "{says}: no part named in {err}");
    }
    // The parts themselves merge (the refusals above are for what was wrong, not for them).
    let mut args = vec!["merge", "-o", s(&out_dir), "--quiet"];
    args.extend(di.iter().map(|p| s(p)));
    ok(&args);
    let _ = std::fs::remove_dir_all(&dir);
}
