"""Does the true error lie within the bar? A case with its default time-step error bars against
much finer runs of the same case (docs/error-bars.md, "Checked on a print strand").

Runs CONFIG's first case through the runner (with its companion), then the same case at
``dt / 4`` and ``dt / 8`` (no companions), and prints per headline metric: the value, its error
bar, the true error against the dt/8 run, and how far dt/4 and dt/8 still differ (the
reference's own uncertainty).

    python experiments/error_bar_check.py                      # a short squeezed print strand
    python experiments/error_bar_check.py CONFIG.yaml [--set KEY=VALUE ...]
"""
from __future__ import annotations

import argparse
import copy
import tempfile
from pathlib import Path

import xarray as xr

from warpdfc.study import errorbars, runner
from warpdfc.validation.keys import read_config
from warpdfc.validation.sweep import expand_sweep, load_config, validate_config

ROOT = Path(__file__).resolve().parents[1]


def small_strand(overrides=()) -> dict:
    """The quickstart's strand, shortened as tests/test_convergence_size.py does (r = 2 mm)."""
    cfg = read_config(str(ROOT / "configs" / "convergence-print-size.yaml"), list(overrides))
    cfg["scene"].update(path_length=0.04, stations=2)
    cfg["solver"]["duration"] = 0.4
    cfg["output"] = {"interval": 0.05, "fields": []}
    cfg["material"].update(aggregate_radius=0.002, mortar_thickness=0.0013333)
    cfg.pop("sweep")
    return validate_config(cfg)


def run(config: dict, out: Path) -> xr.Dataset:
    cases = expand_sweep(config)[:1]
    runner.run_sweep(config, cases, out, device="cpu", quiet=True, workers=1)
    with xr.open_dataset(out / "sweep.nc") as ds:
        return ds.load()


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("config", nargs="?")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)
    config = load_config(args.config, args.overrides) if args.config else small_strand(args.overrides)
    config.pop("sweep", None)
    with tempfile.TemporaryDirectory() as tmp:
        case = run(config, Path(tmp) / "case")
        dt = float(case["dt"].values[0])
        refs = {}
        for k in (4, 8):
            finer = copy.deepcopy(config)
            finer["solver"]["dt"] = dt / k
            finer["error"]["estimates"] = []
            refs[k] = run(validate_config(finer), Path(tmp) / f"dt{k}")
    print(f"dt {dt:.4g} s, error_status {case['error_status'].values[0]}, wall {case['wall_time'].values[0]:.1f} s, "
          f"companions {case['error_wall_time'].values[0]:.1f} s")
    print(f"{'metric':<22}{'value':>12}{'error bar':>12}{'|M - M(dt/8)|':>15}{'|M(dt/4) - M(dt/8)|':>22}  within")
    for name in errorbars.headline_metrics(config["scene"]["kind"]):
        if name not in case:
            continue
        m, bar = float(case[name].values[0]), float(case[f"{name}_error"].values[0])
        if f"{name}_order_dt" in case:
            print(f"{name}: observed order {float(case[f'{name}_order_dt'].values[0]):.3g}")
        true = abs(m - float(refs[8][name].values[0]))
        ref_spread = abs(float(refs[4][name].values[0]) - float(refs[8][name].values[0]))
        print(f"{name:<22}{m:>12.5g}{bar:>12.3g}{true:>15.3g}{ref_spread:>22.3g}  {'yes' if true <= bar else 'no'}")


if __name__ == "__main__":
    main()
