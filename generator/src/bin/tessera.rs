//! The `tessera` command line.
//!
//! Exit codes: 0 success, 1 verification failed, 2 usage or input error (clap's own usage errors
//! also exit with 2). Errors are printed to stderr as `error: …`.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use serde::Serialize;
use tessera::artifact::{Artifact, ArtifactFormat};
use tessera::evaluate::{self, Evaluation};
use tessera::review::LAW_EQUALITY_TOLERANCE;
use tessera::verify::{self, VerifyOptions};

#[derive(Parser)]
#[command(
    name = "tessera",
    version,
    about = "Explicit MPC synthesis by multi-parametric QP"
)]
struct Cli {
    /// Without a subcommand: the demo on the built-in quadrotor example (see `demo`).
    #[command(subcommand)]
    command: Option<Command>,
}

/// What `synth` and `merge` write, and how: the artifact's contents, tree and encoding.
#[derive(clap::Args, Clone, Debug)]
struct ArtifactArgs {
    /// Keep the full optimiser z(θ) per region, not only the first input.
    #[arg(long)]
    full_sequence: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Do not build the search tree (evaluators use the region list).
    #[arg(long)]
    no_tree: bool,
    /// Search-tree budget: largest f64 table size in bytes (default 64 MiB,
    /// `TreeOptions::max_bytes`).
    #[arg(long)]
    tree_max_bytes: Option<usize>,
    /// Search-tree node budget per region (default 8, `TreeOptions::nodes_per_region`): the
    /// tree stops splitting there, and its last leaves hold several candidates. More
    /// nodes, fewer checks per evaluation.
    #[arg(long)]
    tree_nodes_per_region: Option<usize>,
    /// Encoding of the artifact: `json` (readable, diffable) or `cbor` (compact and fast
    /// to load, for large PWA controllers; `tessera convert` turns one into the other).
    #[arg(long, default_value = "json", value_parser = parse_format)]
    format: ArtifactFormat,
}

#[derive(Subcommand)]
enum Command {
    /// Solve a problem file and write DIR/<name>.json (or .cbor with `--format cbor`).
    Synth {
        /// Problem file (.toml or .json).
        problem: PathBuf,
        /// Output directory (created if missing).
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// Stop with an error after this many seconds.
        #[arg(long, allow_negative_numbers = true)]
        time_limit: Option<f64>,
        /// Stop with an error after this many regions.
        #[arg(long)]
        region_limit: Option<usize>,
        #[command(flatten)]
        artifact: ArtifactArgs,
        /// Solve only shard K of N (0-based) and write DIR/<name>.shard-K-of-N.cbor for
        /// `tessera merge`: of a PWA problem, every N-th mode sequence; of a linear problem (an
        /// mpQP, a CFTOC of one mode), the regions meeting slab K of N of the feasible
        /// parameter set. Skipped when that part is there already (docs/scale.md).
        #[arg(long, value_name = "K/N")]
        shard: Option<tessera::shard::ShardSpec>,
    },
    /// Merge the parts of a sharded synthesis into the artifact one process would have
    /// written, byte for byte (with its search tree unless --no-tree).
    Merge {
        /// Every part file, DIR/<name>.shard-K-of-N.cbor for K = 0 … N−1.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// Output directory (created if missing).
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        #[command(flatten)]
        artifact: ArtifactArgs,
    },
    /// Rewrite an artifact in another encoding: OUTPUT's extension (`.json` or `.cbor`) says
    /// which. The artifact is checked on the way; its contents are unchanged.
    Convert {
        artifact: PathBuf,
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
    /// Describe an artifact.
    Info {
        artifact: PathBuf,
        #[arg(long, conflicts_with = "review")]
        json: bool,
        /// The review summary instead (stable lines for snapshot tests; docs: README).
        #[arg(long)]
        review: bool,
    },
    /// Evaluate the explicit law at one state (X...) or at every row of a CSV file.
    Eval {
        artifact: PathBuf,
        /// The state, one number per entry of θ (commas also separate).
        #[arg(allow_negative_numbers = true, conflicts_with = "points")]
        x: Vec<String>,
        /// CSV file, one state per row, separated by `,`, `;` or white space; a first row
        /// with no number in it is a header (then the output starts with one too).
        #[arg(long)]
        points: Option<PathBuf>,
        /// The first row of the points file is a header, whatever it holds.
        #[arg(long)]
        header: bool,
        #[arg(long)]
        json: bool,
    },
    /// Check an artifact against the online oracle by sampling.
    Verify {
        artifact: PathBuf,
        /// The problem file; default: the problem embedded in the artifact.
        #[arg(long)]
        problem: Option<PathBuf>,
        /// Feasible random samples wanted.
        #[arg(long, default_value_t = verify::DEFAULT_SAMPLES)]
        samples: usize,
        #[arg(long, default_value_t = verify::DEFAULT_SEED)]
        seed: u64,
        /// Largest accepted |u_explicit − u_online| (absolute).
        #[arg(long, default_value_t = verify::DEFAULT_MAX_INPUT_ERROR, allow_negative_numbers = true)]
        tolerance: f64,
        /// Random samples only: skip the two samples per facet of every region (for artifacts
        /// with many regions, e.g. PWA ones, where they dominate the run time).
        #[arg(long)]
        no_facets: bool,
        /// Also this many states around randomly chosen regions (within 5 Chebyshev radii of
        /// the centre): for feasible sets that are a sliver of the domain box.
        #[arg(long, default_value_t = 0)]
        near_regions: usize,
        /// Only part K of N of the run (`--part 0/4` … `--part 3/4`): the same states as the
        /// whole run, split so that a long verification can run in pieces; the run passes when
        /// every part passes. The random samples are part 0's.
        #[arg(long, value_parser = parse_part)]
        part: Option<(usize, usize)>,
        #[arg(long)]
        json: bool,
    },
    /// The built-in quadrotor example end to end: synthesise, describe, verify (the default).
    Demo {
        /// Output directory.
        #[arg(short = 'o', long = "output", default_value = "out/demo")]
        output: PathBuf,
    },
    /// Rewrite the checked-in controllers under generated/ (artifact, Rust, C) from their problems.
    Generate {
        /// The manifest listing the controllers.
        #[arg(long, default_value = "generated/manifest.toml")]
        manifest: PathBuf,
        /// Only check; exit 1 if a file is stale.
        #[arg(long)]
        check: bool,
    },
    /// Write the artifact's search tree as C99: DIR/<name>.h and DIR/<name>.c.
    #[cfg(feature = "emit-c")]
    EmitC {
        artifact: PathBuf,
        /// Output directory (created if missing).
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// `float` tables and arithmetic instead of `double` (FPUs without double precision).
        #[arg(long)]
        float: bool,
        /// Prefix of the C names and files (default: the artifact's name as a C identifier).
        #[arg(long)]
        name: Option<String>,
    },
    /// Draw a 2-D slice of the artifact's partition as SVG or PNG (exact polygons).
    Plot {
        artifact: PathBuf,
        /// Output file, `.svg` or `.png`.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// The two entries of θ that vary, by name (default: the first two).
        #[arg(long, value_name = "NAME,NAME")]
        slice: Option<String>,
        /// Values of the other entries (default: the domain's centre).
        #[arg(long, value_name = "NAME=VALUE,...")]
        at: Option<String>,
        /// Fill: region, law, sequence, cost (the tree's multiply-adds), or an output's name.
        #[arg(long, default_value = "law")]
        color: String,
        /// Draw a 1-D cut instead of a slice: every output and the value along θ's entry NAME
        /// (over the domain, or FROM to TO), the other entries from --at.
        #[arg(long, value_name = "NAME[=FROM:TO]", conflicts_with_all = ["slice", "trajectory"])]
        line: Option<String>,
        /// Overlay the closed-loop trajectories of a `tessera simulate` CSV on the slice.
        #[arg(long, value_name = "FILE.csv")]
        trajectory: Option<PathBuf>,
        /// The CSV's columns for the slice's two axes (default: the axes' own names).
        #[arg(long, value_name = "X,Y", requires = "trajectory")]
        trajectory_columns: Option<String>,
    },
    /// Write DIR/<name>.html: one self-contained page with the artifact's summary, tree,
    /// slices, a cut, its regions and (with --verify-json) its last verification.
    Report {
        artifact: PathBuf,
        /// Output directory (created if missing).
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// The JSON that `tessera verify --json` wrote for this artifact.
        #[arg(long, value_name = "FILE.json")]
        verify_json: Option<PathBuf>,
    },
    /// Export the condensed mpQP as JSON (for PPOPT and other peers).
    Mpqp {
        problem: PathBuf,
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
    /// Closed-loop simulation of a scenario file: trajectory CSV, metrics (JSON, Markdown), plots.
    Simulate {
        /// Scenario file (scenarios/*.toml).
        scenario: PathBuf,
        /// Output directory (created if missing); artifacts are cached in DIR/artifacts.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// Skip the SVG/PNG plots.
        #[arg(long)]
        no_plots: bool,
        /// No progress on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Write a problem file from a physical model (`tessera model quadrotor --help`).
    Model {
        #[command(subcommand)]
        model: tessera::model::ModelCommand,
    },
}

/// `--format json|cbor`.
fn parse_format(text: &str) -> Result<ArtifactFormat, String> {
    ArtifactFormat::of_extension(text).ok_or_else(|| format!("`{text}`: expected `json` or `cbor`"))
}

/// `--part K/N` with 0 ≤ K < N (the same form as `--shard`).
fn parse_part(text: &str) -> Result<(usize, usize), String> {
    let part: tessera::shard::ShardSpec = text.parse()?;
    Ok((part.index, part.count))
}

/// Creates an output directory (and its parents), or says which one could not be made.
fn create_output_dir(dir: &Path) -> Result<(), Failure> {
    std::fs::create_dir_all(dir).map_err(|e| {
        input(format!(
            "cannot create output directory `{}`: {e}",
            dir.display()
        ))
    })
}

/// An error with its exit code.
struct Failure {
    code: u8,
    message: String,
}

fn input(message: impl Into<String>) -> Failure {
    Failure {
        code: 2,
        message: message.into(),
    }
}

#[global_allocator]
static ALLOC: tessera::SolverAllocator = tessera::SolverAllocator;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let command = cli.command.unwrap_or(Command::Demo {
        output: PathBuf::from("out/demo"),
    });
    let result = match command {
        Command::Demo { output } => demo(&output),
        Command::Generate { manifest, check } => generate(&manifest, check),
        Command::Synth {
            problem,
            output,
            time_limit,
            region_limit,
            artifact,
            shard,
        } => synth(
            &problem,
            &output,
            (time_limit, region_limit),
            &artifact,
            shard,
        ),
        Command::Merge {
            parts,
            output,
            artifact,
        } => merge(&parts, &output, &artifact),
        Command::Convert { artifact, output } => convert(&artifact, &output),
        Command::Info {
            artifact,
            json,
            review,
        } => {
            if review {
                load_artifact(&artifact).map(|a| print!("{}", tessera::review::summary(&a)))
            } else {
                info(&artifact, json)
            }
        }
        Command::Eval {
            artifact,
            x,
            points,
            header,
            json,
        } => eval(&artifact, &x, points.as_deref(), header, json),
        Command::Verify {
            artifact,
            problem,
            samples,
            seed,
            tolerance,
            no_facets,
            near_regions,
            part,
            json,
        } => run_verify(
            &artifact,
            problem.as_deref(),
            (samples, seed, part),
            tolerance,
            (!no_facets, near_regions),
            json,
        ),
        Command::Mpqp { problem, output } => mpqp(&problem, &output),
        Command::Plot {
            artifact,
            output,
            slice,
            at,
            color,
            line,
            trajectory,
            trajectory_columns,
        } => plot(
            &artifact,
            &output,
            PlotRequest {
                slice: slice.as_deref(),
                at: at.as_deref(),
                color: &color,
                line: line.as_deref(),
                trajectory: trajectory.as_deref(),
                trajectory_columns: trajectory_columns.as_deref(),
            },
        ),
        Command::Report {
            artifact,
            output,
            verify_json,
        } => report(&artifact, &output, verify_json.as_deref()),
        #[cfg(feature = "emit-c")]
        Command::EmitC {
            artifact,
            output,
            float,
            name,
        } => emit_c(&artifact, &output, float, name),
        Command::Simulate {
            scenario,
            output,
            no_plots,
            quiet,
        } => {
            tessera::sim::simulate_cli(&scenario, &output, &shipped::registry(), !no_plots, !quiet)
                .map(|_| ())
                .map_err(|e| input(e.to_string()))
        }
        Command::Model { model } => tessera::model::run(&model)
            .map(|line| println!("{line}"))
            .map_err(|e| input(e.to_string())),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}

/// The controllers under generated/, compiled in (feature `shipped`, via generated/registry.rs),
/// so that `tessera simulate` (`evaluator = "generated"`) and the demo fly exactly the code
/// that ships.
mod shipped {
    use tessera::sim::{Generated, NoControl};

    pub struct Shipped {
        pub name: &'static str,
        pub evaluate: fn(&[f64]) -> Result<Vec<f64>, NoControl>,
    }

    #[cfg(feature = "shipped")]
    macro_rules! shipped_controller {
        ($m:ident) => {
            Shipped {
                name: $m::ARTIFACT_NAME,
                evaluate: |t| {
                    let theta: [f64; $m::NTHETA] = t.try_into().map_err(|_| {
                        NoControl::Error(format!(
                            "θ has {} entries, {} expects {}",
                            t.len(),
                            $m::ARTIFACT_NAME,
                            $m::NTHETA
                        ))
                    })?;
                    match $m::evaluate(&theta) {
                        Ok(u) => Ok(u.to_vec()),
                        Err($m::EvalError::Outside) => Err(NoControl::Outside),
                        Err($m::EvalError::NonFinite) => Err(NoControl::NonFinite),
                    }
                },
            }
        };
    }
    #[cfg(feature = "shipped")]
    include!(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../generated/registry.rs"
    ));
    #[cfg(not(feature = "shipped"))]
    pub const SHIPPED: &[Shipped] = &[];

    /// The shipped controllers under their artifact names.
    pub fn registry() -> Generated {
        let mut g = Generated::default();
        for s in SHIPPED {
            g.register(s.name, s.evaluate);
        }
        g
    }

    pub fn find(name: &str) -> Option<&'static Shipped> {
        SHIPPED.iter().find(|s| s.name == name)
    }
}

/// The flagship demo (`cargo run --release` with no subcommand): the scenario and the problems it
/// flies, built into the binary so that it runs from any directory.
const DEMO_SCENARIO: &str = include_str!("../../../scenarios/demo.toml");
/// (problem file, its text, the generated Rust checked in under generated/ and compiled into this
/// binary through generated/registry.rs).
const DEMO_CONTROLLERS: &[(&str, &str, &str)] = &[
    (
        "quadrotor_m1_paper_ts05_gust.toml",
        include_str!("../../../problems/quadrotor_m1_paper_ts05_gust.toml"),
        include_str!("../../../generated/quadrotor_m1_paper_ts05_gust.rs"),
    ),
    (
        "quadrotor_m1_paper_ts05_wind.toml",
        include_str!("../../../problems/quadrotor_m1_paper_ts05_wind.toml"),
        include_str!("../../../generated/quadrotor_m1_paper_ts05_wind.rs"),
    ),
];
/// Feasible random samples of the demo's verification of each controller.
const DEMO_SAMPLES: usize = 1000;
/// The paper's M = 3 (its modes, guards, inputs and cost) with the gust as a measured parameter,
/// θ = [x; w] (81 mode sequences, 14 971 overlapping regions, a search forest of 81 trees):
/// synthesised, emitted as C and Rust, verified, and flown in the figure-6 gust through its
/// forest. With the gust fixed in its affine term it cannot hold the gust (its guards end at
/// |rate| = 0.05 rad/s; docs/paper-reproduction.md).
const DEMO_PWA: (&str, &str) = (
    "quadrotor_m3_paper_ts05_wind.toml",
    include_str!("../../../problems/quadrotor_m3_paper_ts05_wind.toml"),
);
/// Feasible random samples of the M = 3 verification (each enumerates 81 sequences online).
const DEMO_PWA_SAMPLES: usize = 50;
/// States around randomly chosen regions in that verification: 2 % of the random draws are
/// feasible, these test the law where it is defined.
const DEMO_PWA_NEAR_REGIONS: usize = 200;

/// Synthesises the demo's controllers, emits their C and Rust, checks the Rust against the copy
/// compiled into this binary, verifies them against the online oracle, and flies the figure-6
/// gust scenario with the compiled generated code.
fn demo(output: &Path) -> Result<(), Failure> {
    let started = Instant::now();
    create_output_dir(&output.join("c"))?;
    println!("Tessera demo: the paper's quadrotor (Ts = 0.5 s, five inputs) in the figure-6 wind gust: M = 1 (gust fixed, gust measured) and the PWA M = 3 (gust measured)");
    println!("output: {}\n", output.display());
    let mut shipped_ok = Vec::new();
    for (i, (file, text, shipped_rust)) in DEMO_CONTROLLERS.iter().enumerate() {
        let t0 = Instant::now();
        let (problem, artifact) = demo_synthesize(output, file, text, |name| {
            format!(
                "[{}/{}] {name}: synthesising",
                i + 1,
                DEMO_CONTROLLERS.len()
            )
        })?;
        let synth_seconds = t0.elapsed().as_secs_f64();
        let json = output.join(format!("{}.json", artifact.name));
        // The artifact and its sources: every file staged, then all renamed into place.
        let mut staged = tessera::output::Staged::new();
        staged
            .add(&json, artifact.to_json())
            .map_err(|e| input(e.to_string()))?;
        let emitted = emit_sources(&artifact, output, &mut staged)?;
        staged.commit().map_err(|e| input(e.to_string()))?;
        let tree = artifact.tree.as_ref().map(|t| &t.stats);
        println!(
            "      {} regions, search tree depth {}, worst case {} comparisons, {} B (f32) in {:.2} s -> {}",
            artifact.regions.len(),
            tree.map_or(0, |t| t.depth),
            tree.map_or(0, |t| t.worst_case_comparisons),
            tree.map_or(0, |t| t.bytes_f32),
            synth_seconds,
            json.display()
        );
        let same = emitted.rust == *shipped_rust;
        println!(
            "      C -> {}/c/{}.{{h,c}}, Rust -> {}: {}",
            output.display(),
            emitted.c_name,
            emitted.rs.display(),
            if same {
                "byte-identical to generated/, compiled into this binary: the simulation flies it"
            } else {
                "DIFFERS from the copy in generated/ (stale: run `cargo run --release -- generate`); the simulation uses the tree evaluator"
            }
        );
        shipped_ok.push((
            problem.name.clone(),
            same && shipped::find(&artifact.name).is_some(),
        ));
        let report = verify::verify(
            &artifact,
            &problem,
            &VerifyOptions {
                samples: DEMO_SAMPLES,
                ..Default::default()
            },
        );
        println!(
            "      verified against the online QP: {} ({} states, max |u - u_online| {:.1e}, {} holes)",
            if report.passed { "PASSED" } else { "FAILED" },
            report.samples_tested,
            report.max_input_error,
            report.holes
        );
        verification_passed(&problem.name, &report)?;
    }
    demo_pwa(output)?;
    fly(
        DEMO_SCENARIO,
        output,
        &shipped_ok,
        "150 s closed loop, nonlinear plant (RK4), gust from 25 s to 125 s; the M = 3 through its search forest (the tables of its C and Rust)",
    )?;
    println!(
        "\ndemo finished in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Writes a built-in problem file to `output`, loads it back and synthesises it (with its
/// search tree), after printing `announce(name)`.
fn demo_synthesize(
    output: &Path,
    file: &str,
    text: &str,
    announce: impl Fn(&str) -> String,
) -> Result<(tessera::problem::Problem, Artifact), Failure> {
    let problem_path = output.join(file);
    write_file(&problem_path, text)?;
    let problem = load_problem(&problem_path)?;
    println!("{}", announce(&problem.name));
    let options = tessera::synth::SynthOptions {
        progress: std::io::stderr().is_terminal(),
        ..Default::default()
    };
    let artifact = tessera::synth::synthesize(&problem, &options)
        .map_err(|e| input(format!("synthesis of `{}` failed: {e}", problem.name)))?;
    Ok((problem, artifact))
}

/// What the demo wrote for one controller.
struct DemoSources {
    c_name: String,
    c_bytes: usize,
    rust: String,
    rs: PathBuf,
}

/// Stages the artifact's C (`OUT/c/<name>.{h,c}`) and Rust (`OUT/<name>.rs`) in `staged`.
fn emit_sources(
    artifact: &Artifact,
    output: &Path,
    staged: &mut tessera::output::Staged,
) -> Result<DemoSources, Failure> {
    // Independent renderings of the same tables: one per core.
    let (c, rust) = rayon::join(
        || tessera::emit::c::emit_c(artifact, &Default::default()),
        || tessera::emit::rust::emit_rust_file(artifact, &Default::default()),
    );
    let c = c.map_err(|e| input(e.to_string()))?;
    let rust = rust.map_err(|e| input(e.to_string()))?;
    let rs = output.join(format!("{}.rs", artifact.name));
    for (path, text) in [
        (output.join("c").join(format!("{}.h", c.name)), &c.header),
        (output.join("c").join(format!("{}.c", c.name)), &c.source),
        (rs.clone(), &rust),
    ] {
        staged.add(&path, text).map_err(|e| input(e.to_string()))?;
    }
    Ok(DemoSources {
        c_name: c.name,
        c_bytes: c.source.len(),
        rust,
        rs,
    })
}

/// Flies one of the demo's built-in scenarios with the problems written to `output`; a
/// `generated` controller whose Rust is not the shipped copy falls back to the tree evaluator.
fn fly(
    scenario_text: &str,
    output: &Path,
    shipped_ok: &[(String, bool)],
    what: &str,
) -> Result<(), Failure> {
    use tessera::sim::scenario::{EvaluatorKind, Scenario};
    let mut scenario = Scenario::parse(scenario_text)
        .map_err(|e| input(format!("built-in demo scenario: {e}")))?;
    scenario.base_dir = output.to_path_buf();
    for c in &mut scenario.controllers {
        let file = c.problem.file_name().map(PathBuf::from).unwrap_or_default();
        let stem = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        c.problem = file;
        let shipped = shipped_ok.iter().any(|(n, ok)| *n == stem && *ok);
        if c.evaluator == EvaluatorKind::Generated && !shipped {
            c.evaluator = EvaluatorKind::Tree;
            c.generated = None;
        }
    }
    println!("\n[sim] {}: {what}", scenario.name);
    let report = tessera::sim::run_scenario(
        &scenario,
        output,
        &shipped::registry(),
        &tessera::sim::SimOptions {
            progress: true,
            plots: true,
        },
    )
    .map_err(|e| input(e.to_string()))?;
    println!("\n{}", report.markdown);
    for f in &report.files {
        println!("wrote {}", f.display());
    }
    Ok(())
}

/// The demo's M = 3: synthesised with its search forest, emitted as C and Rust, verified on a
/// sample against the PWA oracle; the artifact goes where the simulation's cache finds it.
fn demo_pwa(output: &Path) -> Result<(), Failure> {
    let (file, text) = DEMO_PWA;
    let t0 = Instant::now();
    let (problem, artifact) = demo_synthesize(output, file, text, |name| {
        format!("[PWA] {name}: synthesising (81 mode sequences) and its search forest")
    })?;
    let cached = tessera::sim::cached_artifact_path(&output.join("artifacts"), &problem);
    std::fs::create_dir_all(output.join("artifacts"))
        .map_err(|e| input(format!("cannot create `{}`: {e}", output.display())))?;
    let pwa = artifact.solver.pwa.as_ref();
    let tree = artifact.tree.as_ref().map(|t| &t.stats);
    println!(
        "      {} of {} sequences feasible, {} regions ({} dominated removed); forest of {} trees, {} nodes, depth {}, {} B (f32) in {:.1} s -> {}",
        pwa.map_or(0, |p| p.sequences_feasible),
        pwa.map_or(0, |p| p.sequences_total),
        artifact.regions.len(),
        pwa.map_or(0, |p| p.regions_dominated),
        artifact.tree.as_ref().map_or(0, |t| t.root_nodes().len()),
        tree.map_or(0, |t| t.nodes),
        tree.map_or(0, |t| t.depth),
        tree.map_or(0, |t| t.bytes_f32),
        t0.elapsed().as_secs_f64(),
        cached.display()
    );
    // The Rust rendering is sequential and the longest step; writing the artifact and the
    // verification run beside it.
    let (emitted, verified) = rayon::join(
        || {
            let t = Instant::now();
            let mut staged = tessera::output::Staged::new();
            emit_sources(&artifact, output, &mut staged)
                .map(|e| (e, staged, t.elapsed().as_secs_f64()))
        },
        || {
            let mut staged = tessera::output::Staged::new();
            staged
                .add(&cached, artifact.to_cbor())
                .map_err(|e| input(e.to_string()))?;
            let t = Instant::now();
            let report = verify::verify(
                &artifact,
                &problem,
                &VerifyOptions {
                    samples: DEMO_PWA_SAMPLES,
                    facet_samples: false,
                    near_region_samples: DEMO_PWA_NEAR_REGIONS,
                    ..Default::default()
                },
            );
            Ok::<_, Failure>((report, staged, t.elapsed().as_secs_f64()))
        },
    );
    let (emitted, mut staged, emit_secs) = emitted?;
    let (report, cached_staged, verify_secs) = verified?;
    // The artifact and its sources renamed into place together.
    staged.append(cached_staged);
    staged.commit().map_err(|e| input(e.to_string()))?;
    println!(
        "      C -> {}/c/{}.{{h,c}} ({:.0} MB), Rust -> {} ({:.0} MB) in {:.1} s; too large to compile into this binary, so the simulation flies the same tables through the library's tree evaluator",
        output.display(),
        emitted.c_name,
        emitted.c_bytes as f64 / 1e6,
        emitted.rs.display(),
        emitted.rust.len() as f64 / 1e6,
        emit_secs
    );
    println!(
        "      verified against the online PWA optimum (81 QPs per state): {} ({} states, {} random feasible, {} near regions, max |u - u_online| {:.1e}, value gap {:.1e}, {} holes, {} tree mismatches) in {:.1} s, beside the emission",
        if report.passed { "PASSED" } else { "FAILED" },
        report.samples_tested,
        report.random_feasible,
        report.near_region_samples,
        report.max_input_error,
        report.max_value_gap,
        report.holes,
        report.tree_mismatches,
        verify_secs
    );
    verification_passed(&problem.name, &report)
}

/// A failed verification as the demo's error.
fn verification_passed(name: &str, report: &verify::VerifyReport) -> Result<(), Failure> {
    if report.passed {
        return Ok(());
    }
    Err(Failure {
        code: 1,
        message: format!("verification of `{name}` failed: {:?}", report.failures),
    })
}

fn generate(manifest: &Path, check: bool) -> Result<(), Failure> {
    use tessera::generate::{run, Mode, REGENERATE_COMMAND};
    let mode = if check { Mode::Check } else { Mode::Write };
    let report = run(manifest, mode, |p| eprintln!("generate: {}", p.display()))
        .map_err(|e| input(e.to_string()))?;
    for p in &report.stale {
        println!(
            "{} {}",
            if check { "stale  " } else { "written" },
            p.display()
        );
    }
    for p in &report.orphans {
        println!(
            "orphan  {} (no controller in the manifest produces it; delete it)",
            p.display()
        );
    }
    println!("{} file(s) up to date", report.fresh.len());
    if check && !report.is_fresh() {
        return Err(Failure {
            code: 1,
            message: format!("generated/ is stale; run `{REGENERATE_COMMAND}`"),
        });
    }
    Ok(())
}

fn read(path: &Path, what: &str) -> Result<String, Failure> {
    std::fs::read_to_string(path)
        .map_err(|e| input(format!("cannot read {what} `{}`: {e}", path.display())))
}

fn load_artifact(path: &Path) -> Result<Artifact, Failure> {
    let bytes = std::fs::read(path)
        .map_err(|e| input(format!("cannot read artifact `{}`: {e}", path.display())))?;
    Artifact::from_bytes(&bytes).map_err(|e| input(format!("{}: {e}", path.display())))
}

/// `tessera report`: the page, and where it went.
fn report(path: &Path, output: &Path, verify_json: Option<&Path>) -> Result<(), Failure> {
    let a = load_artifact(path)?;
    let page = tessera::report::write_report(&a, output, verify_json).map_err(input)?;
    println!("{}: report -> {}", a.name, page.display());
    Ok(())
}

/// What `tessera plot` was asked for.
struct PlotRequest<'a> {
    slice: Option<&'a str>,
    at: Option<&'a str>,
    color: &'a str,
    line: Option<&'a str>,
    trajectory: Option<&'a Path>,
    trajectory_columns: Option<&'a str>,
}

/// `tessera plot`: one slice (or one cut), and a line saying what was drawn.
fn plot(path: &Path, output: &Path, request: PlotRequest) -> Result<(), Failure> {
    use tessera::partition_plot::{
        plot_line, plot_slice, read_trajectories, Colouring, Line, Slice,
    };
    let a = load_artifact(path)?;
    if let Some(line) = request.line {
        let line = Line::parse(&a, line, request.at).map_err(input)?;
        let summary = plot_line(&a, &line, output).map_err(input)?;
        println!(
            "{}: {} region pieces, {} of {} samples outside -> {}",
            summary.title,
            summary.pieces,
            summary.outside,
            summary.samples,
            output.display()
        );
        return Ok(());
    }
    let slice = Slice::parse(&a, request.slice, request.at).map_err(input)?;
    let colouring = Colouring::parse(&a, request.color).map_err(input)?;
    let overlays = match request.trajectory {
        None => Vec::new(),
        Some(csv) => {
            let names = &a.dimensions.theta_names;
            let (x, y) = match request.trajectory_columns {
                Some(c) => c.split_once(',').ok_or_else(|| {
                    input(format!(
                        "--trajectory-columns {c:?}: expected two names, X,Y"
                    ))
                })?,
                None => (&names[slice.axes[0]][..], &names[slice.axes[1]][..]),
            };
            read_trajectories(csv, x.trim(), y.trim()).map_err(input)?
        }
    };
    let summary = plot_slice(&a, &slice, colouring, &overlays, output).map_err(input)?;
    println!(
        "{}: {} polygons{}{} -> {}",
        summary.title,
        summary.polygons,
        if summary.classes > 0 {
            format!(", {} colours", summary.classes)
        } else {
            String::new()
        },
        if overlays.is_empty() {
            String::new()
        } else {
            format!(", {} trajectories", overlays.len())
        },
        output.display()
    );
    Ok(())
}

fn load_problem(path: &Path) -> Result<tessera::problem::Problem, Failure> {
    if !path.exists() {
        return Err(input(format!(
            "problem file `{}` does not exist (pass a .toml or .json problem file)",
            path.display()
        )));
    }
    tessera::problem::load(path).map_err(|e| input(format!("{}: {e}", path.display())))
}

/// Writes a file through a temporary file and a rename (`tessera::output`): a failure leaves
/// the previous file as it was.
fn write_file(
    path: &Path,
    contents: impl AsRef<[u8]>,
) -> Result<tessera::output::Written, Failure> {
    tessera::output::write_file(path, contents).map_err(|e| input(e.to_string()))
}

/// The note printed when a command replaced a file whose content differed.
fn note_replaced(written: &tessera::output::Written) {
    if written.replaced == tessera::output::Replaced::Different {
        eprintln!(
            "note: replaced `{}` (its previous content differed)",
            written.path.display()
        );
    }
}

fn print_json<T: Serialize>(value: &T) -> Result<(), Failure> {
    let text = serde_json::to_string_pretty(value)
        .map_err(|e| input(format!("cannot render JSON output: {e}")))?;
    println!("{text}");
    Ok(())
}

// The struct update keeps this compiling when SynthOptions gains fields.
#[allow(clippy::needless_update)]
fn synth(
    problem: &Path,
    output: &Path,
    (time_limit, region_limit): (Option<f64>, Option<usize>),
    args: &ArtifactArgs,
    shard: Option<tessera::shard::ShardSpec>,
) -> Result<(), Failure> {
    let (quiet, format) = (args.quiet, args.format);
    let tree_options = tree_options(args)?;
    if let Some(t) = time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(input(format!(
                "--time-limit {t}: must be a positive number of seconds"
            )));
        }
    }
    let problem = load_problem(problem)?;
    create_output_dir(output)?;
    let options = tessera::synth::SynthOptions {
        // On stderr, a spinner or plain lines (solver::Progress): also into a log.
        progress: !quiet,
        time_limit_seconds: time_limit,
        region_limit,
        keep_full_sequence: args.full_sequence,
        skip_tree: args.no_tree,
        tree: tree_options,
        ..tessera::synth::SynthOptions::default()
    };
    if let Some(spec) = shard {
        return synth_shard(&problem, &options, spec, output, quiet);
    }
    let start = Instant::now();
    let watchdog = time_limit.map(|limit| time_limit_watchdog(&problem.name, limit));
    let artifact = tessera::synth::synthesize(&problem, &options)
        .map_err(|e| input(format!("synthesis of `{}` failed: {e}", problem.name)))?;
    // Synthesis is over (the watchdog's channel closes): the write below is never cut short.
    drop(watchdog);
    let seconds = start.elapsed().as_secs_f64();
    tessera::output::check_name("name", &artifact.name).map_err(|e| input(e.to_string()))?;
    let path = output.join(format!("{}.{}", artifact.name, format.extension()));
    note_replaced(&write_file(&path, artifact.encode(format))?);
    if !quiet {
        println!(
            "{}: {} regions in {:.2} s -> {}",
            artifact.name,
            artifact.regions.len(),
            seconds,
            path.display()
        );
    }
    Ok(())
}

/// The search-tree options of `--no-tree`, `--tree-max-bytes` and `--tree-nodes-per-region`
/// (`None`: the defaults).
fn tree_options(args: &ArtifactArgs) -> Result<Option<tessera::tree::TreeOptions>, Failure> {
    let (tree_max_bytes, tree_nodes_per_region) = (args.tree_max_bytes, args.tree_nodes_per_region);
    if tree_nodes_per_region == Some(0) {
        return Err(input(format!(
            "--tree-nodes-per-region 0: must be at least 1 (the default is {})",
            tessera::tree::DEFAULT_NODES_PER_REGION
        )));
    }
    Ok(
        (tree_max_bytes.is_some() || tree_nodes_per_region.is_some()).then(|| {
            let default = tessera::tree::TreeOptions::default();
            tessera::tree::TreeOptions {
                max_bytes: tree_max_bytes.unwrap_or(default.max_bytes),
                nodes_per_region: tree_nodes_per_region.unwrap_or(default.nodes_per_region),
                ..default
            }
        }),
    )
}

/// `tessera synth --shard K/N`: one part file, or nothing when it is there already.
fn synth_shard(
    problem: &tessera::problem::Problem,
    options: &tessera::synth::SynthOptions,
    spec: tessera::shard::ShardSpec,
    output: &Path,
    quiet: bool,
) -> Result<(), Failure> {
    use tessera::shard::{run_shard, Part};
    tessera::output::check_name("name", &problem.name).map_err(|e| input(e.to_string()))?;
    let path = output.join(spec.file_name(&problem.name));
    if let Ok(bytes) = std::fs::read(&path) {
        if Part::from_bytes(&bytes, "").is_ok_and(|p| p.is_shard_of(problem, options, spec)) {
            if !quiet {
                println!("{}: done already, skipped", path.display());
            }
            return Ok(());
        }
    }
    let part = run_shard(problem, options, spec).map_err(|e| {
        input(format!(
            "shard {}/{} of `{}` failed: {e}",
            spec.index, spec.count, problem.name
        ))
    })?;
    note_replaced(&write_file(&path, part.to_bytes())?);
    if !quiet {
        println!(
            "{}: shard {}/{}, {} regions, {} LP solves in {:.2} s -> {}",
            problem.name,
            spec.index,
            spec.count,
            part.regions(),
            part.lp_solves(),
            part.seconds,
            path.display()
        );
    }
    Ok(())
}

/// `tessera merge`: the artifact of a sharded run.
fn merge(parts: &[PathBuf], output: &Path, args: &ArtifactArgs) -> Result<(), Failure> {
    let (quiet, format) = (args.quiet, args.format);
    let tree_options = tree_options(args)?;
    let start = Instant::now();
    let paths: Vec<&Path> = parts.iter().map(PathBuf::as_path).collect();
    let options = tessera::synth::SynthOptions {
        // On stderr, as synth's (solver::Progress).
        progress: !quiet,
        keep_full_sequence: args.full_sequence,
        skip_tree: args.no_tree,
        tree: tree_options,
        ..tessera::synth::SynthOptions::default()
    };
    let n = paths.len();
    let artifact =
        tessera::shard::merge(&paths, &options).map_err(|e| input(format!("merge failed: {e}")))?;
    create_output_dir(output)?;
    tessera::output::check_name("name", &artifact.name).map_err(|e| input(e.to_string()))?;
    let path = output.join(format!("{}.{}", artifact.name, format.extension()));
    note_replaced(&write_file(&path, artifact.encode(format))?);
    if !quiet {
        println!(
            "{}: {n} parts merged, {} regions in {:.2} s, peak memory {} -> {}",
            artifact.name,
            artifact.regions.len(),
            start.elapsed().as_secs_f64(),
            peak_memory(),
            path.display()
        );
    }
    Ok(())
}

/// The process's peak resident memory, from /proc (Linux), in words.
fn peak_memory() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().strip_suffix("kB"))
                .and_then(|v| v.trim().parse::<u64>().ok())
        })
        .map_or_else(
            || "unknown".into(),
            |kb| format!("{:.1} MB", kb as f64 / 1024.0),
        )
}

/// Grace after `--time-limit` before [`time_limit_watchdog`] ends the process: the solver checks
/// the clock at every facet and stops with its own error, which the watchdog leaves to it.
const TIME_LIMIT_GRACE_SECONDS: f64 = 1.0;

/// Ends the process with the time-limit error once `limit` (plus the grace) has passed, unless
/// the returned sender is dropped first. The solver checks the clock between facets, but one
/// step can run for minutes without a check (the first region of a large problem: an LP per
/// constraint row); the limit holds all the same. Nothing is written yet while it can fire, and
/// every write is staged and renamed (`tessera::output`), so ending the process loses no file.
fn time_limit_watchdog(name: &str, limit: f64) -> std::sync::mpsc::Sender<()> {
    let (send, receive) = std::sync::mpsc::channel::<()>();
    let name = name.to_string();
    std::thread::spawn(move || {
        let wait = std::time::Duration::from_secs_f64(limit + TIME_LIMIT_GRACE_SECONDS);
        if let Err(std::sync::mpsc::RecvTimeoutError::Timeout) = receive.recv_timeout(wait) {
            eprintln!(
                "error: synthesis of `{name}` failed: limit: time limit of {limit} s reached \
                 (within one step of the solver); raise it with --time-limit"
            );
            std::process::exit(2);
        }
    });
    send
}

fn convert(artifact: &Path, output: &Path) -> Result<(), Failure> {
    let Some(format) = ArtifactFormat::of_path(output) else {
        return Err(input(format!(
            "convert -o `{}`: the extension must be `.json` or `.cbor` (it picks the encoding)",
            output.display()
        )));
    };
    let artifact = load_artifact(artifact)?;
    note_replaced(&write_file(output, artifact.encode(format))?);
    Ok(())
}

#[derive(Serialize)]
struct Info<'a> {
    name: &'a str,
    kind: tessera::artifact::ArtifactKind,
    schema_version: u32,
    tool_version: &'a str,
    problem_hash: &'a str,
    ntheta: usize,
    nout: usize,
    nz: usize,
    theta_names: &'a [String],
    output_names: &'a [String],
    domain_min: &'a [f64],
    domain_max: &'a [f64],
    overlapping: bool,
    regions: usize,
    distinct_laws: usize,
    /// Tolerance used to call two laws equal (entrywise, relative to max(1, |entry|)).
    law_equality_tolerance: f64,
    halfspaces_total: usize,
    halfspaces_min: usize,
    halfspaces_mean: f64,
    halfspaces_max: usize,
    solver: &'a tessera::artifact::SolverReport,
    /// Search-tree statistics (absent when the artifact has no tree).
    #[serde(skip_serializing_if = "Option::is_none")]
    tree: Option<&'a tessera::artifact::TreeStats>,
}

fn info(path: &Path, json: bool) -> Result<(), Failure> {
    let a = load_artifact(path)?;
    let distinct_laws = tessera::law_index::count_distinct(
        a.regions.iter().map(|r| &r.law),
        LAW_EQUALITY_TOLERANCE,
    );
    let counts: Vec<usize> = a.regions.iter().map(|r| r.b.len()).collect();
    let total: usize = counts.iter().sum();
    let info = Info {
        name: &a.name,
        kind: a.kind,
        schema_version: a.schema_version,
        tool_version: &a.tool_version,
        problem_hash: &a.problem_hash,
        ntheta: a.dimensions.ntheta,
        nout: a.dimensions.nout,
        nz: a.dimensions.nz,
        theta_names: &a.dimensions.theta_names,
        output_names: &a.dimensions.output_names,
        domain_min: &a.domain.min,
        domain_max: &a.domain.max,
        overlapping: a.overlapping,
        regions: a.regions.len(),
        distinct_laws,
        law_equality_tolerance: LAW_EQUALITY_TOLERANCE,
        halfspaces_total: total,
        halfspaces_min: counts.iter().copied().min().unwrap_or(0),
        halfspaces_mean: if counts.is_empty() {
            0.0
        } else {
            total as f64 / counts.len() as f64
        },
        halfspaces_max: counts.iter().copied().max().unwrap_or(0),
        solver: &a.solver,
        tree: a.tree.as_ref().map(|t| &t.stats),
    };
    if json {
        return print_json(&info);
    }
    let mut out = String::new();
    let mut line = |s: String| {
        out.push_str(&s);
        out.push('\n');
    };
    line(format!(
        "name:          {} ({:?}, schema {}, written by tessera {})",
        info.name, info.kind, info.schema_version, info.tool_version
    ));
    line(format!("problem hash:  {}", info.problem_hash));
    line(format!(
        "parameter:     {} ({})",
        info.ntheta,
        info.theta_names.join(", ")
    ));
    line(format!(
        "output:        {} ({})",
        info.nout,
        info.output_names.join(", ")
    ));
    for (i, n) in info.theta_names.iter().enumerate() {
        line(format!(
            "domain {n}:{:>w$}[{:?}, {:?}]",
            "",
            info.domain_min[i],
            info.domain_max[i],
            w = 7usize.saturating_sub(n.len()).max(1)
        ));
    }
    line(format!(
        "regions:       {}{}",
        info.regions,
        if info.overlapping {
            " (overlapping: lowest value wins)"
        } else {
            ""
        }
    ));
    line(format!(
        "distinct laws: {} (equal to {:e})",
        info.distinct_laws, LAW_EQUALITY_TOLERANCE
    ));
    line(format!(
        "half-spaces:   {} total, per region min {} / mean {:.2} / max {}",
        info.halfspaces_total, info.halfspaces_min, info.halfspaces_mean, info.halfspaces_max
    ));
    let s = &a.solver.stats;
    line(format!(
        "solver stats:  facets explored {}, QP solves {}, LP solves {}, lower-dimensional dropped {}, degenerate resolutions {}, slivers ignored {}, thin pieces skipped {}",
        s.facets_explored, s.qp_solves, s.lp_solves, s.lower_dimensional_dropped, s.degenerate_resolutions, s.slivers_ignored, s.thin_pieces_skipped
    ));
    if let Some(w) = &a.solver.pwa {
        line(format!(
            "PWA:           {} modes, horizon {}; sequences {} total, {} pruned by prefix, {} infeasible, {} feasible ({} prefix LPs)",
            w.modes, w.horizon, w.sequences_total, w.sequences_pruned, w.sequences_infeasible, w.sequences_feasible, w.prefix_lps
        ));
        line(format!(
            "PWA regions:   {} before pruning, {} after ({} dominated; {} candidate pairs, {} LPs)",
            w.regions_before_pruning,
            w.regions_after_pruning,
            w.regions_dominated,
            w.dominance_candidates,
            w.dominance_lps
        ));
    }
    match &a.tree {
        Some(t) => {
            let t = &t.stats;
            line(format!(
                "search tree:   depth {}, {} nodes, {} leaves, {} hyperplanes, {} laws, at most {} candidates per leaf",
                t.depth, t.nodes, t.leaves, t.hyperplanes, t.laws, t.max_candidates_per_leaf
            ));
            line(format!(
                "tree cost:     worst case {} comparisons ({} of them the domain box), {} multiply-adds, {} boundary checks; tables {} bytes (f64), {} bytes (f32)",
                t.worst_case_comparisons, 2 * a.dimensions.ntheta, t.worst_case_multiply_adds, t.worst_case_boundary_checks, t.bytes_f64, t.bytes_f32
            ));
        }
        None => line("search tree:   none (re-run `tessera synth` to build it)".into()),
    }
    if a.solver.tolerances.is_empty() {
        line("tolerances:    (none recorded)".into());
    } else {
        line("tolerances:".into());
        for (k, v) in &a.solver.tolerances {
            line(format!("  {k} = {v:e}"));
        }
    }
    let c = &a.solver.conditioning;
    line(format!(
        "conditioning:  Hessian condition {:e} before, {:e} after scaling",
        c.hessian_condition_before, c.hessian_condition_after
    ));
    for act in &c.actions {
        line(format!("  - {act}"));
    }
    print!("{out}");
    Ok(())
}

/// Parses one row of numbers (comma separated; whitespace around entries is ignored).
fn parse_row(fields: &[&str]) -> Option<Vec<f64>> {
    fields
        .iter()
        .map(|f| f.trim().parse::<f64>().ok())
        .collect()
}

fn eval(
    path: &Path,
    x: &[String],
    points: Option<&Path>,
    header: bool,
    json: bool,
) -> Result<(), Failure> {
    if header && points.is_none() {
        return Err(input(
            "--header describes the points file: pass it with --points FILE.csv",
        ));
    }
    let a = load_artifact(path)?;
    let ntheta = a.dimensions.ntheta;
    let names = a.dimensions.theta_names.join(", ");
    let mut states: Vec<Vec<f64>> = Vec::new();
    let mut has_header = false;
    match points {
        Some(file) => {
            let text = read(file, "points file")?;
            let mode = if header {
                tessera::points::Header::Present
            } else {
                tessera::points::Header::Auto
            };
            let parsed = tessera::points::parse_points(&text, &a.dimensions.theta_names, mode)
                .map_err(|e| input(format!("{} {e}", file.display())))?;
            has_header = parsed.header.is_some();
            states = parsed.states;
        }
        None => {
            if x.is_empty() {
                return Err(input(format!(
                    "no state given: pass {ntheta} numbers ({names}) after the artifact, or --points FILE.csv"
                )));
            }
            let fields: Vec<&str> = x
                .iter()
                .flat_map(|s| s.split([',', ' ']))
                .filter(|s| !s.trim().is_empty())
                .collect();
            let values = match parse_row(&fields) {
                Some(v) => v,
                None => {
                    let bad = fields
                        .iter()
                        .find(|f| f.trim().parse::<f64>().is_err())
                        .copied()
                        .unwrap_or("");
                    return Err(input(format!(
                        "state entry `{bad}` is not a number (pass {ntheta} numbers: {names})"
                    )));
                }
            };
            if values.len() != ntheta {
                return Err(input(format!(
                    "state has {} entries, expected {ntheta} ({names})",
                    values.len()
                )));
            }
            states.push(values);
        }
    }
    #[derive(Serialize)]
    struct Point {
        status: &'static str,
        region: Option<usize>,
        output: Option<Vec<f64>>,
    }
    let mut results = Vec::with_capacity(states.len());
    for theta in &states {
        let e = evaluate::evaluate(&a, theta).map_err(|e| input(e.to_string()))?;
        results.push(match e {
            Evaluation::Ok { region, output } => Point {
                status: "ok",
                region: Some(region),
                output: Some(output),
            },
            Evaluation::Outside => Point {
                status: "outside",
                region: None,
                output: None,
            },
            Evaluation::NonFinite => Point {
                status: "nonfinite",
                region: None,
                output: None,
            },
        });
    }
    if json {
        return print_json(&results);
    }
    let nout = a.dimensions.nout;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if has_header {
        // One output row per input row: the input's header gets one too.
        writeln!(out, "status,{}", a.dimensions.output_names.join(","))
            .map_err(|e| input(format!("cannot write output: {e}")))?;
    }
    for p in &results {
        let mut line = String::from(p.status);
        match &p.output {
            Some(values) => {
                for v in values {
                    line.push_str(&format!(",{v:?}"));
                }
            }
            None => line.push_str(&",".repeat(nout)),
        }
        writeln!(out, "{line}").map_err(|e| input(format!("cannot write output: {e}")))?;
    }
    out.flush()
        .map_err(|e| input(format!("cannot write output: {e}")))
}

fn run_verify(
    path: &Path,
    problem: Option<&Path>,
    (samples, seed, part): (usize, u64, Option<(usize, usize)>),
    tolerance: f64,
    (facet_samples, near_region_samples): (bool, usize),
    json: bool,
) -> Result<(), Failure> {
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(input(format!(
            "--tolerance {tolerance}: must be a positive number"
        )));
    }
    let options = VerifyOptions {
        samples,
        seed,
        max_input_error: tolerance,
        facet_samples,
        near_region_samples,
        part,
        ..VerifyOptions::default()
    };
    verify::check_options(&options).map_err(input)?;
    let a = load_artifact(path)?;
    let problem = match problem {
        Some(p) => load_problem(p)?,
        None => verify::problem_from_artifact(&a).map_err(input)?,
    };
    let r = verify::verify(&a, &problem, &options);
    if json {
        print_json(&r)?;
    } else {
        println!("artifact:      {} ({} regions)", a.name, a.regions.len());
        if let Some((k, n)) = options.part {
            println!("part:          {k} of {n} (the run's other parts test the other states)");
        }
        println!(
            "problem hash:  {}",
            if r.hash.ok { "ok" } else { &r.hash.message }
        );
        println!(
            "samples:       {} tested ({} random, {} feasible, {} at facets, {} near regions); {} compared",
            r.samples_tested,
            r.random_tries,
            r.random_feasible,
            r.facet_samples,
            r.near_region_samples,
            r.compared
        );
        println!(
            "input error:   max {:e} (tolerance {:e})",
            r.max_input_error, options.max_input_error
        );
        if let Some(at) = &r.max_input_error_at {
            println!("               at θ = {:?} ({:?})", at.theta, at.source);
        }
        for e in &r.input_error_examples {
            println!(
                "               over: {:e} at θ = {:?} ({:?})",
                e.value, e.theta, e.source
            );
        }
        println!(
            "value gap:     max {:e} relative (explicit above online; tolerance {:e})",
            r.max_value_gap, options.max_value_gap
        );
        if let Some(at) = &r.max_value_gap_at {
            println!("               at θ = {:?} ({:?})", at.theta, at.source);
        }
        for e in &r.value_gap_examples {
            println!(
                "               over: {:e} at θ = {:?} ({:?})",
                e.value, e.theta, e.source
            );
        }
        println!(
            "below online:  max {:e} relative (online optimum above the explicit KKT point: the online solver's error, not a failure)",
            r.max_value_below_online
        );
        println!(
            "excused:       {} state(s) over a tolerance where the online optimum is the law of a region within β·scale of θ",
            r.errors_excused_near_region
        );
        for e in &r.error_excused_examples {
            println!("               θ = {:?}: {}", e.theta, e.detail);
        }
        println!(
            "holes:         {} ({} excused near infeasible, {} excused near a region)",
            r.holes, r.holes_excused_near_infeasible, r.holes_excused_near_region
        );
        for e in &r.hole_examples {
            println!("               θ = {:?} ({:?})", e.theta, e.source);
        }
        println!(
            "false inside:  {} ({} excused near feasible)",
            r.false_inside, r.false_inside_excused
        );
        for e in &r.false_inside_examples {
            println!("               θ = {:?} ({:?})", e.theta, e.source);
        }
        println!("overlaps:      {}", r.overlaps);
        for e in &r.overlap_examples {
            println!("               θ = {:?}: {}", e.theta, e.detail);
        }
        println!(
            "tree mismatch: {} (and {} ties: another candidate of equal value that contains θ)",
            r.tree_mismatches, r.tree_ties
        );
        for e in &r.tree_mismatch_examples {
            println!("               θ = {:?}: {}", e.theta, e.detail);
        }
        println!("oracle fails:  {}", r.oracle_failures);
        for e in &r.oracle_failure_examples {
            println!("               {}", e.detail);
        }
        println!(
            "result:        {}",
            if r.passed { "PASSED" } else { "FAILED" }
        );
    }
    if r.passed {
        Ok(())
    } else {
        Err(Failure {
            code: 1,
            message: format!("verification failed: {}", r.failures.join("; ")),
        })
    }
}

fn mpqp(problem: &Path, output: &Path) -> Result<(), Failure> {
    let problem = load_problem(problem)?;
    let m = tessera::condense::condense_problem(&problem);
    write_file(output, tessera::problem::validate::mpqp_to_json(&m)).map(|_| ())
}

#[cfg(feature = "emit-c")]
fn emit_c(path: &Path, output: &Path, float: bool, name: Option<String>) -> Result<(), Failure> {
    use tessera::emit::c::{write_c, COptions, CReal};
    let a = load_artifact(path)?;
    let real = if float { CReal::Float } else { CReal::Double };
    let (h, c) = write_c(&a, &COptions { real, name }, output)
        .map_err(|e| input(format!("{}: {e}", path.display())))?;
    println!("{} -> {}, {}", a.name, h.display(), c.display());
    Ok(())
}
