#!/usr/bin/env bash
# Every GPU figure of docs/performance.md in one go, on a host with Warp importable (an estimated 5-6 min
# on an H100 with an empty kernel cache; measured 2 min before the per-kernel profiles were added). The CPU reference for the agreement check comes from
# a host whose Warp compiles CPU kernels:
#   python benchmarks/gpu_check.py --write-reference benchmarks/ref_cpu.npz
#   bash benchmarks/gpu_all.sh OUTDIR
# Each part has its own time limit, so that one that hangs leaves the others' results.
set -u
mkdir -p "${1:-.}"
out=$(cd "${1:-.}" && pwd)  # absolute: some parts run in benchmarks/
export PYTHONUNBUFFERED=1
py=${PYTHON:-python3}
quiet() { grep -v "^Module\|^Warp CUDA"; }
nvidia-smi --query-gpu=name,memory.total,clocks.max.sm,clocks.max.mem,driver_version --format=csv | tee "$out/gpu.txt"
ref=benchmarks/ref_cpu.npz
timeout 140 $py benchmarks/gpu_check.py ${ref:+--reference $ref} --sizes 1e3,1e4,1e5,1e6,3e6,1e7 --steps 200 2>&1 \
  | quiet | tee "$out/scaling.txt"
if $py -c "import xarray, netCDF4" 2>/dev/null; then
  timeout 50 $py -m warpdfc bench --device cuda --particles 1000000 --steps 500 2>&1 | quiet | tee "$out/bench1m.txt"
else  # the same function `warpdfc bench` calls, without the CLI's netCDF imports
  timeout 50 $py -c "from warpdfc.simulation import bench; print(f'particle_steps_per_s={bench(\"cuda\", 1000000, 500):.6g}')" \
    2>&1 | quiet | tee "$out/bench1m.txt"
fi
# the bench with pair_prefetch on (the default is off since session 6: on an H200 it read 1.69e9 against 2.64e9 off;
# it made the 64-world print steps 3 % faster)
timeout 50 $py -c "from warpdfc.simulation import bench; print(f'pair_prefetch=true particle_steps_per_s={bench(\"cuda\", 1000000, 500, solver_options={\"pair_prefetch\": True}):.6g}')" \
  2>&1 | quiet | tee -a "$out/bench1m.txt"
timeout 90 $py benchmarks/batch_sweep.py --device cuda:0 --scene bed --worlds 1,4,16,64,256 --alone 8 \
  --particles 5000 --duration 0.004 2>&1 | quiet | tee "$out/batch_bed.txt"
timeout 150 $py benchmarks/batch_sweep.py --device cuda:0 --scene print --worlds 1,8,64 --alone 4 2>&1 \
  | quiet | tee "$out/batch_print.txt"
# deferred host work (worker thread, the CUDA default) against none, the 64 worlds against 2 alone each
timeout 110 $py benchmarks/batch_sweep.py --device cuda:0 --scene print --worlds 64 --alone 2 --defer off 2>&1 \
  | quiet | tee "$out/batch_print_nodefer.txt"
# per-kernel device times, the default against one Solver option switched (overlap_flag_reads off: the
# flag read off the critical path; pair_prefetch on: the next neighbour's loads first; shifted_worlds=false:
# Warp's grouped grid for the worlds of a batch)
for mode in default nooverlap:overlap_flag_reads=false prefetch:pair_prefetch=true grouped:shifted_worlds=false; do
  name=${mode%%:*}; opt=""; [[ $mode == *:* ]] && opt="--solver ${mode#*:}"
  (cd benchmarks && if [[ $name != grouped ]]; then timeout 60 $py batch_profile.py --scene bed --particles 1000000 \
    --steps 500 $opt 2>&1 | quiet > "$out/profile_bed_$name.txt"; fi; timeout 90 $py batch_profile.py --worlds 1,64 --at 0.5 --steps 2000 $opt 2>&1 \
    | quiet > "$out/profile_print_$name.txt")
  echo "$name: bed $(grep -s '^graph ' "$out/profile_bed_$name.txt"), print 1/64 worlds $(grep '^graph ' "$out/profile_print_$name.txt")"
done
timeout 35 $py benchmarks/gpu_bandwidth.py --particles 1000000 2>&1 | quiet | tee "$out/bandwidth.txt"
if command -v ncu >/dev/null; then
  timeout 90 ncu --clock-control none --kernel-name regex:'pair_forces|wall_forces|integrate|build_neighbours' \
    --launch-skip 58 --launch-count 14 --csv \
    --metrics gpu__time_duration.sum,dram__bytes_read.sum,dram__bytes_write.sum,lts__t_bytes.sum,sm__throughput.avg.pct_of_peak_sustained_elapsed,dram__throughput.avg.pct_of_peak_sustained_elapsed,sm__warps_active.avg.pct_of_peak_sustained_active \
    $py benchmarks/gpu_bandwidth.py --profile > "$out/ncu.csv" 2> "$out/ncu.err"
  tail -5 "$out/ncu.err"
fi
