//! The mpQP solver: every full-dimensional critical region of the feasible parameter set.
