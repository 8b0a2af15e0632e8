"""The particle-size study with seeds (configs/convergence-print-size-seeds-gpu.yaml): per
aggregate radius the seed mean and standard deviation of the strand's width, height and area
ratio, the change from the next coarser size, the observed order and the Richardson estimate of
the converged value from the three finest sizes, and each size's distance from that estimate.

    python experiments/print_size_seeds.py RESULTS_DIR
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import xarray as xr

METRICS = (("strand_width", 1e3, "mm"), ("strand_height", 1e3, "mm"), ("area_ratio", 1.0, "1"))


def table(ds: xr.Dataset) -> str:
    radii = np.unique(ds["aggregate_radius"].values)[::-1]  # coarse to fine
    refine = radii[-2] / radii[-1]
    lines = []
    for name, scale, units in METRICS:
        groups = [ds[name].values[ds["aggregate_radius"].values == r] * scale for r in radii]
        means = np.array([g.mean() for g in groups])
        sds = np.array([g.std(ddof=1) if len(g) > 1 else math.nan for g in groups])
        d1, d2 = means[-2] - means[-3], means[-1] - means[-2]
        order = math.log(abs(d1 / d2)) / math.log(refine) if d2 != 0 and d1 * d2 > 0 else math.nan
        limit = means[-1] + d2 / (refine ** order - 1) if math.isfinite(order) else math.nan
        lines.append(f"{name} ({units}): observed order {order:.2f} (three finest), Richardson limit {limit:.4g}")
        lines.append("| r (mm) | particles | seeds | mean | seed sd | change from coarser | from the finest | "
                     "from the limit |")
        lines.append("|---|---|---|---|---|---|---|---|")
        for k, r in enumerate(radii):
            n = int(ds["n_particles"].values[ds["aggregate_radius"].values == r][0])
            change = "" if k == 0 else f"{100 * (means[k] - means[k - 1]) / means[k - 1]:+.1f} %"
            lines.append(f"| {r * 1e3:.3f} | {n} | {len(groups[k])} | {means[k]:.4g} | {sds[k]:.2g} | {change} | "
                         f"{100 * (means[k] - means[-1]) / means[-1]:+.1f} % | "
                         f"{100 * (means[k] - limit) / limit:+.1f} % |")
        lines.append("")
    stadium = float(ds["stadium_width"].values[0]) * 1e3
    lines.append(f"stadium estimate of the width: {stadium:.4g} mm")
    return "\n".join(lines)


if __name__ == "__main__":
    with xr.open_dataset(Path(sys.argv[1]) / "sweep.nc") as ds:
        print(table(ds.load()))
