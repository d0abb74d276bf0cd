//! The paper's M = 3 (modes switched by the rates, the gust measured, θ = [x; w]) flown in the
//! demo's scenario (figure 6's gust) through its generated C: the trajectory is the one the demo
//! flies through the search forest, to 1e-9. The controller is too large for `generated/` and for
//! `include_controller!` in the test suite (57 MB of Rust), so the test synthesises it, emits its C
//! (44 MB), compiles it with a small driver and puts the driver in the loop: each step writes θ
//! to the driver's stdin and reads the status and u back, both with 17 significant digits, which
//! round-trip a double exactly.
#![cfg(unix)]

use std::cell::RefCell;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

use tessera::artifact::Artifact;
use tessera::emit::c::{write_c, COptions};
use tessera::problem::validate::parse_toml;
use tessera::sim::scenario::{EvaluatorKind, Scenario};
use tessera::sim::{cached_artifact_path, run_scenario, Generated, NoControl, Run, SimOptions};

/// Largest |difference| allowed between the two trajectories (states and inputs, absolute).
const TRAJECTORY_AGREEMENT: f64 = 1e-9;

/// The demo's M = 3 entry.
const M3_LABEL: &str = "M = 3, gust measured";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The compiled controller behind a pipe.
struct Driver {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    nu: usize,
}

impl Driver {
    fn control(&mut self, theta: &[f64]) -> Result<Vec<f64>, NoControl> {
        let line: Vec<String> = theta.iter().map(|t| format!("{t:e}")).collect();
        writeln!(self.stdin, "{}", line.join(" ")).map_err(|e| NoControl::Error(e.to_string()))?;
        self.stdin
            .flush()
            .map_err(|e| NoControl::Error(e.to_string()))?;
        let mut answer = String::new();
        self.stdout
            .read_line(&mut answer)
            .map_err(|e| NoControl::Error(e.to_string()))?;
        let mut fields = answer.split_whitespace();
        let status: i32 = fields
            .next()
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| NoControl::Error(format!("driver answered {answer:?}")))?;
        let u: Vec<f64> = fields.filter_map(|s| s.parse().ok()).collect();
        match status {
            0 if u.len() == self.nu => Ok(u),
            1 => Err(NoControl::Outside),
            2 => Err(NoControl::NonFinite),
            _ => Err(NoControl::Error(format!("driver answered {answer:?}"))),
        }
    }
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Emits the artifact's C (double) into `dir`, compiles it with a stdin/stdout driver and starts it.
fn start_driver(artifact: &Artifact, dir: &Path) -> Driver {
    let (h, c) = write_c(artifact, &COptions::default(), dir).expect("the C emits");
    let name = c.file_stem().unwrap().to_string_lossy().to_string();
    let (nt, nu) = (artifact.dimensions.ntheta, artifact.dimensions.nout);
    let driver = dir.join("driver.c");
    std::fs::write(
        &driver,
        format!(
            "#include <stdio.h>\n#include \"{header}\"\n\
             int main(void) {{\n  double theta[{nt}], u[{nu}];\n  int i, s;\n  for (;;) {{\n\
             for (i = 0; i < {nt}; i++) if (scanf(\"%lf\", &theta[i]) != 1) return 0;\n\
             s = {name}_evaluate(theta, u);\n    printf(\"%d\", s);\n\
             if (s == 0) for (i = 0; i < {nu}; i++) printf(\" %.17g\", u[i]);\n\
             printf(\"\\n\");\n    fflush(stdout);\n  }}\n}}\n",
            header = h.file_name().unwrap().to_string_lossy()
        ),
    )
    .unwrap();
    let exe = dir.join("driver");
    // -O1: the tables dominate; -O2 adds compile time and changes no result.
    let out = Command::new("gcc")
        .args(["-std=c99", "-O1", "-o"])
        .arg(&exe)
        .arg(&driver)
        .arg(&c)
        .output()
        .expect("gcc runs");
    assert!(
        out.status.success(),
        "gcc failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut child = Command::new(&exe)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("the driver starts");
    let stdin = child.stdin.take().unwrap();
    let stdout = BufReader::new(child.stdout.take().unwrap());
    Driver {
        child,
        stdin,
        stdout,
        nu,
    }
}

fn largest_difference(a: &Run, b: &Run) -> f64 {
    assert_eq!(a.samples.len(), b.samples.len(), "same logged times");
    let mut worst = 0.0_f64;
    for (p, q) in a.samples.iter().zip(&b.samples) {
        assert_eq!(p.t, q.t);
        assert_eq!(p.status, q.status, "status at t = {}", p.t);
        for (x, y) in p.x.iter().zip(&q.x).chain(p.u.iter().zip(&q.u)) {
            worst = worst.max((x - y).abs());
        }
    }
    worst
}

#[test]
fn the_m3_flies_the_demo_through_its_generated_c_as_through_its_forest() {
    if Command::new("gcc").arg("--version").output().is_err() {
        panic!("gcc is needed for the generated C (installed by .ci/run)");
    }
    let mut scenario = Scenario::load(&root().join("scenarios/demo.toml")).expect("the demo");
    scenario.controllers.retain(|c| c.label == M3_LABEL);
    assert_eq!(scenario.controllers.len(), 1, "the demo flies {M3_LABEL:?}");
    assert_eq!(scenario.controllers[0].evaluator, EvaluatorKind::Tree);
    let out = std::env::temp_dir().join(format!("tessera-m3-flight-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let options = SimOptions::default();
    let by_forest =
        run_scenario(&scenario, &out, &Generated::default(), &options).expect("the forest flies");

    let problem_path = scenario.problem_path(&scenario.controllers[0]);
    let problem = parse_toml(&std::fs::read_to_string(&problem_path).unwrap()).unwrap();
    let cached = cached_artifact_path(&out.join("artifacts"), &problem);
    let artifact = Artifact::from_bytes(&std::fs::read(&cached).unwrap()).unwrap();
    assert!(artifact.overlapping && artifact.regions.len() > 10_000);
    let driver = RefCell::new(start_driver(&artifact, &out.join("c")));
    let calls = std::rc::Rc::new(RefCell::new(0usize));
    let counter = calls.clone();
    let mut generated = Generated::default();
    generated.register(&artifact.name, move |theta| {
        *counter.borrow_mut() += 1;
        driver.borrow_mut().control(theta)
    });
    let mut through_c = scenario.clone();
    through_c.name = format!("{}_c", scenario.name);
    through_c.controllers[0].evaluator = EvaluatorKind::Generated;
    through_c.controllers[0].generated = Some(artifact.name.clone());
    let by_c = run_scenario(&through_c, &out, &generated, &options).expect("the C flies");

    let (forest, c) = (&by_forest.runs[0], &by_c.runs[0]);
    // A flight that means something: the gust is met with inputs, every step has a control.
    let steps = (scenario.duration / forest.ts).round() as usize;
    assert!(*calls.borrow() >= steps, "{} calls", calls.borrow());
    assert_eq!(forest.metrics.infeasible_steps, 0);
    let largest_input = forest
        .samples
        .iter()
        .flat_map(|s| s.u.iter())
        .fold(0.0_f64, |m, u| m.max(u.abs()));
    assert!(largest_input > 1e-3, "inputs up to {largest_input:e}");
    let diff = largest_difference(forest, c);
    assert!(
        diff <= TRAJECTORY_AGREEMENT,
        "the C's trajectory is {diff:e} from the forest's"
    );
    eprintln!(
        "{} steps through the C, trajectories {diff:e} apart, inputs up to {largest_input:e}",
        calls.borrow()
    );
    let _ = std::fs::remove_dir_all(&out);
}
