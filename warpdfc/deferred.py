"""Host work that may wait: snapshots and a scene's own bookkeeping, run while the device steps.

At a stop of `Simulation.run_all` the device idles while the host works, unless the work can
wait. A snapshot only reads host copies of the state and writes output; a scene's bookkeeping
(the print scene's layer tags and laid-layer tops) only reads them and changes the scene's own
records. Such work is queued here with the stop's host copies (a `HostChunk`) and runs later,
between chunk launches of the next steps, while the device still has steps queued
(`DeferredWork.while_busy`), reading the copies of its stop as if no step had been taken.

Order is kept per world: a world's queued work runs, in the order queued, before any of its
work that cannot wait (its next event), and everything runs before the results are made. The
values are therefore those of running each piece at its stop (the tests compare both ways
bit for bit). A world's work only reads that world's rows, so other worlds' events at the same
stop change nothing it reads.
"""
from __future__ import annotations

import time as _time
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import CaseFailure


@dataclass
class HostChunk:
    """The host copies of one stop, as deferred work reads them.

    Attributes:
        cache: state array name -> host copy (all worlds' rows), and ``"_table"``: the per-world
            table (`Simulation.world_table`). The simulation's cache dict of that stop, with the
            stop's host writes in it.
        steps: steps taken at the stop. time: simulated time then, s.
        version: the solver's version then (what per-chunk caches are keyed on).
        sealed: the next steps were launched; no array can be added any more.
    """

    cache: dict
    steps: int
    time: float
    version: int
    sealed: bool = False


class DeferredWork:
    """The queue of host work that may wait (see the module docstring).

    Args:
        sim: the `Simulation` whose worlds' work this is.
        enabled: queue work (True) or run it at once (False: each call of `add` runs its work
            before it returns, the order and values of a run without deferral).
    """

    def __init__(self, sim, *, enabled: bool):
        self.sim, self.enabled = sim, bool(enabled)
        self._queue: deque = deque()  # (world, chunk, work, phase)
        self._chunk: HostChunk | None = None  # the chunk of the current stop, once work was queued at it
        self._reads: set = set()  # state arrays the current stop's work reads
        self._failures: list = []  # (world, CaseFailure) stopped by deferred work, not parked yet
        #: host seconds of deferred work that ran while the device was busy (overlapped)
        self.hidden = 0.0

    def __len__(self) -> int:
        return len(self._queue)

    def add(self, world, work: Callable, phase: str, reads=(), *, nested: bool = False) -> None:
        """Run ``work(world)`` with the host state of now: later if enabled, else at once.
        `reads`: the state arrays (beyond ``x`` and ``active``) it reads through the host
        views, and ``"_table"`` if it reads the per-world table; `phase`: the
        `Simulation.timings` entry its host time counts in; `nested`: called from work that is
        timed already (a scene's event), which then counts it when it runs at once."""
        if not self.enabled:
            if nested:
                work(world)
            else:
                self._run(world, None, work, phase)
            return
        sim = self.sim
        if self._chunk is None or self._chunk.version != sim.solver.version:
            steps, t = sim.solver.steps, sim.solver.time
            self._chunk = HostChunk(cache=sim._cache(), steps=steps, time=t, version=sim.solver.version)
            self._reads = set()
        self._reads.update(reads)
        self._queue.append((world, self._chunk, work, phase))

    def seal(self) -> None:
        """The next steps are about to be launched: fetch every host copy the queued work of
        this stop reads (and on the CPU, where a host copy is the device array itself, copy it),
        so that the work reads this stop's values whenever it runs."""
        chunk = self._chunk
        if chunk is None or chunk.sealed:
            return
        sim = self.sim
        for name in sorted(self._reads - {"_table"} | {"x"} | ({"active"} if sim.model.features.insertion else set())):
            sim.host(name)
        if "_table" in self._reads:
            sim.world_table()
        if not sim.device_is_cuda:
            for name, value in chunk.cache.items():
                if isinstance(value, np.ndarray):
                    chunk.cache[name] = value.copy()
        chunk.sealed = True
        self._chunk = None

    def _run(self, world, chunk: HostChunk | None, work: Callable, phase: str) -> None:
        if world.failure is not None:  # a world stopped since: its bookkeeping no longer matters
            return
        sim = self.sim
        t0 = _time.perf_counter()
        sim._frozen = chunk
        try:
            work(world)
        except CaseFailure as failure:  # a scene stopped its case
            if len(sim.worlds) == 1:
                raise
            # the device may be stepping: the world is parked before the next steps
            # (`take_failures`); none of its work runs meanwhile
            world.failure = failure
            self._failures.append((world, failure))
        finally:
            sim._frozen = None
            sim.timings[phase] += _time.perf_counter() - t0

    def take_failures(self) -> list:
        """The (world, CaseFailure) pairs that deferred work stopped since the last call."""
        out, self._failures = self._failures, []
        return out

    def run_next(self) -> None:
        world, chunk, work, phase = self._queue.popleft()
        self._run(world, chunk if chunk.sealed else None, work, phase)

    def drain(self, world=None) -> None:
        """Run the queued work of `world` (all worlds: None) now, in order."""
        if world is None:
            while self._queue:
                self.run_next()
            return
        if not any(w is world for w, *_ in self._queue):
            return
        keep = deque()
        while self._queue:
            item = self._queue.popleft()
            if item[0] is world:
                self._run(world, item[1] if item[1].sealed else None, item[2], item[3])
            else:
                keep.append(item)
        self._queue = keep

    def while_busy(self, busy: Callable[[], bool]) -> None:
        """Run queued work (sealed chunks only) while ``busy()`` says the device still has
        steps to run; its host time is counted as hidden."""
        t0 = _time.perf_counter()
        ran = False
        while self._queue and self._queue[0][1].sealed and busy():
            self.run_next()
            ran = True
        if ran:
            self.hidden += _time.perf_counter() - t0
