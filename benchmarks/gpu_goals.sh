#!/usr/bin/env bash
# The two GPU goals of the performance issue, each as the issue measures it, in one go (about
# 3.5 min on an H200 with a warm kernel cache; run from the repository root):
#   - `warpdfc bench --device cuda --particles 1000000` (three repeats after warm-up; goal 2e9);
#   - the 64-case print sweep batched against case by case, REPEATS times (default 3), each in its
#     own process with its own warm-up and its own 2 cases alone; the median speed-up (goal 20x).
#   bash benchmarks/gpu_goals.sh OUTDIR [REPEATS]
set -u
repeats=${2:-3}
mkdir -p "${1:-.}"
out=$(cd "${1:-.}" && pwd)  # absolute: the sweeps run in benchmarks/
export PYTHONUNBUFFERED=1
py=${PYTHON:-python3}
quiet() { grep -v "^Module\|^Warp CUDA"; }
nvidia-smi --query-gpu=name,memory.total,clocks.max.sm,clocks.max.mem,driver_version --format=csv,noheader | tee "$out/gpu.txt"
for k in $(seq 1 "$repeats"); do
  (cd benchmarks && timeout 170 $py batch_sweep.py --device cuda:0 --scene print --worlds 64 --alone 2 2>&1 | quiet \
    > "$out/print_sweep_$k.txt")
  grep '^speed-up' "$out/print_sweep_$k.txt" | sed "s/^/sweep $k: /"
done
# The issue's own command line (the console script is `python3 -m warpdfc` where not installed).
timeout 90 $py -m warpdfc bench --device cuda --particles 1000000 2>&1 | quiet | tail -2 | tee "$out/bench1m.txt"
$py - "$out" "$repeats" <<'PY'
import re, statistics, sys
out, n = sys.argv[1], int(sys.argv[2])
ups = []
for k in range(1, n + 1):
    try:
        text = open(f"{out}/print_sweep_{k}.txt").read()
    except OSError:
        continue
    m = re.search(r"^speed-up: ([0-9.]+)x", text, re.M)
    if m:
        ups.append(float(m.group(1)))
print(f"print sweep speed-ups: {ups}; median {statistics.median(ups):.1f}x (goal 20x)" if ups else "print sweep: no result")
PY
