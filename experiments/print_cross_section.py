"""Pictures of a printed strand from a ``print`` case file: the cross-section at a station with
the ideal stadium outline of each layer, and a side view of the layers.

    python experiments/print_cross_section.py results/print-strand/cases/<id>.nc
        [--station K] [--time T] [--out FILE.png]

Reads ``x`` (time, particle, xyz; NaN before insertion), ``aggregate_radius`` and
``mortar_thickness`` and the resolved config (global attribute ``config``). A particle's layer is
the pass during which it left the nozzle, estimated from when it appeared plus the time the
column takes to cross the nozzle. The section shows, in the plane x = x_s of station K, the
circles in which that plane cuts the particles' effective spheres (radius r + h/2, filled) and
the outlines of the effective spheres in the station's slab; the red outline is the stadium of
the extruded area A = (pi D^2/4) U/V squeezed to the layer height t, width A/t + t (1 - pi/4).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
import yaml  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

from warpdfc.scenes.printing.particles import make_batches
from warpdfc.scenes.printing.plan import geometry, plan
from warpdfc.scenes.printing.sections import sections


def stadium(W: float, t: float, z0: float, n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Outline (y, z) of a stadium of width W and height t standing on z = z0."""
    r = 0.5 * t
    th = np.linspace(-0.5 * math.pi, 0.5 * math.pi, n)
    y = np.concatenate([(0.5 * W - r) + r * np.cos(th), -(0.5 * W - r) - r * np.cos(th[::-1])])
    z = np.concatenate([z0 + r + r * np.sin(th), z0 + r + r * np.sin(th[::-1])])
    return np.append(y, y[0]), np.append(z, z[0])


def load(path: str, time: float | None):
    ds = xr.open_dataset(path)
    cfg = yaml.safe_load(ds.attrs["config"])
    if cfg["scene"]["kind"] != "print":
        raise SystemExit(f"{path}: not a print case (scene.kind = {cfg['scene']['kind']})")
    X = ds["x"].values
    times = ds["time"].values
    k = len(times) - 1 if time is None else int(np.argmin(np.abs(times - time)))
    r = ds["aggregate_radius"].values
    h = ds["mortar_thickness"].values
    return ds, cfg, X, times, k, r, h


def layers_of(X: np.ndarray, times: np.ndarray, cfg: dict) -> np.ndarray:
    """Layer of each particle: the pass at the time it appeared plus the column's transit."""
    g = geometry(cfg)
    p = plan(g)
    seen = np.isfinite(X[:, :, 0])
    first = np.where(seen.any(0), np.argmax(seen, axis=0), -1)
    b = make_batches(g, cfg, np.random.default_rng(int(cfg.get("seed", 1))))
    transit = b.n_prefill * b.s_z / g.U  # the column between the piston and the tip
    out = np.full(X.shape[1], -1)
    for i in np.flatnonzero(first >= 0):
        t_out = times[first[i]] + (transit if first[i] > 0 else 0.0)
        out[i] = p.at(min(t_out, g.T_ext))[2].layer
    return out


def main(argv=None) -> Path:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("case", help="cases/<id>.nc of a print run")
    ap.add_argument("--station", type=int, default=None, help="station index (default: the middle one)")
    ap.add_argument("--time", type=float, default=None, help="snapshot time, s (default: the last)")
    ap.add_argument("--out", default=None, help="PNG file (default: next to the case file)")
    args = ap.parse_args(argv)

    ds, cfg, X, times, k, r, h = load(args.case, args.time)
    g = geometry(cfg)
    x = X[k]
    Re = r + 0.5 * h
    layer = layers_of(X[: k + 1], times[: k + 1], cfg)
    tip = plan(g).at(times[k])[0]
    ok = np.isfinite(x[:, 0])
    # material out of the nozzle: below the tip, or off the bore's axis
    out = ok & ((x[:, 2] < tip[2]) | (np.hypot(x[:, 0] - tip[0], x[:, 1] - tip[1]) > 0.5 * g.D + g.p_n))
    out &= layer >= 0
    s = len(g.stations) // 2 if args.station is None else args.station
    xs = g.stations[s]
    sec = sections(x[out], Re[out], np.ones(out.sum()), layer[out], g)  # widths and heights (areas unused)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 5), gridspec_kw={"width_ratios": [1, 1.6]})
    colours = plt.cm.viridis(np.linspace(0.1, 0.9, max(g.layers, 2)))
    # cross-section
    slab = out & (np.abs(x[:, 0] - xs) < 0.5 * g.slab + Re)
    ax1.add_collection(PatchCollection([Circle((p[1] * 1e3, p[2] * 1e3), R * 1e3) for p, R in zip(x[slab], Re[slab])],
                                       facecolor="none", edgecolor="0.6", lw=0.6))
    d = x[slab, 0] - xs
    hit = np.abs(d) < Re[slab]
    cut_r = np.sqrt(np.maximum(Re[slab][hit] ** 2 - d[hit] ** 2, 0.0))
    ax1.add_collection(PatchCollection([Circle((p[1] * 1e3, p[2] * 1e3), R * 1e3) for p, R in zip(x[slab][hit], cut_r)],
                                       facecolor=[colours[max(L, 0)] for L in layer[slab][hit]], edgecolor="k", lw=0.4,
                                       alpha=0.8))
    for L in range(g.layers):
        yy, zz = stadium(g.W_st, g.t, L * g.t)
        ax1.plot(yy * 1e3, zz * 1e3, "r-", lw=1.5, label="stadium A/t + t(1-pi/4)" if L == 0 else None)
        q = sec[(L, s)]
        if q.width > 0:
            ax1.plot([-0.5 * q.width * 1e3, 0.5 * q.width * 1e3], [q.top * 1e3] * 2, "--", color=colours[L], lw=1,
                     label=f"layer {L + 1}: W = {q.width * 1e3:.1f} mm, H = {q.height * 1e3:.1f} mm")
    ax1.axhline(0.0, color="k", lw=1)
    half = 0.75 * max(g.W_st, max((q.width for q in sec.values()), default=0.0)) * 1e3 + 5
    ax1.set_xlim(-half, half)
    ax1.set_ylim(-2, (g.layers * g.t + 0.6 * g.t) * 1e3)
    ax1.set_aspect("equal")
    ax1.set_xlabel("y (mm)")
    ax1.set_ylabel("z (mm)")
    ax1.set_title(f"section at x = {xs * 1e3:.0f} mm (station {s}), t = {times[k]:.2f} s")
    ax1.legend(fontsize=7, loc="upper right")
    # side view
    for L in range(g.layers):
        m = out & (layer == L)
        ax2.add_collection(PatchCollection([Circle((p[0] * 1e3, p[2] * 1e3), R * 1e3) for p, R in zip(x[m], Re[m])],
                                           facecolor=colours[L], edgecolor="k", lw=0.3, alpha=0.7))
        ax2.plot([], [], "o", color=colours[L], label=f"layer {L + 1}")
    noz = ok & ~out
    ax2.add_collection(PatchCollection([Circle((p[0] * 1e3, p[2] * 1e3), R * 1e3) for p, R in zip(x[noz], Re[noz])],
                                       facecolor="0.85", edgecolor="0.5", lw=0.3))
    for L in range(g.layers):
        ax2.axhline((L + 1) * g.t * 1e3, color="0.7", lw=0.5, ls=":")
    for j, xj in enumerate(g.stations):
        ax2.axvspan((xj - 0.5 * g.slab) * 1e3, (xj + 0.5 * g.slab) * 1e3, color="r" if j == s else "0.9", alpha=0.15)
    ax2.axhline(0.0, color="k", lw=1)
    ax2.set_xlim(-g.D * 1e3, (g.Lp + g.D) * 1e3)
    top = np.nanmax(np.where(ok, x[:, 2] + Re, np.nan)) if ok.any() else g.layers * g.t
    ax2.set_ylim(-2, (top + 0.3 * g.D) * 1e3)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (mm)")
    ax2.set_ylabel("z (mm)")
    metrics = {v: float(ds[v]) for v in ("strand_width", "strand_height", "area_ratio") if v in ds}
    ax2.set_title("side view, stations shaded")
    ax2.text(0.01, 0.97, "\n".join(f"{k_} = {v * 1e3:.1f} mm" if k_ != "area_ratio" else f"{k_} = {v:.2f}"
                                   for k_, v in metrics.items()), transform=ax2.transAxes, va="top", fontsize=8)
    ax2.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    dest = Path(args.out) if args.out else Path(args.case).with_suffix(".print.png")
    fig.savefig(dest, dpi=120)
    print(dest)
    return dest


if __name__ == "__main__":
    main()
