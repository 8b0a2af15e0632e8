"""Aggregate size distributions (seeded): constant, uniform, or a Fuller curve."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Fuller exponent of the passing fraction by volume, ``P(d) = (d / d_max)^nF``.
FULLER_EXPONENT = 0.5


@dataclass(frozen=True)
class AggregateSizes:
    """A distribution of aggregate radii, m: ``constant`` (`smallest` == `largest`), ``uniform``
    in radius, or ``fuller`` (a Fuller curve by volume cut at `smallest`)."""

    distribution: str
    smallest: float
    largest: float

    @staticmethod
    def constant(radius: float) -> "AggregateSizes":
        return AggregateSizes("constant", float(radius), float(radius))

    @staticmethod
    def from_config(spec) -> "AggregateSizes":
        """From a ``material.aggregate_radius`` value: a radius, or ``{distribution: constant,
        value: r}`` or ``{distribution: uniform|fuller, min: r0, max: r1}``."""
        if isinstance(spec, AggregateSizes):
            return spec
        if isinstance(spec, dict):
            kind = spec.get("distribution", "constant")
            if kind == "constant":
                return AggregateSizes.constant(float(spec.get("value", spec.get("min", spec.get("max")))))
            return AggregateSizes(kind, float(spec["min"]), float(spec["max"]))
        return AggregateSizes.constant(float(spec))

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """`n` aggregate radii (m) drawn with `rng`.

        A Fuller curve is a passing fraction by *volume*; the number density of radii follows
        ``dP/dd / d^3 ~ d^(nF - 4)``, sampled here by inverting its cumulative distribution
        between the cut-off radius (`smallest`) and the largest.
        """
        lo, hi = self.smallest, self.largest
        if self.distribution == "constant" or lo == hi:
            return np.full(n, lo)
        u = rng.random(n)
        if self.distribution == "uniform":
            return lo + (hi - lo) * u
        k = FULLER_EXPONENT - 3.0
        return (lo**k + u * (hi**k - lo**k)) ** (1.0 / k)


def radius_range(spec) -> tuple[float, float]:
    """(smallest, largest) aggregate radius, m, of an `AggregateSizes` or a
    ``material.aggregate_radius`` value."""
    sizes = AggregateSizes.from_config(spec)
    return sizes.smallest, sizes.largest
