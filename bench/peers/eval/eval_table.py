"""Merges the measurements of eval_compare.sh into one Markdown table (stdlib only).

    python3 eval_table.py RESULTS.jsonl DIVAN.txt

RESULTS.jsonl: one object a line, {"controller", "impl", "ns"?, "instr"?, "note"?} and one
{"controller", "regions", "ntheta", "nu", "states", "feasible"} per controller. DIVAN.txt: the
output of `cargo bench -p tessera-tests --bench evaluate`, whose median time per iteration (all
states) is divided by the state count.
"""
import json
import re
import sys

ROWS = [
    ("c_double", "generated C, double"),
    ("c_double_loop", "generated C, double, in the peers' harness (`tessera_bench.c`: best of REPS passes, as PPOPT's and DAQP's)"),
    ("c_float", "generated C, float"),
    ("rust_f64", "generated Rust, f64"),
    ("rust_f32", "generated Rust, f32"),
    ("tree", "tree evaluator (`tessera::tree::evaluate_tree`)"),
    ("sequential", "sequential search (`tessera::evaluate`)"),
    ("upop_nooverlap", "PPOPT C++ point location (`locate_no_overlap` + `evaluate_region`)"),
    ("upop_public", "PPOPT C++ `point_location` + `evaluate_region` (as exported)"),
    ("ppopt_python", "PPOPT Python `PointLocation.locate` (numba; per-call interpreter overhead included)"),
    ("daqp_cold", "DAQP 0.11.0 online QP, cold start (C)"),
    ("daqp_warm", "DAQP online QP, warm start from the previous state's working set (C)"),
    ("daqp_hot", "DAQP online QP, started at the state's own optimal working set (C, lower bound)"),
]
UNIT = {"ns": 1.0, "µs": 1e3, "us": 1e3, "ms": 1e6, "s": 1e9}


def parse_divan(path):
    """{(impl, controller): median ns per iteration} from divan's tree table."""
    out, group = {}, None
    t = r"([\d.]+)\s*(ns|µs|us|ms|s)\s*│"
    row = re.compile(r"^[│\s]+[├╰]─\s*([A-Za-z0-9_]+)\s+" + t + r"\s*" + t + r"\s*" + t)
    for line in open(path, encoding="utf-8"):
        m = re.match(r"^[├╰]─\s*([A-Za-z0-9_]+)\s", line)
        if m:
            group = m.group(1)
            continue
        m = row.match(line)
        if m and group:
            out[(group, m.group(1))] = float(m.group(6)) * UNIT[m.group(7)]
    return out


def fmt(x, digits=0):
    if x is None:
        return "–"
    if x >= 100:
        return f"{x:,.0f}".replace(",", " ")
    return f"{x:.{max(digits,1)}f}"


def main():
    res, info = {}, {}
    for line in open(sys.argv[1]):
        if not line.strip():
            continue
        d = json.loads(line)
        if "regions" in d:
            info[d["controller"]] = d
        else:
            res.setdefault((d["controller"], d["impl"]), {}).update({k: v for k, v in d.items() if v is not None})
    divan = parse_divan(sys.argv[2]) if len(sys.argv) > 2 else {}
    for (imp, ctrl), t in divan.items():
        if ctrl in info:
            res.setdefault((ctrl, imp), {})["ns"] = t / info[ctrl]["states"]
    for ctrl, c in info.items():
        print(f"\n**{ctrl}**: {c['regions']} regions, θ ∈ R^{c['ntheta']}, {c['nu']} outputs; "
              f"{c['states']} states, {c['feasible']} feasible\n")
        # Times are compared with the generated C timed the way the peers are (best pass of a
        # C loop) when that was measured; instructions with the callgrind count of the C.
        base = res.get((ctrl, "c_double"), {})
        base_ns = res.get((ctrl, "c_double_loop"), base).get("ns")
        which = "peers' harness" if (ctrl, "c_double_loop") in res else "divan"
        print(f"| evaluator | ns / eval | instructions / eval | × generated C (ns, {which}) | × generated C (instr) |")
        print("| --- | ---: | ---: | ---: | ---: |")
        notes = []
        for key, label in ROWS:
            r = res.get((ctrl, key))
            if not r:
                continue
            ns, ins = r.get("ns"), r.get("instr")
            rn = f"{ns / base_ns:.1f}" if ns and base_ns else "–"
            ri = f"{ins / base['instr']:.1f}" if ins and base.get("instr") else "–"
            if r.get("note"):
                notes.append(f"{len(notes) + 1}. " + r["note"].replace("|du|", "Δu").strip())
                label += f" [{len(notes)}]"
            print(f"| {label} | {fmt(ns, 1)} | {fmt(ins)} | {rn} | {ri} |")
        if notes:
            print()
            print("\n".join(notes))
        fails = [(k, v["error"]) for (cc, k), v in res.items() if cc == ctrl and v.get("error")]
        for k, e in fails:
            print(f"\n- {k}: not measured: {e}")


if __name__ == "__main__":
    main()
