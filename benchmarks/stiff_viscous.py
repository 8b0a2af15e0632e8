"""Wall time against plastic viscosity for the same scene, explicit and implicit viscous stresses.

    python benchmarks/stiff_viscous.py [--device cpu] [--particles 300] [--duration 0.01]

Each row: eta_inf, treatment, dt (auto), steps, wall time of the stepping (s), final mean
height (m). The explicit rows stop at `--explicit-max` (their step shrinks with 1/eta_inf)."""
from __future__ import annotations

import argparse
import time

import warp as wp

from warpdfc import validate_config
from warpdfc import Simulation


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--particles", type=int, default=300)
    ap.add_argument("--duration", type=float, default=0.01)
    ap.add_argument("--explicit-max", type=float, default=1000.0)
    a = ap.parse_args()
    wp.config.log_level = 30
    wp.init()
    print("eta_inf_Pa_s viscous dt_s steps wall_s mean_height_m")
    for eta in (10.0, 100.0, 1000.0, 10000.0):
        for viscous in ("explicit", "implicit"):
            if viscous == "explicit" and eta > a.explicit_max:
                continue
            cfg = validate_config({"name": "stiff", "material": {"eta_inf": eta},
                                   "scene": {"kind": "bed", "particles": a.particles},
                                   "solver": {"duration": a.duration, "viscous": viscous},
                                   "output": {"interval": a.duration, "fields": ["x"]}})
            sim = Simulation(cfg, device=a.device)
            sim.advance(10)  # compile outside the timing
            wp.synchronize_device(a.device)
            t0 = time.perf_counter()
            sim.advance(sim.total_steps - 10)
            wp.synchronize_device(a.device)
            wall = time.perf_counter() - t0
            z = sim.world.positions()[:, 2].mean()
            print(f"{eta:g} {viscous} {sim.dt:.3e} {sim.total_steps} {wall:.2f} {z:.6f}")


if __name__ == "__main__":
    main()
