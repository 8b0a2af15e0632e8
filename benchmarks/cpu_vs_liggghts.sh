#!/usr/bin/env bash
# warpdfc's dense-bed benchmark against LIGGGHTS 3.8 on one CPU core, interleaved in one run.
#   bash benchmarks/cpu_vs_liggghts.sh [REPEATS=3]
# Both: 32,000 equal spheres of outer radius 3.5 mm on a simple-cubic lattice (6 contacts each),
# resting on a floor under gravity, one process; LIGGGHTS Hertz with tangential history
# (in.bed32k_sc), warpdfc the full DFC law with hard-contact history (bed scene).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repeats="${1:-3}"
lscpu | grep -m1 'Model name'
for k in $(seq "$repeats"); do
  l=$(OMP_NUM_THREADS=1 taskset -c 1 "$here/liggghts/run.sh" 3000 500 "$here/liggghts/in.bed32k_sc" | grep -o 'particle_steps_per_s *= *[0-9.e+]*' | grep -o '[0-9.e+]*$')
  w=$(taskset -c 1 warpdfc bench --device cpu --particles 32000 --steps 300 2>/dev/null | tail -n 1 | cut -d= -f2)
  echo "run $k: liggghts_sc=$l warpdfc=$w"
done
