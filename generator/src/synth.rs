//! From a validated problem to an artifact: condense, solve, package.
