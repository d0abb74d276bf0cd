#!/usr/bin/env bash
# Checks the Python side alone (no Tessera needed): the double integrator N = 2, condensed by
# make_double_integrator.py, must give 9 critical regions with every serial PPOPT algorithm.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh" >/dev/null
py="$here/.venv/bin/python"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$py" "$here/make_double_integrator.py" "$tmp/di2.json" --horizon 2 --r 1 --xmax 10 --terminal q
"$py" "$here/ppopt_run.py" "$tmp/di2.json" --repeat 1 --timeout 120 2>/dev/null > "$tmp/out.jsonl"
"$py" - "$tmp/out.jsonl" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1])]
bad = [r for r in rows if r.get("error") or r["regions"] != 9 or r["gurobi_calls"] != 0]
for r in rows:
    print(f'{r["algorithm"]}: {r["regions"]} regions, {r["seconds"]*1e3:.1f} ms')
print(f"{len(rows) - len(bad)} passed, {len(bad)} failed")
sys.exit(1 if bad or not rows else 0)
PY
