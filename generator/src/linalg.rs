//! Small dense linear-algebra helpers: DARE, zero-order-hold discretisation, symmetry and
//! definiteness checks, condition numbers. Owned by the problem-format work item.
