#!/usr/bin/env bash
# session 6, call 1: 1M bench default / pair_prefetch off / overlap off / old code bc92074 (same card);
# the 64-world print sweep (threaded deferral, the default) against --defer off
out=$OUT; mkdir -p $out/A
export PYTHONUNBUFFERED=1 WARP_CACHE_PATH=/tmp/wcache
[ -d /tmp/wcache ] || tar xzf .devwarp/cache/wcache.tgz -C /tmp
py=python3; q() { grep -v "^Module\|^Warp CUDA"; }
nvidia-smi --query-gpu=name,clocks.max.sm --format=csv,noheader | tee $out/A/gpu.txt
bench() { timeout 60 $py -c "from warpdfc.simulation import bench; print(f'$1 particle_steps_per_s={bench(\"cuda\", 1000000, 500$2):.6g}')" 2>&1 | q | tail -2 | tee -a $out/A/bench1m.txt; }
bench default ""
bench noprefetch ", solver_options={'pair_prefetch': False}"
bench nooverlap ", solver_options={'overlap_flag_reads': False}"
mkdir -p /tmp/old && tar xzf .devwarp/src/bc92074.tgz -C /tmp/old
(cd /tmp/old && PYTHONPATH=/tmp/site:/tmp/old bench old_bc92074 "")
cd benchmarks
run() { name=$1; shift; timeout 150 $py batch_sweep.py --device cuda:0 --scene print --worlds 64 --alone 2 "$@" 2>&1 | q > $out/A/sweep_$name.txt; echo "$name: $(grep '^speed-up' $out/A/sweep_$name.txt) | $(grep '^batch ' $out/A/sweep_$name.txt | sed 's/.*wall=/wall=/') | $(grep '^alone cases' $out/A/sweep_$name.txt | sed 's/.*mean wall=/alone=/')"; }
run defer
run nodefer --defer off
cd ..
echo; cat $out/A/bench1m.txt
