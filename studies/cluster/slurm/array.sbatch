#!/bin/bash
# One shard of a Monte Carlo study per array task: task K of N runs
#   gyrotol run STUDY --shard K/N --out PARTS
# and writes PARTS/part-K-of-N.gyropart (PARTS on a file system every node sees).
# Submit with submit.sh, which queues merge.sbatch after the array; or by hand:
#   sbatch --array=0-15 --export=ALL,STUDY=$PWD/studies/mg4_bench.toml,PARTS=$PWD/parts array.sbatch
#SBATCH --job-name=gyrotol-shard
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --output=gyrotol-shard-%A_%a.out
set -euo pipefail
: "${STUDY:?set STUDY to the study file (absolute path)}"
: "${PARTS:?set PARTS to a shared directory for the part files}"
GYROTOL=${GYROTOL:-gyrotol}
BACKEND=${BACKEND:-cpu}
# --force: a requeued task replaces its own part.
exec "$GYROTOL" run "$STUDY" --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --out "$PARTS" --backend "$BACKEND" --threads "${SLURM_CPUS_PER_TASK:-2}" --quiet --force
