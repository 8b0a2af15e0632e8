#!/usr/bin/env bash
# LIGGGHTS 3.8 single-process baseline for warpdfc's dense-bed benchmark.
#
#   benchmarks/liggghts/run.sh [NSTEPS] [WARMUP] [INPUT]
#
# Runs INPUT (default in.bed32k) on ONE process (no mpirun, OMP_NUM_THREADS=1): a warm-up run of
# WARMUP steps (not timed), then a timed run of NSTEPS steps. The throughput is taken from
# LIGGGHTS's own "Loop time of T on 1 procs for S steps with N atoms" line of the timed run:
#   particle_steps_per_s = N * S / T
# Needs the Debian/Ubuntu package: apt-get install -y liggghts  (binary /usr/bin/liggghts).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
nsteps="${1:-3000}"
warmup="${2:-500}"
input="${3:-$here/in.bed32k}"
bin="${LIGGGHTS:-$(command -v liggghts || true)}"
if [[ -z "$bin" ]]; then
  echo "liggghts not found (apt-get install -y liggghts, or set LIGGGHTS=/path/to/binary)" >&2
  exit 2
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cd "$work"
log="$work/log.liggghts"
OMP_NUM_THREADS=1 "$bin" -in "$input" -var nsteps "$nsteps" -var warmup "$warmup" \
  -log "$log" -screen none -nocite
# the version line and the timed run's loop line (the last "Loop time" line)
version="$(grep -m1 '^LIGGGHTS (Version' "$log" || true)"
loop="$(grep '^Loop time of' "$log" | tail -n 1)"
if [[ -z "$loop" ]]; then
  echo "no 'Loop time' line in the LIGGGHTS log:" >&2
  tail -n 30 "$log" >&2
  exit 1
fi
echo "$version"
echo "$loop"
echo "$loop" | awk '{
  # Loop time of <T> on <P> procs for <S> steps with <N> atoms[, ...]
  t = $4; p = $6; s = $9; n = $12;
  if (p != 1) { print "error: ran on " p " processes, expected 1" > "/dev/stderr"; exit 1 }
  printf "N=%d steps=%d loop_time_s=%.6g\n", n, s, t;
  printf "particle_steps_per_s=%.6g\n", n * s / t
}'
