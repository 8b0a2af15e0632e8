#!/usr/bin/env bash
# Every GPU figure of docs/performance.md in one go (on a host with Warp importable).
#   bash benchmarks/gpu_all.sh OUTDIR
set -u
out=${1:-.}
export PYTHONUNBUFFERED=1
nvidia-smi --query-gpu=name,memory.total,clocks.max.sm,clocks.max.mem --format=csv | tee "$out/gpu.txt"
python3 benchmarks/gpu_check.py --reference benchmarks/ref_cpu.npz --sizes 1e4,1e5,1e6,4e6 --steps 200 2>&1 \
  | grep -v "^Module" | tee "$out/scaling.txt"
python3 -m warpdfc bench --device cuda --particles 1000000 --steps 500 2>&1 | grep -v "^Module" | tee "$out/bench1m.txt"
for w in 1 8 64; do
  python3 benchmarks/batch_sweep.py --device cuda:0 --cases $w --particles 5000 --duration 0.002 --alone $(( w < 16 ? w : 16 )) 2>&1 \
    | grep -v "^Module" | tee "$out/batch$w.txt"
done
