"""What periodic boundaries, Lees-Edwards and the contact virial cost a step: the rheometer cell
of a config run three ways in one process, in turn, so that they share the host's load.

    python benchmarks/periodic_cost.py [configs/rheometer.yaml] [--device cpu] [--steps 3000]

- `plain`: the same lattice and initial velocities with the periodic box and Lees-Edwards off
  (free surfaces: the outer particles have fewer contacts), no virial;
- `periodic`: periodic and sheared, no virial;
- `periodic+virial`: the rheometer as it runs.

Prints particle-steps/s (median of three runs of `--steps` steps, after 200) and the list
rebuilds of each. docs/periodic.md ("What costs what") has the numbers.
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("config", nargs="?", default="configs/rheometer.yaml")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args()

    import warp as wp

    wp.config.log_level = 30
    from warpdfc.run.simulation import Simulation
    from warpdfc.scenes.registry import build
    from warpdfc.validation.sweep import load_config

    cfg = load_config(args.config)
    sims = {}
    for name in ("plain", "periodic", "periodic+virial"):
        setup = build(cfg, np.random.default_rng(int(cfg.get("seed", 1))))
        if name == "plain":
            setup.periodic, setup.shear_rate = (False, False, False), None
        if name != "periodic+virial":
            setup.needs.virial = False
            setup.measure = setup.finish = None
            setup.measure_reads = ()
        sims[name] = Simulation(cfg, device=args.device, setup=setup)
        sims[name].advance(200)
    rates: dict = {}
    for _ in range(3):
        for name, sim in sims.items():
            wp.synchronize_device(args.device)
            t0 = time.perf_counter()
            sim.advance(args.steps)
            wp.synchronize_device(args.device)
            rates.setdefault(name, []).append(args.steps * sim.model.n_particles / (time.perf_counter() - t0))
    for name, values in rates.items():
        print(f"{name}: {np.median(values):.3g} particle-steps/s (runs: {', '.join(f'{v:.3g}' for v in values)}), "
              f"{sims[name].solver.rebuilds} list builds")


if __name__ == "__main__":
    main()
