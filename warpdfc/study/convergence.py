"""Convergence bookkeeping of a sweep: each case's error against the finest case of its study and
the observed order, as ``sweep.nc`` variables beside the scene's own ``error``.

A sweep is a convergence study when it sweeps a refinement parameter (`refinement_key`):
``solver.dt`` (a time-step study) or else ``material.aggregate_radius`` (a particle-size study).
Keys in the same ``zip`` block as the refinement parameter refine with it (`co_refined`: e.g.
``material.mortar_thickness`` shrinking with the radius at fixed h/r); every other swept key
splits the cases into groups (`groups`), each sorted from the coarsest case (largest value) to
the finest.

The compared quantity is the scene's convergence metric (`CONVERGENCE_METRIC`: the print
strand's width, the slump's spread diameter, the shear cell's stress). Scenes without one
(``particles``, ``bed``) get no variables here: their time-step studies compare trajectories,
which ``experiments/work_precision.py`` reads from the case files. Per case (`annotate`):

- ``error_vs_finest``: ``|Q_k - Q_f| / |Q_f|`` (1), Q_f the metric of the finest ok case of the
  group; NaN for that case itself (it is the reference) and for cases not ok.
- ``observed_order``: the order p of ``Q(s) = Q* + C s^p`` through this case and the next two
  finer ones of its group (`observed_order`, exact for any refinement ratios); NaN for the two
  finest cases, and where the two differences have opposite signs (oscillating, not in the
  asymptotic range) or one is zero.

The scene's ``error`` (analytic where it has one, e.g. the print strand's mass-conservation
residual) is left as it is.
"""
from __future__ import annotations

import json
import math

import numpy as np

from warpdfc.scenes.registry import kinds, scene_class

__all__ = ["CONVERGENCE_METRIC", "SIZE_KEY", "refinement_key", "co_refined", "refinement_value", "groups",
           "observed_order", "fitted_order", "annotate"]

#: scene.kind -> the metric a convergence study of that scene compares against its finest case
#: (`warpdfc.scenes.base.Scene.convergence_metric`), for the scenes that have one.
CONVERGENCE_METRIC = {kind: scene_class(kind).convergence_metric for kind in kinds()
                      if scene_class(kind).convergence_metric is not None}
#: The particle-size refinement parameter.
SIZE_KEY = "material.aggregate_radius"
#: Refinement parameters, in order of precedence.
REFINEMENT_KEYS = ("solver.dt", SIZE_KEY)
#: Orders are searched in [-MAX_ORDER, MAX_ORDER].
MAX_ORDER = 20.0


def refinement_key(keys) -> str | None:
    """The refinement parameter among the swept dotted `keys`, or None."""
    return next((k for k in REFINEMENT_KEYS if k in keys), None)


def co_refined(sweep: dict | None, ref_key: str) -> set:
    """Swept keys that refine together with `ref_key`: those of its ``zip`` block (itself included)."""
    zipped = dict((sweep or {}).get("zip") or {})
    return set(zipped) if ref_key in zipped else {ref_key}


def refinement_value(value) -> float:
    """A refinement parameter's value as a number: a radius distribution (a mapping, or its JSON
    text as sweep.nc stores it) counts by its largest radius (``max``, else ``value``); NaN for
    anything else that is not a number (``solver.dt: auto``: use the step the case took)."""
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except ValueError:
            return math.nan
    if isinstance(value, dict):
        value = value.get("max", value.get("value"))
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def groups(params: dict, sweep: dict | None, s) -> list[list[int]]:
    """The case indices of each group of a convergence study, coarsest first.

    Args:
        params: swept dotted key -> that key's value per case (all lists of one length); must
            hold a refinement key.
        sweep: the config's ``sweep`` section (for the ``zip`` block of the refinement key).
        s: the refinement parameter's value per case (NaN where unknown: sorted last).
    """
    tied = co_refined(sweep, refinement_key(params))
    others = [k for k in params if k not in tied]
    by_group: dict = {}
    for i in range(len(s)):
        key = tuple(repr(params[k][i]) for k in others)
        by_group.setdefault(key, []).append(i)
    return [sorted(idx, key=lambda i: -s[i] if s[i] == s[i] else math.inf) for idx in by_group.values()]


def _log_ratio(p: float, a: float, b: float) -> float:
    """log of ``(s0^p - s1^p) / (s1^p - s2^p)`` with ``a = ln(s0/s1) > 0``, ``b = ln(s1/s2) > 0``
    (its limit ``ln(a/b)`` at p = 0). It rises monotonically from -inf to +inf with p."""
    if p == 0.0:
        return math.log(a / b)
    return math.log(math.expm1(p * a) / -math.expm1(-p * b))


def observed_order(s, diffs) -> float:
    """The order p of ``Q(s) = Q* + C s^p`` through three refinements.

    Args:
        s: the refinement parameter at three cases, strictly decreasing (coarse to fine).
        diffs: ``(Q(s0) - Q(s1), Q(s1) - Q(s2))``, signed (or two distances, both positive).

    Returns the p that solves ``(s0^p - s1^p) / (s1^p - s2^p) = d0 / d1``; with a constant ratio
    ``s0/s1 = s1/s2`` that is ``log(d0/d1) / log(s0/s1)``. NaN when the differences differ in sign
    or one is zero (no such p) or p lies outside +-`MAX_ORDER`.
    """
    s0, s1, s2 = (float(v) for v in s)
    d0, d1 = (float(v) for v in diffs)
    if not (s0 > s1 > s2 > 0) or not (math.isfinite(d0) and math.isfinite(d1)) or d0 * d1 <= 0:
        return math.nan
    a, b = math.log(s0 / s1), math.log(s1 / s2)
    target = math.log(d0 / d1)
    if abs(a - b) <= 1e-12 * a:
        p = target / a
        return p if abs(p) <= MAX_ORDER else math.nan
    lo, hi = -MAX_ORDER, MAX_ORDER
    if not (_log_ratio(lo, a, b) <= target <= _log_ratio(hi, a, b)):
        return math.nan
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _log_ratio(mid, a, b) < target:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-13:
            break
    return 0.5 * (lo + hi)


def _shape(p: float, ratio: np.ndarray) -> np.ndarray:
    """``log|1 - ratio^p| - log|p|`` (its limit ``log|ln ratio|`` at p = 0): the part of a
    difference ``|Q(s_k) - Q(s_k+1)| = |C| s_k^p |1 - (s_k+1/s_k)^p|`` that the refinement ratio
    sets, up to a constant (the ``log|p|``, which `fitted_order` leaves to ``C``)."""
    lr = np.log(ratio)
    if p == 0.0:
        return np.log(np.abs(lr))
    return np.log(np.abs(np.expm1(p * lr))) - math.log(abs(p))


def fitted_order(s, diffs) -> float:
    """Least-squares order p of ``Q(s) = Q* + C s^p`` from the differences of neighbouring
    refinements: minimises the scatter of ``log|d_k| - p log s_k - log|1 - (s_k+1/s_k)^p|``
    (the model's log difference, up to ``log|C|``). With one refinement ratio throughout this
    is the slope of ``log|d_k|`` against ``log s_k``; with several ratios it removes their bias.

    Args:
        s: pairs ``(s_k, s_k+1)``, one per difference (coarse, fine).
        diffs: the differences ``d_k`` (their magnitudes are used); at least two.

    NaN with fewer than two usable differences (finite, non-zero) or an optimum at +-`MAX_ORDER`.
    """
    s = np.asarray(s, dtype=np.float64).reshape(-1, 2)
    d = np.abs(np.asarray(diffs, dtype=np.float64))
    use = np.isfinite(d) & (d > 0) & (s[:, 0] > s[:, 1]) & (s[:, 1] > 0)
    if use.sum() < 2:
        return math.nan
    s, d = s[use], d[use]
    log_s, log_d, ratio = np.log(s[:, 0]), np.log(d), s[:, 1] / s[:, 0]
    if np.ptp(log_s) == 0.0:
        return math.nan

    def scatter(p):
        r = log_d - p * log_s - _shape(p, ratio)
        return float(np.sum((r - r.mean()) ** 2))

    grid = np.linspace(-MAX_ORDER, MAX_ORDER, 4001)
    k = int(np.argmin([scatter(p) for p in grid]))
    if k in (0, len(grid) - 1):
        return math.nan
    lo, hi = grid[k - 1], grid[k + 1]  # golden section inside the bracketing grid cell
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(80):
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        if scatter(a) < scatter(b):
            hi = b
        else:
            lo = a
    return 0.5 * (lo + hi)


def annotate(ds, config: dict) -> None:
    """Add ``error_vs_finest`` and ``observed_order`` to a sweep dataset (in place) when it is a
    convergence study of a scene that has a convergence metric; otherwise leave it unchanged.

    Args:
        ds: the ``sweep.nc`` dataset (`warpdfc.study.output.sweep_dataset`).
        config: the sweep's resolved config (its ``scene.kind`` and ``sweep`` section).
    """
    metric = CONVERGENCE_METRIC.get(str((config.get("scene") or {}).get("kind")))
    if metric is None or metric not in ds:
        return
    params = {}
    for name in ds.coords:
        key = ds[name].attrs.get("config_key")
        if key:
            params[key] = list(ds[name].values)
    ref = refinement_key(params)
    if ref is None:
        return
    n = ds.sizes["case"]
    # the step a case took (``dt: auto`` included), or the largest aggregate radius
    s = (np.asarray(ds["dt"].values, dtype=np.float64) if ref == "solver.dt"
         else np.array([refinement_value(v) for v in params[ref]]))
    grouped = groups(params, config.get("sweep"), s)
    q = np.asarray(ds[metric].values, dtype=np.float64)
    ok = np.array([str(v) == "ok" for v in ds["status"].values]) & np.isfinite(q) & np.isfinite(s)
    err = np.full(n, math.nan)
    order = np.full(n, math.nan)
    for idx in grouped:
        idx = [i for i in idx if ok[i]]
        if len(idx) < 2:
            continue
        finest = idx[-1]
        for i in idx[:-1]:
            err[i] = abs(q[i] - q[finest]) / abs(q[finest]) if q[finest] != 0 else math.nan
        for k in range(len(idx) - 2):
            i, j, m = idx[k:k + 3]
            order[i] = observed_order((s[i], s[j], s[m]), (q[i] - q[j], q[j] - q[m]))
    units = ds[metric].attrs.get("units", "1")
    what = "time step" if ref == "solver.dt" else "particle size"
    ds["error_vs_finest"] = ("case", err, {
        "units": "1", "metric": metric, "refinement_key": ref,
        "long_name": f"{what} convergence: |{metric} - {metric} of the finest case| / {metric} of the finest "
                     f"case (finest: smallest {ref} among the ok cases with the same other swept values; NaN "
                     f"for that case)"})
    ds["observed_order"] = ("case", order, {
        "units": "1", "metric": metric, "refinement_key": ref,
        "long_name": f"{what} convergence: order p of {metric} = Q* + C s^p, s = {ref}, through this case "
                     f"and the next two finer ones ({metric} in {units}; NaN for the two finest and where "
                     f"the differences change sign)",
        "comment": "meaningful in the asymptotic range only: where neighbouring differences change sign (NaN) "
                   "or the order is far from that of the discretisation, the refinements are too coarse"})
