"""Work-precision diagram of convergence sweeps: error against wall time, one line per time
treatment (``solver.integrator`` x ``solver.viscous``), with the observed order of convergence.

    python experiments/work_precision.py results/convergence-settle                # one sweep
    python experiments/work_precision.py results/convergence-settle results/convergence-rest \\
        --out docs/work_precision.png                                             # several
    python experiments/work_precision.py results/convergence-print-size            # particle size

Each argument is a sweep's output folder (or its ``sweep.nc``). Cases are grouped by their time
treatment and by every swept parameter except the refinement parameter, which is ``solver.dt``
when it is swept, else ``material.aggregate_radius`` (a particle-size study), and the keys zipped
with it (``material.mortar_thickness`` shrinking with the radius): `warpdfc.study.convergence`, which
also writes the same finest-case error and local order of the scene's metric into ``sweep.nc``
(``error_vs_finest``, ``observed_order``). Per case the error is measured

- against an **analytic answer** where the config has one: a single particle on one horizontal
  padded plane under gravity that has come to rest (final speed below `REST_SPEED`) rests at the
  height where the plane's elastic push balances its weight, ``A(L) (-s_N(L)) = m g``
  (`equilibrium_gap`, solved here from the model page's wall law; the test suite checks it
  against the float64 oracle); the error is the distance of the final centre from that height;
- otherwise against the **finest case** of its group: the largest distance between the two
  cases' particle centres over all snapshots (same particles, same snapshot times), or, with
  ``--metric NAME``, the relative difference ``|q - q_finest| / |q_finest|`` of that scalar
  metric of sweep.nc (``--metric error`` takes each case's own ``error`` as it is: its largest
  relative error bar, docs/error-bars.md; NaN where the sweep ran with ``error.estimates: []``).
  A particle-size study has no common particles to compare: it takes the scene's convergence
  metric (`warpdfc.study.convergence.CONVERGENCE_METRIC`, e.g. the print strand's width) unless
  ``--metric`` names another, and draws the scene's own ``error`` beside it.

The **observed order** comes from successive differences ``d_k = q(s_k) - q(s_k+1)`` of
neighbouring refinements, which the finest case's own error does not bias: the local order of
three refinements solves ``(s_k^p - s_k+1^p) / (s_k+1^p - s_k+2^p) = d_k / d_k+1``
(`warpdfc.study.convergence.observed_order`; ``log(d_k / d_k+1) / log(s_k / s_k+1)`` for a constant
ratio; none where a scalar's differences change sign); the fitted order is the least-squares fit
of the same model over the differences above the round-off floor
(`warpdfc.study.convergence.fitted_order`; the slope of ``log d`` against ``log s`` for a constant
ratio). With positions, that floor is ``FLOOR_FACTOR * eps32 * v_max * T`` (velocities are
float32: a step's velocity is rounded by ``eps32 |v|``; over the run that moves a position by up
to about ``eps32 v_max T``).

Prints one table (a row per case, then the fitted order per group) and writes a PNG (matplotlib
Agg): error against wall time, log-log (the work-precision diagram), and error against the
refinement parameter with the integrators' nominal slopes for comparison (a size study: one
labelled marker per size, its particle count beside it).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from warpdfc.study import convergence

#: A particle whose final speed is below this (m/s) counts as at rest.
REST_SPEED = 1e-6
#: Float32 machine epsilon (velocities and the contact law are float32).
EPS32 = float(np.finfo(np.float32).eps)
#: Differences below FLOOR_FACTOR * eps32 * v_max * T are taken as round-off, not fitted.
FLOOR_FACTOR = 4.0
#: Nominal orders of the time treatments (for the reference slopes and the summary).
NOMINAL_ORDER = {"symplectic_euler": 1, "velocity_verlet": 2}


# ----------------------------------------------------------------------------- analytic answer


def _wall_push(L: float, r: float, h: float, p: float, mat: dict) -> float:
    """Elastic force (N) with which a padded plane pushes a particle whose centre is `L` from
    its core surface (positive: away from the plane); the model page's wall law."""
    R = r + h
    if L >= R + p:
        return 0.0
    L0 = r + 0.5 * h + p
    eps = math.log(L / L0)
    eps_a = math.log(r / L0)
    E_Nm, E_Na = float(mat["E_Nm"]), float(mat["E_Na"])
    if eps >= 0.0:
        s = E_Nm * eps
        if mat.get("sigma_t") is not None:
            s = min(s, float(mat["sigma_t"]))
    elif eps >= eps_a:
        s = E_Nm * eps
    else:
        s = E_Nm * eps_a + E_Na * (eps - eps_a)
    a = L - p
    area = math.pi * R * R if a < 0 else math.pi * max(R * R - a * a, 0.0)
    return -area * s


def equilibrium_gap(r: float, h: float, p: float, mat: dict, weight: float) -> float:
    """Distance (m) from the plane's core surface at which a particle of `weight` (N) rests:
    ``A(L) (-s_N(L)) = weight``, by bisection on (0, L0] (the push falls strictly with L)."""
    L0 = r + 0.5 * h + p
    if weight <= 0.0:
        return L0
    lo, hi = 0.5 * L0, L0
    while _wall_push(lo, r, h, p, mat) < weight:
        lo *= 0.5
        if lo < 1e-12:
            raise ValueError("no equilibrium: the plane cannot carry the particle")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _wall_push(mid, r, h, p, mat) > weight:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def analytic_rest_position(cfg: dict, case) -> np.ndarray | None:
    """The analytic resting centre (3,) of a case, or None when the case has none: a
    ``particles`` scene of one particle, one plane wall facing against gravity, the particle at
    rest at the end (final speed < `REST_SPEED`; needs the ``v`` field)."""
    sc = cfg.get("scene", {})
    walls = sc.get("walls") or []
    if sc.get("kind") != "particles" or len(walls) != 1 or walls[0].get("type") != "plane":
        return None
    if case.sizes.get("particle") != 1 or "v" not in case or "x" not in case:
        return None
    g = np.asarray(cfg["solver"]["gravity"], float)
    n = np.asarray(walls[0]["normal"], float)
    n = n / np.linalg.norm(n)
    gmag = float(np.linalg.norm(g))
    if gmag == 0.0 or abs(float(n @ g) + gmag) > 1e-9 * gmag:
        return None  # the plane must face straight up against gravity
    v_end = np.asarray(case["v"].values[-1, 0], float)
    if not np.isfinite(v_end).all() or float(np.linalg.norm(v_end)) >= REST_SPEED:
        return None
    mat = cfg["material"]
    r = float(case["aggregate_radius"].values[0])
    h = float(case["mortar_thickness"].values[0])
    m = float(case["mass"].values[0])
    p = walls[0].get("padding")
    p = h if p is None else float(p)
    gap = equilibrium_gap(r, h, p, mat, m * gmag)
    x_end = np.asarray(case["x"].values[-1, 0], float)
    point = np.asarray(walls[0]["point"], float)
    # keep the in-plane position, put the centre `gap` above the core surface
    return x_end - ((x_end - point) @ n - gap) * n


# ----------------------------------------------------------------------------- loading


@dataclass
class Case:
    id: str
    config: dict
    method: str
    group: tuple
    refinement: float
    dt: float
    steps: int
    wall_time: float
    scene_error: float  # the case's own `error` in sweep.nc (its largest relative error bar)
    n_particles: int = 0
    metric: float = math.nan
    times: np.ndarray | None = None
    x: np.ndarray | None = None
    v_max: float = math.nan
    analytic: np.ndarray | None = None
    error: float = math.nan
    reference: str = ""
    diff_next: float = math.nan
    order: float = math.nan


@dataclass
class Group:
    sweep: str
    method: str
    label: str
    refinement_key: str
    cases: list = field(default_factory=list)
    fitted_order: float = math.nan
    fitted_pairs: int = 0
    reference: str = ""
    metric: str | None = None  # the scalar compared (None: particle positions)
    scene_error_name: str = "error"  # long_name of the cases' own `error`


def _open(path):
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return ds.load()


def method_of(cfg: dict) -> str:
    sol = cfg["solver"]
    return f"{sol.get('integrator', 'symplectic_euler')}/{sol.get('viscous', 'explicit')}"


def load_sweep(path, metric: str | None = None) -> tuple[str, list[Group]]:
    """The groups of one sweep (ok cases only), each sorted from the coarsest refinement."""
    path = Path(path)
    nc = path / "sweep.nc" if path.is_dir() else path
    root = nc.parent
    ds = _open(nc)
    keys = {name: ds[name].attrs.get("config_key", name) for name in ds.coords if name != "case"}
    by_key = {k: n for n, k in keys.items()}
    ref_key = convergence.refinement_key(by_key)
    if ref_key is None:
        raise SystemExit(f"{nc}: neither solver.dt nor {convergence.SIZE_KEY} is swept")
    sweep_cfg = yaml.safe_load(ds.attrs.get("config") or "{}") or {}
    tied = convergence.co_refined(sweep_cfg.get("sweep"), ref_key)
    other = [k for k in by_key if k not in tied and k not in ("solver.integrator", "solver.viscous")]
    if metric is None and ref_key == convergence.SIZE_KEY:  # no common particles: compare a metric
        kind = (sweep_cfg.get("scene") or {}).get("kind")
        metric = convergence.CONVERGENCE_METRIC.get(kind)
        if metric is None:
            raise SystemExit(f"{nc}: a particle-size study of the {kind!r} scene has no convergence metric; "
                             "give --metric")
    name = str(ds.attrs.get("name") or root.name)
    groups: dict = {}
    for k, cid in enumerate(ds["case"].values):
        if str(ds["status"].values[k]) != "ok":
            continue
        case = _open(root / "cases" / f"{cid}.nc")
        cfg = yaml.safe_load(case.attrs["config"])
        dt = float(ds["dt"].values[k])  # the step taken (also for dt: auto)
        ref_value = cfg["material"]["aggregate_radius"] if ref_key != "solver.dt" else dt
        meth = method_of(cfg)
        gkey = (meth,) + tuple(str(ds[by_key[o]].values[k]) for o in other)
        label = meth + "".join(f", {o.rsplit('.', 1)[-1]}={ds[by_key[o]].values[k]}" for o in other)
        c = Case(id=str(cid), config=cfg, method=meth, group=gkey,
                 refinement=convergence.refinement_value(ref_value), dt=dt,
                 steps=int(ds["steps"].values[k]), wall_time=float(ds["wall_time"].values[k]),
                 scene_error=float(ds["error"].values[k]), n_particles=int(ds["n_particles"].values[k]))
        if metric is not None:
            if metric not in ds:
                raise SystemExit(f"{nc}: no variable {metric!r} (have: {', '.join(ds.data_vars)})")
            c.metric = float(ds[metric].values[k])
        elif "x" in case:
            c.times = case["time"].values
            c.x = case["x"].values.astype(float)
            if "v" in case:
                c.v_max = float(np.nanmax(np.linalg.norm(case["v"].values, axis=-1)))
            c.analytic = analytic_rest_position(cfg, case)
        else:
            raise SystemExit(f"{nc}: cases store no positions (output.fields lacks x); give --metric")
        groups.setdefault(gkey, Group(name, meth, label, ref_key, metric=metric,
                                      scene_error_name=str(ds["error"].attrs.get("long_name", "error")))
                          ).cases.append(c)
    for g in groups.values():
        g.cases.sort(key=lambda c: -c.refinement)
    return name, list(groups.values())


# ----------------------------------------------------------------------------- errors and orders


def _distance(a: Case, b: Case) -> float:
    """The largest distance between the two cases' particle centres over all snapshots (m)."""
    if a.x.shape != b.x.shape or not np.allclose(a.times, b.times, rtol=1e-9, atol=1e-12):
        raise SystemExit(f"cases {a.id} and {b.id} differ in particles or snapshot times: "
                         "choose output.interval a whole number of every step")
    return float(np.nanmax(np.linalg.norm(a.x - b.x, axis=-1)))


def round_off_floor(group: Group) -> float:
    """Position differences below this (m) are float32 round-off (0 for scalar metrics): for
    trajectories ``FLOOR_FACTOR eps32 v_max T``; for a resting particle against its analytic
    height ``FLOOR_FACTOR eps32 L`` (the law is evaluated in float32 at the gap L)."""
    c = group.cases[-1]
    if c.x is None:
        return 0.0
    if c.analytic is not None and group.reference.startswith("analytic"):
        wall = c.config["scene"]["walls"][0]
        n = np.asarray(wall["normal"], float)
        gap = float((c.analytic - np.asarray(wall["point"], float)) @ (n / np.linalg.norm(n)))
        return FLOOR_FACTOR * EPS32 * abs(gap)
    if not math.isfinite(c.v_max):
        return 0.0
    duration = float(c.times[-1] - c.times[0])
    return FLOOR_FACTOR * EPS32 * c.v_max * duration


def evaluate(group: Group, metric: str | None = None) -> None:
    """Errors, successive differences, local and fitted orders of one group (in place).
    `metric` (default: the group's own, None for positions) is the scalar of sweep.nc compared."""
    metric = metric if metric is not None else group.metric
    cases = group.cases
    finest = cases[-1]
    if metric == "error":
        group.reference = "analytic (the scene's own error)"
        for c in cases:
            c.error, c.reference = abs(c.scene_error), "scene"
        diffs = [cases[i].scene_error - cases[i + 1].scene_error for i in range(len(cases) - 1)]
    elif metric is not None:
        at = (f"r = {finest.refinement * 1e3:.3g} mm" if group.refinement_key == convergence.SIZE_KEY
              else f"{finest.refinement:.4g}")
        group.reference = f"finest case ({at}), {metric}"
        for c in cases[:-1]:
            c.error = abs(c.metric - finest.metric) / abs(finest.metric) if finest.metric else math.nan
            c.reference = "finest"
        diffs = [cases[i].metric - cases[i + 1].metric for i in range(len(cases) - 1)]
    else:
        analytic = all(c.analytic is not None for c in cases)
        group.reference = "analytic equilibrium height" if analytic else f"finest case ({finest.refinement:.4g})"
        for c in cases:
            if analytic:
                c.error = float(np.linalg.norm(c.x[-1, 0] - c.analytic))
                c.reference = "analytic"
            elif c is not finest:
                c.error = _distance(c, finest)
                c.reference = "finest"
        if analytic:  # differences of the same quantity: the final centre
            diffs = [float(np.linalg.norm(cases[i].x[-1, 0] - cases[i + 1].x[-1, 0])) for i in range(len(cases) - 1)]
        else:
            diffs = [_distance(cases[i], cases[i + 1]) for i in range(len(cases) - 1)]
    for i, d in enumerate(diffs):
        cases[i].diff_next = abs(d)
    floor = round_off_floor(group) if metric is None else 0.0
    s = [c.refinement for c in cases]
    for i in range(len(diffs) - 1):
        if abs(diffs[i]) > floor and abs(diffs[i + 1]) > floor:
            cases[i].order = convergence.observed_order(s[i:i + 3], diffs[i:i + 2])
    use = [i for i, d in enumerate(diffs) if abs(d) > floor]
    group.fitted_pairs = len(use)
    if len({math.copysign(1.0, diffs[i]) for i in use}) == 1:  # a scalar that oscillates has no order
        group.fitted_order = convergence.fitted_order([s[i:i + 2] for i in use], [diffs[i] for i in use])


# ----------------------------------------------------------------------------- output


def table(groups: list[Group]) -> str:
    lines = []
    head = (f"{'sweep':<20} {'method':<26} {'refine':>11} {'particles':>9} {'steps':>8} {'wall s':>8} "
            f"{'error':>10} {'diff next':>10} {'order':>6} {'own error':>9}")
    lines.append(head)
    lines.append("-" * len(head))
    for g in groups:
        for c in g.cases:
            err = "ref" if (c.reference == "" and c is g.cases[-1]) else f"{c.error:.3e}"
            lines.append(f"{g.sweep:<20.20} {g.label:<26.26} {c.refinement:>11.4e} {c.n_particles:>9d} "
                         f"{c.steps:>8d} {c.wall_time:>8.3f} {err:>10} {c.diff_next:>10.3e} {c.order:>6.2f} "
                         f"{c.scene_error:>9.2e}")
    lines.append("")
    lines.append(f"{'sweep':<20} {'method':<26} {'reference':<44} {'fitted order':>12} {'pairs':>5} {'nominal':>7}")
    for g in groups:
        nominal = NOMINAL_ORDER.get(g.method.split("/")[0], math.nan) if g.refinement_key == "solver.dt" else math.nan
        lines.append(f"{g.sweep:<20.20} {g.label:<26.26} {g.reference:<44.44} {g.fitted_order:>12.2f} "
                     f"{g.fitted_pairs:>5d} {nominal:>7.0f}")
    return "\n".join(lines)


def _plot_size_group(ax_w, ax_s, g: Group, label: str) -> None:
    """A particle-size study: the metric against the finest size and the scene's own error, one
    marker per size labelled with its radius and particle count."""
    series = [(lambda c: c.error, "o-", f"{label}: {g.metric} vs finest")]
    if g.metric != "error":
        what = g.scene_error_name.split(" |")[0].split(" (")[0]
        series.append((lambda c: abs(c.scene_error), "s--", f"{g.label}: own error ({what})"))
    for value, style, lab in series:
        pts = [(c, value(c)) for c in g.cases if math.isfinite(value(c)) and value(c) > 0]
        if not pts:
            continue
        lines = ax_w.loglog([c.wall_time for c, _ in pts], [e for _, e in pts], style, label=lab)
        ax_s.loglog([c.refinement * 1e3 for c, _ in pts], [e for _, e in pts], style, color=lines[0].get_color(),
                    label=lab)
        for c, e in pts:
            ax_w.annotate(f"r={c.refinement * 1e3:.3g} mm\n{c.n_particles} p", (c.wall_time, e), fontsize=6,
                          textcoords="offset points", xytext=(4, 4))


def plot(sweeps: list[tuple[str, list[Group]]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(sweeps), 2, figsize=(11, 4.2 * len(sweeps)), squeeze=False)
    for row, (name, groups) in zip(axes, sweeps):
        ax_w, ax_s = row
        for g in groups:
            pts = [c for c in g.cases if math.isfinite(c.error) and c.error > 0]
            if not pts:
                continue
            lab = g.label + (f" (order {g.fitted_order:.2f})" if math.isfinite(g.fitted_order) else "")
            if g.refinement_key == convergence.SIZE_KEY:
                _plot_size_group(ax_w, ax_s, g, lab)
                continue
            ax_w.loglog([c.wall_time for c in pts], [c.error for c in pts], "o-", label=lab)
            ax_s.loglog([c.refinement for c in pts], [c.error for c in pts], "o-", label=g.label)
        if groups and groups[0].refinement_key == "solver.dt" and not groups[0].reference.startswith("analytic"):
            s_all = [c.refinement for g in groups for c in g.cases]
            e_all = [c.error for g in groups for c in g.cases if math.isfinite(c.error) and c.error > 0]
            if e_all:
                s0, s1 = min(s_all), max(s_all)
                e1 = max(e_all)
                for p, style in ((1, "k--"), (2, "k:")):
                    ax_s.loglog([s0, s1], [e1 * (s0 / s1) ** p, e1], style, lw=0.8, label=f"slope {p}")
        floor = max((round_off_floor(g) for g in groups), default=0.0)
        if floor > 0:
            for ax in (ax_w, ax_s):
                ax.axhline(floor, color="0.6", lw=0.8, ls="-.")
            ax_s.text(ax_s.get_xlim()[0], floor, " float32 round-off floor", va="bottom", fontsize=7, color="0.4")
        ref = groups[0].reference if groups else ""
        metric = groups[0].metric if groups else None
        ylabel = "error (m)" if metric is None else ("error (the scene's own)" if metric == "error" else
                                                     "relative error")
        ax_w.set(xlabel="wall time (s)", ylabel=ylabel, title=f"{name}: error vs wall time\n(reference: {ref})")
        size = bool(groups) and groups[0].refinement_key == convergence.SIZE_KEY
        ax_s.set(xlabel="aggregate radius (mm)" if size else (groups[0].refinement_key + " (s)" if groups else ""),
                 ylabel=ylabel, title=f"{name}: error vs refinement")
        if size:  # a narrow range of radii: plain tick labels
            from matplotlib.ticker import NullFormatter, ScalarFormatter

            ax_s.xaxis.set_major_formatter(ScalarFormatter())
            ax_s.xaxis.set_minor_formatter(NullFormatter())
            ax_s.set_xticks(sorted({c.refinement * 1e3 for g in groups for c in g.cases}))
        for ax in (ax_w, ax_s):
            ax.grid(True, which="both", lw=0.3)
            if size:  # below the axes, clear of the markers' labels
                ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2))
            else:
                ax.legend(fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("sweeps", nargs="+", help="sweep output folders (or their sweep.nc)")
    ap.add_argument("--metric", default=None,
                    help="compare this sweep.nc variable instead of positions ('error': the case's own error)")
    ap.add_argument("--out", default=None, help="PNG path (default: <first sweep>/work_precision.png)")
    args = ap.parse_args(argv)
    sweeps = []
    for path in args.sweeps:
        name, groups = load_sweep(path, args.metric)
        for g in groups:
            evaluate(g, args.metric)
        sweeps.append((name, groups))
    print(table([g for _, gs in sweeps for g in gs]))
    first = Path(args.sweeps[0])
    out = Path(args.out) if args.out else (first if first.is_dir() else first.parent) / "work_precision.png"
    plot(sweeps, out)
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
