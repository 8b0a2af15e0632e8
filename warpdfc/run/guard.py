"""The run-time guard: a case stops (`CaseFailure`) when its state shows that the step went
wrong, read from the device-side per-world table (`Simulation.world_table`), so that checking
every world costs one launch pair and one copy."""
from __future__ import annotations

import time as _time

import numpy as np

from warpdfc.engine import kernels_reduce as kr
from warpdfc.errors import CaseFailure
from warpdfc.physics.tolerances import RUNAWAY_SPEED
from warpdfc.run.schedules import StepInterval


def check_world(world) -> None:
    """Raise `CaseFailure` for `world` on NaN/Inf, runaway speed, lost particles, or a
    neighbour list or history that overflowed."""
    step = world.steps
    row = world.sim.world_table()[world.index]
    solver = world.solver
    if row[kr.NONFINITE] > 0:
        raise CaseFailure("NaN or Inf in positions or velocities: the step is unstable; "
                          "lower solver.dt or solver.safety", step)
    speed = float(row[kr.MAX_SPEED])
    if speed > RUNAWAY_SPEED:
        raise CaseFailure(f"runaway velocity {speed:.3g} m/s > {RUNAWAY_SPEED} m/s: unstable step or overlaps", step)
    if row[kr.OUTSIDE] > 0:
        lo, hi = world.setup.bounds
        raise CaseFailure(f"{int(row[kr.OUTSIDE])} particle(s) left the domain {np.round(lo, 4).tolist()}.."
                          f"{np.round(hi, 4).tolist()} m", step)
    if row[kr.STALE]:
        raise CaseFailure("particles moved more than half the neighbour skin within the "
                          f"{solver.window} steps a list rebuild may take (faster than "
                          f"{solver.skin / 4 / (solver.window * world.dt):.3g} m/s); "
                          "lower solver.dt", step)
    if row[kr.NEIGHBOUR_OVERFLOW]:
        raise CaseFailure(
            f"a particle had {int(row[kr.NEIGHBOUR_OVERFLOW])} neighbours, more than the "
            f"{world.state.neighbours.shape[0]} its list holds (the packing compacted far beyond its start)", step)
    if world.model.features.history and row[kr.HISTORY_OVERFLOW]:
        raise CaseFailure(
            f"a particle had more {'contacts' if world.model.features.all_contacts else 'hard contacts'} "
            f"than its {world.state.hist_id.shape[0]} history slots; raise solver.history_slots", step)


class Guard:
    """The guard as an activity of `Simulation.run_all`: due at every stop and after at most
    `schedule.every` steps between stops; a world that fails it stops (alone: the run)."""

    timing = "check"

    def __init__(self, schedule: StepInterval):
        self.schedule = schedule

    def due(self, sim) -> set:
        return set()  # it cuts the advance into chunks (`StepInterval`) but adds no stop

    def __call__(self, sim, step: int) -> None:
        t0 = _time.perf_counter()
        for world in sim.live_worlds():
            try:
                check_world(world)
            except CaseFailure as failure:
                sim.world_failed(world, failure)
        sim.timings[self.timing] += _time.perf_counter() - t0
