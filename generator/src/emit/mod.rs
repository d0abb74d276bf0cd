//! Code generators: the search tree of an artifact as source code.
//!
//! Not behind the `synthesis` feature: `include_controller!` and build scripts use the emitters
//! with only the artifact types.

#[cfg(feature = "emit-rust")]
pub mod rust;
