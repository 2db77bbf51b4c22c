#!/usr/bin/env bash
# One shard of a `rememnav eval` per task of a SLURM array job (docs/distributed.md, "SLURM").
# `--shard auto` reads the shard from SLURM_ARRAY_TASK_ID and the array's range, so the array
# size is the number of shards: change it here or with `sbatch --array=0-15`.
#
#   RUN_ROOT=/shared/runs/oracle-1000 sbatch deploy/slurm/eval-array.sbatch --concurrency 8
#
# Every argument is passed to `rememnav eval` (give each task the same ones); the shard of task
# ID goes to "$RUN_ROOT/shard-ID". RUN_ROOT must be on a file system every node sees. A task run
# again (requeued, or resubmitted with the same RUN_ROOT) resumes its shard. deploy/slurm/submit.sh
# submits this array and the merge after it.
#SBATCH --job-name=rememnav-eval
#SBATCH --array=0-7
#SBATCH --cpus-per-task=8
#SBATCH --mem=16G
#SBATCH --time=04:00:00
#SBATCH --output=rememnav-eval-%A_%a.out

set -euo pipefail

REMEMNAV=${REMEMNAV:-rememnav}
: "${RUN_ROOT:?set RUN_ROOT to the directory that holds the shards of this run}"
: "${SLURM_ARRAY_TASK_ID:?not a task of a SLURM array job: submit with sbatch --array=0-N}"

mkdir -p "$RUN_ROOT"
exec "$REMEMNAV" eval --shard auto --out "$RUN_ROOT/shard-$SLURM_ARRAY_TASK_ID" "$@"
