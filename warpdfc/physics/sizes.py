"""Aggregate size distributions (seeded): constant, uniform, or a Fuller curve."""
from __future__ import annotations

import numpy as np

#: Fuller exponent of the passing fraction by volume, ``P(d) = (d / d_max)^nF``.
FULLER_EXPONENT = 0.5


def radius_range(spec) -> tuple[float, float]:
    """(smallest, largest) aggregate radius, m, of a ``material.aggregate_radius`` value."""
    if isinstance(spec, dict):
        if spec.get("distribution", "constant") == "constant":
            v = float(spec.get("value", spec.get("min", spec.get("max"))))
            return v, v
        return float(spec["min"]), float(spec["max"])
    return float(spec), float(spec)


def sample_radii(spec, n: int, rng: np.random.Generator) -> np.ndarray:
    """`n` aggregate radii (m) drawn from `spec` with `rng`.

    A Fuller curve is a passing fraction by *volume*; the number density of radii follows
    ``dP/dd / d^3 ~ d^(nF - 4)``, sampled here by inverting its cumulative distribution
    between the cut-off radius (``min``) and the largest (``max``).
    """
    lo, hi = radius_range(spec)
    kind = spec.get("distribution", "constant") if isinstance(spec, dict) else "constant"
    if kind == "constant" or lo == hi:
        return np.full(n, lo)
    u = rng.random(n)
    if kind == "uniform":
        return lo + (hi - lo) * u
    k = FULLER_EXPONENT - 3.0
    return (lo**k + u * (hi**k - lo**k)) ** (1.0 / k)
