//! Synthesis benchmark: wall time of `tessera::synth::synthesize` on the flagship problems and on
//! random mpQPs with fixed seeds.
//!
//! ```text
//! cargo bench -p tessera --bench synthesis                      # Markdown table on stdout
//! cargo bench -p tessera --bench synthesis -- --json out.jsonl  # plus one JSON line per problem
//! cargo bench -p tessera --bench synthesis -- --export DIR      # write the random mpQPs as JSON, exit
//! cargo bench -p tessera --bench synthesis -- --only random_p4 --repeat 3
//! ```
//!
//! Options: `--repeat K` (runs per problem, default 5), `--budget SECONDS` (stop repeating a
//! problem once its runs add up to this, default 60; at least one run), `--time-limit SECONDS`
//! (passed to the solver, default 600), `--only A,B` (problems whose name contains A or B),
//! `--problems DIR` (default: the workspace's `problems/`), `--list`, `--tree-max-regions N`
//! (build the tree only on artifacts with at most N regions; default: every artifact).
//! After the timed runs, the default search tree is built on the last artifact (without the
//! size limits, repeated as the mpQP is) and timed beside it: `tree ms` (fastest build),
//! `tree / min` (over the fastest mpQP run), its node count and worst-case multiply-adds.
//! A problem whose file is missing is reported as skipped, never a panic.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

use tessera::problem::{MpQp, Problem, ProblemKind, ProblemSpec};
use tessera::random_mpqp::{random_mpqp, random_name, to_raw_json};
use tessera::synth::{synthesize, SynthOptions};
use tessera::tree::TreeOptions;

/// Problem files, relative to the problems directory.
const FILES: &[&str] = &[
    "double_integrator_n2.toml",
    "double_integrator_n5.toml",
    "double_integrator_n10.toml",
    "double_integrator_n15.toml",
    "quadrotor_m1_torques_ts01_n4.toml",
    "quadrotor_m1_torques_ts01_n4_xN0.toml",
    "quadrotor_m1_paper_ts05_n4_xN0.toml",
];

/// Random mpQPs: (seed, nθ, n, m).
const RANDOM: &[(u64, usize, usize, usize)] = &[
    (1, 4, 5, 20),
    (2, 4, 10, 30),
    (3, 6, 15, 40),
    (4, 8, 20, 50),
    (5, 8, 30, 60),
    (4, 5, 8, 20),
    (8, 5, 8, 20),
    (1, 5, 8, 40),
    (2, 5, 8, 40),
];

/// The one place that wraps a raw mpQP into a `Problem`.
///
/// The library has no constructor for a raw mpQP built in memory, so the spec is
/// `ProblemSpec::default()`: the bench times the solver and never reads the spec (or the problem
/// hash derived from it) back. A constructor that records the matrices would replace this.
fn problem_from_mpqp(name: &str, mpqp: MpQp) -> Problem {
    Problem {
        name: name.to_string(),
        kind: ProblemKind::MpQp(mpqp),
        spec: ProblemSpec::default(),
    }
}

struct Args {
    repeat: usize,
    budget: f64,
    time_limit: f64,
    only: Vec<String>,
    problems: PathBuf,
    json: Option<PathBuf>,
    export: Option<PathBuf>,
    list: bool,
    /// Build (and time) the search tree only on artifacts with at most this many regions.
    tree_max_regions: usize,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        repeat: 5,
        budget: 60.0,
        time_limit: 600.0,
        only: Vec::new(),
        problems: Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .unwrap_or(Path::new("."))
            .join("problems"),
        json: None,
        export: None,
        list: false,
        tree_max_regions: usize::MAX,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            // `cargo bench` passes `--bench` to harness = false targets.
            "--bench" => {}
            "--repeat" => {
                args.repeat = value(&a)?
                    .parse::<usize>()
                    .map_err(|e| format!("--repeat: {e}"))?
                    .max(1)
            }
            "--budget" => args.budget = value(&a)?.parse().map_err(|e| format!("--budget: {e}"))?,
            "--time-limit" => {
                args.time_limit = value(&a)?
                    .parse()
                    .map_err(|e| format!("--time-limit: {e}"))?
            }
            "--only" => args.only.extend(
                value(&a)?
                    .split(',')
                    .filter(|s| !s.is_empty())
                    .map(String::from),
            ),
            "--problems" => args.problems = PathBuf::from(value(&a)?),
            "--json" => args.json = Some(PathBuf::from(value(&a)?)),
            "--export" => args.export = Some(PathBuf::from(value(&a)?)),
            "--list" => args.list = true,
            "--tree-max-regions" => {
                args.tree_max_regions = value(&a)?
                    .parse()
                    .map_err(|e| format!("--tree-max-regions: {e}"))?
            }
            "-h" | "--help" => {
                println!("{}", HELP);
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other:?}\n{HELP}")),
        }
    }
    Ok(args)
}

const HELP: &str = "usage: cargo bench -p tessera --bench synthesis -- [--repeat K] [--budget S] \
[--time-limit S] [--only A,B] [--problems DIR] [--json FILE|-] [--export DIR] [--list] \
[--tree-max-regions N]";

/// A benchmark problem: a file to load, or a random mpQP to build.
enum Source {
    File(PathBuf),
    Random(u64, usize, usize, usize),
}

struct Case {
    name: String,
    source: Source,
}

fn cases(args: &Args) -> Vec<Case> {
    let files = FILES.iter().map(|f| Case {
        name: f.trim_end_matches(".toml").to_string(),
        source: Source::File(args.problems.join(f)),
    });
    let random = RANDOM.iter().map(|&(s, p, n, m)| Case {
        name: random_name(s, p, n, m),
        source: Source::Random(s, p, n, m),
    });
    files
        .chain(random)
        .filter(|c| args.only.is_empty() || args.only.iter().any(|o| c.name.contains(o.as_str())))
        .collect()
}

enum Outcome {
    Skipped(String),
    Failed(String),
    Timed {
        regions: usize,
        times_ms: Vec<f64>,
        /// The search tree of the last artifact: (fastest build in ms, nodes, worst-case
        /// multiply-adds), or why it failed.
        tree: Option<Result<(f64, usize, usize), String>>,
    },
}

fn run_case(case: &Case, args: &Args) -> Outcome {
    let problem = match &case.source {
        Source::File(path) => {
            if !path.exists() {
                return Outcome::Skipped(format!("file missing: {}", path.display()));
            }
            match tessera::problem::load(path) {
                Ok(p) => p,
                Err(e) => return Outcome::Failed(format!("load: {e}")),
            }
        }
        &Source::Random(s, p, n, m) => problem_from_mpqp(&case.name, random_mpqp(s, p, n, m)),
    };
    // The timed runs solve the mpQP only (what PPOPT does); the search tree is built once
    // afterwards and timed on its own.
    let options = SynthOptions {
        progress: false,
        time_limit_seconds: Some(args.time_limit),
        skip_tree: true,
        ..SynthOptions::default()
    };
    let mut last = None;
    let mut times_ms = Vec::new();
    let mut regions = None;
    let mut spent = 0.0;
    while times_ms.len() < args.repeat && (times_ms.is_empty() || spent < args.budget) {
        let t0 = Instant::now();
        let result = synthesize(&problem, &options);
        let dt = t0.elapsed().as_secs_f64();
        let artifact = match result {
            Ok(a) => a,
            Err(e) => return Outcome::Failed(format!("synthesize: {e}")),
        };
        let r = artifact.regions.len();
        if let Some(prev) = regions {
            if prev != r {
                return Outcome::Failed(format!(
                    "region count changed between runs: {prev} then {r}"
                ));
            }
        }
        regions = Some(r);
        times_ms.push(dt * 1e3);
        spent += dt;
        last = Some(artifact);
    }
    // The default tree, without the size limits (the largest random mpQPs' law tables alone
    // exceed the default `max_bytes`): the build is what is timed.
    let tree_options = TreeOptions {
        max_nodes: usize::MAX,
        max_bytes: usize::MAX,
        ..TreeOptions::default()
    };
    // Repeated like the mpQP (`--repeat`, `--budget`), and the fastest run reported: a single
    // cold build of a small tree is several times its warm time.
    let tree = last
        .as_ref()
        .filter(|a| a.regions.len() <= args.tree_max_regions)
        .map(|a| {
            let (mut best, mut spent, mut runs) = (f64::INFINITY, 0.0, 0);
            loop {
                let t0 = Instant::now();
                let tree =
                    tessera::tree::build_tree(a, &tree_options).map_err(|e| e.to_string())?;
                let dt = t0.elapsed().as_secs_f64();
                best = best.min(dt * 1e3);
                spent += dt;
                runs += 1;
                if runs >= args.repeat || spent >= args.budget {
                    return Ok((best, tree.stats.nodes, tree.stats.worst_case_multiply_adds));
                }
            }
        });
    Outcome::Timed {
        regions: regions.unwrap_or(0),
        times_ms,
        tree,
    }
}

fn min_median(times: &[f64]) -> (f64, f64) {
    let mut t = times.to_vec();
    t.sort_by(|a, b| a.total_cmp(b));
    let n = t.len();
    let median = if n % 2 == 1 {
        t[n / 2]
    } else {
        0.5 * (t[n / 2 - 1] + t[n / 2])
    };
    (t[0], median)
}

fn export(dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    for &(s, p, n, m) in RANDOM {
        let name = random_name(s, p, n, m);
        let path = dir.join(format!("{name}.json"));
        let json = to_raw_json(&name, &random_mpqp(s, p, n, m));
        std::fs::write(&path, serde_json::to_string(&json)? + "\n")?;
        println!("{}", path.display());
    }
    Ok(())
}

#[global_allocator]
static ALLOC: tessera::SolverAllocator = tessera::SolverAllocator;

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    if let Some(dir) = &args.export {
        if let Err(e) = export(dir) {
            eprintln!("export to {}: {e}", dir.display());
            std::process::exit(1);
        }
        return;
    }
    let cases = cases(&args);
    if args.list {
        for c in &cases {
            println!("{}", c.name);
        }
        return;
    }
    let mut json_out: Option<Box<dyn Write>> = match &args.json {
        None => None,
        Some(p) if p.as_os_str() == "-" => Some(Box::new(std::io::stderr())),
        Some(p) => match std::fs::File::create(p) {
            Ok(f) => Some(Box::new(f)),
            Err(e) => {
                eprintln!("--json {}: {e}", p.display());
                std::process::exit(2);
            }
        },
    };

    println!("| problem | regions | runs | min ms | median ms | tree ms | tree / min | tree nodes | worst multiply-adds | note |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|");
    let mut failures = 0;
    for case in &cases {
        let outcome = run_case(case, &args);
        let record = match &outcome {
            Outcome::Skipped(why) => {
                println!("| {} | | | | | | | | | skipped: {why} |", case.name);
                serde_json::json!({"problem": case.name, "skipped": why})
            }
            Outcome::Failed(why) => {
                failures += 1;
                println!("| {} | | | | | | | | | error: {why} |", case.name);
                serde_json::json!({"problem": case.name, "error": why})
            }
            Outcome::Timed {
                regions,
                times_ms,
                tree,
            } => {
                let (min, median) = min_median(times_ms);
                let (tree_cells, note) = match tree {
                    Some(Ok((ms, nodes, madds))) => (
                        format!("{ms:.2} | {:.2} | {nodes} | {madds}", ms / min),
                        String::new(),
                    ),
                    Some(Err(e)) => ("- | - | - | -".to_string(), format!("tree: {e}")),
                    None => ("- | - | - | -".to_string(), String::new()),
                };
                println!(
                    "| {} | {regions} | {} | {min:.2} | {median:.2} | {tree_cells} | {note} |",
                    case.name,
                    times_ms.len()
                );
                let (tree_ms, tree_nodes, tree_madds, tree_error) = match tree {
                    Some(Ok((ms, n, m))) => (Some(*ms), Some(*n), Some(*m), None),
                    Some(Err(e)) => (None, None, None, Some(e.clone())),
                    None => (None, None, None, None),
                };
                serde_json::json!({
                    "problem": case.name, "regions": regions, "runs": times_ms.len(),
                    "min_ms": min, "median_ms": median, "times_ms": times_ms,
                    "tree_ms": tree_ms, "tree_nodes": tree_nodes,
                    "tree_worst_multiply_adds": tree_madds, "tree_error": tree_error,
                })
            }
        };
        if let Some(out) = json_out.as_mut() {
            let _ = writeln!(out, "{record}");
            let _ = out.flush();
        }
    }
    // Exits 0 even with failed problems (the table says which); `--strict`-like behaviour can
    // come later. Report the count on stderr so scripts can see it.
    if failures > 0 {
        eprintln!("{failures} problem(s) failed");
    }
}
