"""Printability map of a print sweep: strand width and area ratio over nozzle speed x layer
height, one panel per yield stress, failed or collapsed cases marked; and a table on the terminal.

    python experiments/printability_map.py results/print-window [--out map.png]

Copy and adapt: it only needs `sweep.nc` (xarray) with the swept coordinates whose
``config_key`` is ``scene.nozzle_speed`` and ``scene.layer_height`` (and optionally
``material.tau0``), and the print metrics ``strand_width``, ``area_ratio``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import xarray as xr

from warpdfc.study.output import summary_table


def coord_for(ds: xr.Dataset, key: str):
    """The name of the coordinate holding swept config key `key` (None if not swept)."""
    for name, c in ds.coords.items():
        if c.attrs.get("config_key") == key:
            return name
    return None


def failed(ds: xr.Dataset) -> np.ndarray:
    """True for a case that did not finish, or whose strand collapsed or tore."""
    bad = np.array([str(s) != "ok" for s in ds["status"].values])
    for flag in ("collapsed", "torn"):
        if flag in ds:
            bad |= np.nan_to_num(ds[flag].values.astype(float)) > 0.5
    return bad


def draw(ds: xr.Dataset, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    speed, layer = coord_for(ds, "scene.nozzle_speed"), coord_for(ds, "scene.layer_height")
    if speed is None or layer is None:
        raise SystemExit("error: sweep.nc has no swept scene.nozzle_speed and scene.layer_height")
    tau = coord_for(ds, "material.tau0")
    groups = sorted(set(ds[tau].values.tolist())) if tau else [None]
    bad = failed(ds)
    fig, axes = plt.subplots(2, len(groups), figsize=(4.2 * len(groups), 7.0), squeeze=False)
    for col, t in enumerate(groups):
        sel = np.ones(ds.sizes["case"], bool) if t is None else ds[tau].values == t
        v = ds[speed].values[sel] * 1e3
        hgt = ds[layer].values[sel] * 1e3
        for row, (name, label, cmap) in enumerate([("strand_width", "strand width (mm)", "viridis"),
                                                   ("area_ratio", "area ratio (1)", "coolwarm")]):
            ax = axes[row, col]
            vals = ds[name].values[sel] * (1e3 if name == "strand_width" else 1.0)
            sc = ax.scatter(v, hgt, c=vals, s=260, cmap=cmap, edgecolors="k",
                            vmin=None if name == "strand_width" else 0.5, vmax=None if name == "strand_width" else 1.5)
            for x, y, val, b in zip(v, hgt, vals, bad[sel]):
                ax.annotate("failed" if b else f"{val:.3g}", (x, y), textcoords="offset points", xytext=(0, 11),
                            ha="center", fontsize=7, color="red" if b else "black")
            ax.scatter(v[bad[sel]], hgt[bad[sel]], marker="x", s=200, c="red")
            fig.colorbar(sc, ax=ax, label=label)
            ax.set_xlabel("nozzle speed (mm/s)")
            ax.set_ylabel("layer height (mm)")
            ax.set_title(("tau0 = %g Pa" % t) if t is not None else "all cases")
    fig.suptitle(f"printability map: {ds.attrs.get('name', '')}")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def map_main(argv, doc: str, png: str, table, draw_fn, needs=()) -> int:
    """The command line of a map script: ``RESULTS [--out PNG]``; prints ``table(ds)`` and
    draws ``draw_fn(ds, out)`` (default ``RESULTS/png``); exit 2 without `sweep.nc` or a
    variable of `needs`."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    ap.add_argument("results", help="results directory (holds sweep.nc)")
    ap.add_argument("--out", help=f"PNG to write (default RESULTS/{png})")
    a = ap.parse_args(argv)
    path = Path(a.results) / "sweep.nc"
    if not path.is_file():
        print(f"error: {path}: no such file; run the sweep first", file=sys.stderr)
        return 2
    with xr.open_dataset(path) as ds:
        missing = [n for n in needs if n not in ds]
        if missing:
            print(f"error: {path}: no variable {missing[0]!r}; is this the right sweep?", file=sys.stderr)
            return 2
        print(table(ds), end="")
        out = Path(a.out) if a.out else Path(a.results) / png
        draw_fn(ds.load(), out)
    print(f"wrote {out}")
    return 0


def main(argv=None):
    return map_main(argv, __doc__, "printability.png", summary_table, draw)


if __name__ == "__main__":
    sys.exit(main())
