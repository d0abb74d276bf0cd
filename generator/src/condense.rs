//! Condensing a CFTOC into an mpQP with θ = x(0). Owned by the problem-format work item.
