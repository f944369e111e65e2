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
# returns 1 (Slurm itself reports a cancelled job's exit as 0). Paths may hold
# spaces but not commas (sbatch --export splits at them).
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
for p in "$study" "$parts" "$out"; do
    if [[ $p == *,* ]]; then
        echo "submit.sh: $p: a path with a comma cannot be passed to the jobs (sbatch --export splits at commas)" >&2
        exit 2
    fi
done
mkdir -p "$parts"
# Parts of another shard count would only fail the merge after the whole array.
shopt -s nullglob
for f in "$parts"/part-*-of-*.gyropart; do
    if [[ $f != *-of-"$n".gyropart ]]; then
        echo "submit.sh: $parts holds $(basename "$f"), a part of another shard count than $n; remove it or use another PARTS" >&2
        exit 2
    fi
done
shopt -u nullglob
# Absolute, as the other paths: the tasks run in PARTS, not here.
gyrotol=${GYROTOL:-$(command -v gyrotol || true)}
if [[ -z $gyrotol ]]; then
    echo "submit.sh: no gyrotol on PATH; set GYROTOL to the binary" >&2
    exit 2
fi
if [[ $gyrotol == */* ]]; then
    gyrotol=$(realpath "$gyrotol")
fi
if [[ $gyrotol == *,* ]]; then
    echo "submit.sh: $gyrotol: a path with a comma cannot be passed to the jobs (sbatch --export splits at commas)" >&2
    exit 2
fi
array=$(sbatch --parsable --array="0-$((n - 1))" --chdir="$parts" \
    --export="ALL,STUDY=$study,PARTS=$parts,GYROTOL=$gyrotol" "$script")
echo "shards: job $array ($n tasks)" >&2
# If a shard fails, the merge is cancelled rather than left pending forever
# (which would also keep --wait from returning).
merge=$(sbatch --parsable "${wait[@]}" --dependency="afterok:$array" --kill-on-invalid-dep=yes \
    --chdir="$parts" \
    --export="ALL,PARTS=$parts,OUT=$out,GYROTOL=$gyrotol" "$here/merge.sbatch")
echo "merge: job $merge" >&2
if [[ ${#wait[@]} -gt 0 ]]; then
    # A merge cancelled because a shard failed "exits" 0: ask for its state.
    state=$(scontrol show job -o "$merge" 2>/dev/null | grep -o 'JobState=[A-Z_]*' | cut -d= -f2 || true)
    if [[ -z $state ]]; then
        state=$(sacct -n -X -P -o State -j "$merge" 2>/dev/null | head -1 | cut -d' ' -f1 || true)
    fi
    if [[ $state != COMPLETED ]]; then
        echo "submit.sh: the merge job $merge ended ${state:-in an unknown state}: a shard failed (see gyrotol-shard-${array}_*.out in $parts); $out was not updated" >&2
        exit 1
    fi
fi
echo "$merge"
