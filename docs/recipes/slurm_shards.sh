#!/usr/bin/env bash
# A sharded Tessera synthesis as a Slurm job array, then a merge that waits for it.
#
#   PROBLEM=problems/quadrotor_m3_paper_ts05_wind.toml SHARDS=8 DIR="$SCRATCH/m3" \
#     bash docs/recipes/slurm_shards.sh
#
# DIR must be on storage every node sees. A failed array task can be resubmitted alone
# (`sbatch --array=K …`) or the whole script rerun: a part already in DIR/parts is skipped.
set -euo pipefail
: "${PROBLEM:?set PROBLEM to the problem file}" "${SHARDS:?set SHARDS}" "${DIR:?set DIR}"
mkdir -p "$DIR/parts"
array=$(sbatch --parsable --array=0-$((SHARDS - 1)) --cpus-per-task=2 --job-name=tessera-shard \
  --output="$DIR/parts/shard-%a.log" \
  --wrap="tessera synth '$PROBLEM' --shard \${SLURM_ARRAY_TASK_ID}/$SHARDS -o '$DIR/parts' --quiet")
sbatch --dependency=afterok:"$array" --cpus-per-task=2 --job-name=tessera-merge \
  --output="$DIR/merge.log" \
  --wrap="tessera merge '$DIR'/parts/*.shard-*-of-$SHARDS.cbor -o '$DIR' --format cbor"
echo "submitted array $array and its merge"
