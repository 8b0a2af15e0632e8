"""Flow curve of a ``shear`` sweep: fit Bingham and Herschel-Bulkley laws, plot, calibrate.

    python experiments/flow_curve.py results/shear-flow-curve            # fit and plot
    python experiments/flow_curve.py results/shear-calibration \\
        --target-tau0 60 --target-eta 8                                  # contact parameters
                                                                         # for a measured curve
    python experiments/flow_curve.py results/X --measured lab.csv        # overlay measured data

The argument is a sweep's output folder (or its ``sweep.nc``). Cases are grouped by every swept
parameter but ``scene.shear_rate`` and the ``solver.*`` and ``output.*`` keys (run length and
snapshots, swept with the rate to keep the strain fixed); each group with at least two rates is one
flow curve
(``shear_stress`` against ``shear_rate``), fitted by least squares with

- Bingham: ``tau = tau0_eff + eta_eff * rate``;
- Herschel-Bulkley: ``tau = tau0_eff + K * rate^n``, the flow index on a fine grid and, for each,
  the linear least-squares ``tau0_eff, K`` (both kept >= 0).

``--target-tau0/--target-eta`` (a measured Bingham yield stress and plastic viscosity) fit the
effective parameters of the groups as linear functions of the contact law's ``material.tau0`` and
``material.eta_inf`` (at least three groups not on a line, e.g. a 2 x 2 grid) and solve for the
contact values that give the targets. The PNG (``flow_curve.png`` in the folder, or ``--out``)
shows each curve (bars: the two plates' tractions) with its Bingham and Herschel-Bulkley fits;
``--measured`` (CSV with columns rate, stress) overlays a measured curve.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

RATE_KEY = "scene.shear_rate"


def fit_bingham(rate, stress) -> dict:
    """Least-squares Bingham fit ``stress = tau0 + eta * rate``: {tau0, eta, rms}."""
    rate, stress = np.asarray(rate, float), np.asarray(stress, float)
    A = np.stack([np.ones_like(rate), rate], 1)
    (tau0, eta), *_ = np.linalg.lstsq(A, stress, rcond=None)
    rms = float(np.sqrt(np.mean((A @ [tau0, eta] - stress) ** 2)))
    return {"tau0": float(tau0), "eta": float(eta), "rms": rms}


def fit_herschel_bulkley(rate, stress, n_grid=None) -> dict:
    """Least-squares Herschel-Bulkley fit ``stress = tau0 + K rate^n``: {tau0, K, n, rms}; n on a
    grid (0.1 .. 3 by 0.01), ``tau0, K >= 0`` linear for each n. Needs three rates or more."""
    rate, stress = np.asarray(rate, float), np.asarray(stress, float)
    if len(np.unique(rate)) < 3:
        raise ValueError("a Herschel-Bulkley fit needs at least three shear rates")
    best = None
    for n in (np.arange(0.1, 3.0001, 0.01) if n_grid is None else n_grid):
        A = np.stack([np.ones_like(rate), rate**n], 1)
        coef, *_ = np.linalg.lstsq(A, stress, rcond=None)
        if coef[0] < 0:  # a yield stress is not negative: the best fit on the boundary tau0 = 0
            coef = np.array([0.0, max(float(A[:, 1] @ stress / (A[:, 1] @ A[:, 1])), 0.0)])
        elif coef[1] < 0:
            coef = np.array([float(stress.mean()), 0.0])
        rms = float(np.sqrt(np.mean((A @ coef - stress) ** 2)))
        if best is None or rms < best["rms"]:
            best = {"tau0": float(coef[0]), "K": float(coef[1]), "n": float(n), "rms": rms}
    return best


def load_flow_curves(path) -> tuple[list[dict], str]:
    """The flow curves of a sweep: a list of {params: {key: value}, rate, stress, error, ids}
    (sorted by rate, ok cases only), and the sweep's name."""
    import xarray as xr

    path = Path(path)
    nc = path / "sweep.nc" if path.is_dir() else path
    with xr.open_dataset(nc) as ds:
        ds = ds.load()
    keys = {name: ds[name].attrs.get("config_key", name) for name in ds.coords if name != "case"}
    rate_name = next((n for n, k in keys.items() if k == RATE_KEY), None)
    n = ds.sizes["case"]
    ok = np.array([str(s) == "ok" for s in ds["status"].values])
    if rate_name is not None:
        rates = ds[rate_name].values.astype(float)
    else:  # a single rate: read it from the manifest's resolved config
        import yaml

        cfg = yaml.safe_load(ds.attrs.get("config", "")) or {}
        rates = np.full(n, float(cfg.get("scene", {}).get("shear_rate", math.nan)))
    # a curve is the cases that differ only in the rate and in how long and how often they run
    # (a zip of shear_rate with solver.duration and output.interval keeps the strain fixed)
    others = [name for name in keys if name != rate_name and not keys[name].startswith(("solver.", "output."))]
    groups: dict = {}
    for k in range(n):
        if not ok[k] or not np.isfinite(ds["shear_stress"].values[k]):
            continue
        params = tuple((keys[o], _plain(ds[o].values[k])) for o in others)
        g = groups.setdefault(params, {"params": dict(params), "rate": [], "stress": [], "error": [], "ids": [],
                                       "top": [], "bottom": []})
        g["rate"].append(rates[k])
        g["stress"].append(float(ds["shear_stress"].values[k]))
        g["error"].append(float(ds["error"].values[k]))
        g["ids"].append(str(ds["case"].values[k]))
        for key, name in (("top", "top_plate_stress"), ("bottom", "bottom_plate_stress")):
            g[key].append(float(ds[name].values[k]) if name in ds else math.nan)
    out = []
    for g in groups.values():
        order = np.argsort(g["rate"])
        for key in ("rate", "stress", "error", "ids", "top", "bottom"):
            g[key] = [g[key][i] for i in order]
        out.append(g)
    return out, str(ds.attrs.get("name", nc.parent.name))


def _plain(v):
    v = v.item() if hasattr(v, "item") else v
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v


def fit_groups(groups: list[dict]) -> list[dict]:
    """Add ``bingham`` (and ``herschel_bulkley`` with three rates or more) to each group."""
    for g in groups:
        if len(set(g["rate"])) >= 2:
            g["bingham"] = fit_bingham(g["rate"], g["stress"])
        if len(set(g["rate"])) >= 3:
            g["herschel_bulkley"] = fit_herschel_bulkley(g["rate"], g["stress"])
    return groups


def calibrate(groups: list[dict], target_tau0: float, target_eta: float,
              tau_key: str = "material.tau0", eta_key: str = "material.eta_inf") -> dict:
    """Contact ``tau0, eta_inf`` whose assembly has the target Bingham parameters.

    The effective yield stress and plastic viscosity of the groups are fitted as linear functions
    ``y = c0 + c1 tau0 + c2 eta_inf`` of the contact values (the DFC stress is linear in both
    above the regularisation rate, so the effective ones are nearly so), and the 2 x 2 system for
    the targets is solved. Returns {tau0, eta_inf, model: {...}, groups: n}."""
    rows = [g for g in groups if "bingham" in g and tau_key in g["params"] and eta_key in g["params"]]
    if len(rows) < 3:
        raise ValueError(f"calibration needs at least three flow curves that sweep {tau_key} and {eta_key} "
                         f"(found {len(rows)})")
    X = np.array([[1.0, g["params"][tau_key], g["params"][eta_key]] for g in rows])
    if np.linalg.matrix_rank(X) < 3:
        raise ValueError(f"the swept ({tau_key}, {eta_key}) points lie on a line: sweep both (e.g. a 2 x 2 grid)")
    ty = np.array([g["bingham"]["tau0"] for g in rows])
    ey = np.array([g["bingham"]["eta"] for g in rows])
    ct, *_ = np.linalg.lstsq(X, ty, rcond=None)
    ce, *_ = np.linalg.lstsq(X, ey, rcond=None)
    M = np.array([[ct[1], ct[2]], [ce[1], ce[2]]])
    rhs = np.array([target_tau0 - ct[0], target_eta - ce[0]])
    tau0, eta = np.linalg.solve(M, rhs)
    lo = X[:, 1:].min(0)
    hi = X[:, 1:].max(0)
    inside = bool(lo[0] <= tau0 <= hi[0] and lo[1] <= eta <= hi[1])
    return {"tau0": float(tau0), "eta_inf": float(eta), "inside_swept_range": inside, "groups": len(rows),
            "model": {"tau0_eff": ct.tolist(), "eta_eff": ce.tolist()}}


def _label(params: dict) -> str:
    return ", ".join(f"{k.rsplit('.', 1)[-1]}={v:g}" if isinstance(v, float) else f"{k.rsplit('.', 1)[-1]}={v}"
                     for k, v in params.items()) or "flow curve"


def plot(groups: list[dict], out, title: str = "", measured=None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    top = max([max(g["rate"]) for g in groups] + ([max(measured[0])] if measured is not None else []))
    grid = np.linspace(0, 1.05 * top, 100)
    for k, g in enumerate(groups):
        color = f"C{k % 10}"
        lo = np.fmin(g["top"], g["bottom"])
        hi = np.fmax(g["top"], g["bottom"])
        ax.vlines(g["rate"], lo, hi, color=color, lw=1, alpha=0.6)
        ax.plot(g["rate"], g["stress"], "o", color=color, label=_label(g["params"]) + " (bars: the two plates)")
        if "bingham" in g:
            b = g["bingham"]
            ax.plot(grid, b["tau0"] + b["eta"] * grid, "-", color=color, lw=1,
                    label=f"  Bingham: tau0_eff={b['tau0']:.3g} Pa, eta_eff={b['eta']:.3g} Pa s")
        if "herschel_bulkley" in g:
            hb = g["herschel_bulkley"]
            ax.plot(grid, hb["tau0"] + hb["K"] * grid ** hb["n"], ":", color=color, lw=1,
                    label=f"  Herschel-Bulkley: tau0_eff={hb['tau0']:.3g} Pa, K={hb['K']:.3g} Pa s^n, n={hb['n']:.2f}")
    if measured is not None:
        ax.plot(measured[0], measured[1], "ks", mfc="none", label="measured")
    ax.set_xlabel("shear rate (1/s)")
    ax.set_ylabel("shear stress (Pa)")
    ax.set_xlim(0, 1.05 * top)
    ax.set_ylim(bottom=0)
    ax.set_title(title or "flow curve")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results", help="sweep output folder or its sweep.nc")
    ap.add_argument("--out", help="PNG path (default: <folder>/flow_curve.png)")
    ap.add_argument("--target-tau0", type=float, help="measured Bingham yield stress to calibrate for, Pa")
    ap.add_argument("--target-eta", type=float, help="measured plastic viscosity to calibrate for, Pa s")
    ap.add_argument("--measured", help="CSV of a measured flow curve (rate, stress), overlaid; with no targets "
                                       "given, its Bingham fit gives them")
    ap.add_argument("--json", help="write the fits (and the calibration) to this JSON file")
    args = ap.parse_args(argv)

    groups, name = load_flow_curves(args.results)
    if not groups:
        print("error: no finished shear cases in " + str(args.results), file=sys.stderr)
        return 1
    fit_groups(groups)
    print(f"{'flow curve':40s} {'rates':>6s} {'tau0_eff/Pa':>12s} {'eta_eff/Pa s':>13s} {'HB tau0':>9s} {'K':>8s} "
          f"{'n':>5s}")
    for g in groups:
        b, hb = g.get("bingham", {}), g.get("herschel_bulkley", {})
        print(f"{_label(g['params']):40s} {len(g['rate']):6d} {b.get('tau0', math.nan):12.4g} "
              f"{b.get('eta', math.nan):13.4g} {hb.get('tau0', math.nan):9.4g} {hb.get('K', math.nan):8.4g} "
              f"{hb.get('n', math.nan):5.2f}")
    measured = None
    if args.measured:
        data = np.loadtxt(args.measured, delimiter=",", comments="#", ndmin=2)
        measured = (data[:, 0], data[:, 1])
        m = fit_bingham(*measured)
        print(f"measured: Bingham tau0 = {m['tau0']:.4g} Pa, eta = {m['eta']:.4g} Pa s")
        if args.target_tau0 is None:
            args.target_tau0 = m["tau0"]
        if args.target_eta is None:
            args.target_eta = m["eta"]
    result = {"name": name, "groups": groups}
    if args.target_tau0 is not None and args.target_eta is not None:
        cal = calibrate(groups, args.target_tau0, args.target_eta)
        result["calibration"] = cal
        note = "" if cal["inside_swept_range"] else "  (outside the swept range: extrapolated, verify and re-sweep)"
        print(f"calibrated contact law: material.tau0 = {cal['tau0']:.4g} Pa, material.eta_inf = {cal['eta_inf']:.4g} "
              f"Pa s{note}")
        print(f"verify: warpdfc run CONFIG --set material.tau0={cal['tau0']:.4g} --set material.eta_inf="
              f"{cal['eta_inf']:.4g}")
    out = args.out or str((Path(args.results) if Path(args.results).is_dir() else Path(args.results).parent)
                          / "flow_curve.png")
    plot(groups, out, title=f"{name}: flow curve", measured=measured)
    print(f"wrote {out}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
