//! `include_controller!` lands with the code-generation issue; the crate exists so that the
//! workspace layout is fixed from the start.
