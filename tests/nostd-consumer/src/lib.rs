//! A `no_std` library that compiles two controllers with `include_controller!`: that it builds
//! (as part of `cargo test --workspace`) is the test that the generated code needs neither `std`
//! nor `alloc`.

#![no_std]
#![forbid(unsafe_code)]
#![deny(warnings)]

tessera_macros::include_controller!("../fixtures/double_integrator_n2.json", name = di);
tessera_macros::include_controller!(
    "../fixtures/scalar_overlap.json",
    name = overlap,
    precision = f32,
    vis = pub(crate),
);

/// The double integrator's input at `x`, or a safe zero input outside the feasible set (or for a
/// non-finite state).
pub fn control(x: [f64; di::NTHETA]) -> f64 {
    match di::evaluate(&x) {
        Ok([u]) => u,
        Err(di::EvalError::Outside | di::EvalError::NonFinite) => 0.0,
    }
}

/// The overlapping scalar controller in f32; `None` when it has no law at `theta`.
pub fn control_overlap_f32(theta: f32) -> Option<f32> {
    overlap::evaluate(&[theta]).ok().map(|[u]| u)
}
