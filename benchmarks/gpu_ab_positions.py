"""Final positions of a config's first case and of a 20,000-particle bench bed after 300 steps,
on CUDA, into an .npz (for benchmarks/gpu_ab.sh, which runs it in two trees and compares).

    python benchmarks/gpu_ab_positions.py CONFIG OUT.npz
"""
from __future__ import annotations

import sys

import numpy as np


def main(config: str, out: str) -> None:
    import warpdfc

    try:  # the restructured tree's public face; an older tree has the same names deeper
        load, expand = warpdfc.load_config, warpdfc.expand_sweep
        run_case, Simulation = warpdfc.run_case, warpdfc.Simulation
        from warpdfc import bench_config
    except AttributeError:
        from warpdfc.config import load_config as load
        from warpdfc.simulation import Simulation, bench_config, run_case
        from warpdfc.sweep import expand_sweep as expand
    case = expand(load(config))[0].config
    case["device"] = "cuda"
    result = run_case(case, device="cuda")
    sim = Simulation(bench_config(20000), device="cuda")
    sim.advance(300)
    bed = sim.state.x.numpy()
    np.savez(out, print_case=result.fields["x"][-1], bench_bed=bed)


if __name__ == "__main__":
    main(*sys.argv[1:3])
