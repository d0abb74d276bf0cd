#!/usr/bin/env bash
# Side-by-side benchmark: Tessera (timed in-process by the `synthesis` bench binary, so process
# start-up is excluded) against PPOPT's mpQP algorithms on the same mpQPs.
#
#   bench/peers/compare.sh [--only A,B] [--repeat K] [--tessera-repeat K] [--timeout S]
#                          [--algorithms a,b] [--out DIR] [--skip-tessera] [--skip-ppopt]
#
# --repeat: PPOPT's runs per algorithm (default 3). --tessera-repeat: Tessera's (default 20, capped
# by the bench's 60 s budget per problem): a 3-5 ms problem needs more than 3 runs for a stable
# minimum (quadrotor_m1_torques_ts01_n4 on 2026-12-21: 5.00 ms in 3 runs, 3.13 ms in 20).
#
# Steps: (1) bench/peers/setup.sh; (2) export every benchmark problem as raw mpQP JSON: problem
# files with `tessera mpqp problems/X.toml -o DIR/X.json`, random mpQPs with the bench binary's
# `--export DIR`; (3) time Tessera with `cargo bench -p tessera --bench synthesis -- --json`;
# (4) time PPOPT with ppopt_run.py; (5) print the merged Markdown table (table.py).
# Everything lands in DIR (default ${TMPDIR:-/tmp}/tessera-peers): *.json problems,
# tessera.jsonl, tessera.md, ppopt.jsonl, compare.md.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${TMPDIR:-/tmp}/tessera-peers"
only="" repeat=3 tessera_repeat=20 timeout=300 algorithms="" skip_tessera=0 skip_ppopt=0
while [ $# -gt 0 ]; do
    case "$1" in
        --only) only="$2"; shift 2 ;;
        --repeat) repeat="$2"; shift 2 ;;
        --tessera-repeat) tessera_repeat="$2"; shift 2 ;;
        --timeout) timeout="$2"; shift 2 ;;
        --algorithms) algorithms="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        --skip-tessera) skip_tessera=1; shift ;;
        --skip-ppopt) skip_ppopt=1; shift ;;
        -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
done
mkdir -p "$out"
cd "$root"
target="${CARGO_TARGET_DIR:-$root/target}"
only_args=()
[ -n "$only" ] && only_args=(--only "$only")

echo "== setup (PPOPT venv)" >&2
bash "$here/setup.sh" >&2
py="$here/.venv/bin/python"

echo "== build" >&2
cargo build --release -p tessera --bin tessera >&2
bench() { cargo bench -q -p tessera --bench synthesis -- "$@"; }

echo "== export mpQPs to $out" >&2
bench --export "$out" >&2
mapfile -t names < <(bench --list "${only_args[@]}")
files=()
for name in "${names[@]}"; do
    json="$out/$name.json"
    case "$name" in
        random_*) ;;
        *)
            toml="problems/$name.toml"
            if [ ! -f "$toml" ]; then
                echo "skip $name: $toml missing" >&2; continue
            fi
            rm -f "$json"
            if ! "$target/release/tessera" mpqp "$toml" -o "$json" >&2; then
                echo "skip $name: 'tessera mpqp $toml -o $json' failed" >&2; rm -f "$json"; continue
            fi ;;
    esac
    if [ -f "$json" ]; then
        files+=("$json")
    else
        echo "skip $name: no $json was written (is 'tessera mpqp' implemented?)" >&2
    fi
done

if [ "$skip_tessera" = 0 ]; then
    echo "== Tessera (cargo bench)" >&2
    bench --repeat "$tessera_repeat" --json "$out/tessera.jsonl" "${only_args[@]}" | tee "$out/tessera.md" >&2
fi

if [ "$skip_ppopt" = 0 ] && [ ${#files[@]} -gt 0 ]; then
    echo "== PPOPT" >&2
    algo_args=()
    [ -n "$algorithms" ] && algo_args=(--algorithms "$algorithms")
    "$py" "$here/ppopt_run.py" "${files[@]}" --repeat "$repeat" --timeout "$timeout" \
        "${algo_args[@]}" | tee "$out/ppopt.jsonl" >&2
fi

"$py" "$here/table.py" --tessera "$out/tessera.jsonl" --ppopt "$out/ppopt.jsonl" | tee "$out/compare.md"
