"""Where a CPU step of the bench bed goes: each kernel of the step launched alone.

    taskset -c 1 python benchmarks/cpu_step_breakdown.py [--particles 32000] [--repeats 25]

Builds the `warpdfc bench` case, settles it for 50 steps, records the kernel launches of one
step and times each of them (eager launches, best of `repeats`, CPU time of the thread so that
another process on the same core does not count), one neighbour-list rebuild and a replayed
step; prints ms per call and the contact statistics of the bed (list entries, contacts and hard
contacts per particle, particles near a wall).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

from warpdfc import Simulation
from warpdfc import bench_config


def best(fn, repeats):
    out = []
    for _ in range(repeats):
        t0 = time.thread_time()
        fn()
        wp.synchronize_device("cpu")
        out.append(time.thread_time() - t0)
    return 1e3 * min(out)


def record_step(sol):
    """The (kernel, args) of the launches of one step, without running them."""
    launches = []
    real = wp.launch

    def record(kernel, *args, **kwargs):
        launches.append((kernel, args, kwargs))

    wp.launch = record
    try:
        sol._step_kernels()
    finally:
        wp.launch = real
    return launches


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--particles", type=int, default=32000)
    ap.add_argument("--repeats", type=int, default=25)
    ap.add_argument("--steps", type=int, default=50)
    a = ap.parse_args()
    wp.init()
    sim = Simulation(bench_config(a.particles), device="cpu")
    sol, s = sim.solver, sim.state
    with wp.ScopedDevice("cpu"):
        sim.advance(a.steps)
        wp.synchronize_device("cpu")
        x = s.x.numpy()
        nb = s.neighbours.numpy()
        cnt = s.neighbour_count.numpy()
        R = sim.model.outer_radius.numpy()
        r = sim.model.aggregate_radius.numpy()
        pairs = contacts = hard = 0
        for k in range(int(cnt.max())):
            i = np.nonzero(cnt > k)[0]
            j = nb[k, i]
            L = np.linalg.norm(x[j] - x[i], axis=1)
            pairs += len(i)
            contacts += int(np.sum(L < R[i] + R[j]))
            hard += int(np.sum(L < r[i] + r[j]))
        n = a.particles
        near = int(np.count_nonzero(s.wall_near.numpy())) if s.wall_near.shape[0] else 0
        print(f"list entries/particle {pairs / n:.2f}  contacts/particle {contacts / n:.2f}  "
              f"hard contacts/particle {hard / n:.3f}  (half list: each pair once)  "
              f"particles near a wall {near}")
        times = []
        for kernel, args, kwargs in record_step(sol):
            t = best(lambda: wp.launch(kernel, *args, **kwargs), a.repeats)
            times.append(f"{kernel.key.split('.')[-1]} {t:.2f} ms")
        t_build = best(sol._build_neighbours, max(3, a.repeats // 3))
        t_step = best(lambda: sim.advance(10), a.repeats) / 10
    print("  ".join(times) + f"  list rebuild {t_build:.2f} ms  replayed step {t_step:.2f} ms "
          f"({n / (t_step * 1e-3):.3g} particle-steps/s)")


if __name__ == "__main__":
    main()
