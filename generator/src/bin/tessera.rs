//! The `tessera` command line. Owned by the oracle/verify/CLI work item.
fn main() {}
