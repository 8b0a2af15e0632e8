"""Wall time of one case of a config run alone through the Python API (no companions, no files):
the lone-case baseline of issue #22 goal 2, host work included.

    python benchmarks/lone_case.py CONFIG [--device cuda] [--case K]

Prints the case's steps, wall time, steps/s and the host timings the run keeps
(`Simulation.timings`), as ``key=value`` lines.
"""
from __future__ import annotations

import argparse
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config")
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--case", type=int, default=0)
    args = ap.parse_args()
    from warpdfc import Simulation, expand_sweep, load_config

    cfg = expand_sweep(load_config(args.config))[args.case].config
    cfg["device"] = args.device
    start = time.perf_counter()
    sim = Simulation(cfg, device=args.device)
    built = time.perf_counter()
    sim.run()
    done = time.perf_counter()
    print(f"config={args.config} case={args.case} device={args.device} particles={sim.worlds[0].n_particles}")
    print(f"steps={sim.total_steps} build_s={built - start:.2f} run_s={done - built:.2f} "
          f"steps_per_s={sim.total_steps / (done - built):.4g}")
    print(" ".join(f"{k}_s={v:.2f}" for k, v in sorted(sim.timings.items())))


if __name__ == "__main__":
    main()
