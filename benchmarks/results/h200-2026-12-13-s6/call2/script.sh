#!/usr/bin/env bash
# session 6, call 2: print sweep default vs pair_prefetch=false (same call); bench on/off at 1e5, 3e5;
# 1M with register caps; main-thread profile of the 64-world batch
out=$OUT; mkdir -p $out/B
export PYTHONUNBUFFERED=1 WARP_CACHE_PATH=/tmp/wcache
[ -d /tmp/wcache ] || tar xzf .devwarp/cache/wcache.tgz -C /tmp
py=python3; q() { grep -v "^Module\|^Warp CUDA"; }
nvidia-smi --query-gpu=name,clocks.max.sm --format=csv,noheader | tee $out/B/gpu.txt
bench() { timeout 60 $py -c "from warpdfc.simulation import bench; print(f'$1 particle_steps_per_s={bench(\"cuda\", $2, 500$3):.6g}')" 2>&1 | q | tail -1 | tee -a $out/B/bench.txt; }
cd benchmarks
run() { name=$1; shift; timeout 150 $py batch_sweep.py --device cuda:0 --scene print --worlds 64 --alone 2 "$@" 2>&1 | q > $out/B/sweep_$name.txt; echo "$name: $(grep '^speed-up' $out/B/sweep_$name.txt) | $(grep '^batch ' $out/B/sweep_$name.txt | sed 's/.*wall=/wall=/') | $(grep '^alone cases' $out/B/sweep_$name.txt | sed 's/.*mean wall=/alone=/')" | tee -a $out/B/table.txt; }
run default
run noprefetch --solver pair_prefetch=false
timeout 120 $py batch_sweep.py --device cuda:0 --scene print --worlds 64 --alone 0 --profile 45 2>&1 | q > $out/B/profile.txt
cd ..
bench "1e5 default" 100000 ""
bench "1e5 noprefetch" 100000 ", solver_options={'pair_prefetch': False}"
bench "3e5 default" 300000 ""
bench "3e5 noprefetch" 300000 ", solver_options={'pair_prefetch': False}"
bench "1e6 prefetch maxreg64" 1000000 ", solver_options={'pair_max_registers': 64}"
bench "1e6 noprefetch maxreg64" 1000000 ", solver_options={'pair_prefetch': False, 'pair_max_registers': 64}"
echo; cat $out/B/table.txt; cat $out/B/bench.txt; grep "^batch" $out/B/profile.txt
