"""Where a batched print step spends its time: per-kernel device time at mid-run, one world
against many, on a CUDA device.

    python benchmarks/batch_profile.py [--device cuda:0] [--worlds 1,64] [--at 0.5] [--steps 2000]
    python benchmarks/batch_profile.py --scene bed --particles 1000000 [--steps 500]
    python benchmarks/batch_profile.py ... --solver KEY=VALUE   # a Solver option, e.g. overlap_flag_reads=false

For each number of worlds W the print sweep of `batch_sweep.py` (W cases, one strand of two
layers, 4,495 particles a case) runs as one `Simulation` up to the fraction `--at` of its
duration (the whole `run_all`: insertions, wall motions, snapshots). From that state:

- `graph`: `--steps` steps as a run takes them (graph replays of a chunk, the rebuild flag read
  between chunks, rebuilds as needed), device synchronised: microseconds a step;
- `kernels`: the same number of steps launched without graphs under Warp's activity timing
  (`wp.timing_begin`): device time per kernel (and memcpy/memset) a step, and the rebuilds
  separately (grid build, list build, wall culling);
- what the state holds then: active particles, mean list entries and contacts a particle.

With `--scene bed` the same for the dense bed of `warpdfc bench` (one world of `--particles`,
after 50 steps of settling).

Printed last: one table, microseconds a step per kernel and W. The per-kernel times are
device times without the launch gaps that a graph removes, so they add up to less than
`graph` when launches, not kernels, set the pace.
"""
from __future__ import annotations

import argparse
import collections
import time

import numpy as np
import warp as wp

from warpdfc import Simulation
from warpdfc import bench_config


class _Reached(Exception):
    pass


def run_to(sim: Simulation, fraction: float) -> None:
    """`run_all` until `fraction` of the duration (stopped from the progress callback)."""
    target = fraction * sim.total_steps

    def progress(_t, step):
        if step >= target:
            raise _Reached

    try:
        sim.run_all(progress)
    except _Reached:
        pass


def graph_rate(sim: Simulation, steps: int) -> tuple[float, int]:
    """(microseconds a step, rebuilds) over `steps` steps as a run takes them."""
    wp.synchronize_device(sim.device)
    before = sim.solver.rebuilds
    t0 = time.perf_counter()
    sim.solver.advance(steps)
    wp.synchronize_device(sim.device)
    return 1e6 * (time.perf_counter() - t0) / steps, sim.solver.rebuilds - before


def nosync_rate(sim: Simulation, steps: int) -> float:
    """Microseconds a step replaying chunk graphs back to back, without reading the rebuild
    flag (no rebuilds: for timing only, what the flag reads cost)."""
    solver = sim.solver
    k = solver.chunk
    solver._replay(k)
    wp.synchronize_device(sim.device)
    t0 = time.perf_counter()
    for _ in range(steps // k):
        solver._replay(k)
    wp.synchronize_device(sim.device)
    return 1e6 * (time.perf_counter() - t0) / (k * (steps // k))


def kernel_times(sim: Simulation, steps: int) -> dict:
    """Device microseconds a step per activity name, stepping without graphs."""
    solver = sim.solver
    solver.use_graph = False
    wp.synchronize_device(sim.device)
    wp.timing_begin(cuda_filter=wp.TIMING_ALL)
    solver.advance(steps)
    results = wp.timing_end()
    solver.use_graph = True
    out = collections.defaultdict(float)
    for r in results:
        name = r.name.split("(")[0].strip()
        for key in ("pair_forces", "wall_forces", "integrate", "build_neighbours", "cull_walls", "verlet_kick",
                    "structure_mean"):
            if key in name:
                name = key
        out[name] += 1e3 * r.elapsed / steps  # elapsed is in ms
    return dict(out)


def state_summary(sim: Simulation) -> dict:
    s = sim.state
    act = s.active.numpy().astype(bool)
    counts = s.neighbour_count.numpy()[act]
    near = s.wall_near.numpy()[act] != 0 if sim.model.features.walls else np.zeros(act.sum(), bool)
    return {"particles": int(act.size), "active": int(act.sum()), "list_entries": float(counts.mean()),
            "near_wall": float(near.mean())}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--worlds", default="1,64")
    ap.add_argument("--at", type=float, default=0.5, help="fraction of the run at which to profile")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--nozzle", type=float, default=0.04)
    ap.add_argument("--scene", default="print", choices=["print", "bed"])
    ap.add_argument("--particles", type=int, default=1000000, help="bed: particles")
    ap.add_argument("--overlap-flag-reads", action="store_true",
                    help="Solver(overlap_flag_reads=True), the CUDA default: read each chunk's rebuild flag while the "
                         "next runs (--solver overlap_flag_reads=false: the other way)")
    ap.add_argument("--solver", action="append", metavar="KEY=VALUE",
                    help="a Solver option (e.g. shifted_worlds=false)")
    a = ap.parse_args()
    from batch_sweep import solver_options  # noqa: PLC0415

    options = {**({"overlap_flag_reads": True} if a.overlap_flag_reads else {}), **solver_options(a.solver)}
    wp.config.log_level = 30
    wp.init()
    worlds = sorted({int(w) for w in a.worlds.split(",")}) if a.scene == "print" else [1]
    if a.scene == "print":
        from batch_sweep import configs, warm_up  # noqa: PLC0415 (the bed needs neither)

        cfgs = configs("print", max(max(worlds), 2), 0, 0.0, a.nozzle)
        warm_up(cfgs, a.device, options)
    print(f"device={a.device} ({wp.get_device(a.device).name}) scene={a.scene} solver_options={options}", flush=True)
    table = {}
    for w in worlds:
        sim = Simulation(cfgs[:w] if a.scene == "print" else bench_config(a.particles), device=a.device,
                         solver_options=options)
        with wp.ScopedDevice(a.device):
            if a.scene == "print":
                run_to(sim, a.at)
            else:
                sim.advance(50)
            summary = state_summary(sim)
            us, rebuilds = graph_rate(sim, a.steps)
            nosync = nosync_rate(sim, a.steps)
            kern = kernel_times(sim, a.steps) if wp.get_device(a.device).is_cuda else {}
        print(f"worlds={w} at={a.at} {summary} graph_us_per_step={us:.2f} no_flag_reads={nosync:.2f} "
              f"rebuilds={rebuilds} "
              f"kernels_us_per_step={ {k: round(v, 2) for k, v in sorted(kern.items(), key=lambda kv: -kv[1])} }",
              flush=True)
        table[w] = (us, rebuilds, kern, summary, nosync)
        del sim
    names = sorted({k for _, _, kern, _, _ in table.values() for k in kern},
                   key=lambda k: -table[max(worlds)][2].get(k, 0))
    print("\nmicroseconds a step (graph: as run; the rest: device time of each activity, no graph)")
    print("what " + " ".join(f"W={w}" for w in worlds))
    print("graph " + " ".join(f"{table[w][0]:.2f}" for w in worlds))
    print("graph_no_flag_reads " + " ".join(f"{table[w][4]:.2f}" for w in worlds))
    print("rebuilds/1000steps " + " ".join(f"{1000 * table[w][1] / a.steps:.1f}" for w in worlds))
    for k in names:
        print(f"{k.replace(' ', '_')} " + " ".join(f"{table[w][2].get(k, 0.0):.2f}" for w in worlds))
    print("sum_of_device " + " ".join(f"{sum(table[w][2].values()):.2f}" for w in worlds))


if __name__ == "__main__":
    main()
