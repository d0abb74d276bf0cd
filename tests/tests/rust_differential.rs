//! Differential test of the generated Rust: every controller below is compiled by
//! `include_controller!` (in f64 and in f32) and compared with the reference evaluator
//! (`tessera::evaluate::evaluate`, sequential search over the regions) and with the literal
//! reading of the `SearchTree` semantics (`evaluate_tree_reference`) on 100 000 random states
//! (the domain widened by 10 %), on states ±1e-6 off every region facet and domain face, and on
//! non-finite states: same status everywhere, |Δu| ≤ 1e-9 in f64, ≤ 1e-4 relative in f32.
//!
//! To cover another artifact, add a line to `controllers!` (path relative to `tests/`).

use tessera::artifact::Artifact;
use tessera::evaluate::{evaluate, Evaluation};
use tessera_tests::{evaluate_tree_reference, facet_states, float_status_flip, random_states};

#[derive(Debug, PartialEq)]
enum Status {
    Ok(Vec<f64>),
    Outside,
    NonFinite,
}

struct Controller {
    file: &'static str,
    f64: fn(&[f64]) -> Status,
    f32: fn(&[f32]) -> Status,
}

macro_rules! status {
    ($m:ident, $theta:expr, $real:ty) => {{
        let theta: [$real; $m::NTHETA] = $theta.try_into().expect("state length is NTHETA");
        match $m::evaluate(&theta) {
            Ok(u) => Status::Ok(u.iter().map(|x| f64::from(*x)).collect()),
            Err($m::EvalError::Outside) => Status::Outside,
            Err($m::EvalError::NonFinite) => Status::NonFinite,
        }
    }};
}

macro_rules! controllers {
    ($($m64:ident, $m32:ident: $file:tt;)*) => {
        $(
            tessera_macros::include_controller!($file, name = $m64);
            tessera_macros::include_controller!($file, name = $m32, precision = f32, vis = pub(crate));
        )*
        fn controllers() -> Vec<Controller> {
            vec![$(Controller {
                file: $file,
                f64: |t| status!($m64, t, f64),
                f32: |t| status!($m32, t, f32),
            }),*]
        }
    };
}

controllers! {
    clip64, clip32: "fixtures/scalar_clip.json";
    overlap64, overlap32: "fixtures/scalar_overlap.json";
    pwa64, pwa32: "fixtures/pwa_two_mode_n3.json";
    di2_64, di2_32: "fixtures/double_integrator_n2.json";
    di5_64, di5_32: "fixtures/double_integrator_n5.json";
    di10_64, di10_32: "../generated/double_integrator_n10.json";
    quad_m1_64, quad_m1_32: "../generated/quadrotor_m1_paper_ts05_gust.json";
    quad_wind_64, quad_wind_32: "../generated/quadrotor_m1_paper_ts05_wind.json";
    quad_ts01_wind_64, quad_ts01_wind_32: "../generated/quadrotor_m1_paper_ts01_wind.json";
    quad_torques_64, quad_torques_32: "../generated/quadrotor_m1_torques_ts05.json";
}

fn load(file: &str) -> Artifact {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
    Artifact::from_json(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn reference(artifact: &Artifact, theta: &[f64]) -> Status {
    match evaluate(artifact, theta).unwrap() {
        Evaluation::Ok { output, .. } => Status::Ok(output),
        Evaluation::Outside => Status::Outside,
        Evaluation::NonFinite => Status::NonFinite,
    }
}

fn tree_reference(artifact: &Artifact, theta: &[f64]) -> Status {
    match evaluate_tree_reference(artifact, theta) {
        Ok(u) => Status::Ok(u),
        Err(Evaluation::Outside) => Status::Outside,
        Err(_) => Status::NonFinite,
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
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..n {
            let mut theta = vec![0.0; n];
            theta[i] = bad;
            out.push(theta);
        }
    }
    out
}

#[test]
fn generated_rust_agrees_with_the_reference_evaluators() {
    for c in controllers() {
        let artifact = load(c.file);
        let n = artifact.dimensions.ntheta;
        let scale = artifact
            .domain
            .min
            .iter()
            .chain(&artifact.domain.max)
            .fold(1.0_f64, |m, v| m.max(v.abs()));
        let random = random_states(&artifact, 100_000, 7);
        let facets = facet_states(&artifact, 1e-6, 11);
        // f32 cannot resolve 1e-6 next to |θ| ≈ 10; its facet states are 1e-5 · scale off.
        let facets_f32 = facet_states(&artifact, 1e-5 * scale, 13);
        let special = non_finite_states(n);
        let mut counts = [0usize; 3];

        for theta in random.iter().chain(&facets).chain(&special) {
            let want = reference(&artifact, theta);
            let tree = tree_reference(&artifact, theta);
            let got = (c.f64)(theta);
            // Same leaf, same law; the compiler may order the multiply-adds differently.
            assert!(
                close(&got, &tree, 1e-12, 1e-12),
                "{}: generated f64 {got:?} vs tree semantics {tree:?} at {theta:?}",
                c.file
            );
            assert!(
                close(&got, &want, 1e-9, 0.0),
                "{}: f64 at {theta:?}: generated {got:?}, reference {want:?}",
                c.file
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
            let want = reference(&artifact, &rounded);
            let got = (c.f32)(&theta32);
            if close(&got, &want, 0.0, 1e-4) {
                continue;
            }
            // Within float rounding of a boundary either status is right.
            let ok_vs_outside = matches!(
                (&got, &want),
                (Status::Ok(_), Status::Outside) | (Status::Outside, Status::Ok(_))
            );
            assert!(
                float_status_flip(&artifact, &rounded, ok_vs_outside, scale).is_some(),
                "{}: f32 at {rounded:?}: generated {got:?}, reference {want:?}",
                c.file
            );
            float_boundary += 1;
        }
        assert!(
            float_boundary * 1000 <= float_states,
            "{}: {float_boundary} of {float_states} float states at a boundary",
            c.file
        );
        // The test means something only if every status occurs.
        assert!(
            counts.iter().all(|k| *k > 0),
            "{}: statuses {counts:?}",
            c.file
        );
        eprintln!(
            "{}: {} states (ok, outside, non-finite = {counts:?}), {} facet states",
            c.file,
            counts.iter().sum::<usize>(),
            facets.len()
        );
    }
}

#[test]
fn overlapping_artifact_picks_the_lowest_value_and_ties_go_first() {
    // A (z = 1, J = θ) against B (z = −θ, J = 0.25 − θ): A below θ = 0.125, B above, A at the tie.
    assert_eq!(overlap64::evaluate(&[-1.5]), Ok([1.0]));
    assert_eq!(overlap64::evaluate(&[0.1]), Ok([1.0]));
    assert_eq!(overlap64::evaluate(&[0.125]), Ok([1.0]));
    assert_eq!(overlap64::evaluate(&[0.5]), Ok([-0.5]));
    assert_eq!(
        overlap64::evaluate(&[2.5]),
        Err(overlap64::EvalError::Outside)
    );
    assert_eq!(overlap32::evaluate(&[0.5]), Ok([-0.5f32]));
    assert_eq!(
        overlap32::evaluate(&[f32::NAN]),
        Err(overlap32::EvalError::NonFinite)
    );
}

#[test]
fn generated_module_shape() {
    assert_eq!((clip64::NTHETA, clip64::NU, clip64::NLAWS), (1, 1, 3));
    assert_eq!(clip64::THETA_NAMES, ["theta"]);
    assert_eq!(di2_64::OUTPUT_NAMES, ["u1"]);
    assert_eq!(di2_64::DOMAIN_MAX, [10.0, 10.0]);
    const { assert!(!clip64::OVERLAPPING && overlap64::OVERLAPPING) };
    assert_eq!(clip64::locate(&[0.0]), Ok(0));
    assert_eq!(clip64::evaluate(&[-1.5]), Ok([1.0]));
    assert_eq!(clip64::evaluate(&[0.25]), Ok([-0.25]));
    assert_eq!(clip64::evaluate(&[2.0]), Ok([-1.0]));
    assert_eq!(clip64::evaluate(&[2.1]), Err(clip64::EvalError::Outside));
    assert_eq!(clip64::evaluate(&[-2.1]), Err(clip64::EvalError::Outside));
    let e: clip32::EvalError = clip32::evaluate(&[f32::INFINITY]).unwrap_err();
    assert_eq!(e.to_string(), "state has a NaN or infinite entry");
}

#[test]
fn no_std_consumer_works() {
    assert_eq!(tessera_nostd_consumer::control([0.0, 0.0]), 0.0);
    assert_eq!(tessera_nostd_consumer::control([f64::NAN, 0.0]), 0.0);
    assert_eq!(tessera_nostd_consumer::control_overlap_f32(0.5), Some(-0.5));
    assert_eq!(tessera_nostd_consumer::control_overlap_f32(3.0), None);
}
