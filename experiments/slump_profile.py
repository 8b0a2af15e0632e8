"""Slump profile of a ``slump`` case: the material's height against the distance from the cone axis,
just before the lift and at the end, with the cone's outline and the Roussel-Coussot thin-layer
shape for the input yield stress.

    python experiments/slump_profile.py results/slump-mini/cases/<id>.nc [--out profile.png]

Reads the case netCDF: ``x`` (time, particle, xyz), ``aggregate_radius``, ``mortar_thickness``,
the ``cone_rim_height`` series (the lift starts at its first rise) and the metrics; the resolved
config (global attribute ``config``) gives the cone, the base padding and the material.

The profile is the top of the particles' zero-stress cells (``z + r + h/2`` above the padded base
surface, the scene's height measure) taken as the highest particle in each radial bin one
zero-stress spacing wide, over the specimen's main body (the spheres that broke away and rolled,
drawn as crosses, are left out); the right half is drawn mirrored on the left. The thin-layer shape of a
yield-stress fluid spread on a plane, ``h(r) = sqrt(2 tau0 (R - r) / (rho g))`` with ``R`` from the
Roussel-Coussot formula, is what the spread would look like if the DEM assembly had the contact
law's yield stress (an assembly's effective one differs: see docs/scenes-slump-shear.md).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np


def radial_profile(x: np.ndarray, cell: np.ndarray, base: float, width: float, r_max: float | None = None):
    """(bin centres, height) of the highest zero-stress cell top in radial bins of `width` (m);
    NaN where a bin is empty."""
    ok = np.isfinite(x).all(1)
    x, cell = x[ok], cell[ok]
    rho = np.hypot(x[:, 0], x[:, 1])
    top = x[:, 2] + cell - base
    r_max = float(rho.max() + width) if r_max is None else r_max
    edges = np.arange(0.0, r_max + width, width)
    k = np.digitize(rho, edges) - 1
    heights = np.full(len(edges) - 1, np.nan)
    for b in range(len(edges) - 1):
        sel = k == b
        if sel.any():
            heights[b] = top[sel].max()
    return 0.5 * (edges[:-1] + edges[1:]), heights


def main(argv=None) -> int:
    import xarray as xr
    import yaml

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", help="a slump case netCDF (cases/<id>.nc)")
    ap.add_argument("--out", help="PNG path (default: next to the case, <id>-profile.png)")
    args = ap.parse_args(argv)

    with xr.open_dataset(args.case) as ds:
        ds = ds.load()
    cfg = yaml.safe_load(ds.attrs["config"])
    if cfg["scene"]["kind"] != "slump":
        print(f"error: {args.case} is a {cfg['scene']['kind']} case, not slump", file=sys.stderr)
        return 2
    if "x" not in ds:
        print(f"error: {args.case} has no positions: run with output.fields: [x]", file=sys.stderr)
        return 2
    from warpdfc.scenes.slump import CONES, main_body

    mat, sc = cfg["material"], cfg["scene"]
    d_b, d_t, H = CONES[sc["cone"]]
    h = float(mat["mortar_thickness"])
    base = h if sc.get("base_padding") is None else float(sc["base_padding"])
    cell = ds["aggregate_radius"].values + 0.5 * ds["mortar_thickness"].values
    width = 2.0 * float(np.max(cell))
    rim = ds["cone_rim_height"].values
    times = ds["time"].values
    lifted = np.flatnonzero(rim > 1e-9)
    k0 = max(int(lifted[0]) - 1, 0) if len(lifted) else 0
    x = ds["x"].values
    outer = ds["aggregate_radius"].values + ds["mortar_thickness"].values
    body = main_body(x[-1], outer)  # the specimen without the spheres that rolled away
    r_far = float(np.nanmax(np.hypot(x[-1][body, 0], x[-1][body, 1]))) + width
    r0, h0 = radial_profile(x[k0], cell, base, width, r_far)
    r1, h1 = radial_profile(x[-1][body], cell[body], base, width, r_far)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    reach = max(r_far, d_b / 2) * 1e3 * 1.1
    top = 1.25 * H * 1e3
    fig, ax = plt.subplots(figsize=(8.0, max(2.6, 8.0 * top / (2 * reach)) + 1.6))
    for r, hh, style, label in ((r0, h0, "-", f"before the lift (t = {times[k0]:.3g} s)"),
                                (r1, h1, "-", f"final (t = {times[-1]:.3g} s)")):
        rr = np.concatenate([-r[::-1], r]) * 1e3
        zz = np.concatenate([hh[::-1], hh]) * 1e3
        ax.step(rr, zz, where="mid", label=label)
    cone_r = np.array([-d_b / 2, -d_t / 2, d_t / 2, d_b / 2]) * 1e3
    ax.plot(cone_r, np.array([0, H, H, 0]) * 1e3, "k--", lw=0.8, label=f"{sc['cone']} cone")
    tau0 = float(mat["tau0"])
    rho, g = float(mat["density"]), float(np.linalg.norm(cfg["solver"]["gravity"]))
    vol = float(ds["cone_volume"].values) if "cone_volume" in ds else math.nan
    if tau0 > 0 and g > 0 and np.isfinite(vol):
        R = (225 * rho * g * vol**2 / (128 * math.pi**2 * tau0)) ** 0.2
        rr = np.linspace(0, R, 200)
        hh = np.sqrt(2 * tau0 * (R - rr) / (rho * g))
        ax.plot(np.concatenate([-rr[::-1], rr]) * 1e3, np.concatenate([hh[::-1], hh]) * 1e3, ":", color="gray",
                label=f"thin-layer shape for tau0 = {tau0:g} Pa (R = {R * 1e3:.0f} mm)")
    txt = []
    for name, scale, unit in (("slump", 1e3, "mm"), ("settlement", 1e3, "mm"), ("spread_diameter", 1e3, "mm"),
                              ("yield_stress_inferred", 1, "Pa")):
        if name in ds:
            txt.append(f"{name} = {float(ds[name].values) * scale:.3g} {unit}")
    if (~body).any():
        txt.append(f"{int((~body).sum())} detached spheres (rolled away) not drawn")
    ax.set_xlabel("distance from the axis (mm)")
    ax.set_ylabel("height (mm)")
    ax.set_xlim(-reach, reach)
    ax.set_ylim(0, top)
    ax.set_aspect("equal", adjustable="box")
    ax.set_title(f"{sc['cone']} cone, tau0 = {tau0:g} Pa, eta_inf = {float(mat['eta_inf']):g} Pa s\n"
                 + ", ".join(txt[:3]) + ("\n" + ", ".join(txt[3:]) if txt[3:] else ""), fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, frameon=False)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = args.out or str(Path(args.case).with_name(Path(args.case).stem + "-profile.png"))
    fig.savefig(out, dpi=130)
    plt.close(fig)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
