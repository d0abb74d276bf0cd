//! Random mpQPs for benchmarks and tests (H = MMᵀ, feasible by construction, fixed seeds).
//! Owned by the benchmark work item.
