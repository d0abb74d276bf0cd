#!/usr/bin/env python3
"""Writes a condensed double-integrator CFTOC as a raw mpQP JSON, independently of Tessera.

    make_double_integrator.py OUT.json [--horizon N] [--r R] [--umax U] [--xmax X]
                              [--terminal {dare,q,zero}] [--b2 B2]

System x⁺ = [[1, 1], [0, 1]] x + [[b1], [b2]] u, cost Σ_{k<N} xₖᵀQxₖ + uₖᵀRuₖ + x_NᵀPx_N with
Q = I, |u| ≤ umax, |x(k)|∞ ≤ xmax for k = 1..N, θ = x(0) ∈ [−xmax, xmax]². Condensed with
z = (u(0), …, u(N−1)): the cost becomes ½ zᵀHz + (Fθ)ᵀz + ½ θᵀYθ with H = 2(R̄ + ΓᵀQ̄Γ),
F = 2ΓᵀQ̄Φ, Y = 2(Q + ΦᵀQ̄Φ) (x(k) = Φₖθ + Γₖz). It is a check of the PPOPT side that does not
need Tessera's condensing; the Tessera problem files are exported with `tessera mpqp`.
"""

import argparse
import json

import numpy as np


def dare(A, B, Q, R, iters=100000, tol=1e-13):
    P = Q.copy()
    for _ in range(iters):
        K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        Pn = Q + A.T @ P @ (A - B @ K)
        if np.max(np.abs(Pn - P)) < tol:
            return Pn
        P = Pn
    return P


def condense(A, B, Q, R, P, N, umax, xmax):
    nx, nu = B.shape
    Phi = [np.linalg.matrix_power(A, k) for k in range(N + 1)]
    Gam = []
    for k in range(N + 1):
        G = np.zeros((nx, nu * N))
        for j in range(k):
            G[:, j * nu:(j + 1) * nu] = Phi[k - 1 - j] @ B
        Gam.append(G)
    H = np.kron(np.eye(N), R) * 2.0
    F = np.zeros((nu * N, nx))
    Y = 2.0 * Q.copy()
    for k in range(1, N + 1):
        W = P if k == N else Q
        H += 2.0 * Gam[k].T @ W @ Gam[k]
        F += 2.0 * Gam[k].T @ W @ Phi[k]
        Y += 2.0 * Phi[k].T @ W @ Phi[k]
    rows_a, rows_b, rows_B = [], [], []
    for j in range(N * nu):  # u bounds
        e = np.zeros(N * nu)
        e[j] = 1.0
        for s in (1.0, -1.0):
            rows_a.append(s * e)
            rows_b.append(umax)
            rows_B.append(np.zeros(nx))
    for k in range(1, N + 1):  # state bounds: ±(Φθ + Γz) ≤ xmax
        for i in range(nx):
            for s in (1.0, -1.0):
                rows_a.append(s * Gam[k][i])
                rows_b.append(xmax)
                rows_B.append(-s * Phi[k][i])
    return H, F, Y, np.array(rows_a), np.array(rows_b), np.array(rows_B)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--horizon", type=int, default=2)
    ap.add_argument("--r", type=float, default=1.0)
    ap.add_argument("--umax", type=float, default=1.0)
    ap.add_argument("--xmax", type=float, default=10.0)
    ap.add_argument("--b1", type=float, default=0.0)
    ap.add_argument("--b2", type=float, default=1.0)
    ap.add_argument("--terminal", choices=["dare", "q", "zero"], default="q")
    args = ap.parse_args()
    A = np.array([[1.0, 1.0], [0.0, 1.0]])
    B = np.array([[args.b1], [args.b2]])
    Q = np.eye(2)
    R = np.array([[args.r]])
    P = {"dare": lambda: dare(A, B, Q, R), "q": lambda: Q, "zero": lambda: 0 * Q}[args.terminal]()
    H, F, Y, Am, b, Bm = condense(A, B, Q, R, P, args.horizon, args.umax, args.xmax)
    out = {
        "kind": "mpqp",
        "name": f"double_integrator_n{args.horizon}_python",
        "H": H.tolist(), "f": [0.0] * H.shape[0], "F": F.tolist(),
        "A": Am.tolist(), "b": b.tolist(), "B": Bm.tolist(), "equalities": [],
        "theta_min": [-args.xmax] * 2, "theta_max": [args.xmax] * 2,
        "Y": Y.tolist(), "c": [0.0, 0.0], "c0": 0.0,
    }
    with open(args.out, "w") as fh:
        json.dump(out, fh)


if __name__ == "__main__":
    main()
