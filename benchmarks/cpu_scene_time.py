"""CPU time, steps and neighbour-list rebuilds of one case of a config, with the solver's skin
and chunk as they are, or with the given ones at any size (to weigh the cost of rebuilds in a
flowing scene; see `solver.CPU_SMALL_SKIN_PARTICLES`).

    taskset -c 1 python benchmarks/cpu_scene_time.py CONFIG [--steps N] [--skin F --chunk K] [KEY=VALUE ...]

Runs the first case of CONFIG on the CPU (through `simulation.run_case`, so the scene drives
its walls and insertions as in a real run), stopping after N steps if given; prints particles,
steps, rebuilds and the process CPU time after the first `advance` call (set-up and kernel
compilation excluded).
"""
from __future__ import annotations

import argparse
import time

import warp as wp

import warpdfc.engine.solver as solver
from warpdfc.run import simulation
from warpdfc import load_config
from warpdfc import expand_sweep


class _Stop(Exception):
    pass


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("config")
    ap.add_argument("overrides", nargs="*", help="KEY=VALUE, as for warpdfc run --set")
    ap.add_argument("--steps", type=int, default=0, help="stop after this many steps (0: the whole case)")
    ap.add_argument("--skin", type=float, help="CPU skin, fraction of the largest outer diameter")
    ap.add_argument("--chunk", type=int, help="CPU steps per graph replay")
    a = ap.parse_args()
    if a.skin is not None or a.chunk is not None:  # the CPU's smaller-skin setting, at every size
        solver.CPU_SMALL_SKIN_PARTICLES = 0
        solver.CPU_SKIN_FRACTION = a.skin if a.skin is not None else solver.CPU_SKIN_FRACTION
        solver.CPU_CHUNK = a.chunk if a.chunk is not None else solver.CPU_CHUNK
    wp.config.quiet = True
    seen = []
    init, advance = solver.Solver.__init__, solver.Solver.advance

    def counting_init(self, *args, **kwargs):
        seen.append(self)
        init(self, *args, **kwargs)

    def limited_advance(self, n):
        if a.steps and self.steps >= a.steps:
            raise _Stop()
        advance(self, n)
        if not hasattr(self, "_cpu0"):  # from the end of the first call on: compilation excluded
            self._cpu0, self._rebuilds0, self._steps0 = time.process_time(), self.rebuilds, self.steps

    solver.Solver.__init__, solver.Solver.advance = counting_init, limited_advance
    case = expand_sweep(load_config(a.config, a.overrides))[0]
    try:
        simulation.run_case(getattr(case, "config", case), device="cpu")
    except _Stop:
        pass
    s = seen[0]
    print(f"{a.config}: particles {s.model.n_particles} steps {s.steps - s._steps0} rebuilds "
          f"{s.rebuilds - s._rebuilds0} cpu_s {time.process_time() - s._cpu0:.2f} "
          f"(skin {s.skin / (2.0 * s.model.max_outer_radius):.3g} d, chunk {getattr(s, 'chunk', solver.CHUNK)})")


if __name__ == "__main__":
    main()
