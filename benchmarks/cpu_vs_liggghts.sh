#!/usr/bin/env bash
# warpdfc's dense-bed benchmark against LIGGGHTS 3.8 on one CPU core, interleaved in one run.
#   bash benchmarks/cpu_vs_liggghts.sh [REPEATS=3]
# Both: 32,000 equal spheres of outer radius 3.5 mm on a simple-cubic lattice (6 contacts each),
# resting on a floor under gravity, one process; LIGGGHTS Hertz with tangential history
# (in.bed32k_sc), warpdfc the full DFC law with hard-contact history (bed scene).
# WARPDFC: the warpdfc command (default: warpdfc on PATH). BEFORE=DIR: also run the warpdfc
# tree in DIR (a checkout of another commit, put first on PYTHONPATH) in the same rounds, for a
# before/after comparison. CORE: the core all of them are pinned to (default 1).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repeats="${1:-3}"
warpdfc="${WARPDFC:-warpdfc}"
core="${CORE:-1}"
bench() { taskset -c "$core" $warpdfc bench --device cpu --particles 32000 --steps 300 2>/dev/null | tail -n 1 | cut -d= -f2; }
lscpu | grep -m1 'Model name'
for k in $(seq "$repeats"); do
  l=$(OMP_NUM_THREADS=1 taskset -c "$core" "$here/liggghts/run.sh" 3000 500 "$here/liggghts/in.bed32k_sc" | grep -o 'particle_steps_per_s *= *[0-9.e+]*' | grep -o '[0-9.e+]*$')
  b=""
  if [[ -n "${BEFORE:-}" ]]; then b=" warpdfc_before=$(PYTHONPATH="$BEFORE${PYTHONPATH:+:$PYTHONPATH}" bench)"; fi
  w=$(bench)
  echo "run $k: liggghts_sc=$l$b warpdfc=$w load=$(cut -d' ' -f1 /proc/loadavg)"
done
