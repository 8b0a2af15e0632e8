"""Buildability map of a print sweep: the number of layers at which the wall failed over layer
cycle time x structural build-up rate A (A_thix, plus tau0 / T of a structural parameter with
m = 0), with Roussel's prediction ``n_max = sqrt(3) tau0 / (rho g t - sqrt(3) A t_c)`` drawn over
it; a second panel puts the measured layers at failure against n_max; a table on the terminal.

    python experiments/buildability_map.py results/buildability-map [--out map.png]

It needs `sweep.nc` (xarray) of a print sweep with layers: its swept keys (any of
``scene.cycle_time``, ``material.A_thix``, ``material.thixotropy``, ``material.tau0``; the rest
is read from the resolved config in the attributes) and the print metrics
``layers_at_failure`` (NaN: the wall stood), ``layers_printed`` and ``roussel_layers``. Copy and
adapt.
"""
from __future__ import annotations

import json
from pathlib import Path
import math
import sys

import numpy as np
import xarray as xr
import yaml

from printability_map import coord_for, map_main  # same folder

from warpdfc.physics.material import MaterialParams
from warpdfc.scenes.printing.buildability import linear_build_up, roussel_layers


def values(ds: xr.Dataset, key: str, cfg: dict) -> np.ndarray:
    """Per-case values of config key `key` (``section.name``): the swept coordinate, or the
    resolved config's value for every case."""
    name = coord_for(ds, key)
    if name is not None:
        return np.asarray(ds[name].values, float)
    section, leaf = key.split(".")
    return np.full(ds.sizes["case"], float(cfg[section][leaf] or 0.0))


def case_materials(ds: xr.Dataset, cfg: dict) -> list[dict]:
    """Each case's ``material`` section: the resolved config's with the swept material keys."""
    mats = []
    for k in range(ds.sizes["case"]):
        mat = dict(cfg["material"])
        for name, c in ds.coords.items():
            key = c.attrs.get("config_key", "")
            if key.startswith("material.") and key.count(".") == 1:
                v = c.values[k]
                mat[key.split(".")[1]] = json.loads(v) if isinstance(v, str) else float(v)
        mats.append(mat)
    return mats


def roussel_table(ds: xr.Dataset) -> str:
    """One row per case: tau0, Roussel's linear build-up rate A (A_thix, plus tau0 / T of a
    structural parameter with m = 0), t_c, n_max, and the layers at failure, predicted and run."""
    cfg = yaml.safe_load(ds.attrs["config"])
    tc = values(ds, "scene.cycle_time", cfg)
    rows = ["case        tau0 (Pa)  A (Pa/s)  t_c (s)  n_max  Roussel fails at  measured fails at  printed"]
    for k, (case, mat) in enumerate(zip(ds["case"].values, case_materials(ds, cfg))):
        tau0, A = linear_build_up(MaterialParams.from_config(mat))
        n_max = float(ds["roussel_layers"].values[k])
        pred = "?" if math.isnan(n_max) else "never" if math.isinf(n_max) else str(math.floor(n_max) + 1)
        got = ds["layers_at_failure"].values[k]
        meas = "stood" if np.isnan(got) else str(int(got))
        rows.append(f"{case:<11} {tau0:>9.4g}  {A:>8.4g}  {tc[k]:>7.3g}  {n_max:>5.3g}  {pred:>16}  {meas:>17}  "
                    f"{int(ds['layers_printed'].values[k]):>7}")
    return "\n".join(rows) + "\n"


def draw(ds: xr.Dataset, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = yaml.safe_load(ds.attrs["config"])
    tc = values(ds, "scene.cycle_time", cfg)
    lin = np.array([linear_build_up(MaterialParams.from_config(m)) for m in case_materials(ds, cfg)])
    tau0, A = lin[:, 0], lin[:, 1]
    mat = cfg["material"]
    rho, t = float(mat["density"]), float(cfg["scene"]["layer_height"])
    grav = float(np.linalg.norm(cfg["solver"]["gravity"]))
    n_fail = np.asarray(ds["layers_at_failure"].values, float)
    printed = np.asarray(ds["layers_printed"].values, float)
    n_max = np.asarray(ds["roussel_layers"].values, float)
    stood = np.isnan(n_fail)

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11.5, 4.8))
    vmax = max(float(np.nanmax(printed)), 1.0)
    sc = ax.scatter(tc[~stood], A[~stood], c=n_fail[~stood], s=380, cmap="viridis", vmin=1, vmax=vmax, edgecolors="k")
    ax.scatter(tc[stood], A[stood], s=380, facecolors="white", edgecolors="k", hatch="//")
    for x, y, n, p in zip(tc, A, n_fail, printed):
        ax.annotate(f"stood {int(p)}" if np.isnan(n) else f"{int(n)}", (x, y), ha="center", va="center", fontsize=8,
                    color="black" if np.isnan(n) else "white")
    fig.colorbar(sc, ax=ax, label="layers at failure (1)")
    if len(set(tau0.tolist())) == 1:  # Roussel's n_max over the plane, for this tau0
        tg = np.linspace(0.8 * tc.min(), 1.1 * tc.max(), 200)
        Ag = np.linspace(0.0, 1.1 * max(A.max(), 1.0), 200)
        T, AA = np.meshgrid(tg, Ag)
        N = np.vectorize(lambda a, c: roussel_layers(tau0[0], a, rho, grav, t, c))(AA, T)
        levels = [lv for lv in (2, 3, 4, 5, 6, 8, 10, 15, 20, 30) if np.nanmin(N) <= lv <= np.nanmax(N[np.isfinite(N)])]
        cs = ax.contour(T, AA, np.where(np.isfinite(N), N, 1e9), levels=levels, colors="tab:red", linewidths=0.8)
        ax.clabel(cs, fmt="n_max %g", fontsize=7)
        ax.plot(tg, rho * grav * t / (math.sqrt(3.0) * tg), "r--", lw=1.2, label="n_max = inf (strength outgrows load)")
        ax.set_ylim(Ag[0], Ag[-1])
        ax.legend(loc="upper right", fontsize=7)
    ax.set_xlabel("layer cycle time t_c (s)")
    ax.set_ylabel("build-up rate A (Pa/s): A_thix + tau0 / T")
    ax.set_title(f"layers at failure (tau0 = {', '.join(f'{v:g}' for v in sorted(set(tau0.tolist())))} Pa)")

    finite = np.isfinite(n_max)
    top = float(np.nanmax(np.concatenate([n_fail[~stood], printed, n_max[finite]]))) + 1
    ax2.plot([0, top], [0, top], "k:", lw=0.8, label="measured = n_max")
    ax2.step(np.arange(0, top + 1), np.floor(np.arange(0, top + 1)) + 1, where="post", color="tab:red", lw=0.8,
             label="first whole layer above n_max")
    shown = np.where(finite, n_max, top)
    ax2.scatter(shown[~stood], n_fail[~stood], c="tab:blue", label="failed", zorder=3)
    ax2.scatter(shown[stood], printed[stood], marker="^", facecolors="none", edgecolors="tab:green",
                label="stood (layers printed)", zorder=3)
    ax2.set_xlabel("Roussel n_max (1); inf drawn at the right edge")
    ax2.set_ylabel("layers at failure (1)")
    ax2.set_xlim(0, top)
    ax2.set_ylim(0, top)
    ax2.legend(fontsize=7)
    ax2.set_title("measured against Roussel")
    strain = float(mat.get("rest_strain") or 0.0)  # the critical flow strain of A_thix, when set
    fig.suptitle(f"buildability map: {ds.attrs.get('name', '')}" + (f" (rest_strain {strain:g})" if strain else ""))
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main(argv=None):
    return map_main(argv, __doc__, "buildability.png", roussel_table, draw,
                    needs=("layers_at_failure", "layers_printed", "roussel_layers"))


if __name__ == "__main__":
    sys.exit(main())
