#!/usr/bin/env bash
# The GPU check for a machine with a data-centre GPU and no Rust toolchain
# (BENCHMARKS.md): it needs only the stripped release binary and the
# repository's studies/, and writes everything to one log, $OUT/log.txt:
#   gyrotol devices; gyrotol selftest --backend gpu (when the binary has it);
#   gyrotol bench --backend gpu for every shape at 2^24 samples, and the CPU's
#   main shape beside it; the main study on CPU and GPU with their headlines;
#   a 1e9-sample run with its wall time and peak memory.
# It is sized to finish in under 8 minutes on an H100-class card.
#
#   GYROTOL=.device/gyrotol OUT=/tmp/out tests/device/check.sh
#
# Where the Vulkan loader is missing (a bare device machine), .gl/ holds its
# .deb packages (libvulkan1, libegl1, libglvnd0, ...), unpacked first.
# SMALL=1 shrinks every size, to try the script on lavapipe first.
set -uo pipefail
cd "$(dirname "$0")/../.."
OUT=${OUT:-$(mktemp -d)}
mkdir -p "$OUT"
G=${GYROTOL:-.device/gyrotol}
# A step's limit (seconds) is sized for a hardware GPU; lavapipe on two cores
# takes minutes for the lot shape even at SMALL's sizes, so SMALL waits longer.
if [ "${SMALL:-0}" = 1 ]; then BIG=131072; HUGE=1e6; CPU=262144; LONG=420; else BIG=16777216; HUGE=1e9; CPU=4194304; LONG=120; fi
log() { echo "== $*" | tee -a "$OUT/log.txt"; }
step() { local t=$1; shift; log "$*"; timeout "$t" "$@" 2>&1 | tee -a "$OUT/log.txt"; log "exit ${PIPESTATUS[0]}"; }

if [ -d .gl ]; then for f in .gl/*.deb; do dpkg -x "$f" /; done; ldconfig; fi
command -v nvidia-smi >/dev/null && step 20 nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv
nv=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
if [ -f "$nv" ] && ! "$G" devices 2>&1 | grep -qiE 'nvidia|discrete'; then
    export VK_DRIVER_FILES=$nv
    export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
fi
step 30 "$G" devices
"$G" --help 2>&1 | grep -q selftest && step 120 "$G" selftest --backend gpu
for shape in main two_specs axis_corrected lot; do
    step "$LONG" "$G" bench --backend gpu --shape "$shape" --samples "$BIG" --repeat 3
done
step 120 "$G" bench --backend cpu --samples "$CPU" --repeat 2
for b in cpu gpu; do
    step 120 "$G" run studies/mg4_bench.toml --backend "$b" --out "$OUT/main-$b" --force --quiet
done
for b in cpu gpu; do
    log "headline $b"
    python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print(s['backend'], s['adapter'].get('name'), s['adapter'].get('choice'), 'joint', s['joint'], 'band_worst', s['band_worst'])" \
        "$OUT/main-$b/summary.json" 2>&1 | tee -a "$OUT/log.txt"
done
rm -f "$OUT"/main-*/samples.parquet "$OUT"/main-*/*.png "$OUT"/main-*/report.html
if command -v /usr/bin/time >/dev/null; then
    step 240 /usr/bin/time -v "$G" run studies/mg4_bench.toml --backend gpu --samples "$HUGE" --checkpoint off --out "$OUT/huge" --force --quiet
else
    step 240 "$G" run studies/mg4_bench.toml --backend gpu --samples "$HUGE" --checkpoint off --out "$OUT/huge" --force --quiet
fi
rm -f "$OUT"/huge/samples.parquet "$OUT"/huge/*.png "$OUT"/huge/report.html
log "done"
