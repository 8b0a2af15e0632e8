"""Error bars: each case's discretisation error from companion runs (docs/error-bars.md).

The config's ``error:`` block names the estimates (``estimates: [dt]`` by default, ``[]`` none):

- ``dt``: the same case at a step ``q dt`` (`dt_companion`). ``q`` is 2 where ``2 dt`` stays
  within ``error.stable_fraction`` (0.9) of the stable bound, else the largest ratio that does,
  down to 5/3 (the companion then takes at most 60 % of the case's steps). ``dt: auto`` steps at
  ``solver.safety`` = 0.5 of the bound, so by default ``q`` = 1.8, the companion at 0.9 of the
  bound, 56 % of the case's steps. Where no coarser step is stable the companion runs at
  ``dt / 2`` instead (twice the case's cost). The companion's step divides the case's run into
  a whole number of steps, so both end at the same time.
- ``size``: the same case at a coarser aggregate radius ``q r`` (``error.size_ratio``, the mortar
  thickness scaled with it, h/r fixed) and at the case's own step, so that only the size changes;
  for the scenes whose resolution the radius sets (those with a convergence metric).

For every scalar metric M of the case, the companion's M_c gives the Richardson estimate of the
case's error at order p (nominal: 1 for symplectic_euler, 2 for velocity_verlet in dt;
``error.size_order`` in size):  ``M - M* = (M_c - M) / (q^p - 1)``; ``M_error`` is its magnitude
(M's units), the estimates' magnitudes summed where there are several (each then also as
``M_error_dt``, ``M_error_size``). A companion that fails or is refused gives NaN error bars, and
``error_status`` says why; the case itself stays ``ok``.
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field

from warpdfc.errors import InputError
from warpdfc.physics.stability import bounds_for
from warpdfc.scenes import registry as scenes
from warpdfc.study import output
from warpdfc.validation.case import validate_case

#: The nominal order of each integrator's global error in the time step.
NOMINAL_DT_ORDER = {"symplectic_euler": 1.0, "velocity_verlet": 2.0}
#: The smallest automatic step ratio: a companion of 1/q of the case's steps costs <= 60 % of it.
MIN_AUTO_DT_RATIO = 5.0 / 3.0
#: The automatic step ratio where the stable bound allows it.
AUTO_DT_RATIO = 2.0
SUFFIX = "_error"


@dataclass(frozen=True)
class Companion:
    """One companion run of a case.

    Attributes:
        estimate: ``dt`` or ``size``.
        ratio: the companion's refinement parameter (step, or aggregate radius) over the case's.
        order: the order p assumed for the error in that parameter.
        config: the companion's resolved config; None when it cannot run (`reason` says why).
        reason: why it cannot run ("" when it can).
    """

    estimate: str
    ratio: float
    order: float
    config: dict | None
    reason: str = ""


@dataclass
class ErrorBars:
    """What the companions of one case give its case file and sweep row.

    Attributes:
        scalars: name -> (value, units, long_name): ``M_error`` per metric (and ``M_error_dt``,
            ``M_error_size`` with several estimates) and ``error``.
        status: ``ok``, ``off`` (no estimates) or why some error bars are NaN.
        wall_time: the companions' wall time, s (as the case's: simulation, without the build).
    """

    scalars: dict = field(default_factory=dict)
    status: str = "off"
    wall_time: float = 0.0


def estimates_of(config: dict) -> list[str]:
    """The estimates a resolved config asks for."""
    return list((config.get("error") or {}).get("estimates") or [])


def headline_metrics(kind: str) -> tuple[str, ...]:
    """The metrics whose relative error bars make a case's ``error`` (the scene's summary
    metrics and its convergence metric)."""
    cls = scenes.scene_class(kind)
    names = tuple(cls.summary_metrics)
    if cls.convergence_metric and cls.convergence_metric not in names:
        names += (cls.convergence_metric,)
    return names


# ---------------------------------------------------------------------------------------------
# planning


def _companion_config(config: dict) -> dict:
    """A copy of `config` for a companion: no error bars of its own, no per-particle fields
    (the orientation stays where asked: it decides which kernels run)."""
    out = copy.deepcopy(config)
    out["error"] = dict(out.get("error") or {}, estimates=[])
    out["output"]["fields"] = [f for f in out["output"]["fields"] if f == "q"]
    return out


def dt_companion(config: dict, dt: float) -> Companion:
    """The time-step companion of a case that stepped at `dt` (s); see the module docstring."""
    err, sol = config["error"], config["solver"]
    order = NOMINAL_DT_ORDER[sol["integrator"]] if err["dt_order"] == "nominal" else float(err["dt_order"])
    limit = float(err["stable_fraction"]) * bounds_for(config, **scenes.step_traits(config))["bound"]
    steps = max(1, int(round(float(sol["duration"]) / dt)))
    if err["dt_ratio"] == "auto":
        want = min(AUTO_DT_RATIO, limit / dt)
        coarser = want >= MIN_AUTO_DT_RATIO
        want = want if coarser else AUTO_DT_RATIO
    else:
        want = float(err["dt_ratio"])
        coarser = want * dt <= limit
    companion_steps = math.ceil(steps / want - 1e-9) if coarser else int(round(steps * want))
    if companion_steps >= steps:  # too few steps to coarsen: refine
        companion_steps = max(int(round(steps * want)), steps + 1)
    dt_c = dt * steps / companion_steps
    cfg = _companion_config(config)
    cfg["solver"]["dt"] = dt_c
    return Companion("dt", dt_c / dt, order, validate_case(cfg))


def _scaled_radius(value, q: float):
    if isinstance(value, dict):
        return {k: (v * q if k in ("value", "min", "max") else v) for k, v in value.items()}
    return float(value) * q


def size_companion(config: dict, dt: float) -> Companion:
    """The particle-size companion of a case that stepped at `dt` (s): radius and mortar
    thickness times ``error.size_ratio``, at the case's step."""
    err = config["error"]
    q = float(err["size_ratio"])
    cfg = _companion_config(config)
    mat = cfg["material"]
    mat["aggregate_radius"] = _scaled_radius(mat["aggregate_radius"], q)
    mat["mortar_thickness"] = float(mat["mortar_thickness"]) * q
    cfg["solver"]["dt"] = float(dt)
    return Companion("size", q, float(err["size_order"]), validate_case(cfg))


def plan(config: dict, dt: float) -> list[Companion]:
    """The companions of a case (resolved `config`) that stepped at `dt` (s), in the order of
    ``error.estimates``; one that its checks refuse has no config and says why."""
    out = []
    for name in estimates_of(config):
        make = dt_companion if name == "dt" else size_companion
        try:
            out.append(make(config, dt))
        except InputError as exc:
            out.append(Companion(name, math.nan, math.nan, None, f"{name} companion refused: {exc}"))
    return out


# ---------------------------------------------------------------------------------------------
# the estimate


def richardson(value: float, companion_value: float, ratio: float, order: float) -> float:
    """The signed error ``M(h) - M*`` of ``M(h) = M* + C h^p`` from ``M(q h)``: ``(M(q h) - M(h))
    / (q^p - 1)`` (any ``q != 1``; NaN where a value is not finite)."""
    if not (math.isfinite(value) and math.isfinite(companion_value)) or ratio == 1.0:
        return math.nan
    return (companion_value - value) / (ratio ** order - 1.0)


def _describe(c: Companion) -> str:
    what = "time step" if c.estimate == "dt" else "aggregate radius"
    return f"{what} x {c.ratio:.4g}, order {c.order:g}"


def error_bars(kind: str, metrics: dict, companions: list, outcomes: list, wall_time: float) -> ErrorBars:
    """The error bars of a case.

    Args:
        kind: the scene kind (its headline metrics make ``error``).
        metrics: the case's metrics, name -> (value, units, long_name).
        companions: its `Companion` list (`plan`).
        outcomes: per companion, its metrics (name -> value) or the reason it gave none (str).
        wall_time: the companions' wall time, s.
    """
    if not companions:
        return ErrorBars({"error": (math.nan, "1", output.NO_ESTIMATE)}, "off", 0.0)
    reasons = [o for o in outcomes if isinstance(o, str)]
    parts: dict = {}  # metric -> [magnitude per estimate]
    for c, outcome in zip(companions, outcomes):
        for name, (value, _, _) in metrics.items():
            got = math.nan if isinstance(outcome, str) else richardson(value, float(outcome.get(name, math.nan)),
                                                                       c.ratio, c.order)
            parts.setdefault(name, []).append(abs(got))
    several = len(companions) > 1
    how = "; ".join(_describe(c) for c in companions if c.config is not None)
    scalars = {}
    for name, (value, units, long_name) in metrics.items():
        total = sum(parts[name])
        scalars[f"{name}{SUFFIX}"] = (total, units, f"estimated discretisation error of {long_name} (absolute; "
                                                    f"Richardson from companions: {how or 'none ran'})")
        if several:
            for c, part in zip(companions, parts[name]):
                scalars[f"{name}{SUFFIX}_{c.estimate}"] = (part, units, f"{c.estimate} part of {name}{SUFFIX}")
    relative = []
    headline = [m for m in headline_metrics(kind) if m in metrics]
    for name in headline:
        value = metrics[name][0]
        if math.isfinite(value) and value != 0.0:
            relative.append(scalars[f"{name}{SUFFIX}"][0] / abs(value))
    largest = max(relative) if relative else math.nan  # NaN propagates: a NaN bar gives a NaN error
    if any(math.isnan(r) for r in relative):
        largest = math.nan
    scalars["error"] = (largest, "1", "largest relative error bar M_error / |M| over the metrics "
                                      f"{', '.join(headline) or '(none)'} (docs/error-bars.md)")
    return ErrorBars(scalars, "; ".join(reasons) if reasons else "ok", wall_time)


def metric_values(result) -> dict:
    """A `CaseResult`'s metrics as name -> float."""
    return {name: float(q.value) for name, q in result.metrics.items()}


def metric_table(result) -> dict:
    """A `CaseResult`'s metrics as name -> (value, units, long_name)."""
    return {name: (float(q.value), q.units, q.long_name) for name, q in result.metrics.items()}


def outcome_of(companion: Companion, result) -> dict | str:
    """A companion's metrics from its engine outcome (a CaseResult or the exception it raised)."""
    if isinstance(result, BaseException):
        message = " ".join(str(result).split())
        return f"{companion.estimate} companion failed: {type(result).__name__}: {message}"
    return metric_values(result)


def run_companions(config: dict, result, engine, device: str) -> ErrorBars:
    """Plan and run the companions of a finished case one after another with `engine`
    (``engine(config, device=..., progress=None)``), and its error bars."""
    companions = plan(config, float(result.dt))
    outcomes, wall = [], 0.0
    for c in companions:
        if c.config is None:
            outcomes.append(c.reason)
            continue
        start = time.perf_counter()
        try:
            res = engine(c.config, device=device, progress=None)
        except Exception as exc:  # unstable, guard tripped, ...: NaN error bars, the case stays ok
            res = exc
            wall += time.perf_counter() - start
        else:
            wall += float(res.wall_time)
        outcomes.append(outcome_of(c, res))
    return error_bars(config["scene"]["kind"], metric_table(result), companions, outcomes, wall)


def failed_bars(config: dict, result, reason: str) -> ErrorBars:
    """NaN error bars for every metric of a finished case, with the `reason`."""
    companions = [Companion(name, math.nan, math.nan, None, reason) for name in estimates_of(config)]
    bars = error_bars(config["scene"]["kind"], metric_table(result), companions, [reason] * len(companions), 0.0)
    bars.status = reason if companions else "off"
    return bars
