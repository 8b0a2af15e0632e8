"""Wall time of one calibration (issue #19 item 6): a Bingham mortar's flow curve at 5 rates in the
converged rheometer cell (the 4 cm cube of configs/rheometer.yaml, 500 particles), from an empty
cache, through `warpdfc calibrate`.

    python benchmarks/calibrate_speed.py [--device cpu|cuda] [--rates 2.5 5 10 20 40] [--out DIR]

The issue's bound: at most 2 minutes on one H100, 15 minutes on one CPU core (Warp runs a CPU
case on one thread; a batch of worlds is one case). Prints ``key=value`` lines: the device, the
iterations and runs, the wall time and the result line of ``warpdfc calibrate``; the exit
status is the calibration's (docs/calibration.md).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
TARGET = yaml.safe_load((ROOT / "configs" / "calibrate-mortar.yaml").read_text(encoding="utf-8"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--rates", type=float, nargs="+", default=[2.5, 5.0, 10.0, 20.0, 40.0])
    ap.add_argument("--out", default=None, help="results directory (default: a temporary one)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="calibrate-speed-") as tmp:
        target = dict(TARGET, rates=list(args.rates))
        path = Path(tmp) / "target.yaml"
        path.write_text(yaml.safe_dump(target), encoding="utf-8")
        out = args.out or str(Path(tmp) / "out")
        env = dict(os.environ, WARPDFC_CACHE_DIR=str(Path(tmp) / "cache"))  # an empty cache: a real calibration
        start = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "warpdfc", "calibrate", str(path), "--out", out,
                               "--device", args.device], env=env, capture_output=True, text=True)
        wall = time.perf_counter() - start
        sys.stderr.write(proc.stderr)
        last = (proc.stdout.strip().splitlines() or [""])[-1]
        record = {}
        material = Path(out) / "material.yaml"
        if proc.returncode == 0 and material.is_file():
            record = yaml.safe_load(material.read_text(encoding="utf-8"))["calibration"]
        print(f"device={args.device} rates={' '.join(f'{r:g}' for r in args.rates)} exit={proc.returncode}")
        print(f"iterations={record.get('iterations', 'nan')} runs={record.get('runs', 'nan')} wall_s={wall:.1f}")
        print(last)
        return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
