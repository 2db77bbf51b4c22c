#!/usr/bin/env bash
# Submits the shards of one evaluation as a SLURM array job and their merge as a job that starts
# once every task has succeeded (docs/distributed.md, "SLURM"):
#
#   RUN_ROOT=/shared/runs/oracle-1000 deploy/slurm/submit.sh --concurrency 8
#
# Arguments go to `rememnav eval` in every task. SBATCH_ARRAY (e.g. 0-15) sets the number of
# shards instead of the script's `#SBATCH --array`. REMEMNAV (the program, default `rememnav`)
# and RUN_ROOT reach the jobs through sbatch's exported environment.

set -euo pipefail

: "${RUN_ROOT:?set RUN_ROOT to the directory that holds the shards of this run}"
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
SBATCH=${SBATCH:-sbatch}

array_options=()
if [[ -n ${SBATCH_ARRAY:-} ]]; then
    array_options=(--array="$SBATCH_ARRAY")
fi

# `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
array_job=$("$SBATCH" --parsable --export=ALL "${array_options[@]}" "$here/eval-array.sbatch" "$@")
array_job=${array_job%%;*}
merge_job=$("$SBATCH" --parsable --export=ALL --dependency="afterok:$array_job" \
    "$here/eval-merge.sbatch")
merge_job=${merge_job%%;*}
echo "shards: job $array_job; merge: job $merge_job into ${MERGED:-$RUN_ROOT/merged}"
