#!/usr/bin/env bash
# Alternates Tessera's generated C and PPOPT's point location in the same harness style, pinned to
# one core, and prints min / median / max ns per state of each and of the per-pair ratio. One
# timing per binary is too noisy on this VM (both programs speed up and slow down together by
# up to 1.6x between runs); the ratio of a pair run back to back is steadier.
#
#   bash bench/peers/eval/alternate.sh DIR NAME [ROUNDS] [REPS] [CPU]
#
# DIR is an `eval_compare.sh --out DIR` directory, which holds NAME.states, NAME.tessera_bench
# and NAME.upop_bench (built there by eval_compare.sh from generated/NAME.c and PPOPT's export).
set -euo pipefail
dir=$1 name=$2 rounds=${3:-20} reps=${4:-100} cpu=${5:-0}
states="$dir/$name.states"
n=$(head -1 "$states" | cut -d' ' -f1)
ns() { sed -n 's/.*ns_per_state=\([0-9.]*\).*/\1/p'; }
for _ in $(seq 1 "$rounds"); do
    t=$(taskset -c "$cpu" "$dir/$name.tessera_bench" "$states" "$n" "$reps" | ns)
    u=$(taskset -c "$cpu" "$dir/$name.upop_bench" "$states" "$n" nooverlap "$reps" | ns)
    echo "$t $u"
done | python3 -c '
import statistics as st, sys
rows = [list(map(float, l.split())) for l in sys.stdin]
def show(label, xs):
    print(f"{label:<28} min {min(xs):8.2f}  median {st.median(xs):8.2f}  max {max(xs):8.2f}")
show("tessera C ns/state", [r[0] for r in rows])
show("PPOPT locate_no_overlap ns", [r[1] for r in rows])
show("ratio PPOPT / tessera", [r[1] / r[0] for r in rows])
print(f"{len(rows)} pairs, best of '"$reps"' passes each, cpu '"$cpu"'")
'
