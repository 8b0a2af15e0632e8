"""What the default error bars add to a sweep's wall time (docs/performance.md, "Error bars").

Runs one sweep twice through the runner, with ``error: {estimates: []}`` and with the default
``error:`` block (a time-step companion per case), and prints the sweep's wall time both ways,
and per case the companion's simulation time over the case's own (``error_wall_time /
wall_time`` of sweep.nc). Kernels are compiled by a warm-up case first, so neither run pays it.

    python benchmarks/error_overhead.py                    # a small bed sweep, on the CPU
    python benchmarks/error_overhead.py CONFIG.yaml [--set KEY=VALUE ...] [--device D]
"""
from __future__ import annotations

import argparse
import copy
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from warpdfc.study import runner
from warpdfc.validation.sweep import expand_sweep, load_config, validate_config

#: A small sweep: beds of 300 spheres settling, two viscosities.
BED_SWEEP = {
    "name": "error-overhead", "seed": 1,
    "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.0015},
    "scene": {"kind": "bed", "particles": 300},
    "solver": {"duration": 0.01},
    "output": {"interval": 0.005, "fields": []},
    "sweep": {"grid": {"material.eta_inf": [20.0, 40.0]}},
}


def run(config: dict, out: Path, device: str) -> tuple[float, xr.Dataset]:
    cases = expand_sweep(config)
    start = time.perf_counter()
    rc = runner.run_sweep(config, cases, out, device=device, quiet=True, workers=1)
    elapsed = time.perf_counter() - start
    if rc != 0:
        raise SystemExit(f"the sweep in {out} had failed cases")
    with xr.open_dataset(out / "sweep.nc") as ds:
        return elapsed, ds.load()


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("config", nargs="?", help="a sweep config (default: a small bed sweep)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--device", default="cpu")
    args = p.parse_args(argv)
    base = load_config(args.config, args.overrides) if args.config else validate_config(BED_SWEEP)
    off = copy.deepcopy(base)
    off["error"] = dict(off["error"], estimates=[])
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        warm = copy.deepcopy(off)
        warm.pop("sweep", None)
        warm["solver"]["duration"] = warm["output"]["interval"]
        run(validate_config(warm), tmp / "warm", args.device)  # compiles the kernels
        t_off, ds_off = run(off, tmp / "off", args.device)
        t_on, ds_on = run(base, tmp / "on", args.device)
    per_case = ds_on["error_wall_time"].values / ds_on["wall_time"].values
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()}, device {args.device}")
    print(f"cases: {ds_on.sizes['case']}, particles: {ds_on['n_particles'].values.tolist()}, "
          f"steps: {ds_on['steps'].values.tolist()}, error estimates: {base['error']['estimates']}")
    print(f"sweep wall time without error bars: {t_off:.2f} s; with the default: {t_on:.2f} s; "
          f"added: {100 * (t_on / t_off - 1):.0f} %")
    print(f"per case, companions' simulation time / the case's: {np.round(100 * per_case).astype(int).tolist()} %")
    print(f"error: {np.round(ds_on['error'].values, 6).tolist()}; status: {ds_on['error_status'].values.tolist()}")


if __name__ == "__main__":
    main()
