"""Wall time against plastic viscosity for the same scene: explicit, implicit and the default
(``solver.viscous: auto``, which resolves to one of them per case) viscous stresses.

    python benchmarks/stiff_viscous.py [--device cpu] [--particles 300] [--duration 0.01]

Each row: eta_inf, treatment asked (auto: `-> what it resolved to`), dt (auto), steps, wall time
of the stepping (s), final mean height (m). The explicit rows stop at `--explicit-max` (their
step shrinks with 1/eta_inf). The last lines: the default's wall time at each viscosity over its
wall time at the least one (issue #20 item 7 asks at most 3 for a hundredfold viscosity)."""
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
    default_wall = {}
    for eta in (10.0, 100.0, 1000.0, 10000.0):
        for viscous in ("explicit", "implicit", "auto"):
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
            asked = f"auto->{sim.viscous_treatment}" if viscous == "auto" else viscous
            print(f"{eta:g} {asked} {sim.dt:.3e} {sim.total_steps} {wall:.2f} {z:.6f}")
            if viscous == "auto":
                default_wall[eta] = wall
    base = min(default_wall)
    for eta, wall in default_wall.items():
        print(f"default wall time at eta_inf {eta:g} / at {base:g}: {wall / default_wall[base]:.2f}")


if __name__ == "__main__":
    main()
