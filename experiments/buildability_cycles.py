"""Cycle by cycle of block-deposited walls (`docs/buildability.md`, "Over the cycle time"): for
each case file, the layers at failure and the top layer's drop within each cycle, in layer
heights ``t``, 0.1 s after the landing and at the cycle's last snapshot (``top_layer_drop_t``),
up to the layer it failed with; and the layers at failure rescored with a window fixed in time
(``--window W``: the highest layer sinking more than ``FAIL_TOP t`` within W s of its landing, or
the bottom layer losing more than ``FAIL_BOTTOM t``), from the snapshots; for W >= t_c that is
the scene's own criterion, and its record (which also looks at the moment before each landing)
is shown instead. Blocks land at multiples of the cycle time: the snapshot interval should
divide it.

    python experiments/buildability_cycles.py results/buildability-cycle/cases/*.nc [--window 0.2]
"""
from __future__ import annotations

import argparse
import math

import numpy as np
import xarray as xr
import yaml

from warpdfc.scenes.printing.buildability import FAIL_BOTTOM, FAIL_TOP


def at(times: np.ndarray, values: np.ndarray, t: float) -> float:
    """The value at the snapshot at time `t` (NaN if there is none within 1e-6 s)."""
    i = int(np.argmin(np.abs(times - t)))
    return float(values[i]) if abs(times[i] - t) < 1e-6 else float("nan")


def rescored(times, laid, top, bottom, t: float, t_c: float, window: float) -> tuple[float, float]:
    """(layers on, time) of the first snapshot failing the fixed-window criterion; NaNs: none."""
    for k in range(len(times)):
        since = times[k] - (laid[k] - 1) * t_c  # time since the highest layer landed
        if bottom[k] > FAIL_BOTTOM * t or (since <= window + 1e-6 and top[k] > FAIL_TOP * t):
            return float(laid[k]), float(times[k])
    return float("nan"), float("nan")


def report(path: str, window: float) -> str:
    ds = xr.open_dataset(path)
    cfg = yaml.safe_load(ds.attrs["config"])
    mat, t_c, t = cfg["material"], float(cfg["scene"]["cycle_time"]), float(cfg["scene"]["layer_height"])
    times = ds["time"].values
    laid, top = ds["layers_laid_t"].values, ds["top_layer_drop_t"].values
    n_fail, t_fail = float(ds["layers_at_failure"]), float(ds["failure_time"])
    interval = float(cfg["output"]["interval"])
    last = math.floor((t_c - 0.5 * interval) / interval) * interval  # the cycle's last snapshot
    cycles = []
    for k in range(1, int(np.nanmax(laid)) + 1):
        start = (k - 1) * t_c
        cycles.append(f"{k}: {at(times, top, start + 0.1) / t:.3f} / {at(times, top, start + last) / t:.3f}")
        if math.isfinite(n_fail) and k >= n_fail:
            break
    n_w, t_w = (n_fail, t_fail) if window >= t_c - 1e-9 else rescored(times, laid, top,
                                                                          ds["bottom_layer_loss_t"].values,
                                                                          t, t_c, window)
    fmt = lambda n, s: "stood" if math.isnan(n) else f"{n:g} ({s:.2f} s)"  # noqa: E731
    return (f"{path}: A_thix {mat['A_thix']:g} Pa/s, t_c {t_c:g} s, kappa0 {mat['kappa0']:g}, rest_strain "
            f"{mat['rest_strain']:g}; n_max {float(ds['roussel_layers']):.3g}; fails with {fmt(n_fail, t_fail)}; "
            f"{window:g} s window: {fmt(n_w, t_w)}\n  top drop (t) by layers on, 0.1 s / end of cycle: "
            + ", ".join(cycles))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("cases", nargs="+", help="case files (cases/<id>.nc) of print sweeps with layers")
    ap.add_argument("--window", type=float, default=0.2, help="fixed window after each landing, s (default 0.2)")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.window) and args.window > 0):
        ap.exit(2, f"error: --window = {args.window:g}: must be a positive time in s\n")
    for path in args.cases:
        print(report(path, args.window))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
