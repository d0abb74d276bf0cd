#!/usr/bin/env python3
"""Compare the critical regions of a Tessera artifact with PPOPT's, by active set.

    active_sets.py ARTIFACT.json PPOPT_SETS.json

ARTIFACT.json: `tessera synth FILE.json -o DIR` on a raw mpQP (its regions' `active_set` are row
indices of FILE); PPOPT_SETS.json: `ppopt_run.py FILE.json --active-sets DIR` (the same rows).
Prints both counts, the distinct active sets, and those found by one side only. The artifact is
read as a stream (a 260 000-region artifact is several GB), only its `active_set` lists.
"""

import json
import re
import sys

ACTIVE_SET = re.compile(rb'"active_set"\s*:\s*\[([0-9,\s]*)\]')
CHUNK = 1 << 26
# Longer than any one `"active_set": [...]` list, so that one cut by a chunk end is read whole.
OVERLAP = 1 << 20


def artifact_active_sets(path):
    sets, tail = [], b""
    with open(path, "rb") as f:
        while True:
            chunk = f.read(CHUNK)
            buf = tail + chunk
            # Unless this is the end, a list ending in the last OVERLAP bytes may be cut: it and
            # anything after it are read again with the next chunk.
            keep = max(0, len(buf) - OVERLAP)
            for m in ACTIVE_SET.finditer(buf):
                if chunk and m.end() > len(buf) - OVERLAP:
                    keep = m.start()
                    break
                sets.append(tuple(sorted(int(x) for x in m.group(1).split(b",") if x.strip())))
                keep = max(keep, m.end())
            if not chunk:
                return sets
            tail = buf[keep:]


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    ours = artifact_active_sets(argv[0])
    with open(argv[1]) as f:
        theirs = [tuple(s) for s in json.load(f)["active_sets"]]
    a, b = set(ours), set(theirs)
    print(f"Tessera: {len(ours)} regions, {len(a)} distinct active sets")
    print(f"PPOPT:   {len(theirs)} regions, {len(b)} distinct active sets")
    for label, only in (("only Tessera", sorted(a - b)), ("only PPOPT", sorted(b - a))):
        print(f"{label}: {len(only)}")
        for s in only[:20]:
            print("   ", list(s))
    return 0 if a == b and len(ours) == len(a) and len(theirs) == len(b) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
