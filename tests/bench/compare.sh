#!/usr/bin/env bash
# The CPU backend against the numpy baseline, side by side on the same
# machine: each round runs tests/bench/numpy_baseline.py and `gyrotol bench`
# one after the other, alternating which goes first, and prints both rates and
# their ratio; then the median of the ratios (BENCHMARKS.md reports it).
#
#   tests/bench/compare.sh [ROUNDS] [NUMPY_SAMPLES] [GYROTOL_SAMPLES]
#
# GYROTOL (default target/release/gyrotol) is the binary; SHAPE (default main)
# the bench shape. numpy's shape is the main study's only.
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds=${1:-5}
np_samples=${2:-200000}
g_samples=${3:-1048576}
gyrotol=${GYROTOL:-target/release/gyrotol}
shape=${SHAPE:-main}
[[ -x $gyrotol ]] || { echo "compare.sh: no $gyrotol (cargo build --release first, or set GYROTOL)" >&2; exit 2; }
python3 -c 'import numpy' 2>/dev/null || { echo "compare.sh: python3 with numpy is needed" >&2; exit 2; }

numpy_rate() {
    python3 tests/bench/numpy_baseline.py "$np_samples" |
        grep -o '[0-9.]*e[+-]\?[0-9]* evaluations/s' | tail -1 | cut -d' ' -f1
}
gyrotol_rate() {
    "$gyrotol" bench --shape "$shape" --samples "$g_samples" --repeat 1 | grep '^best:' |
        grep -o '[0-9.]*e[+-]\?[0-9]* evaluations/s' | cut -d' ' -f1
}

ratios=()
printf '%-6s %14s %14s %8s\n' round numpy gyrotol ratio
for ((r = 1; r <= rounds; r++)); do
    if ((r % 2)); then n=$(numpy_rate); g=$(gyrotol_rate); else g=$(gyrotol_rate); n=$(numpy_rate); fi
    ratio=$(python3 -c "print(f'{$g/$n:.1f}')")
    ratios+=("$ratio")
    printf '%-6s %14s %14s %8s\n' "$r" "$n" "$g" "$ratio"
done
median=$(printf '%s\n' "${ratios[@]}" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}')
echo "median ratio gyrotol/numpy over $rounds rounds: ${median}x (target 80x)"
