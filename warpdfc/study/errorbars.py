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
``M_error_dt``, ``M_error_size``). With ``dt_order: observed`` (or ``size_order: observed``) a
second companion at ``q^2`` gives three levels, the order is observed through them per metric
(``M_order_dt``, ``M_order_size``) and used in place of the nominal one. A companion that fails
or is refused gives NaN error bars, and ``error_status`` says why; the case itself stays ``ok``.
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
from warpdfc.study.convergence import observed_order
from warpdfc.validation.case import validate_case

#: The nominal order of each integrator's global error in the time step.
NOMINAL_DT_ORDER = {"symplectic_euler": 1.0, "velocity_verlet": 2.0}
#: The smallest automatic step ratio: a companion of 1/q of the case's steps costs <= 60 % of it.
MIN_AUTO_DT_RATIO = 5.0 / 3.0
#: The automatic step ratio where the stable bound allows it.
AUTO_DT_RATIO = 2.0
#: The smallest ratio between the levels of an observed order (closer levels leave the order to
#: round-off).
MIN_OBSERVED_DT_RATIO = 1.2
SUFFIX = "_error"


@dataclass(frozen=True)
class Companion:
    """One companion run of a case.

    Attributes:
        estimate: ``dt`` or ``size``.
        ratio: the companion's refinement parameter (step, or aggregate radius) over the case's.
        order: the order p assumed for the error in that parameter (NaN: observed from the two
            levels of this estimate).
        config: the companion's resolved config; None when it cannot run (`reason` says why).
        reason: why it cannot run ("" when it can).
        level: 1, or 2 for the second, coarser companion of an observed order (ratio q^2).
    """

    estimate: str
    ratio: float
    order: float
    config: dict | None
    reason: str = ""
    level: int = 1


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


def _dt_order(config: dict) -> float:
    order = config["error"]["dt_order"]
    if order == "nominal":
        return NOMINAL_DT_ORDER[config["solver"]["integrator"]]
    return math.nan if order == "observed" else float(order)


def dt_companion(config: dict, dt: float) -> Companion:
    """The time-step companion of a case that stepped at `dt` (s); see the module docstring."""
    err, sol = config["error"], config["solver"]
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
    return _dt_level(config, dt, steps, companion_steps, _dt_order(config), 1)


def _dt_level(config: dict, dt: float, steps: int, companion_steps: int, order: float, level: int) -> Companion:
    dt_c = dt * steps / companion_steps  # a whole number of steps to the case's end
    cfg = _companion_config(config)
    cfg["solver"]["dt"] = dt_c
    return Companion("dt", dt_c / dt, order, validate_case(cfg), level=level)


def observed_dt_companions(config: dict, dt: float) -> list[Companion]:
    """The two coarser companions of ``dt_order: observed``: steps q dt and q^2 dt, q = 2 or,
    where q^2 dt would exceed the stable fraction of the bound, the largest q that fits (at least
    `MIN_OBSERVED_DT_RATIO`: the three levels must differ)."""
    err, sol = config["error"], config["solver"]
    limit = float(err["stable_fraction"]) * bounds_for(config, **scenes.step_traits(config))["bound"]
    q = min(AUTO_DT_RATIO, math.sqrt(limit / dt)) if err["dt_ratio"] == "auto" else float(err["dt_ratio"])
    if q < MIN_OBSERVED_DT_RATIO or q * q * dt > limit * (1 + 1e-12):
        raise InputError("error.dt_order", "observed",
                         f"two coarser stable steps (q dt and q^2 dt within {err['stable_fraction']:g} of the "
                         f"stable bound, q >= {MIN_OBSERVED_DT_RATIO:g}); the case steps at {dt / limit:.3g} of that "
                         "limit: lower solver.safety or use dt_order: nominal")
    steps = max(1, int(round(float(sol["duration"]) / dt)))
    first = math.ceil(steps / q - 1e-9)
    second = math.ceil(steps / (q * q) - 1e-9)
    if not steps > first > second >= 1:
        raise InputError("error.dt_order", "observed", f"three distinct step counts; the case has only {steps} steps")
    return [_dt_level(config, dt, steps, first, math.nan, 1), _dt_level(config, dt, steps, second, math.nan, 2)]


def _scaled_radius(value, q: float):
    if isinstance(value, dict):
        return {k: (v * q if k in ("value", "min", "max") else v) for k, v in value.items()}
    return float(value) * q


def size_companion(config: dict, dt: float, level: int = 1) -> Companion:
    """The particle-size companion of a case that stepped at `dt` (s): radius and mortar
    thickness times ``error.size_ratio`` (its square at `level` 2), at the case's step."""
    err = config["error"]
    q = float(err["size_ratio"]) ** level
    cfg = _companion_config(config)
    mat = cfg["material"]
    mat["aggregate_radius"] = _scaled_radius(mat["aggregate_radius"], q)
    mat["mortar_thickness"] = float(mat["mortar_thickness"]) * q
    cfg["solver"]["dt"] = float(dt)
    order = math.nan if err["size_order"] == "observed" else float(err["size_order"])
    return Companion("size", q, order, validate_case(cfg), level=level)


def _companions_of(config: dict, dt: float, name: str) -> list[Companion]:
    if name == "dt":
        return observed_dt_companions(config, dt) if config["error"]["dt_order"] == "observed" \
            else [dt_companion(config, dt)]
    if config["error"]["size_order"] == "observed":
        return [size_companion(config, dt, 1), size_companion(config, dt, 2)]
    return [size_companion(config, dt)]


def plan(config: dict, dt: float) -> list[Companion]:
    """The companions of a case (resolved `config`) that stepped at `dt` (s), in the order of
    ``error.estimates`` (two per estimate whose order is observed, levels 1 and 2); one that its
    checks refuse has no config and says why."""
    out = []
    for name in estimates_of(config):
        try:
            out += _companions_of(config, dt, name)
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
    return f"{what} x {c.ratio:.4g}, order " + ("observed" if math.isnan(c.order) else f"{c.order:g}")


def _estimate(value: float, levels: list) -> tuple[float, float]:
    """(signed error, order) of one estimate from its levels [(Companion, its value or NaN)]:
    the Richardson error at the companion's order, or with two levels at the order observed
    through the three values (`warpdfc.study.convergence.observed_order`). The error is NaN
    where the two differences change sign or the order is not positive (the differences do not
    shrink with the step): the levels are not in the asymptotic range."""
    (first, m1), *rest = levels
    if not rest:
        return richardson(value, m1, first.ratio, first.order), first.order
    second, m2 = rest[0]
    p = observed_order((second.ratio, first.ratio, 1.0), (m2 - m1, m1 - value))
    return (richardson(value, m1, first.ratio, p) if p > 0 else math.nan), p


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
    estimates = list(dict.fromkeys(c.estimate for c in companions))
    parts: dict = {}  # metric -> [magnitude per estimate]
    orders: dict = {}  # (metric, estimate) -> observed order
    for est in estimates:
        mine = [(c, o) for c, o in zip(companions, outcomes) if c.estimate == est]
        for name, (value, _, _) in metrics.items():
            levels = [(c, math.nan if isinstance(o, str) else float(o.get(name, math.nan))) for c, o in mine]
            got, order = _estimate(value, levels)
            parts.setdefault(name, []).append(abs(got))
            if len(levels) > 1:
                orders[(name, est)] = order
    several = len(estimates) > 1
    how = "; ".join(_describe(c) for c in companions if c.config is not None)
    scalars = {}
    for name, (value, units, long_name) in metrics.items():
        total = sum(parts[name])
        scalars[f"{name}{SUFFIX}"] = (total, units, f"estimated discretisation error of {long_name} (absolute; "
                                                    f"Richardson from companions: {how or 'none ran'})")
        if several:
            for est, part in zip(estimates, parts[name]):
                scalars[f"{name}{SUFFIX}_{est}"] = (part, units, f"{est} part of {name}{SUFFIX}")
        for est in estimates:
            if (name, est) in orders:
                scalars[f"{name}_order_{est}"] = (orders[(name, est)], "1", f"order of {name} in {est} observed "
                                                  "through the case and its two companions (NaN: the differences "
                                                  "change sign, not in the asymptotic range)")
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
