"""Memory bandwidth of the dense-bed step on a CUDA device, against what the device can stream.

    python benchmarks/gpu_bandwidth.py [--particles 1000000]            # copy bandwidth, step time
    ncu --clock-control none --kernel-name regex:'pair_forces|wall_forces|integrate|build_neighbours' \\
        --metrics gpu__time_duration.sum,dram__bytes_read.sum,dram__bytes_write.sum,lts__t_bytes.sum \\
        --csv python benchmarks/gpu_bandwidth.py --profile                # bytes per kernel

Without --profile it prints the device-to-device copy bandwidth (a 1 GiB float32 array copied,
bytes read plus written, median of 10), the time of a step of the `--particles` bed (graph
replays, median of 5 blocks) and the bytes a step must move at the least: every per-particle
array it reads or writes, once (`compulsory` below, neighbour data taken as cache hits). With
--profile it takes a few steps without graphs, so that Nsight Compute sees each kernel by name.
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

from warpdfc import Simulation
from warpdfc import bench_config


def copy_bandwidth(device: str, nbytes: int = 1 << 30, repeats: int = 10) -> float:
    """Bytes read plus written per second by a device-to-device copy."""
    n = nbytes // 4
    a = wp.zeros(n, dtype=wp.float32, device=device)
    b = wp.empty(n, dtype=wp.float32, device=device)
    wp.copy(b, a)
    wp.synchronize_device(device)
    rates = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        wp.copy(b, a)
        wp.synchronize_device(device)
        rates.append(2 * n * 4 / (time.perf_counter() - t0))
    return float(np.median(rates))


def compulsory_bytes(sim) -> dict:
    """Bytes per particle a step reads and writes at the least, per array: each array touched
    once per step, a neighbour's data counted as a cache hit, the neighbour list by the entries
    in use; the wall kernel reads only its near-wall mask for particles far from the walls, and
    the history slots are read only in hard contact (none in the settled bed)."""
    s, m, f = sim.state, sim.model, sim.model.features
    used_slots = float(s.neighbour_count.numpy().mean())
    out = {
        "pair: radii (3) and world (read)": 4 * 4,
        "pair: x, v (read)": 24 + 12,
        "pair: list count and entries in use (read)": 4 + 4 * used_slots,
        "pair: force (write)": 12,
        "wall: near-wall mask (read)": 4,
        "integrate: inv_mass, world, force, x_ref (read)": 4 + 4 + 12 + 24,
        "integrate: x, v (read + write)": 2 * (24 + 12),
    }
    if f.spin:
        out["pair: w (read), torque (write)"] = 12 + 12
        out["integrate: inv_inertia, torque (read); w (read + write)"] = 4 + 12 + 24
    if f.energy:
        out["pair: energy (read + write)"] = 2 * 24
    out["_particles"] = m.n_particles
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--particles", type=int, default=1_000_000)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--profile", action="store_true", help="a few eager steps for Nsight Compute, nothing timed")
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--copy-bytes", type=float, default=2**30)
    a = ap.parse_args()
    wp.config.log_level = 30
    wp.init()
    dev = a.device
    sim = Simulation(bench_config(a.particles), device=dev)
    with wp.ScopedDevice(dev):
        if a.profile:  # eager launches: a list build, then whole steps
            sim.solver.use_graph = False
            sim.advance(20)
            sim.solver.compute_forces()
            sim.advance(3)
            wp.synchronize_device(dev)
            return
        sim.advance(20)
        wp.synchronize_device(dev)
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            sim.advance(a.steps)
            wp.synchronize_device(dev)
            times.append((time.perf_counter() - t0) / a.steps)
    step = float(np.median(times))
    bw = copy_bandwidth(dev, int(a.copy_bytes))
    need = compulsory_bytes(sim)
    n = need.pop("_particles")
    per_particle = sum(need.values())
    print(f"device: {wp.get_device(dev).name}")
    print(f"copy bandwidth ({a.copy_bytes / 2**30:.3g} GiB device-to-device, read + write): {bw / 1e12:.2f} TB/s")
    print(f"step of the {n}-particle bed: {step * 1e3:.3f} ms ({n / step:.3e} particle-steps/s), "
          f"mean list entries in use {sim.state.neighbour_count.numpy().mean():.2f}")
    for k, v in need.items():
        print(f"  {v:7.1f} B/particle  {k}")
    print(f"compulsory traffic: {per_particle:.0f} B/particle-step -> at least {per_particle * n / bw * 1e3:.3f} ms "
          f"a step at the copy bandwidth; achieved {per_particle * n / step / 1e12:.2f} TB/s of compulsory traffic "
          f"({per_particle * n / step / bw:.0%} of the copy bandwidth)")


if __name__ == "__main__":
    main()
