"""Writes a raw mpQP JSON (`tessera mpqp PROBLEM -o FILE.json`) as the whitespace-separated
text that daqp_bench.c reads: `n m p nu`, then H (n×n), f, F (n×p), A (m×n), b, B (m×p), one
equality flag per row of A, all row-major. nu (outputs) is the first argument after the files.
Standard library only.

    python3 mpqp_to_txt.py IN.json OUT.txt NU
"""
import json
import sys


def main():
    src, dst, nu = sys.argv[1], sys.argv[2], int(sys.argv[3])
    q = json.load(open(src))
    H, f, F, A, b, B = (q[k] for k in ("H", "f", "F", "A", "b", "B"))
    n, m = len(H), len(A)
    p = len(q["theta_min"])
    eq = set(q.get("equalities") or [])
    rows = [f"{n} {m} {p} {nu}"]
    flat = lambda M: " ".join(repr(float(x)) for r in M for x in r)
    vec = lambda v: " ".join(repr(float(x)) for x in v)
    if m and not B:
        B = [[0.0] * p for _ in range(m)]
    rows += [flat(H), vec(f), flat(F) if p else "", flat(A), vec(b), flat(B)]
    rows.append(" ".join("1" if i in eq else "0" for i in range(m)))
    open(dst, "w").write("\n".join(rows) + "\n")


if __name__ == "__main__":
    main()
