"""Per world-call host time of the print scene's on_event and World.snapshot at a mid-run state
(the host work a batched print sweep pays per world; no GPU needed).

    python benchmarks/print_host_time.py W FRACTION [REPEATS] [STATE.pkl]
    PROF=tottime python benchmarks/print_host_time.py ...   # also a cProfile of world 0's calls

Runs the W-world print sweep of benchmarks/batch_sweep.py on the CPU up to the first event step
at or after FRACTION of the duration (stopped before that stop's events run), then for each
world times its pending on_event and one snapshot REPEATS times, restoring the scene's and the
simulation's host state after each call; the solver version is bumped before each call, so
every call sees a new chunk (as in a run: host copies and per-chunk caches are made again).
Last, the events of the whole stop, each world asking its own clearance query against all of
them answered in one launch first."""
import copy
import math
import os
import sys
import time
import pickle

import numpy as np
import warp as wp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from batch_sweep import configs
from warpdfc import Simulation

wp.config.log_level = 30
wp.init()
W, frac = int(sys.argv[1]), float(sys.argv[2])
reps = int(sys.argv[3]) if len(sys.argv) > 3 else 30
cfgs = configs("print", W, 0, 0)
# DEFER=1: as on CUDA, the scene's bookkeeping is queued (`World.later`): on_event times only
# the part that must run at its stop
sim = Simulation(cfgs, device="cpu", defer_host_work=bool(os.environ.get("DEFER")))
dt = sim.dt
ev_steps = sorted({int(math.ceil(t / dt - 1e-9)) for w in sim.worlds for t in w.setup.events if 0 <= t < sim.duration})
target = next(s for s in ev_steps if s >= frac * sim.total_steps)


class Reached(Exception):
    pass


def progress(_t, step):
    if step >= target:
        raise Reached


STATE = ("x", "v", "w", "active", "step", "time", "energy")
t0 = time.perf_counter()
dump = sys.argv[4] if len(sys.argv) > 4 else None
if dump and os.path.exists(dump):  # the mid-run state saved by an earlier run
    with open(dump, "rb") as f:
        d = pickle.load(f)
    for k, a in d["state"].items():
        if getattr(sim.state, k, None) is not None:
            np.copyto(getattr(sim.state, k).numpy(), a)
    sim.solver.version += 1
    for w, (sc, ws, specs) in zip(sim.worlds, d["worlds"]):
        w.setup.scene.__dict__.update(sc)
        w.store, w.wall_origin, w.wall_velocity, w.series, w._e0, w._scale = ws
        sim.model.wall_specs[w.index][:] = specs
    print("loaded", dump)
else:
    try:
        sim.run_all(progress)
    except Reached:
        pass
    if dump:
        sim.flush_writes()
        d = {"state": {k: getattr(sim.state, k).numpy().copy() for k in STATE
                       if getattr(sim.state, k, None) is not None},
             "worlds": [({k: v for k, v in w.setup.scene.__dict__.items() if k not in ("cfg", "g", "plan", "b")},
                         (w.store, w.wall_origin, w.wall_velocity, w.series, w._e0, w._scale),
                         sim.model.wall_specs[w.index])
                        for w in sim.worlds]}
        with open(dump, "wb") as f:
            pickle.dump(d, f)
print(f"reached step {sim.steps} of {sim.total_steps} (t = {sim.time:.4f} s) in {time.perf_counter() - t0:.1f} s")
pending = {id(w) for w in sim.worlds if any(int(math.ceil(t / dt - 1e-9)) == target for t in w.setup.events)}


ARRAYS = ("x", "v", "active")


def save(w):
    sc = w.setup.scene
    sim.flush_writes()
    return (copy.deepcopy({k: v for k, v in sc.__dict__.items() if k not in ("cfg", "g", "plan", "b")}),
            {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in sim._host_cache.items()},
            copy.deepcopy(sim._pending), set(sim._walls_dirty), copy.deepcopy(sim.model.wall_specs[w.index]),
            {k: list(v) for k, v in w.store.items()}, list(w.wall_origin), list(w.wall_velocity),
            {k: (list(v[0]), v[1], v[2]) for k, v in w.series.items()}, w._e0, w._scale,
            {k: getattr(sim.state, k).numpy().copy() for k in ARRAYS})


def restore(w, s):
    sc = w.setup.scene
    sc.__dict__.update(copy.deepcopy(s[0]))
    sim._host_cache = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in s[1].items()}
    sim._pending = copy.deepcopy(s[2])
    sim._walls_dirty = set(s[3])
    sim.model.wall_specs[w.index][:] = copy.deepcopy(s[4])
    w.store = {k: list(v) for k, v in s[5].items()}
    w.wall_origin = list(s[6])
    w.wall_velocity = list(s[7])
    w.series = {k: (list(v[0]), v[1], v[2]) for k, v in s[8].items()}
    w._e0, w._scale = s[9], s[10]
    sim.flush_writes()
    for k in ARRAYS:
        np.copyto(getattr(sim.state, k).numpy(), s[11][k])  # a view on the CPU


def timeit(w, call):
    """Median and least ms of `call` over the repeats; `w`: a world, or a list whose states are
    all saved and restored around each repeat."""
    ws = w if isinstance(w, list) else [w]
    w = ws[0]
    s = [save(v) for v in ws]
    ts = []
    prof = None
    if os.environ.get("PROF"):
        import cProfile
        prof = cProfile.Profile()
    for _ in range(reps):
        for v, sv in zip(ws, s):
            restore(v, sv)
        sim.solver.version += 1  # a new chunk
        sim.solver._clock_at = sim.solver.version  # the clock is the same (no steps were taken)
        sim.world_table()  # shared by all worlds of a chunk: not a per-world cost
        t0 = time.perf_counter()
        if prof:
            prof.enable()
        call()
        if prof:
            prof.disable()
        ts.append(time.perf_counter() - t0)
        sim.deferred.drain()  # what was queued (DEFER=1) is not part of the call's time
    for v, sv in zip(ws, s):
        restore(v, sv)
    if prof and w.index == 0:
        import pstats
        print("=" * 30, call)
        pstats.Stats(prof).sort_stats(os.environ.get("PROF")).print_stats(int(os.environ.get("NPROF", "25")))
    return 1e3 * np.median(ts), 1e3 * np.min(ts)


with wp.ScopedDevice("cpu"):
    for w in sim.worlds:
        n_act = int(w.active_mask().sum())
        line = f"world {w.index}: {n_act} active of {w.n_particles}"
        if id(w) in pending:
            med, lo = timeit(w, lambda: w.setup.on_event(w, target * dt))
            line += f"  on_event {med:.3f} ms (min {lo:.3f})"
        med, lo = timeit(w, lambda: w.snapshot())
        line += f"  snapshot {med:.3f} ms (min {lo:.3f})"
        medm, lom = timeit(w, lambda: w.setup.measure(w))
        line += f"  [measure {medm:.3f} ms]"
        print(line)

    # the whole stop's events: each world asking its own clearance, against every world's
    # answered in one launch first (`Simulation.answer_ahead`, what run_all does)
    at_stop = [w for w in sim.worlds if id(w) in pending]

    def stop(ahead):
        if ahead:
            sim.answer_ahead(at_stop, target * dt)
        for w in at_stop:
            w.setup.on_event(w, target * dt)
            w._answers = []

    if at_stop:
        for ahead in (False, True):
            med, lo = timeit(at_stop, lambda: stop(ahead))
            print(f"the stop's events, {len(at_stop)} worlds, {'answered ahead' if ahead else 'each asks alone'}: "
                  f"{med:.3f} ms (min {lo:.3f}), {med / len(at_stop):.3f} ms a world-event")
