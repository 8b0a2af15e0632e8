"""Nsight Compute over the step of a batched print sweep at mid-run: the kernels of a few
steps and one list build, launched without graphs, inside a cuProfilerStart/Stop range.

    ncu --profile-from-start off --kernel-name regex:'pair_forces|build_neighbours|wall_forces|integrate' \\
        --section SpeedOfLight --section Occupancy --section LaunchStats --section WarpStateStats \\
        python benchmarks/ncu_print.py [--worlds 64] [--at 0.5] [--solver KEY=VALUE ...]

Without ncu it just runs (the range calls are harmless)."""
from __future__ import annotations

import argparse
import ctypes

import warp as wp

from batch_profile import run_to
from batch_sweep import configs, solver_options
from warpdfc import Simulation


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--worlds", type=int, default=64)
    ap.add_argument("--at", type=float, default=0.5)
    ap.add_argument("--steps", type=int, default=2)
    ap.add_argument("--solver", action="append", metavar="KEY=VALUE")
    a = ap.parse_args()
    wp.config.log_level = 30
    wp.init()
    sim = Simulation(configs("print", a.worlds, 0, 0.0), device=a.device, solver_options=solver_options(a.solver))
    with wp.ScopedDevice(a.device):
        run_to(sim, a.at)
        wp.synchronize_device(a.device)
        cuda = ctypes.CDLL("libcuda.so.1")
        solver = sim.solver
        solver.use_graph = False
        cuda.cuProfilerStart()
        solver._build_neighbours()
        solver.advance(a.steps)
        wp.synchronize_device(a.device)
        cuda.cuProfilerStop()
    print(f"profiled {a.steps} steps and one list build of {a.worlds} worlds at {a.at} of the run")


if __name__ == "__main__":
    main()
