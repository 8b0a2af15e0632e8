"""When a scheduled activity of `Simulation.run_all` is due, as the steps it falls on.

A schedule turns times (s) into whole steps of size ``dt`` once, before the run, so that every
activity of a run is due at steps fixed in advance: the run advances from one such step (a
stop) to the next.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class TimeInterval:
    """Due at ``t = k * interval`` (s) for k = 0, 1, ... while ``t <= duration``, each at the
    nearest step (snapshots)."""

    interval: float

    def steps(self, dt: float, duration: float) -> list[int]:
        per_step = self.interval / dt
        count = int(math.floor(duration / self.interval + 1e-9)) + 1
        return [int(round(k * per_step)) for k in range(count)]


@dataclass(frozen=True)
class SpecifiedTimes:
    """Due at the given times (s) in ``[0, duration)``, each at the first step at or after it
    (scene events: what a scene does at t is done before the step from t on)."""

    times: tuple

    def steps(self, dt: float, duration: float) -> list[int]:
        return [int(math.ceil(t / dt - 1e-9)) for t in self.times if 0 <= t < duration]


@dataclass(frozen=True)
class StepInterval:
    """Due at every stop and after every `steps` steps since the last one (the guard: no
    stretch of more than `steps` steps goes unchecked). It adds no stops of its own: it cuts
    the advance between two stops into chunks of at most `steps`."""

    every: int

    def chunk(self, remaining: int) -> int:
        """Steps to advance before it is due again, with `remaining` steps to the next stop."""
        return min(remaining, self.every)
