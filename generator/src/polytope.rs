//! H-polytopes {θ : Aθ ≤ b}: normalisation, Chebyshev ball, redundancy removal.
