"""The scheduled activities of `Simulation.run_all` besides the guard (`warpdfc.run.guard`):
the scenes' events and the snapshots.

An activity has a `timing` (its `Simulation.timings` key), `due(sim)`: the steps it is due at
(from its schedules, `warpdfc.run.schedules`), `start(sim)`: what it does before the first
step, and ``activity(sim, step)``: what it does at a stop it is due at.
"""
from __future__ import annotations

import time as _time

from warpdfc.errors import CaseFailure
from warpdfc.run.schedules import SpecifiedTimes, TimeInterval


class SceneEvents:
    """Each world's scene events (`SceneSetup.events`, `on_event`) at their steps. At a stop,
    each world's deferred work is drained first, then every world's announced clearance
    queries are answered in one launch, then the events run world by world."""

    timing = "events"

    def __init__(self, sim):
        self.worlds_at: dict = {}  # step -> the worlds with an event there, in world order
        for world in sim.worlds:
            if world.setup.on_event is not None:
                for step in SpecifiedTimes(tuple(world.setup.events)).steps(sim.dt, sim.duration):
                    self.worlds_at.setdefault(step, []).append(world)

    def due(self, sim) -> set:
        return set(self.worlds_at)

    def start(self, sim) -> None:
        # the events at step 0 run here and again at the stop of step 0 (after the guard), as
        # they always have: results stay equal to those of earlier runs, bit for bit
        self(sim, 0)

    def __call__(self, sim, step: int) -> None:
        worlds, t = self.worlds_at.get(step, []), step * sim.dt
        timings = sim.timings
        for world in worlds:
            sim.deferred.drain(world)  # its bookkeeping comes first
        t0 = _time.perf_counter()
        sim.answer_ahead(worlds, t)  # every world's clearance queries in one launch
        timings[self.timing] += _time.perf_counter() - t0
        for world in worlds:
            t0 = _time.perf_counter()
            if world.failure is None:
                try:
                    world.setup.on_event(world, t)
                except CaseFailure as failure:  # a scene stopped its case
                    sim.world_failed(world, failure)
            world.forget_answers()  # answers not taken do not outlive their stop
            timings[self.timing] += _time.perf_counter() - t0


class Snapshots:
    """A snapshot of every world at ``t = k * output.interval`` (`World.snapshot`), queued as
    deferred work that reads the output fields, the scene's own reads and the energy table."""

    timing = "snapshot"

    def __init__(self, sim):
        self.steps = TimeInterval(sim.interval).steps(sim.dt, sim.duration)
        self.reads = {"_table"} | {name for w in sim.worlds for name in w.field_reads()}
        self.reads |= {name for w in sim.worlds for name in w.setup.measure_reads}

    def due(self, sim) -> set:
        return set(self.steps[1:])  # the first one is the start's

    def start(self, sim) -> None:
        self(sim, 0)

    def __call__(self, sim, step: int) -> None:
        for world in sim.worlds:
            sim.deferred.add(world, type(world).snapshot, self.timing, self.reads)
