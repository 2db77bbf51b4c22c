#!/usr/bin/env bash
# The shards of deploy/slurm/eval-array.sbatch merged into one run directory, "$RUN_ROOT/merged"
# (or "$MERGED"): `rememnav eval merge` checks they are every shard of one run and writes the
# unsharded run's episodes.jsonl and summary.json. Submit it after the array has succeeded:
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID deploy/slurm/eval-merge.sbatch
#
# (deploy/slurm/submit.sh does both). Arguments are passed to `rememnav eval merge` (`--json`).
#SBATCH --job-name=rememnav-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=00:30:00
#SBATCH --output=rememnav-merge-%j.out

set -euo pipefail

REMEMNAV=${REMEMNAV:-rememnav}
: "${RUN_ROOT:?set RUN_ROOT to the directory that holds the shards of this run}"
MERGED=${MERGED:-$RUN_ROOT/merged}

shopt -s nullglob
shards=("$RUN_ROOT"/shard-*)
if ((${#shards[@]} == 0)); then
    echo "eval-merge: no shard directories $RUN_ROOT/shard-*" >&2
    exit 1
fi
exec "$REMEMNAV" eval merge --out "$MERGED" "$@" "${shards[@]}"
