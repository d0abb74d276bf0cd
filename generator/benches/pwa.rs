//! PWA synthesis benchmark: wall time of `tessera::pwa::solve_pwa` (enumeration with prefix
//! pruning, one mpQP per feasible sequence, dominance pruning) and its throughput, with the
//! scaling in the number of modes M and the horizon N.
//!
//! ```text
//! cargo bench -p tessera --bench pwa                        # Markdown table on stdout
//! cargo bench -p tessera --bench pwa -- --only two_mode      # cases whose name contains it
//! cargo bench -p tessera --bench pwa -- --repeat 3 --budget 30 --json out.jsonl
//! ```
//!
//! Cases: the two-mode benchmark (`problems/pwa_two_mode_n3.toml` with N = 2…6: scaling in N
//! at M = 2) and the quadrotor built in memory by `tessera::model::quadrotor` (torques inputs,
//! yaw-rate scheduling, Ts = 0.5, x(N) = 0): M = 1, 3, 5 at N = 4 (scaling in M) and M = 3 at
//! N = 2, 3 (scaling in N). Per case: sequences M^N, pruned by prefix, feasible, regions before
//! and after dominance pruning, the median time, feasible sequences solved per second and
//! regions (before pruning) found per second. Options: `--repeat K` (default 3), `--budget S`
//! (stop repeating a case once its runs add up to S seconds, default 60; at least one run),
//! `--only A,B`, `--json FILE` (one JSON line per case; `-` = stdout), `--list`.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use tessera::model::quadrotor::{self, Inputs, QuadrotorOptions, Scheduling};
use tessera::problem::{parse_toml, Cftoc, ProblemKind};
use tessera::pwa::solve_pwa;
use tessera::solver::SolverOptions;

struct Args {
    repeat: usize,
    budget: f64,
    only: Vec<String>,
    json: Option<String>,
    list: bool,
}

const HELP: &str = "usage: cargo bench -p tessera --bench pwa -- [--repeat K] [--budget S] \
[--only A,B] [--json FILE|-] [--list]";

fn parse_args() -> Result<Args, String> {
    let mut args = Args {
        repeat: 3,
        budget: 60.0,
        only: Vec::new(),
        json: None,
        list: false,
    };
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        let mut value = |name: &str| it.next().ok_or(format!("{name} needs a value"));
        match a.as_str() {
            "--bench" => {}
            "--repeat" => {
                args.repeat = value(&a)?
                    .parse::<usize>()
                    .map_err(|e| format!("--repeat: {e}"))?
                    .max(1)
            }
            "--budget" => args.budget = value(&a)?.parse().map_err(|e| format!("--budget: {e}"))?,
            "--only" => args.only.extend(
                value(&a)?
                    .split(',')
                    .filter(|s| !s.is_empty())
                    .map(String::from),
            ),
            "--json" => args.json = Some(value(&a)?),
            "--list" => args.list = true,
            "-h" | "--help" => {
                println!("{HELP}");
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other:?}\n{HELP}")),
        }
    }
    Ok(args)
}

enum Source {
    TwoMode(usize),
    Quadrotor { modes: usize, horizon: usize },
}

fn name(s: &Source) -> String {
    match s {
        Source::TwoMode(n) => format!("two_mode_m2_n{n}"),
        Source::Quadrotor { modes, horizon } => {
            format!("quadrotor_torques_yaw_m{modes}_n{horizon}")
        }
    }
}

fn load(s: &Source) -> Result<Cftoc, String> {
    let text = match s {
        Source::TwoMode(n) => {
            let path =
                Path::new(env!("CARGO_MANIFEST_DIR")).join("../problems/pwa_two_mode_n3.toml");
            std::fs::read_to_string(&path)
                .map_err(|e| format!("{}: {e}", path.display()))?
                .replace("horizon = 3", &format!("horizon = {n}"))
        }
        &Source::Quadrotor { modes, horizon } => {
            let o = QuadrotorOptions {
                name: name(s),
                modes,
                horizon,
                inputs: Inputs::Torques,
                scheduling: Scheduling::YawRate,
                ..QuadrotorOptions::default()
            };
            quadrotor::build(&o, "bench")
                .and_then(|b| b.to_toml())
                .map_err(|e| e.to_string())?
        }
    };
    match parse_toml(&text).map_err(|e| e.to_string())?.kind {
        ProblemKind::Cftoc(c) => Ok(c),
        ProblemKind::MpQp(_) => Err("not a CFTOC".into()),
    }
}

#[global_allocator]
static ALLOC: tessera::SolverAllocator = tessera::SolverAllocator;

fn main() {
    let args = match parse_args() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    let sources: Vec<Source> = (2..=6)
        .map(Source::TwoMode)
        .chain([1, 3, 5].map(|modes| Source::Quadrotor { modes, horizon: 4 }))
        .chain([2, 3].map(|horizon| Source::Quadrotor { modes: 3, horizon }))
        .filter(|s| args.only.is_empty() || args.only.iter().any(|o| name(s).contains(o.as_str())))
        .collect();
    if args.list {
        for s in &sources {
            println!("{}", name(s));
        }
        return;
    }
    let mut json: Option<Box<dyn Write>> = match args.json.as_deref() {
        None => None,
        Some("-") => Some(Box::new(std::io::stdout())),
        Some(p) => match std::fs::File::create(p) {
            Ok(f) => Some(Box::new(f)),
            Err(e) => {
                eprintln!("error: cannot create {p}: {e}");
                std::process::exit(2);
            }
        },
    };
    println!(
        "threads: {} (rayon); repeat {}, budget {} s",
        rayon::current_num_threads(),
        args.repeat,
        args.budget
    );
    println!("| case | M | N | sequences | pruned | feasible | regions before | after | median s | sequences/s | regions/s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for s in &sources {
        let n = name(s);
        let c = match load(s) {
            Ok(c) => c,
            Err(e) => {
                println!("| {n} | skipped: {e} |");
                continue;
            }
        };
        let options = SolverOptions::default();
        let mut times = Vec::new();
        let mut spent = 0.0;
        let mut last = None;
        while times.len() < args.repeat && (times.is_empty() || spent < args.budget) {
            let t0 = Instant::now();
            let r = solve_pwa(&c, &options);
            let dt = t0.elapsed().as_secs_f64();
            match r {
                Ok(sol) => last = Some(sol.report),
                Err(e) => {
                    println!("| {n} | failed: {e} |");
                    break;
                }
            }
            times.push(dt);
            spent += dt;
        }
        let Some(w) = last else { continue };
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let seq_rate = w.sequences_feasible as f64 / median;
        let reg_rate = w.regions_before_pruning as f64 / median;
        println!(
            "| {n} | {} | {} | {} | {} | {} | {} | {} | {median:.3} | {seq_rate:.1} | {reg_rate:.1} |",
            w.modes,
            w.horizon,
            w.sequences_total,
            w.sequences_pruned,
            w.sequences_feasible,
            w.regions_before_pruning,
            w.regions_after_pruning
        );
        if let Some(out) = json.as_mut() {
            let line = serde_json::json!({
                "case": n, "modes": w.modes, "horizon": w.horizon,
                "sequences_total": w.sequences_total, "sequences_pruned": w.sequences_pruned,
                "sequences_infeasible": w.sequences_infeasible,
                "sequences_feasible": w.sequences_feasible,
                "regions_before_pruning": w.regions_before_pruning,
                "regions_after_pruning": w.regions_after_pruning,
                "times_s": times, "median_s": median,
                "sequences_per_s": seq_rate, "regions_per_s": reg_rate,
            });
            let _ = writeln!(out, "{line}");
        }
    }
}
