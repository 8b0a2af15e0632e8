#!/usr/bin/env bash
# This tree against another on one GPU, in one run: the 1M dense-bed bench interleaved, and the
# final positions of a small print case and of the bench bed, compared.
#   BEFORE=DIR [AFTER=DIR] bash benchmarks/gpu_ab.sh OUT [ROUNDS=3] [PARTICLES=1000000]
# BEFORE: the root of another checkout (put first on PYTHONPATH); AFTER: the tree measured against
# it (default: this one); OUT: a folder for the raw output.
set -euo pipefail
out=${1:?usage: BEFORE=DIR gpu_ab.sh OUT [ROUNDS] [PARTICLES]}; rounds=${2:-3}; n=${3:-1000000}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
mkdir -p "$out"; out=$(cd "$out" && pwd)
before=$(cd "${BEFORE:?set BEFORE to the root of the other checkout}" && pwd)
after=$(cd "${AFTER:-$here}" && pwd)
# from /tmp: `python -m` puts the current folder first on sys.path, ahead of PYTHONPATH
run() { (cd /tmp && PYTHONPATH="$1${PYTHONPATH:+:$PYTHONPATH}" "${@:2}"); }
bench() { run "$1" python3 -m warpdfc bench --device cuda --particles "$n" --steps 200 2>&1 | tee -a "$out/bench_$2.txt" | tail -n 1 | cut -d= -f2; }
nvidia-smi --query-gpu=name,driver_version --format=csv,noheader | tee "$out/gpu.txt"
bench "$before" before >/dev/null; bench "$after" after >/dev/null  # first runs compile (Warp's kernel cache)
for k in $(seq "$rounds"); do
  echo "round $k: before=$(bench "$before" before) after=$(bench "$after" after)"
done | tee "$out/rounds.txt"
for tree in before after; do
  dir=$before; [[ $tree == after ]] && dir=$after
  run "$dir" python3 "$here/benchmarks/gpu_ab_positions.py" "$here/configs/quickstart.yaml" "$out/positions_$tree.npz"
done
python3 - "$out" <<'PY'
import sys, numpy as np
out = sys.argv[1]
a, b = np.load(f"{out}/positions_before.npz"), np.load(f"{out}/positions_after.npz")
for k in a.files:
    d = np.nanmax(np.abs(a[k] - b[k]))
    print(f"{k}: max |after - before| = {d:.3g} m over {a[k].shape[0]} particles")
PY
