"""Compares a peer's answers with Tessera's on the same states (stdlib only).

    python3 check_peer.py TESSERA_EVAL.csv PEER_DUMP

TESSERA_EVAL.csv: `tessera eval ARTIFACT --points STATES.csv` (status,u1,...). PEER_DUMP: one
line a state, `flag z_1 ... z_nu`, flag > 0 meaning solved/located. Prints
`status mismatches M of N, max Δu D` (D over the states both solved).
"""
import sys

tess = [l.strip().split(",") for l in open(sys.argv[1]) if l.strip()]
peer = [l.split() for l in open(sys.argv[2]) if l.strip()]
assert len(tess) == len(peer), (len(tess), len(peer))
mis, maxd = 0, 0.0
for t, p in zip(tess, peer):
    tok, pok = t[0] == "ok", float(p[0]) > 0
    if tok != pok:
        mis += 1
    elif tok:
        maxd = max([maxd] + [abs(float(a) - float(b)) for a, b in zip(t[1:], p[1:])])
print(f"status mismatches {mis} of {len(tess)}, max Δu {maxd:.1e}")
