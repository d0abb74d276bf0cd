#!/usr/bin/env python3
"""Merges Tessera's bench JSON lines and ppopt_run.py's JSON lines into one Markdown table.

    table.py --tessera tessera.jsonl --ppopt ppopt.jsonl

Rows are problems (matched by name: the bench binary's `problem`, the stem of ppopt_run.py's
`file`). Per PPOPT algorithm: regions (marked `≠` when they differ from Tessera's), the minimum
solve time in ms (excluding PPOPT's MPQP_Program construction, which is reported once per problem
as `PPOPT setup ms`), and the ratio PPOPT ms / Tessera ms (> 1: Tessera is faster). Either file
may be missing or partial.
"""

import argparse
import json
import os


def read_jsonl(path):
    if not path or not os.path.exists(path):
        return []
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def fmt_ms(x):
    return "" if x is None else (f"{x:.1f}" if x >= 10 else f"{x:.2f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tessera")
    ap.add_argument("--ppopt")
    args = ap.parse_args()

    tessera = {r["problem"]: r for r in read_jsonl(args.tessera)}
    ppopt = {}
    algorithms = []
    for r in read_jsonl(args.ppopt):
        name = os.path.splitext(os.path.basename(r["file"]))[0]
        ppopt.setdefault(name, {})
        if r.get("algorithm") is None:
            ppopt[name]["__error__"] = r.get("error")
            continue
        ppopt[name][r["algorithm"]] = r
        ppopt[name]["__setup__"] = r.get("setup_seconds")
        if r["algorithm"] not in algorithms:
            algorithms.append(r["algorithm"])

    names = list(tessera) + [n for n in ppopt if n not in tessera]
    head = ["problem", "Tessera regions", "Tessera ms", "Tessera tree ms", "PPOPT setup ms"]
    for a in algorithms:
        head += [f"{a} regions", f"{a} ms", f"{a} ×"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" + "---:|" * (len(head) - 1))
    for name in names:
        t = tessera.get(name, {})
        t_regions = t.get("regions")
        t_ms = t.get("min_ms")
        if "skipped" in t:
            t_cell = ("skipped", "", "")
        elif "error" in t:
            t_cell = ("error", "", "")
        else:
            t_cell = ("" if t_regions is None else str(t_regions), fmt_ms(t_ms), fmt_ms(t.get("tree_ms")))
        p = ppopt.get(name, {})
        setup = p.get("__setup__")
        row = [name, *t_cell, fmt_ms(None if setup is None else setup * 1e3)]
        for a in algorithms:
            r = p.get(a)
            if r is None:
                row += ["", "", ""]
                continue
            if r.get("error"):
                err = "timeout" if "timeout" in r["error"] else "error"
                row += [err if r.get("regions") is None else f"{r['regions']} ({err})", "", ""]
                continue
            regions = str(r["regions"])
            if t_regions is not None and r["regions"] != t_regions:
                regions += " ≠"
            ms = r["seconds"] * 1e3
            ratio = f"{ms / t_ms:.1f}" if t_ms else ""
            row += [regions, fmt_ms(ms), ratio]
        print("| " + " | ".join(row) + " |")
    errors = [(n, p["__error__"]) for n, p in ppopt.items() if p.get("__error__")]
    errors += [(n, t["error"]) for n, t in tessera.items() if t.get("error")]
    errors += [(f"{n} ({a})", r["error"]) for n, p in ppopt.items() for a, r in p.items()
               if isinstance(r, dict) and r.get("error")]
    if errors:
        print()
        for n, e in errors:
            print(f"- {n}: {e}")


if __name__ == "__main__":
    main()
