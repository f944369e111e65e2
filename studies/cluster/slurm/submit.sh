#!/usr/bin/env bash
# Submit a sharded Monte Carlo run to Slurm: an array of N shard tasks, then a
# merge job that depends on all of them (afterok).
#
#   studies/cluster/slurm/submit.sh STUDY PARTS OUT N [--gpu] [--wait]
#
# STUDY, PARTS and OUT are made absolute; PARTS and OUT must be on a file
# system the nodes share. GYROTOL (default: gyrotol on PATH, made absolute) is
# the binary the tasks run. --wait returns when the merge has finished, with
# its exit status; if a shard fails, the merge job is cancelled and --wait
# returns non-zero.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
if [[ $# -lt 4 ]]; then
    echo "usage: submit.sh STUDY PARTS OUT N [--gpu] [--wait]" >&2
    exit 2
fi
study=$(realpath "$1")
parts=$(realpath -m "$2")
out=$(realpath -m "$3")
n=$4
shift 4
script=$here/array.sbatch
wait=()
for a in "$@"; do
    case $a in
        --gpu) script=$here/gpu-array.sbatch ;;
        --wait) wait=(--wait) ;;
        *) echo "submit.sh: unknown option $a" >&2; exit 2 ;;
    esac
done
[[ $n =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: N must be a whole number of shards, got $n" >&2; exit 2; }
mkdir -p "$parts"
# Absolute, as the other paths: the tasks run in PARTS, not here.
gyrotol=${GYROTOL:-$(command -v gyrotol || true)}
if [[ -z $gyrotol ]]; then
    echo "submit.sh: no gyrotol on PATH; set GYROTOL to the binary" >&2
    exit 2
fi
if [[ $gyrotol == */* ]]; then
    gyrotol=$(realpath "$gyrotol")
fi
array=$(sbatch --parsable --array="0-$((n - 1))" --chdir="$parts" \
    --export="ALL,STUDY=$study,PARTS=$parts,GYROTOL=$gyrotol" "$script")
echo "shards: job $array ($n tasks)" >&2
# If a shard fails, the merge is cancelled rather than left pending forever
# (which would also keep --wait from returning).
sbatch --parsable "${wait[@]}" --dependency="afterok:$array" --kill-on-invalid-dep=yes \
    --chdir="$parts" \
    --export="ALL,PARTS=$parts,OUT=$out,GYROTOL=$gyrotol" "$here/merge.sbatch"
