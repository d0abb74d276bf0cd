"""PPOPT's point location on the evaluation benchmark's states.

    .venv/bin/python eval/ppopt_eval.py MPQP.json STATES.txt OUTDIR [--algorithm graph]
        [--timeout S] [--upop-template PATH] [--python-states K]

1. Solves the raw mpQP (`tessera mpqp PROBLEM -o MPQP.json`) with PPOPT (the mapping and solver
   routing of ../ppopt_run.py; default algorithm `graph`) in this process, with a timeout.
2. Exports the solution as C++ with `ppopt.upop.linear_code_gen.generate_code_cpp(solution,
   'double')` into OUTDIR/upop.hpp (timed by upop_bench.cpp). PPOPT 1.6.12's wheel (and the 1.4.0 sdist) on
   PyPI do not contain `ppopt/upop/lib_upop/` (the C++ template `upop_cpp_template.py` that
   generate_code_cpp imports), so the export fails with ModuleNotFoundError unless
   --upop-template names a copy of `src/ppopt/upop/lib_upop/upop_cpp_template.py` from PPOPT's
   GitHub repository; it is then installed into the venv's ppopt package (with an empty JS
   template, which the module imports too).
3. Times PPOPT's Python point location (`ppopt.upop.point_location.PointLocation`, numba) on the
   first K states (default all), per call, and an empty Python call on the same loop for the
   interpreter's per-call overhead.

Prints one JSON object: regions, solve_s, cpp (path or the error), python ns per locate, the
per-call overhead, and how many states PPOPT located in a region.
"""
import argparse
import json
import os
import signal
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import ppopt_run  # noqa: E402


def read_states(path):
    with open(path) as fh:
        count, nt = (int(x) for x in fh.readline().split())
        data = np.loadtxt(fh, ndmin=2) if count else np.zeros((0, nt))
    assert data.shape == (count, nt), data.shape
    return data


def install_template(path):
    import ppopt.upop as upop

    d = os.path.join(os.path.dirname(upop.__file__), "lib_upop")
    os.makedirs(d, exist_ok=True)
    with open(path) as src, open(os.path.join(d, "upop_cpp_template.py"), "w") as dst:
        dst.write(src.read())
    for name, body in (("__init__.py", ""), ("upop_js_template.py", "js_upop = ''\n")):
        p = os.path.join(d, name)
        if not os.path.exists(p):
            with open(p, "w") as fh:
                fh.write(body)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mpqp")
    ap.add_argument("states")
    ap.add_argument("outdir")
    ap.add_argument("--algorithm", default="graph")
    ap.add_argument("--timeout", type=float, default=900)
    ap.add_argument("--upop-template")
    ap.add_argument("--python-states", type=int, default=0)
    ap.add_argument("--cache", help="pickle of the PPOPT solution: loaded when present, else written")
    a = ap.parse_args()
    os.makedirs(a.outdir, exist_ok=True)
    out = {"mpqp": a.mpqp}

    q = ppopt_run.load_mpqp(a.mpqp)
    program = ppopt_run.to_ppopt(q)
    gurobi = ppopt_run.install_solver_patches("glpk")
    from ppopt.mp_solvers.solve_mpqp import mpqp_algorithm, solve_mpqp

    def timeout(*_):
        raise TimeoutError(f"PPOPT {a.algorithm} did not finish in {a.timeout} s")

    import pickle

    if a.cache and os.path.exists(a.cache):
        with open(a.cache, "rb") as fh:
            sol, out["solve_s"] = pickle.load(fh)
        out["cached"] = a.cache
    else:
        signal.signal(signal.SIGALRM, timeout)
        signal.alarm(int(a.timeout))
        t0 = time.perf_counter()
        try:
            sol = solve_mpqp(program, mpqp_algorithm[a.algorithm])
        except TimeoutError as e:
            out["error"] = str(e)
            print(json.dumps(out))
            return
        finally:
            signal.alarm(0)
        out["solve_s"] = time.perf_counter() - t0
        if a.cache:
            with open(a.cache, "wb") as fh:
                pickle.dump((sol, out["solve_s"]), fh)
    out["algorithm"] = a.algorithm
    out["regions"] = len(sol.critical_regions)
    out["gurobi_calls"] = sum(gurobi.values())

    # C++ export
    if a.upop_template:
        install_template(a.upop_template)
    try:
        from ppopt.upop.linear_code_gen import generate_code_cpp

        code = generate_code_cpp(sol, "double")
        hpp = os.path.join(a.outdir, "upop.hpp")
        with open(hpp, "w") as fh:
            fh.write(code)
        out["cpp"] = hpp
    except Exception as e:  # reported, not hidden
        out["cpp_error"] = f"{type(e).__name__}: {e}"

    # Python point location
    from ppopt.upop.point_location import PointLocation

    states = read_states(a.states)
    k = a.python_states or len(states)
    thetas = [states[i].reshape(-1, 1) for i in range(k)]
    pl = PointLocation(sol)
    pl.locate(thetas[0])  # numba compilation
    best, found = float("inf"), 0
    for _ in range(3):
        t0 = time.perf_counter_ns()
        found = sum(1 for t in thetas if pl.locate(t) >= 0)
        best = min(best, time.perf_counter_ns() - t0)
    noop = lambda t: 0  # noqa: E731
    t0 = time.perf_counter_ns()
    sum(1 for t in thetas if noop(t) >= 0)
    out["python_states"] = k
    out["python_locate_ns"] = best / k
    out["python_call_overhead_ns"] = (time.perf_counter_ns() - t0) / k
    out["python_located"] = found
    print(json.dumps(out))


if __name__ == "__main__":
    main()
