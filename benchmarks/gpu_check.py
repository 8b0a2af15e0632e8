"""GPU check and scaling: the same small case on the CPU and on CUDA (results must agree to
float32 round-off), then dense-bed throughput against N on each device.

    python benchmarks/gpu_check.py [--sizes 1e3,1e4,1e5,1e6,1e7] [--steps 200] [--cpu-sizes 1e3,1e4]
    python benchmarks/gpu_check.py --write-reference ref.npz     # CPU positions, for a GPU host
    python benchmarks/gpu_check.py --reference ref.npz ...        # whose Warp has no CPU compiler
    python benchmarks/gpu_check.py --no-check --sizes '' --cpu-sizes 1e3,1e4,1e5   # CPU table only

Throughput: the median of `--repeats` timed blocks of steps after a warm-up, the device
synchronised around each block. Memory: what the device's memory pool holds for the case
(model, state, neighbour grid and list, history, the per-world table), over N. The last lines
are `device N particle_steps_per_s bytes_per_particle steps_per_block`."""
from __future__ import annotations

import argparse
import gc
import time

import numpy as np
import warp as wp

from warpdfc import Simulation
from warpdfc import bench_config


def positions_after(dev: str, steps: int = 2000) -> np.ndarray:
    """Positions (m) after `steps` steps of a 2000-particle bed on `dev`."""
    sim = Simulation(bench_config(2000), device=dev)
    with wp.ScopedDevice(dev):
        sim.advance(steps)
        wp.synchronize_device(dev)
    return sim.world.positions()


def _nbytes(a: wp.array) -> int:
    # elements times their size, not `capacity`: the CPU's slot tables are transposed views,
    # whose capacity Warp reports as one row's (64 B for a 16-slot neighbour table)
    return a.size * wp.types.type_size_in_bytes(a.dtype)


def _arrays(obj):
    """The arrays among `obj`'s attributes, those of Warp structs in it (the contact history) too."""
    for v in vars(obj).values():
        if isinstance(v, wp.array):
            yield v
        elif hasattr(v, "_ctype"):  # a Warp struct instance
            yield from _arrays(v)


def array_bytes(sim) -> int:
    """Bytes of the model's and state's arrays and of the per-world table's inputs."""
    total = sum(_nbytes(v) for obj in (sim.model, sim.state) for v in _arrays(obj))
    return total + sum(_nbytes(a) for a in sim._table_inputs.values())


def pool_bytes(dev: str) -> int | None:
    if not wp.get_device(dev).is_cuda:
        return None
    try:
        return int(wp.get_mempool_used_mem_current(dev))
    except Exception:  # no memory pool on this device/driver
        return None


def throughput(dev: str, n: int, steps: int, repeats: int) -> tuple[float, int]:
    gc.collect()
    before = pool_bytes(dev)
    sim = Simulation(bench_config(n), device=dev)
    with wp.ScopedDevice(dev):
        sim.advance(20)
        wp.synchronize_device(dev)
        after = pool_bytes(dev)
        rates = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sim.advance(steps)
            wp.synchronize_device(dev)
            rates.append(n * steps / (time.perf_counter() - t0))
        sim.world.check()
    used = (after - before) if before is not None and after is not None else array_bytes(sim)
    print(f"  {dev} N={n}: repeats {[f'{r:.3g}' for r in rates]}, list rebuilds {sim.solver.rebuilds}, "
          f"{used / n:.0f} B/particle ({'memory pool' if before is not None else 'arrays'}), "
          f"{array_bytes(sim) / n:.0f} B/particle in arrays", flush=True)
    return float(np.median(rates)), used // n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1e4,1e5,1e6")
    ap.add_argument("--cpu-sizes", default="")
    ap.add_argument("--steps", type=int, default=200, help="steps per timed block on CUDA (on the CPU, blocks of "
                    "about 2e6 particle-steps, at least 10 steps)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-check", action="store_true", help="skip the CPU-CUDA agreement check")
    ap.add_argument("--write-reference", help="write the CPU positions to this .npz and stop")
    ap.add_argument("--reference", help="CPU positions (.npz) to compare the CUDA run with (on a GPU host "
                    "whose Warp has no CPU compiler)")
    a = ap.parse_args()
    wp.config.log_level = 30
    wp.init()
    if a.write_reference:
        np.savez(a.write_reference, x=positions_after("cpu"))
        return
    if not a.no_check:
        print("device:", wp.get_device("cuda:0").name)
        cpu = np.load(a.reference)["x"] if a.reference else positions_after("cpu")
        dx = np.abs(cpu - positions_after("cuda:0")).max()
        print(f"cpu-vs-cuda max |dx| after 2000 steps of a 2000-particle bed: {dx:.3e} m", flush=True)
    rows = []
    for n in [int(float(s)) for s in a.cpu_sizes.split(",") if s]:
        steps = max(10, 2_000_000 // n)  # blocks of about 2e6 particle-steps (half a second on a core)
        rows.append(("cpu", n, *throughput("cpu", n, steps, a.repeats), steps))
    for n in [int(float(s)) for s in a.sizes.split(",") if s]:
        rows.append(("cuda:0", n, *throughput("cuda:0", n, a.steps, a.repeats), a.steps))
    print("device N particle_steps_per_s bytes_per_particle steps_per_block")
    for dev, n, rate, b, steps in rows:
        print(f"{dev} {n} {rate:.3e} {b} {steps}")


if __name__ == "__main__":
    main()
