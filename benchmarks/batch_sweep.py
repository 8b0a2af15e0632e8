"""Many small cases on one device: case by case against one multi-world launch.

    python benchmarks/batch_sweep.py [--device cuda:0] [--cases 64] [--particles 5000]
                                     [--scene bed|print] [--duration 0.002]

Each case is the same scene with its own yield stress (tau0 from 20 to 500 Pa). Both ways run
the whole cases (set-up, steps, snapshots) with the same time step; the script prints the wall
time of each, the speed-up, and how far the batched worlds are from the cases run alone."""
from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

from warpdfc.config import validate_config
from warpdfc.simulation import Simulation


def configs(scene: str, n_cases: int, particles: int, duration: float) -> list:
    out = []
    for tau0 in np.linspace(20.0, 500.0, n_cases):
        sc = {"kind": "bed", "particles": particles} if scene == "bed" else {"kind": "print"}
        out.append(validate_config({
            "name": "batch-bench", "material": {"tau0": float(tau0)}, "scene": sc,
            "solver": {"duration": duration}, "output": {"interval": duration, "fields": ["x"]},
        }))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--cases", type=int, default=64)
    ap.add_argument("--particles", type=int, default=5000)
    ap.add_argument("--scene", default="bed", choices=["bed", "print"])
    ap.add_argument("--duration", type=float, default=0.002)
    ap.add_argument("--alone", type=int, default=0, help="run only this many cases alone and scale (0: all)")
    a = ap.parse_args()
    wp.config.log_level = 30
    wp.init()
    cfgs = configs(a.scene, a.cases, a.particles, a.duration)
    # warm-up: compile every kernel once so neither side pays compilation
    Simulation(cfgs[:2], device=a.device).run_all()
    Simulation(cfgs[0], device=a.device).run()

    t0 = time.perf_counter()
    batch = Simulation(cfgs, device=a.device)
    batched = batch.run_all()
    wp.synchronize_device(a.device)
    t_batch = time.perf_counter() - t0
    dt = batch.dt

    n_alone = a.alone or a.cases
    t0 = time.perf_counter()
    alone = []
    for c in cfgs[:n_alone]:
        c = {**c, "solver": {**c["solver"], "dt": dt, "check_dt": False}}
        alone.append(Simulation(c, device=a.device).run())
    wp.synchronize_device(a.device)
    t_alone = (time.perf_counter() - t0) * a.cases / n_alone
    diff = max(float(np.nanmax(np.abs(b.fields["x"] - s.fields["x"]))) for b, s in zip(batched, alone))
    steps = batched[0].steps
    print(f"device={a.device} scene={a.scene} cases={a.cases} particles/case={batched[0].n_particles} steps={steps}")
    print(f"case by case: {t_alone:.2f} s{' (scaled from %d cases)' % n_alone if n_alone < a.cases else ''}")
    print(f"batched:      {t_batch:.2f} s")
    print(f"speed-up:     {t_alone / t_batch:.1f}x   max |x_batch - x_alone| = {diff:.2e} m")
    total = a.cases * batched[0].n_particles * steps
    print(f"batched particle_steps_per_s={total / t_batch:.3e}")


if __name__ == "__main__":
    main()
