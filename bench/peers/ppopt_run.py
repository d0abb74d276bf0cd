#!/usr/bin/env python3
"""Solve a raw mpQP JSON (Tessera's exchange format) with PPOPT's mpQP algorithms and time them.

    ppopt_run.py FILE.json [FILE.json ...] [--algorithms geometric,graph,...] [--repeat K]
                 [--timeout SECONDS] [--active-sets DIR]

Tessera's mpQP (generator/src/mpqp.rs):

    min_z ½ zᵀHz + (f + Fθ)ᵀz + ½ θᵀYθ + cᵀθ + c0   s.t.  A z ≤ b + B θ  (rows `equalities` with =),
                                                           theta_min ≤ θ ≤ theta_max

PPOPT's MPQP_Program (ppopt/mpqp_program.py, 1.6.12):

    min_x ½ xᵀQx + θᵀHᵀx + cᵀx + c_c + c_tᵀθ + ½ θᵀQ_tθ   s.t.  A x ≤ b + F θ,  A_t θ ≤ b_t

and `solve_theta` uses the linear term `H @ θ + c`, so PPOPT's H is n×p. The map is therefore
Q = H, c = f, H_ppopt = F (n×p, no transpose), A = A, b = b, F_ppopt = B, equality_indices =
equalities, A_t = [I; −I], b_t = [theta_max; −theta_min], c_c = c0, c_t = c, Q_t = Y.

Sub-solvers are chosen explicitly: LP `glpk` (through cvxopt), QP `daqp`. PPOPT's default depends
on which modules happen to be imported, and Gurobi (when present) is several times slower here.

For each file and algorithm, one JSON line on stdout:
    {"file", "name", "algorithm", "seconds" (min over repeats), "median_seconds", "runs",
     "setup_seconds" (building MPQP_Program, incl. its redundant-constraint removal), "regions",
     "error" (only on failure or timeout)}
     "gurobi_calls" (calls PPOPT still made to Gurobi in the last run: 0 unless --ppopt-defaults),
Every run is a forked child with a wall-clock timeout, so a hanging algorithm cannot hang the run.

--active-sets DIR also writes, after each run (untimed), DIR/NAME.ALGORITHM.json:
    {"regions", "active_sets": [sorted row indices of FILE, ...] (sorted)}
with PPOPT's row numbers (after its redundant-constraint removal) mapped back to the file's rows,
for `active_sets.py`, which compares them with a Tessera artifact's.
"""

import argparse
import json
import multiprocessing as mp
import os
import signal
import statistics
import sys
import time
import traceback
import warnings

import numpy as np

# The serial algorithms of ppopt.mp_solvers.solve_mpqp.mpqp_algorithm and the two parallel graph
# algorithms (a process pool over the machine's cores), which were PPOPT's fastest on the
# mid-sized problems on 2 cores (docs/benchmarks.md, 2026-12-18). The other parallel ones
# (combinatorial_parallel*, geometric_parallel*) were slower than a serial algorithm on every
# problem tried; ask for them with --algorithms.
DEFAULT_ALGORITHMS = ["combinatorial", "combinatorial_graph", "graph", "graph_exp", "geometric",
                      "graph_parallel", "graph_parallel_exp"]


def load_mpqp(path):
    with open(path) as fh:
        d = json.load(fh)
    kind = d.get("kind", "mpqp")
    if kind != "mpqp":
        raise ValueError(f"{path}: kind = {kind!r}, expected 'mpqp'")

    def mat(key, rows, cols):
        m = np.array(d[key], dtype=float).reshape(rows, cols)
        return m

    f = np.array(d["f"], dtype=float)
    n = f.shape[0]
    tmin = np.array(d["theta_min"], dtype=float)
    tmax = np.array(d["theta_max"], dtype=float)
    p = tmin.shape[0]
    b = np.array(d["b"], dtype=float)
    m = b.shape[0]
    out = {
        "name": d.get("name", os.path.splitext(os.path.basename(path))[0]),
        "H": mat("H", n, n),
        "f": f,
        "F": mat("F", n, p) if p else np.zeros((n, 0)),
        "A": mat("A", m, n),
        "b": b,
        "B": mat("B", m, p) if p else np.zeros((m, 0)),
        "equalities": sorted(int(i) for i in d.get("equalities", [])),
        "theta_min": tmin,
        "theta_max": tmax,
        "Y": mat("Y", p, p) if "Y" in d else np.zeros((p, p)),
        "c": np.array(d["c"], dtype=float) if "c" in d else np.zeros(p),
        "c0": float(d.get("c0", 0.0)),
    }
    if not (np.all(np.isfinite(tmin)) and np.all(np.isfinite(tmax))):
        raise ValueError(f"{path}: theta box must be finite")
    return out


def to_ppopt(q):
    """Builds PPOPT's MPQP_Program for Tessera's mpQP `q` (see the module docstring)."""
    from ppopt.mpqp_program import MPQP_Program
    from ppopt.solver import Solver

    p = q["theta_min"].shape[0]
    col = lambda v: np.asarray(v, dtype=float).reshape(-1, 1)
    A_t = np.vstack([np.eye(p), -np.eye(p)])
    b_t = np.vstack([col(q["theta_max"]), -col(q["theta_min"])])
    solver = Solver({"lp": "glpk", "qp": "daqp"})
    return MPQP_Program(
        A=q["A"],
        b=col(q["b"]),
        c=col(q["f"]),
        H=q["F"],
        Q=q["H"],
        A_t=A_t,
        b_t=b_t,
        F=q["B"],
        c_c=np.array([[q["c0"]]]),
        c_t=col(q["c"]),
        Q_t=q["Y"],
        equality_indices=list(q["equalities"]),
        solver=solver,
    )


GUROBI_FUNCTIONS = ("solve_lp_gurobi", "solve_qp_gurobi", "solve_milp_gurobi", "solve_miqp_gurobi")


def install_solver_patches(lp_solver, patch_defaults=True):
    """Counts every call PPOPT still makes to Gurobi and, unless `patch_defaults` is false, routes
    the one known call that ignores the program's Solver to `lp_solver`.

    PPOPT 1.6.12 installs gurobipy as a dependency, and `CriticalRegion.is_full_dimension` (used by
    the combinatorial and graph algorithms on every region) calls `chebyshev_ball(E, f)` with its
    default `deterministic_solver='gurobi'`, whatever Solver the program was given. Returns the
    call counter (a dict) that the caller reports as `gurobi_calls`.
    """
    import ppopt.critical_region as cr
    import ppopt.solver as solver_mod
    import ppopt.solver_interface.solver_interface as si

    calls = {}
    for mod in (solver_mod, si):
        for name in GUROBI_FUNCTIONS:
            orig = getattr(mod, name)

            def counted(*a, _orig=orig, _name=name, **k):
                calls[_name] = calls.get(_name, 0) + 1
                return _orig(*a, **k)

            setattr(mod, name, counted)
    if patch_defaults:
        orig_ball = cr.chebyshev_ball

        def ball(*a, **k):
            k.setdefault("deterministic_solver", lp_solver)
            return orig_ball(*a, **k)

        cr.chebyshev_ball = ball
    return calls


def file_row_map(q, program):
    """PPOPT's constraint rows (after MPQP_Program's processing) as row indices of the file: each
    row [A −B b] of the program matched, after normalising its [A −B] part, to the file's."""
    def unit(m):
        return m / np.linalg.norm(m[:, :-1], axis=1, keepdims=True)

    ours = unit(np.hstack([q["A"], -q["B"], np.asarray(q["b"], float).reshape(-1, 1)]))
    theirs = unit(np.hstack([program.A, -program.F, np.asarray(program.b, float).reshape(-1, 1)]))
    rows = []
    for r in theirs:
        gap = np.abs(ours - r).max(axis=1)
        j = int(gap.argmin())
        if gap[j] > 1e-9:
            raise ValueError(f"PPOPT's constraint row {len(rows)} matches no row of the file (gap {gap[j]:.1e})")
        rows.append(j)
    return rows


def write_active_sets(path, rows, sol):
    sets = sorted(sorted(rows[i] for i in cr.active_set) for cr in sol.critical_regions)
    with open(path, "w") as f:
        json.dump({"regions": len(sets), "active_sets": sets}, f)


def _child(program, algorithm, conn, patch_defaults, dump=None):
    # Own process group, so that a timeout also ends the pool workers of the parallel algorithms.
    os.setsid()
    try:
        from ppopt.mp_solvers.solve_mpqp import mpqp_algorithm, solve_mpqp

        calls = install_solver_patches(program.solver.solvers["lp"], patch_defaults)

        algo = mpqp_algorithm[algorithm]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t0 = time.perf_counter()
            sol = solve_mpqp(program, algo)
            dt = time.perf_counter() - t0
        if dump is not None:
            write_active_sets(*dump, sol)
        conn.send({"seconds": dt, "regions": len(sol.critical_regions), "gurobi_calls": calls})
    except BaseException as e:  # report, never hang the parent
        conn.send({"error": f"{type(e).__name__}: {e}", "trace": traceback.format_exc(limit=3)})
    finally:
        conn.close()


def run_once(program, algorithm, timeout, patch_defaults=True, dump=None):
    """One timed run in a forked child; `dump` = (path, file_row_map) writes its active sets."""
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child,
                       args=(program, algorithm, child, patch_defaults, dump))
    proc.start()
    child.close()
    result = None
    if parent.poll(timeout):
        try:
            result = parent.recv()
        except EOFError:
            result = None
    proc.join(1.0)
    if proc.is_alive():
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.join()
        if result is None:
            return {"error": f"timeout after {timeout:g} s"}
    if result is None:
        return {"error": f"child exited with code {proc.exitcode} without a result"}
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--algorithms", default=",".join(DEFAULT_ALGORITHMS),
                    help="comma-separated mpqp_algorithm names, or 'all' (default: %(default)s)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per algorithm (default 3)")
    ap.add_argument("--timeout", type=float, default=300.0,
                    help="seconds per run before it is killed (default 300); after a timeout or "
                         "error the algorithm is not repeated on that file")
    ap.add_argument("--ppopt-defaults", action="store_true",
                    help="do not route CriticalRegion.is_full_dimension's LP away from PPOPT's "
                         "default (Gurobi); see install_solver_patches")
    ap.add_argument("--active-sets", metavar="DIR",
                    help="write each run's active sets to DIR/NAME.ALGORITHM.json (see above)")
    args = ap.parse_args(argv)
    if args.active_sets:
        os.makedirs(args.active_sets, exist_ok=True)

    # Results go to the real stdout; anything else that writes to fd 1 (gurobipy, installed as a
    # PPOPT dependency, prints its licence banner from C) is sent to stderr instead.
    out = os.fdopen(os.dup(1), "w", buffering=1)
    sys.stdout.flush()
    os.dup2(2, 1)

    def emit(obj):
        out.write(json.dumps(obj) + "\n")
        out.flush()

    from ppopt.mp_solvers.solve_mpqp import mpqp_algorithm

    if args.algorithms == "all":
        algorithms = [a.name for a in mpqp_algorithm]
    else:
        algorithms = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    for a in algorithms:
        if a not in mpqp_algorithm.__members__:
            ap.error(f"unknown algorithm {a!r}; PPOPT offers {', '.join(mpqp_algorithm.__members__)}")

    status = 0
    for path in args.files:
        base = {"file": path}
        try:
            q = load_mpqp(path)
            base["name"] = q["name"]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t0 = time.perf_counter()
                program = to_ppopt(q)
                setup = time.perf_counter() - t0
            base["setup_seconds"] = setup
            rows = file_row_map(q, program) if args.active_sets else None
        except Exception as e:
            emit({**base, "algorithm": None, "error": f"{type(e).__name__}: {e}"})
            status = 1
            continue
        for algorithm in algorithms:
            times, regions, error, gurobi_calls = [], None, None, {}
            dump = ((os.path.join(args.active_sets, f"{q['name']}.{algorithm}.json"), rows)
                    if args.active_sets else None)
            for _ in range(max(1, args.repeat)):
                r = run_once(program, algorithm, args.timeout, not args.ppopt_defaults, dump)
                if "error" in r:
                    error = r["error"]
                    break
                times.append(r["seconds"])
                if regions is not None and regions != r["regions"]:
                    error = f"region count changed between runs: {regions} then {r['regions']}"
                regions = r["regions"]
                gurobi_calls = r.get("gurobi_calls", {})
            line = {**base, "algorithm": algorithm, "regions": regions, "runs": len(times),
                    "seconds": min(times) if times else None,
                    "median_seconds": statistics.median(times) if times else None,
                    "gurobi_calls": sum(gurobi_calls.values())}
            if error is not None:
                line["error"] = error
            emit(line)
    return status


if __name__ == "__main__":
    sys.exit(main())
