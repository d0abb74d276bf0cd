#!/usr/bin/env bash
# Evaluation speed of the controllers in generated/ against sequential search, the tree
# evaluator, PPOPT's point location and DAQP's online QP, on the same states; prints one
# Markdown table per controller (ns per evaluation and instructions per evaluation) and the
# Cortex-M4F flash bytes from bench/arm-size.sh. See docs/benchmarks.md, "Evaluation speed".
#
#   bash bench/peers/eval_compare.sh [--out DIR] [--only NAME,...] [--no-ppopt] [--no-daqp]
#        [--no-callgrind] [--no-arm] [--ppopt-timeout S] [--ppopt-algorithm A] [--reps K]
#
# Environment: PPOPT_UPOP_TEMPLATE=path to src/ppopt/upop/lib_upop/upop_cpp_template.py from
# PPOPT's GitHub repository (not shipped on PyPI; without it PPOPT's C++ export cannot run and
# only PPOPT's Python point location is timed). CARGO_TARGET_DIR is honoured.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
target="${CARGO_TARGET_DIR:-$root/target}"
out="$target/evalbench"
only="" ppopt=1 daqp=1 callgrind=1 arm=1 ppopt_timeout=900 reps=5 ppopt_alg=graph,geometric
while [ $# -gt 0 ]; do
    case "$1" in
        --out) out="$2"; shift 2 ;;
        --only) only="$2"; shift 2 ;;
        --no-ppopt) ppopt=0; shift ;;
        --no-daqp) daqp=0; shift ;;
        --no-callgrind) callgrind=0; shift ;;
        --no-arm) arm=0; shift ;;
        --ppopt-timeout) ppopt_timeout="$2"; shift 2 ;;
        --reps) reps="$2"; shift 2 ;;
        --ppopt-algorithm) ppopt_alg="$2"; shift 2 ;;
        *) echo "unknown argument $1" >&2; exit 2 ;;
    esac
done
mkdir -p "$out"
out="$(cd "$out" && pwd)"
results="$out/results.jsonl"
: > "$results"
log() { echo "eval_compare: $*" >&2; }
emit() { echo "$1" >> "$results"; }

# instructions per evaluation: callgrind of N states minus callgrind of 0 states, over N.
count() { # count N CMD... (the command takes N where the literal @N@ is)
    local n="$1"; shift
    local c0 cn a0=() an=()
    for x in "$@"; do a0+=("${x//@N@/0}"); an+=("${x//@N@/$n}"); done
    c0=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "${a0[@]}" 2>&1 >/dev/null | sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
    cn=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null "${an[@]}" 2>&1 >/dev/null | sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
    python3 -c "print(($cn - $c0) / $n)"
}

log "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg)"
cd "$root"
log "building tessera and the evalcount example"
cargo build --release -q -p tessera
cargo build --release -q -p tessera-tests --example evalcount
tessera="$target/release/tessera"
evalcount="$target/release/examples/evalcount"

mapfile -t controllers < <("$evalcount" list)
for line in "${controllers[@]}"; do
    read -r name file regions ntheta nu <<<"$line"
    if [ -n "$only" ] && [[ ",$only," != *",$name,"* ]]; then continue; fi
    st="$out/$name.states"
    "$evalcount" states "$name" "$st" 2> "$out/$name.states.log"
    count_states=$(head -1 "$st" | cut -d' ' -f1)
    feasible=$(sed -n 's/.*(\([0-9]*\) feasible).*/\1/p' "$out/$name.states.log")
    emit "{\"controller\": \"$name\", \"regions\": $regions, \"ntheta\": $ntheta, \"nu\": $nu, \"states\": $count_states, \"feasible\": $feasible}"
    log "$name: $count_states states ($feasible feasible), $regions regions"

    if [ "$callgrind" = 1 ]; then
        for imp in c_double c_float rust_f64 rust_f32 tree sequential; do
            ins=$(count "$count_states" "$evalcount" run "$imp" "$name" "$st" @N@)
            emit "{\"controller\": \"$name\", \"impl\": \"$imp\", \"instr\": $ins}"
            log "$name $imp: $ins instructions/eval"
        done
    fi

    # Tessera's generated C in the peers' harness style (best of $reps passes, clock_gettime, -O2)
    cbase="$root/tests/${file%.json}"
    if [ -f "$cbase.c" ]; then
        cname=$(python3 -c "import re,sys; s=re.sub('[^a-z0-9_]','_',sys.argv[1].lower()); print('c_'+s if s[0].isdigit() or s[0]=='_' else s)" "$name")
        gcc -std=c99 -O2 -I"$(dirname "$cbase")" -DCTRL_H="\"$(basename "$cbase").h\"" \
            -DCTRL_EVALUATE="${cname}_evaluate" -DCTRL_NTHETA="$ntheta" -DCTRL_NU="$nu" \
            "$here/eval/tessera_bench.c" "$cbase.c" -o "$out/$name.tessera_bench"
        r=$("$out/$name.tessera_bench" "$st" "$count_states" "$reps")
        log "$name $r"
        ns=$(sed -n 's/.*ns_per_state=\([0-9.]*\).*/\1/p' <<<"$r")
        loc=$(sed -n 's/.*located=\([0-9]*\).*/\1/p' <<<"$r")
        emit "{\"controller\": \"$name\", \"impl\": \"c_double_loop\", \"ns\": $ns, \"note\": \"$loc located\"}"
    fi

    # Tessera's answers on the states, to check the peers against
    tail -n +2 "$st" | tr ' ' ',' > "$out/$name.states.csv"
    "$tessera" eval "$root/tests/$file" --points "$out/$name.states.csv" > "$out/$name.tessera.csv"

    problem="$root/problems/$name.toml"
    if [ -f "$problem" ]; then
        "$tessera" mpqp "$problem" -o "$out/$name.mpqp.json" >/dev/null
    else
        log "$name: no $problem, so no mpQP for the peers"
        continue
    fi

    if [ "$daqp" = 1 ]; then
        daqp_dir="$out/daqp-0.11.0"
        if [ ! -f "$out/libdaqp.a" ]; then
            log "fetching the DAQP 0.11.0 sdist from PyPI (its C sources)"
            curl -sSfL -o "$out/daqp-0.11.0.tar.gz" \
                https://files.pythonhosted.org/packages/c2/5d/6ae925a74c02e68a1356a49261dc42af98fa1cda75c16428e49cb7b1f0f9/daqp-0.11.0.tar.gz
            echo "2f27baf18d2acca14186498e651b34e0bed455627e777d3fd8ba655e7e40f920  $out/daqp-0.11.0.tar.gz" | sha256sum -c --quiet
            tar xzf "$out/daqp-0.11.0.tar.gz" -C "$out"
            (cd "$out" && gcc -O3 -I"$daqp_dir/csrc/include" -c "$daqp_dir"/csrc/src/*.c && ar rcs libdaqp.a ./*.o && rm -f ./*.o)
        fi
        gcc -O2 -I"$daqp_dir/csrc/include" "$here/eval/daqp_bench.c" "$out/libdaqp.a" -lm -o "$out/daqp_bench"
        python3 "$here/eval/mpqp_to_txt.py" "$out/$name.mpqp.json" "$out/$name.daqp.txt" "$nu"
        declare -A dns=() dins=()
        for mode in cold warm hot; do
            r=$("$out/daqp_bench" "$out/$name.daqp.txt" "$st" "$count_states" "$mode" "$reps")
            log "$name $r"
            dns[$mode]=$(sed -n 's/.*ns_per_state=\([0-9.]*\).*/\1/p' <<<"$r")
            flags=$(grep -o 'exit[-+0-9]*=[0-9]*' <<<"$r" | tr '\n' ' ' | sed 's/ $//')
            DAQP_BENCH_DUMP="$out/$name.daqp_$mode.dump" "$out/daqp_bench" "$out/$name.daqp.txt" "$st" "$count_states" "$mode" 1 >/dev/null
            check=$(python3 "$here/eval/check_peer.py" "$out/$name.tessera.csv" "$out/$name.daqp_$mode.dump")
            log "$name daqp $mode vs Tessera: $check"
            if [ "$callgrind" = 1 ]; then
                dins[$mode]=$(count "$count_states" "$out/daqp_bench" "$out/$name.daqp.txt" "$st" @N@ "$mode" 1)
            else
                dins[$mode]=null
            fi
            if [ "$mode" = hot ]; then
                ns=$(python3 -c "print(${dns[hot]} - ${dns[warm]})")
                ins=$( [ "${dins[hot]}" = null ] && echo null || python3 -c "print(${dins[hot]} - ${dins[warm]})")
            else
                ns=${dns[$mode]} ins=${dins[$mode]}
            fi
            emit "{\"controller\": \"$name\", \"impl\": \"daqp_$mode\", \"ns\": $ns, \"instr\": $ins, \"note\": \"exit flags $flags; vs Tessera: $check\"}"
        done
        unset dns dins
    fi

    if [ "$ppopt" = 1 ]; then
        bash "$here/setup.sh" >/dev/null
        py="$here/.venv/bin/python"
        args=()
        [ -n "${PPOPT_UPOP_TEMPLATE:-}" ] && args+=(--upop-template "$PPOPT_UPOP_TEMPLATE")
        # The first algorithm whose region count is Tessera's is used (PPOPT 1.6.12's graph
        # algorithm returns 1 region for the quadrotor, whose terminal constraint is an equality).
        pj="" pnote=""
        for alg in ${ppopt_alg//,/ }; do
            log "$name: solving with PPOPT ($alg, timeout $ppopt_timeout s)"
            rm -f "$out/$name.ppopt_$alg/upop.hpp"   # no stale export from an earlier run
            pj=$("$py" "$here/eval/ppopt_eval.py" "$out/$name.mpqp.json" "$st" "$out/$name.ppopt_$alg" \
                    --algorithm "$alg" --cache "$out/$name.ppopt_$alg.pickle" --timeout "$ppopt_timeout" \
                    "${args[@]}" 2> "$out/$name.ppopt_$alg.log" | tail -1) || true
            echo "$pj" > "$out/$name.ppopt_$alg.json"
            log "$name ppopt $alg: $pj"
            pr=$(python3 -c "import json,sys; print(json.loads(sys.argv[1] or '{}').get('regions', ''))" "$pj")
            if [ "$pr" = "$regions" ]; then break; fi
            pnote="$pnote PPOPT $alg: ${pr:-no} regions (not used);"
        done
        hppdir="$out/$name.ppopt_$alg"
        err=$(python3 -c "import json,sys; d=json.loads(sys.argv[1] or '{}'); print(d.get('error') or ('' if d else 'ppopt_eval.py failed, see $out/$name.ppopt.log'))" "$pj")
        if [ -n "$err" ]; then
            emit "{\"controller\": \"$name\", \"impl\": \"upop_nooverlap\", \"error\": $(python3 -c 'import json,sys; print(json.dumps(sys.argv[1]))' "$err")}"
        else
            python3 - "$pj" "$name" "$pnote" >> "$results" <<'PY'
import json, sys
d, name = json.loads(sys.argv[1]), sys.argv[2]
note = sys.argv[3] + (f" PPOPT {d['algorithm']}: {d['regions']} regions; {d['python_located']} of {d['python_states']} located; "
        f"empty Python call {d['python_call_overhead_ns']:.0f} ns")
print(json.dumps({"controller": name, "impl": "ppopt_python", "ns": d["python_locate_ns"], "note": note}))
if "cpp_error" in d:
    print(json.dumps({"controller": name, "impl": "upop_nooverlap", "error": "PPOPT C++ export: " + d["cpp_error"]}))
PY
            hpp="$hppdir/upop.hpp"
            if [ -f "$hpp" ]; then
                g++ -std=c++17 -O2 -include limits -DUPOP_HPP="\"$hpp\"" "$here/eval/upop_bench.cpp" -o "$out/$name.upop_bench"
                for mode in nooverlap public; do
                    r=$("$out/$name.upop_bench" "$st" "$count_states" "$mode" "$reps")
                    log "$name $r"
                    ns=$(sed -n 's/.*ns_per_state=\([0-9.]*\).*/\1/p' <<<"$r")
                    loc=$(sed -n 's/.*located=\([0-9]*\).*/\1/p' <<<"$r")
                    UPOP_BENCH_DUMP="$out/$name.upop_$mode.dump" UPOP_BENCH_NU="$nu" "$out/$name.upop_bench" "$st" "$count_states" "$mode" 1 >/dev/null
                    check=$(python3 "$here/eval/check_peer.py" "$out/$name.tessera.csv" "$out/$name.upop_$mode.dump")
                    log "$name upop $mode vs Tessera: $check"
                    ins=null
                    [ "$callgrind" = 1 ] && ins=$(count "$count_states" "$out/$name.upop_bench" "$st" @N@ "$mode" 1)
                    emit "{\"controller\": \"$name\", \"impl\": \"upop_$mode\", \"ns\": $ns, \"instr\": $ins, \"note\": \"$loc located; vs Tessera: $check\"}"
                done
            fi
        fi
    fi
done

log "timing the generated code, tree and sequential search (cargo bench, divan)"
cargo bench -q -p tessera-tests --bench evaluate 2>/dev/null | tee "$out/divan.txt" >&2

echo "# Evaluation speed ($(date -u +%Y-%m-%d), $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load $(cut -d' ' -f1-3 /proc/loadavg))"
python3 "$here/eval/eval_table.py" "$results" "$out/divan.txt"

if [ "$arm" = 1 ]; then
    cfiles=()
    for line in "${controllers[@]}"; do
        read -r name file _ <<<"$line"
        if [ -n "$only" ] && [[ ",$only," != *",$name,"* ]]; then continue; fi
        "$tessera" emit-c "$root/tests/$file" -o "$out/arm" --float >/dev/null
        cname=$(python3 -c "import re,sys; s=re.sub('[^a-z0-9_]','_',sys.argv[1].lower()); print('c_'+s if s[0].isdigit() or s[0]=='_' else s)" "$name")
        cfiles+=("$out/arm/$cname.c")
    done
    echo
    echo "Cortex-M4F (float, bench/arm-size.sh):"
    echo
    bash "$root/bench/arm-size.sh" "${cfiles[@]}"
fi
