#!/bin/bash
# Merge the parts of a sharded run into the files one run writes. Queued by
# submit.sh with --dependency=afterok on the array, so it runs once every
# shard has succeeded (and never if one failed).
#SBATCH --job-name=gyrotol-merge
#SBATCH --cpus-per-task=2
#SBATCH --output=gyrotol-merge-%j.out
set -euo pipefail
: "${PARTS:?set PARTS to the directory of the part files}"
: "${OUT:?set OUT to the results directory}"
GYROTOL=${GYROTOL:-gyrotol}
exec "$GYROTOL" merge "$PARTS" --out "$OUT" --force
