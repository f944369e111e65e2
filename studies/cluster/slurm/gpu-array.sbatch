#!/bin/bash
# array.sbatch on a GPU partition: each task takes one GPU and runs its shard
# with --backend gpu. Parts from the GPU merge with each other bit for bit;
# with CPU parts only under `gyrotol merge --mixed-backends`.
#   sbatch --array=0-7 --export=ALL,STUDY=…,PARTS=… gpu-array.sbatch
# The partition and GPU request below are a common site's; sbatch's own
# options override them (sbatch --partition=a100 --gres=gpu:a100:1 …).
# The GPU is the first hardware adapter wgpu lists: the one the task sees
# where Slurm constrains devices (ConstrainDevices=yes in cgroup.conf).
#SBATCH --job-name=gyrotol-shard-gpu
#SBATCH --array=0-3
#SBATCH --partition=gpu
#SBATCH --gres=gpu:1
#SBATCH --cpus-per-task=2
#SBATCH --output=gyrotol-shard-gpu-%A_%a.out
set -euo pipefail
: "${STUDY:?set STUDY to the study file (absolute path)}"
: "${PARTS:?set PARTS to a shared directory for the part files}"
GYROTOL=${GYROTOL:-gyrotol}
exec "$GYROTOL" run "$STUDY" --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --out "$PARTS" --backend gpu --quiet --force
