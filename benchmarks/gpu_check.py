"""GPU check and scaling: the same small case on the CPU and on CUDA (results must agree to
float32 round-off), then dense-bed throughput against N on each device.

    python benchmarks/gpu_check.py [--sizes 1e4,1e5,1e6] [--steps 200] [--cpu-sizes 4000,32000]

Prints a table; the last lines are `device N particle_steps_per_s bytes_per_particle`."""
from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

from warpdfc.simulation import Simulation, bench_config


def positions_after(dev: str, steps: int = 2000) -> np.ndarray:
    """Positions (m) after `steps` steps of a 2000-particle bed on `dev`."""
    sim = Simulation(bench_config(2000), device=dev)
    with wp.ScopedDevice(dev):
        sim.solver.advance(steps)
        wp.synchronize_device(dev)
    return sim.positions()


def gpu_bytes(sim) -> int:
    total = 0
    for obj in (sim.model, sim.state):
        for v in vars(obj).values():
            if isinstance(v, wp.array):
                total += v.capacity
    return total


def throughput(dev: str, n: int, steps: int, repeats: int = 5) -> tuple[float, int]:
    sim = Simulation(bench_config(n), device=dev)
    with wp.ScopedDevice(dev):
        sim.solver.advance(20)
        wp.synchronize_device(dev)
        rates = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sim.solver.advance(steps)
            wp.synchronize_device(dev)
            rates.append(n * steps / (time.perf_counter() - t0))
        sim.check()
    return float(np.median(rates)), gpu_bytes(sim) // n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1e4,1e5,1e6")
    ap.add_argument("--cpu-sizes", default="")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--write-reference", help="write the CPU positions to this .npz and stop")
    ap.add_argument("--reference", help="CPU positions (.npz) to compare the CUDA run with (on a GPU host "
                    "whose Warp has no CPU compiler)")
    a = ap.parse_args()
    wp.config.log_level = 30
    wp.init()
    if a.write_reference:
        np.savez(a.write_reference, x=positions_after("cpu"))
        return
    print("device:", wp.get_device("cuda:0").name)
    cpu = np.load(a.reference)["x"] if a.reference else positions_after("cpu")
    dx = np.abs(cpu - positions_after("cuda:0")).max()
    print(f"cpu-vs-cuda max |dx| after 2000 steps of a 2000-particle bed: {dx:.3e} m")
    rows = []
    for n in [int(float(s)) for s in a.cpu_sizes.split(",") if s]:
        rows.append(("cpu", n, *throughput("cpu", n, max(10, a.steps // 10), 3)))
    for n in [int(float(s)) for s in a.sizes.split(",") if s]:
        rows.append(("cuda:0", n, *throughput("cuda:0", n, a.steps)))
    print("device N particle_steps_per_s bytes_per_particle")
    for dev, n, rate, b in rows:
        print(f"{dev} {n} {rate:.3e} {b}")


if __name__ == "__main__":
    main()
