"""The dense-bed benchmark behind ``warpdfc bench``: particle-steps per second of the ``bed``
scene, timed with the device synchronised."""
from __future__ import annotations

import time as _time
from typing import Optional

import numpy as np
import warp as wp

from warpdfc.run.simulation import Simulation, resolve_device
from warpdfc.validation.sweep import validate_config


def bench_config(particles: int) -> dict:
    """The dense-bed benchmark case (``bed`` scene) as a resolved config."""
    return validate_config({
        "name": "bench",
        "scene": {"kind": "bed", "particles": int(particles)},
        "solver": {"duration": 1.0},
        "output": {"interval": 1.0, "fields": []},
    })


def bench(device: str = "auto", particles: int = 32000, steps: int = 200, *, warmup: int = 50, repeats: int = 3,
          log=print, solver_options: Optional[dict] = None) -> float:
    """Dense-bed throughput, particle-steps/s: settle `warmup` steps (includes compilation),
    then time `steps` steps `repeats` times with the device synchronised; the median.
    `solver_options`: `Solver` keyword arguments (benchmarks' A/B comparisons)."""
    device = resolve_device(device)
    sim = Simulation(bench_config(particles), device=device, solver_options=solver_options)
    with wp.ScopedDevice(device):
        sim.advance(warmup)
        wp.synchronize_device(device)
        rates = []
        for _ in range(repeats):
            t0 = _time.perf_counter()
            sim.advance(steps)
            wp.synchronize_device(device)
            rates.append(particles * steps / (_time.perf_counter() - t0))
        sim.world.check()
    rate = float(np.median(rates))
    log(f"bench: device={device} particles={particles} steps={steps} dt={sim.dt:.3g} s "
        f"repeats={[f'{r:.3g}' for r in rates]}")
    return rate
