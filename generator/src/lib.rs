//! Tessera: explicit model predictive control by multi-parametric quadratic programming.
//!
//! The pipeline is `problem` (TOML/JSON) → `condense` (CFTOC → mpQP) → `solver` (every critical
//! region) → `artifact` (versioned JSON) → evaluators, tree and emitters.
//!
//! With `default-features = false` only the artifact types, the reference evaluator and the small
//! self-contained helpers are built; that is what the proc macro depends on.

// `!(x > tol)` is deliberate throughout: it is true for NaN, so a NaN fails the test it meets.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod artifact;
pub mod emit;
pub mod evaluate;
pub mod hash;
pub mod law_index;
pub mod output;
pub mod points;
pub mod review;
pub mod rng;
/// The search tree: evaluator always, builder with `synthesis`.
pub mod tree;

#[cfg(feature = "synthesis")]
pub mod condense;
#[cfg(all(feature = "synthesis", feature = "emit-rust", feature = "emit-c"))]
pub mod generate;
#[cfg(feature = "synthesis")]
pub mod linalg;
#[cfg(feature = "synthesis")]
pub mod lp;
#[cfg(feature = "synthesis")]
pub mod model;
#[cfg(feature = "synthesis")]
pub mod mpqp;
#[cfg(feature = "synthesis")]
pub mod oracle;
#[cfg(feature = "synthesis")]
pub mod partition_plot;
#[cfg(feature = "synthesis")]
pub mod polytope;
#[cfg(feature = "synthesis")]
pub mod problem;
#[cfg(feature = "synthesis")]
pub mod pwa;
#[cfg(feature = "synthesis")]
pub mod qp;
#[cfg(feature = "synthesis")]
pub mod random_mpqp;
#[cfg(feature = "synthesis")]
pub mod report;
#[cfg(feature = "synthesis")]
pub mod shard;
#[cfg(feature = "synthesis")]
pub mod sim;
#[cfg(feature = "synthesis")]
pub mod solver;
#[cfg(feature = "synthesis")]
pub mod synth;
#[cfg(feature = "synthesis")]
pub mod verify;

/// The allocator that the `tessera` binary and the benchmarks install
/// (`#[global_allocator] static ALLOC: tessera::SolverAllocator = tessera::SolverAllocator;`):
/// the solver allocates and frees millions of small blocks from every rayon thread, which
/// glibc's allocator answered with trimming and fresh page faults (see the `mimalloc` entry of
/// generator/Cargo.toml). A library cannot choose the allocator of its users; a program that
/// synthesises large problems should install this one too.
#[cfg(feature = "synthesis")]
pub use mimalloc::MiMalloc as SolverAllocator;
