"""Host work that may wait: snapshots and a scene's own bookkeeping, run while the device steps.

At a stop of `Simulation.run_all` the device idles while the host works, unless the work can
wait. A snapshot only reads host copies of the state and writes output; a scene's bookkeeping
(the print scene's layer tags and laid-layer tops) only reads them and changes the scene's own
records. Such work is queued here with the stop's host copies (a `HostChunk`) and runs later,
once the next steps are launched, reading the copies of its stop as if no step had been taken:

- threaded (the CUDA default): a worker thread runs it while the main thread launches the
  steps and waits for the device. The main thread waits mostly inside Warp's native calls,
  which release the GIL; while the worker holds it, Python's switch interval is shortened
  (`SWITCH_INTERVAL`) so that the main thread gets it back within a fraction of a chunk. It
  takes new pieces only while the device steps (`resume` to `pause`), so that at a stop it does
  not compete for the GIL with the host work the device waits for.
- in turn: the main thread runs it between chunk launches while the device still has steps
  queued (`DeferredWork.while_busy`). The device has at most two chunks queued (the list
  rebuild flag is read a chunk behind), under 1 ms on the 64-world print sweep, so a longer
  piece of work lets it run dry: measured on an H200, a third of such work was not hidden.

Order is kept per world: a world's queued work runs, in the order queued, before any of its
work that cannot wait (its next event), and everything runs before the results are made. The
values are therefore those of running each piece at its stop (the tests compare both ways
bit for bit). A world's work only reads that world's rows, so other worlds' events at the same
stop change nothing it reads.
"""
from __future__ import annotations

import sys
import threading
import time as _time
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from warpdfc.errors import CaseFailure

#: Python's thread switch interval while a worker runs deferred work, s (default 5 ms): the main
#: thread must launch a chunk of steps about every 0.4 ms on the 64-world print sweep.
SWITCH_INTERVAL = 1.0e-4

# the switch interval is the process's: lowered while any worker runs, restored after the last
_switch_lock = threading.Lock()
_switch_users = 0
_switch_saved = None


def _lower_switch_interval() -> None:
    global _switch_users, _switch_saved
    with _switch_lock:
        if _switch_users == 0:
            _switch_saved = sys.getswitchinterval()
            sys.setswitchinterval(min(_switch_saved, SWITCH_INTERVAL))
        _switch_users += 1


def _restore_switch_interval() -> None:
    global _switch_users
    with _switch_lock:
        _switch_users -= 1
        if _switch_users == 0:
            sys.setswitchinterval(_switch_saved)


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
        threaded: run queued work on a worker thread (True) or in turn on the main thread. The
            worker runs only between `open` and `close` (`Simulation.run_all`), so that a
            simulation stepped by hand leaves no thread behind; outside, work runs in turn.
    """

    def __init__(self, sim, *, enabled: bool, threaded: bool = True):
        self.sim, self.enabled, self.threaded = sim, bool(enabled), bool(threaded)
        self._queue: deque = deque()  # (world, chunk, work, phase)
        self._chunk: HostChunk | None = None  # the chunk of the current stop, once work was queued at it
        self._reads: set = set()  # state arrays the current stop's work reads
        self._failures: list = []  # (world, CaseFailure) stopped by deferred work, not parked yet
        #: host seconds of deferred work that ran while the device was busy (overlapped): by the
        #: worker, or in turn (`in_turn`, part of `Simulation.advance`'s wall time)
        self.hidden = 0.0
        self.in_turn = 0.0
        self._cv = threading.Condition()
        self._running = None  # the world whose work the worker runs now
        self._worker: threading.Thread | None = None
        self._stop = False
        self._worker_times: dict = {}  # phase -> seconds the worker spent (added to the timings at `close`)
        self._error: BaseException | None = None  # what the worker raised (raised again in the main thread)
        self._open = False  # between `open` and `close`: the worker may run
        self._paused = True  # between `resume` and `pause` (the device steps): the worker works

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
            self._chunk = HostChunk(cache=sim.host_copies(), steps=steps, time=t, version=sim.solver.version)
            self._reads = set()
        self._reads.update(reads)
        with self._cv:
            self._queue.append((world, self._chunk, work, phase))

    def seal(self) -> None:
        """The next steps are about to be launched: fetch every host copy the queued work of
        this stop reads (and on the CPU, where a host copy is the device array itself, copy it),
        so that the work reads this stop's values whenever it runs; the worker may start on it."""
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
        self._chunk = None
        with self._cv:
            chunk.sealed = True
            if self.threaded and self._open:
                self._start_worker()
                self._cv.notify_all()

    def _run(self, world, chunk: HostChunk | None, work: Callable, phase: str, times: dict | None = None) -> None:
        """Run one piece: on its chunk's copies once the chunk is sealed; before that (still at
        its stop, no step taken since) on the live host views."""
        if world.failure is not None:  # a world stopped since: its bookkeeping no longer matters
            return
        sim = self.sim
        if chunk is not None and not chunk.sealed:
            chunk = None
        t0 = _time.perf_counter()
        try:
            with sim.reading_copies(chunk):
                work(world)
        except CaseFailure as failure:  # a scene stopped its case
            if len(sim.worlds) == 1 and chunk is None:
                raise
            # the device may be stepping: the world is parked before the next steps
            # (`take_failures`); none of its work runs meanwhile
            world.failure = failure
            with self._cv:
                self._failures.append((world, failure))
        finally:
            times = sim.timings if times is None else times
            times[phase] = times.get(phase, 0.0) + _time.perf_counter() - t0

    def take_failures(self) -> list:
        """The (world, CaseFailure) pairs that deferred work stopped since the last call (a
        single world's failure is raised: its run stops)."""
        with self._cv:
            out, self._failures = self._failures, []
        if out and len(self.sim.worlds) == 1:
            raise out[0][1]
        return out

    def run_next(self) -> None:
        with self._cv:
            world, chunk, work, phase = self._queue.popleft()
        self._run(world, chunk, work, phase)

    def drain(self, world=None) -> None:
        """Run the queued work of `world` (all worlds: None) now, in order: wait for the piece
        the worker runs, if it is that world's, then run the rest here."""
        mine = (lambda w: True) if world is None else (lambda w: w is world)  # noqa: E731
        with self._cv:
            while self._error is None and self._running is not None and mine(self._running):
                self._cv.wait()
            self._raise_worker_error()
            here = [item for item in self._queue if mine(item[0])]
            if here:
                self._queue = deque(item for item in self._queue if not mine(item[0]))
        for w, chunk, work, phase in here:
            self._run(w, chunk, work, phase)
        if world is None:
            self.take_failures()  # a single world's failure is raised here at the latest

    def while_busy(self, busy: Callable[[], bool]) -> None:
        """Run queued work (sealed chunks only) while ``busy()`` says the device still has
        steps to run; its host time is counted as hidden (in turn only: a worker runs it
        otherwise)."""
        if self._worker is not None:
            return
        t0 = _time.perf_counter()
        ran = False
        while self._queue and self._queue[0][1].sealed and busy():
            self.run_next()
            ran = True
        if ran:
            self.hidden += _time.perf_counter() - t0
            self.in_turn += _time.perf_counter() - t0

    # -- the worker ---------------------------------------------------------------------------
    def _start_worker(self) -> None:
        if self._worker is None:
            self._stop = False
            _lower_switch_interval()
            self._worker = threading.Thread(target=self._work, name="warpdfc-deferred", daemon=True)
            self._worker.start()

    def _work(self) -> None:
        while True:
            with self._cv:
                while not self._stop and (self._paused or not (self._queue and self._queue[0][1].sealed)):
                    self._cv.wait()
                if self._stop:
                    return
                item = self._queue.popleft()
                self._running = item[0]
            t0 = _time.perf_counter()
            try:
                self._run(item[0], item[1], item[2], item[3], times=self._worker_times)
            except BaseException as error:  # noqa: BLE001 - handed to the main thread
                with self._cv:
                    self._error = error
            finally:
                with self._cv:
                    self.hidden += _time.perf_counter() - t0
                    self._running = None
                    self._cv.notify_all()

    def _raise_worker_error(self) -> None:
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def resume(self) -> None:
        """The device is about to step: the worker may take queued work."""
        with self._cv:
            self._paused = False
            self._cv.notify_all()

    def pause(self) -> None:
        """The device has stopped (the host works at a stop): the worker takes no new piece, so
        that it does not compete for the GIL with the host work the device waits for."""
        with self._cv:
            self._paused = True

    @property
    def on_worker(self) -> bool:
        """Whether a worker thread runs the queued work (else it runs in turn)."""
        return self._worker is not None

    def open(self) -> None:
        """From now on (until `close`) a worker may run the queued work, if `threaded`."""
        self._open = True

    def close(self) -> None:
        """Stop the worker (after `drain`) and add its time to the simulation's timings."""
        self._open = False
        if self._worker is not None:
            with self._cv:
                self._stop = True
                self._cv.notify_all()
            self._worker.join()
            self._worker = None
            _restore_switch_interval()
        for phase, seconds in self._worker_times.items():
            self.sim.timings[phase] = self.sim.timings.get(phase, 0.0) + seconds
        self._worker_times = {}
        with self._cv:
            self._raise_worker_error()
