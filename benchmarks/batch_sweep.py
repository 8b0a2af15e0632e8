"""Many small cases on one device: case by case against one multi-world launch.

    python benchmarks/batch_sweep.py [--device cuda:0] [--scene bed|print] [--worlds 1,8,64]
                                     [--alone 8] [--particles 5000] [--duration 0.004]

The sweep is one scene with its own yield stress per case (tau0 from 200 to 500 Pa), all with
the same time step (the smallest of the cases'), so a world of a batch takes the same steps as
its case alone. For each number of worlds W the first W cases run as one `Simulation` (set-up,
steps, snapshots, guard checks, scene events: the whole `run_all`); then the first `--alone`
cases run one after another, each as its own `Simulation`, and their mean wall time stands for
every case. Printed: wall time and throughput per W, the host time per phase of the largest
batch, the speed-up of the largest batch over case by case, and how far its worlds are from the
same cases run alone.

Scenes: ``bed`` (a dense bed of `--particles` spheres, snapshots every duration/4) or ``print``
(one strand of two layers, by default a 40 mm nozzle over an 81 mm path at 0.5 m/s: about 4,900
particles inserted in batches from the nozzle, 10 snapshots; `--particles` and `--duration` are
ignored)."""
from __future__ import annotations

import argparse
import time

import numpy as np
import warp as wp

from warpdfc import validate_config
from warpdfc import Simulation
from warpdfc.physics.stability import choose_dt
from warpdfc.scenes import registry as scenes


def configs(scene: str, n_cases: int, particles: int, duration: float, nozzle: float = 0.04) -> list:
    out = []
    for tau0 in np.linspace(200.0, 500.0, n_cases):
        if scene == "bed":
            raw = {"name": "batch-bench", "material": {"tau0": float(tau0)},
                   "scene": {"kind": "bed", "particles": particles},
                   "solver": {"duration": duration}, "output": {"interval": duration / 4, "fields": ["x"]}}
        else:
            length, speed, layers = 2 * nozzle + 0.001, 0.5, 2
            t_print = layers * length / speed + (layers - 1) * 0.5 * nozzle / speed
            raw = {"name": "batch-bench", "seed": 1,
                   "material": {"density": 2300, "aggregate_radius": 0.0015, "mortar_thickness": 0.001, "E_Nm": 5e5,
                                "tau0": float(tau0), "eta_inf": 5},
                   "scene": {"kind": "print", "nozzle_diameter": nozzle, "nozzle_speed": speed,
                             "extrusion_speed": speed, "layer_height": 0.5 * nozzle, "layers": layers,
                             "path_length": length, "stations": 2},
                   "solver": {"duration": round(t_print + 0.01, 4)},
                   "output": {"interval": round(t_print + 0.01, 4) / 10, "fields": ["x"]}}
        out.append(validate_config(raw))
    # one time step for all: the smallest of the cases'
    dt = min(choose_dt(c, **scenes.step_traits(c)) for c in out)
    return [{**c, "solver": {**c["solver"], "dt": dt, "check_dt": False}} for c in out]


def solver_options(pairs) -> dict:
    """``--solver KEY=VALUE`` pairs as `Solver` keyword arguments (true/false, integers, none)."""
    out = {}
    for pair in pairs or []:
        key, _, value = pair.partition("=")
        low = value.strip().lower()
        out[key.strip()] = {"true": True, "false": False, "none": None}.get(
            low, int(low) if low.lstrip("-").isdigit() else value)
    return out


#: `Simulation` keyword arguments of every run (``--defer``)
SIM_OPTIONS: dict = {}


def warm_up(cfgs: list, device: str, options: dict | None = None, largest: int = 2, steps: int = 20) -> None:
    """Compile every kernel the timed runs use (single- and multi-world variants) by a few
    steps, a table, an event and a snapshot of a one- and a two-world simulation; then, with
    `largest` > 2, `steps` steps of a simulation of that many worlds (on the GPU hosts the first
    timed batch of a process had been up to 1.6 s slower than later ones, with time that no
    phase of its run accounted for: device and host warm-up)."""
    groups = [cfgs[:1], cfgs[:2]] + ([cfgs[:largest]] if largest > 2 else [])
    for group in groups:
        sim = Simulation(group, device=device, solver_options=options, **SIM_OPTIONS)
        with wp.ScopedDevice(device):
            for world in sim.worlds:
                if world.setup.on_event is not None:
                    world.setup.on_event(world, 0.0)
                world.snapshot()
            sim.advance(steps if len(group) > 2 else 20)
            sim.world_table()
            wp.synchronize_device(device)
        del sim


def run_batch(cfgs: list, device: str, options: dict | None = None) -> tuple[list, float, dict, Simulation]:
    t0 = time.perf_counter()
    sim = Simulation(cfgs, device=device, solver_options=options, **SIM_OPTIONS)
    setup = time.perf_counter() - t0
    results = sim.run_all()
    wp.synchronize_device(device)
    wall = time.perf_counter() - t0
    return results, wall, dict(setup=setup, **sim.timings), sim


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--device", default="cuda:0")
    ap.add_argument("--scene", default="bed", choices=["bed", "print"])
    ap.add_argument("--worlds", default="1,8,64", help="numbers of worlds to batch (comma-separated)")
    ap.add_argument("--alone", type=int, default=8, help="cases run alone (their mean stands for every case)")
    ap.add_argument("--particles", type=int, default=5000, help="bed: particles per case")
    ap.add_argument("--duration", type=float, default=0.004, help="bed: simulated time, s")
    ap.add_argument("--nozzle", type=float, default=0.04, help="print: nozzle diameter, m (the path is twice it)")
    ap.add_argument("--warm-up-steps", type=int, default=3000,
                    help="steps of a throw-away batch of the largest size before the timed runs (GPU)")
    ap.add_argument("--solver", action="append", metavar="KEY=VALUE",
                    help="a Solver option for every run, batched and alone (e.g. overlap_flag_reads=true)")
    ap.add_argument("--defer", choices=["auto", "on", "off", "in-turn"], default="auto",
                    help="Simulation(defer_host_work=): snapshots and scene bookkeeping while the device steps "
                         "(on a worker thread; in-turn: on the main thread between chunk launches)")
    ap.add_argument("--profile", type=int, default=0, metavar="N",
                    help="run the largest batch under cProfile (main thread only) and print its N costliest "
                         "functions by own time and by total time; its timings are then inflated by the profiler")
    a = ap.parse_args()
    options = solver_options(a.solver)
    SIM_OPTIONS["defer_host_work"] = {"auto": None, "on": True, "off": False, "in-turn": True}[a.defer]
    if a.defer == "in-turn":
        SIM_OPTIONS["deferred_threaded"] = False
    wp.config.log_level = 30
    wp.init()
    worlds = sorted({int(w) for w in a.worlds.split(",")})
    n_max = max(worlds)
    cfgs = configs(a.scene, max(n_max, a.alone, 2), a.particles, a.duration, a.nozzle)
    print(f"device={a.device} ({wp.get_device(a.device).name}) scene={a.scene} dt={cfgs[0]['solver']['dt']:.4g} s "
          f"solver_options={options} defer={a.defer}", flush=True)
    warm_up(cfgs, a.device, options, largest=n_max if a.device != 'cpu' else 2, steps=a.warm_up_steps)

    rows, largest = [], None
    for w in worlds:
        if a.profile and w == n_max:
            import cProfile
            import pstats
            profiler = cProfile.Profile()
            results, wall, timings, sim = profiler.runcall(run_batch, cfgs[:w], a.device, options)
            print(f"profile of the {w}-world batch (main thread; wall {wall:.3f} s under the profiler):")
            for key in ("tottime", "cumulative"):
                pstats.Stats(profiler).sort_stats(key).print_stats(a.profile)
        else:
            results, wall, timings, sim = run_batch(cfgs[:w], a.device, options)
        bad = [r for r in results if isinstance(r, Exception)]
        n = sim.model.n_particles
        rate = n * sim.total_steps / wall
        rows.append((w, n, sim.total_steps, wall, rate, len(bad)))
        untimed = timings["run"] - sum(v for k, v in timings.items() if k not in ("hidden", "run", "setup"))
        print(f"batch worlds={w} particles={n} steps={sim.total_steps} wall={wall:.3f} s "
              f"particle_steps_per_s={rate:.3e} failed={len(bad)} list_rebuilds={sim.solver.rebuilds} "
              + " ".join(f"{k}={v:.3f}" for k, v in timings.items())
              + f" untimed={untimed:.3f}",
              flush=True)
        if w == n_max:
            largest = (results, wall, timings)
        del sim

    if a.alone < 1:  # nothing to compare with
        return
    t0 = time.perf_counter()
    alone, alone_rebuilds = [], []
    for c in cfgs[:a.alone]:
        one = Simulation(c, device=a.device, solver_options=options, **SIM_OPTIONS)
        alone.append(one.run_all()[0])
        alone_rebuilds.append(one.solver.rebuilds)
    wp.synchronize_device(a.device)
    per_case = (time.perf_counter() - t0) / a.alone
    results, t_batch, timings = largest
    pairs = [(b, s) for b, s in zip(results, alone) if not isinstance(b, Exception) and not isinstance(s, Exception)]
    same_fate = all(isinstance(b, Exception) == isinstance(s, Exception) for b, s in zip(results, alone))
    diff = max([float(np.nanmax(np.abs(b.fields["x"] - s.fields["x"]))) for b, s in pairs] or [float("nan")])
    print(f"alone: {sum(isinstance(s, Exception) for s in alone)} of {a.alone} failed; "
          f"batched worlds failed as their cases alone: {same_fate}")
    steps = cfgs[0]["solver"]["duration"] / cfgs[0]["solver"]["dt"]
    n_case = np.mean([r.n_particles for r in alone if not isinstance(r, Exception)] or [float("nan")])
    print(f"alone cases={a.alone} mean wall={per_case:.3f} s per case "
          f"particle_steps_per_s={n_case * steps / per_case:.3e} list_rebuilds={np.mean(alone_rebuilds):.0f}")
    print(f"case by case, {n_max} cases: {per_case * n_max:.2f} s (mean of {a.alone} run alone, times {n_max})")
    print(f"batched, {n_max} worlds:     {t_batch:.2f} s")
    print(f"speed-up: {per_case * n_max / t_batch:.1f}x   "
          f"max |x_batch - x_alone| over {len(pairs)} cases = {diff:.2e} m")
    print("worlds particles steps wall_s particle_steps_per_s speedup_vs_alone failed")
    for w, n, s, wall, rate, bad in rows:
        print(f"{w} {n} {s} {wall:.3f} {rate:.3e} {per_case * w / wall:.2f} {bad}")


if __name__ == "__main__":
    main()
