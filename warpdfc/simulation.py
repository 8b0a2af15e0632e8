"""`Simulation`: one case from config to `CaseResult` — the scene, the model, the stop time,
snapshots at ``k * output.interval``, the run-time guard, and the scene's metrics.

Public entry points used by the runner and the CLI: `run_case`, `bench`, `resolve_device`.
"""
from __future__ import annotations

import math
import time as _time
from typing import Callable, Optional

import numpy as np
import warp as wp

from . import scenes
from .errors import CaseFailure
from .model import build as build_model, upload_walls
from .result import CaseResult, Quantity
from .scene import SceneSetup
from .solver import CHUNK, Solver
from .timestep import choose_dt

#: Per-particle output fields: name -> (state attribute, units, long_name).
FIELDS = {
    "x": ("x", "m", "particle centre position"),
    "v": ("v", "m s-1", "particle velocity"),
    "w": ("w", "s-1", "particle spin (angular velocity)"),
    "f": ("force", "N", "contact force on the particle"),
    "q": ("q", "1", "particle orientation quaternion (x, y, z, w)"),
}
#: Steps between run-time guard checks at most (NaN, runaway speed, lost particles).
GUARD_STEPS = 2000
#: Speed (m/s) above which a particle is taken as runaway; far above any printing process.
RUNAWAY_SPEED = 50.0


def resolve_device(name: str = "auto") -> str:
    """``auto`` -> ``cuda:0`` when a CUDA device is available, else ``cpu``."""
    wp.config.log_level = 30  # warnings only: no banner, no per-module load lines on stdout
    wp.init()
    if name in (None, "auto"):
        return "cuda:0" if wp.is_cuda_available() else "cpu"
    if name == "cuda":
        name = "cuda:0"
    wp.get_device(name)  # raises for an unknown device
    return name


class World:
    """One case (world) of a `Simulation`: its config, scene and particle slice, and the host
    API that scenes use (positions, insertion, wall motion, energies). Every array it returns
    holds this world's particles only.

    Attributes:
        index: world index. config: resolved case config. setup: its `SceneSetup`.
        particles: slice of this world's particles in the model's arrays.
        failure: the `CaseFailure` that stopped this world, or None.
    """

    def __init__(self, sim: "Simulation", index: int, config: dict, setup: SceneSetup, particles: slice):
        self.sim, self.index, self.config, self.setup, self.particles = sim, index, config, setup, particles
        self.fields = list(config["output"]["fields"])
        self.failure: Optional[CaseFailure] = None
        self._gravity = np.asarray(config["solver"]["gravity"], float)
        self._e0 = None
        self._scale = 0.0
        self.store = {name: [] for name in self.fields}
        self.wall_origin, self.wall_velocity = [], []  # per snapshot: (W, 3) m and m/s
        self.series: dict = {}

    # engine views shared by all worlds
    @property
    def model(self):
        return self.sim.model

    @property
    def state(self):
        return self.sim.state

    @property
    def solver(self):
        return self.sim.solver

    @property
    def dt(self) -> float:
        return self.sim.dt

    @property
    def time(self) -> float:
        return self.sim.time

    @property
    def steps(self) -> int:
        return self.sim.steps

    @property
    def n_particles(self) -> int:
        return self.particles.stop - self.particles.start

    # -- host views of this world -------------------------------------------------------
    def positions(self) -> np.ndarray:
        """Centres, m, (n, 3) float64."""
        return self.sim.host("x")[self.particles]

    def velocities(self) -> np.ndarray:
        """Velocities, m/s, (n, 3)."""
        return self.sim.host("v")[self.particles].astype(np.float64)

    def spins(self) -> np.ndarray:
        """Spins, 1/s, (n, 3) (zeros without spin)."""
        if not self.model.features.spin:
            return np.zeros((self.n_particles, 3))
        return self.sim.host("w")[self.particles].astype(np.float64)

    def forces(self) -> np.ndarray:
        """Contact forces of the last step (pairs and walls), N, (n, 3)."""
        return self.sim.host("force")[self.particles].astype(np.float64)

    def masses(self) -> np.ndarray:
        return self.model.mass_np[self.particles]

    def active_mask(self) -> np.ndarray:
        if self.model.features.insertion:
            return self.sim.host("active")[self.particles].astype(bool)
        return np.ones(self.n_particles, bool)

    def energies(self) -> dict:
        """Kinetic, gravitational (relative to the origin along g), stored elastic, dissipated
        and wall-supplied energy over the active particles, J."""
        act = self.active_mask()
        m = self.masses()[act]
        v = self.velocities()[act]
        ek = 0.5 * float(np.sum(m * np.sum(v * v, 1)))
        if self.model.features.spin:
            w = self.spins()[act]
            ek += 0.5 * float(np.sum(self.model.inertia_np[self.particles][act] * np.sum(w * w, 1)))
        eg = -float(np.sum(m * (self.positions()[act] @ self._gravity)))
        out = {"kinetic": ek, "gravitational": eg}
        if self.model.features.energy:
            e = self.sim.host("energy")[self.particles]
            out.update(dissipated=float(e[:, 0].sum()), stored=float(e[:, 1].sum()), supplied=float(e[:, 2].sum()))
        return out

    def energy_residual(self) -> tuple[float, float]:
        """(residual, scale) of the energy balance ``E_kin + E_grav + stored + dissipated -
        supplied = const``; the residual is the time-discretisation error of the explicit
        scheme (zero in exact time), the scale the largest energy that moved."""
        e = self.energies()
        total = e["kinetic"] + e["gravitational"] + e.get("stored", 0.0) + e.get("dissipated", 0.0) - e.get("supplied", 0.0)
        if self._e0 is None:
            self._e0 = (total, e["gravitational"])
        self._scale = max(
            self._scale,
            e["kinetic"] + abs(e["gravitational"] - self._e0[1]) + abs(e.get("stored", 0.0)) + e.get("dissipated", 0.0),
        )
        return total - self._e0[0], self._scale

    # -- host-side changes by scenes (between chunks of steps) ------------------------------
    def activate(self, indices, x, v=None) -> None:
        """Insert this world's particles `indices` at centres `x` (m, (k, 3)), velocity `v` (m/s)."""
        idx = np.asarray(indices, int) + self.particles.start
        self.sim.write("x", idx, np.asarray(x, float))
        self.sim.write("v", idx, 0.0 if v is None else np.asarray(v, float))
        self.sim.write("active", idx, 1)
        self.solver.request_rebuild()

    def set_wall_velocity(self, index: int, velocity) -> None:
        """From now on move wall `index` with `velocity` (m/s), continuing from where it is."""
        self.set_wall_motion(index, self.wall_position(index), velocity)

    def set_wall_motion(self, index: int, position, velocity) -> None:
        """Put wall `index`'s origin at `position` (m) now and move it with `velocity` (m/s)."""
        spec = self.model.wall_specs[self.index][index]
        spec.velocity = np.asarray(velocity, float).copy()
        spec.origin = np.asarray(position, float) - spec.velocity * self.time
        upload_walls(self.model)
        # the near-wall masks hold for the walls' motion since the last build: a wall that jumps
        # or changes speed needs new ones
        self.solver.request_rebuild()

    def wall_position(self, index: int) -> np.ndarray:
        """Where wall `index`'s origin is now, m."""
        return self.model.wall_specs[self.index][index].position_at(self.time)

    # -- guard ----------------------------------------------------------------------------
    def check(self) -> None:
        """Stop the case (CaseFailure) on NaN/Inf, runaway speed, lost particles, or a
        neighbour list or history that overflowed; cheap enough for every few thousand steps."""
        step = self.steps
        act = self.active_mask()
        x = self.positions()[act]
        v = self.velocities()[act]
        if not (np.isfinite(x).all() and np.isfinite(v).all()):
            raise CaseFailure("NaN or Inf in positions or velocities: the step is unstable; lower solver.dt or solver.safety", step)
        speed = np.sqrt((v * v).sum(1)).max(initial=0.0)
        if speed > RUNAWAY_SPEED:
            raise CaseFailure(f"runaway velocity {speed:.3g} m/s > {RUNAWAY_SPEED} m/s: unstable step or overlaps", step)
        lo, hi = self.setup.bounds
        out = ((x < lo) | (x > hi)).any(1)
        if out.any():
            raise CaseFailure(f"{int(out.sum())} particle(s) left the domain {np.round(lo, 4).tolist()}..{np.round(hi, 4).tolist()} m", step)
        if self.solver.list_went_stale(self.index):
            raise CaseFailure("particles moved more than half the neighbour skin within one chunk of "
                              f"{CHUNK} steps (faster than {self.solver.skin / 4 / (CHUNK * self.dt):.3g} m/s); "
                              "lower solver.dt", step)
        if self.solver.neighbour_overflow(self.index):
            raise CaseFailure(
                f"a particle had {self.solver.neighbour_overflow(self.index)} neighbours, more than the "
                f"{self.state.neighbours.shape[0]} its list holds (the packing compacted far beyond its start)", step)
        if self.model.features.history and self.solver.history_overflow(self.index):
            raise CaseFailure(
                f"a particle had more {'contacts' if self.model.features.all_contacts else 'hard contacts'} "
                f"than its {self.state.hist_id.shape[0]} history slots; raise solver.history_slots", step)

    # -- output ---------------------------------------------------------------------------
    def snapshot(self) -> None:
        act = self.active_mask()
        specs = self.model.wall_specs[self.index]  # host side: W is small
        self.wall_origin.append(np.array([s.position_at(self.time) for s in specs], np.float64).reshape(-1, 3))
        self.wall_velocity.append(np.array([s.velocity for s in specs], np.float64).reshape(-1, 3))
        for name in self.fields:
            a = self.sim.host(FIELDS[name][0])[self.particles].astype(np.float64).reshape(self.n_particles, -1)
            a[~act] = np.nan
            self.store[name].append(a)
        residual, scale = self.energy_residual()
        e = self.energies()
        rows = {
            "kinetic_energy": (e["kinetic"], "J", "kinetic energy (translation and spin)"),
            "dissipated_energy": (e.get("dissipated", np.nan), "J", "energy dissipated by viscous stresses since t = 0"),
            "energy_residual": (residual / scale if scale > 0 else 0.0, "1",
                                "energy-balance residual over the largest energy moved (time-discretisation error)"),
            "active_particles": (float(act.sum()), "1", "number of inserted particles"),
        }
        if self.setup.measure is not None:
            rows.update(self.setup.measure(self))
        for k, (val, units, long_name) in rows.items():
            self.series.setdefault(k, ([], units, long_name))[0].append(float(val))

    def walls_record(self) -> dict:
        """`CaseResult.walls`: where the walls were at each snapshot, and what they are."""
        specs = self.model.wall_specs[self.index]
        if not specs:
            return {}
        return {
            "origin": np.stack(self.wall_origin), "velocity": np.stack(self.wall_velocity),
            "kind": [s.kind.name.lower() for s in specs],
            "axis": np.array([s.axis for s in specs], np.float64).reshape(-1, 3),
            "radius0": np.array([s.radius0 for s in specs], np.float64),
            "radius1": np.array([s.radius1 for s in specs], np.float64),
            "length": np.array([s.length for s in specs], np.float64),
            "half": np.array([s.half for s in specs], np.float64).reshape(-1, 3),
            "inside": np.array([bool(s.inside) for s in specs]),
            "open_top": np.array([bool(s.open_top) for s in specs]),
            "padding": np.array([s.padding for s in specs], np.float64),
        }

    def result(self, wall_time: float) -> CaseResult:
        metrics, err = {}, None
        if self.setup.finish is not None:
            metrics, err = self.setup.finish(self)
        if err is None:
            residual, scale = self.energy_residual()
            err = (abs(residual) / scale if scale > 0 else 0.0, "1",
                   "relative energy-balance residual at the end (time-discretisation error of the explicit scheme)")
        n_snap = len(next(iter(self.series.values()))[0])
        return CaseResult(
            times=np.arange(n_snap) * self.sim.interval,
            fields={k: np.stack(v) for k, v in self.store.items()},
            field_units={k: FIELDS[k][1:] for k in self.store},
            particle_data={
                "aggregate_radius": Quantity(self.setup.aggregate_radius.astype(np.float64), "m", "aggregate radius r"),
                "mortar_thickness": Quantity(self.setup.mortar_thickness.astype(np.float64), "m", "mortar layer thickness h"),
                "mass": Quantity(self.masses().astype(np.float64), "kg", "particle mass"),
            },
            series={k: Quantity(np.asarray(vals), u, ln) for k, (vals, u, ln) in self.series.items()},
            walls=self.walls_record(),
            metrics=metrics,
            error=float(err[0]),
            error_units=err[1],
            error_description=err[2],
            steps=self.sim.total_steps,
            dt=self.dt,
            n_particles=self.n_particles,
            wall_time=wall_time,
            device=str(self.sim.device),
        )


#: Solver settings that every world of one launch must share.
SHARED_KEYS = ("duration", "integrator", "history_slots", "viscous")


class Simulation:
    """One or more cases of the same scene kind on one device, stepped together: one launch per
    kernel for all worlds (per-world materials, walls and gravity; a grouped neighbour grid).

    Args:
        config: a validated, resolved case config, or a list of them (one world each); they
            must share ``solver.duration``, ``output.interval`` and the scene kind.
        setup: the `SceneSetup` (or list, one per config); built from the configs when None.
        device: Warp device name.

    All worlds take the smallest of their time steps, so a world's result equals the same case
    run alone with that ``solver.dt``. With one config, the `World` API is also available on
    the simulation itself (``sim.positions()``, ``sim.check()``, ...).
    """

    def __init__(self, config, *, device: str = "cpu", setup=None):
        configs = [config] if isinstance(config, dict) else list(config)
        setups = setup if isinstance(setup, (list, tuple)) else ([setup] if setup is not None else None)
        built_here = False
        if setups is None:
            setups = [scenes.build(c) for c in configs]
            built_here = True
        self.configs, self.device = configs, device
        first = configs[0]
        for c in configs[1:]:
            for key in SHARED_KEYS:
                if c["solver"].get(key) != first["solver"].get(key):
                    raise ValueError(f"worlds of one simulation must share solver.{key}")
            if c["output"]["interval"] != first["output"]["interval"] or c["scene"]["kind"] != first["scene"]["kind"]:
                raise ValueError("worlds of one simulation must share output.interval and scene.kind")
        sol = first["solver"]
        # each world's step: the one its pre-run checks saw (`scenes.step_traits`), or for a
        # setup handed in, from that setup's own walls, spin and radii
        self.dt = min(choose_dt(c, **(scenes.step_traits(c) if built_here else
                                      {"walls": bool(s.walls), "spin": s.needs.spin,
                                       "aggregate_radius": float(np.min(s.aggregate_radius))}))
                      for c, s in zip(configs, setups))
        self.duration = float(sol["duration"])
        self.interval = float(first["output"]["interval"])
        self.total_steps = int(round(self.duration / self.dt))
        self._host_cache: dict = {}
        with wp.ScopedDevice(device):
            self.model, self.state = build_model(
                setups,
                [c["material"] for c in configs],
                [c["solver"]["gravity"] for c in configs],
                self.dt,
                history_slots=None if sol.get("history_slots", "auto") == "auto" else int(sol["history_slots"]),
                device=device,
                integrator=sol.get("integrator", "symplectic_euler"),
                viscous=sol.get("viscous", "explicit"),
            )
            extent = np.max([_extent(s) for s in setups], axis=0)
            self.solver = Solver(self.model, self.state, extent=extent,
                                 min_neighbours=max(s.max_neighbours or 0 for s in setups))
        self.worlds, start = [], 0
        for k, (c, s) in enumerate(zip(configs, setups)):
            self.worlds.append(World(self, k, c, s, slice(start, start + s.n_particles)))
            start += s.n_particles

    # -- shared host access ---------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.solver.time

    @property
    def steps(self) -> int:
        return self.solver.steps

    def host(self, name: str) -> np.ndarray:
        """A host copy of state array `name`, made once per chunk of steps for all worlds."""
        epoch = self.solver.version
        if self._host_cache.get("_epoch") != epoch:
            self._host_cache = {"_epoch": epoch}
        if name not in self._host_cache:
            self._host_cache[name] = getattr(self.state, name).numpy()
        return self._host_cache[name]

    def write(self, name: str, index, values) -> None:
        """Set ``state.<name>[index] = values`` on the device (between chunks of steps)."""
        a = self.host(name).copy()
        a[index] = values
        getattr(self.state, name).assign(a)
        self._host_cache.pop(name, None)

    def advance(self, n_steps: int) -> None:
        self.solver.advance(n_steps)

    def __getattr__(self, name):  # a single-world simulation speaks for its world
        worlds = self.__dict__.get("worlds")
        if worlds is not None and len(worlds) == 1 and hasattr(World, name):
            return getattr(worlds[0], name)
        raise AttributeError(name)

    # -- failures of one world in a batch --------------------------------------------------
    def _retire(self, world: World, failure: CaseFailure) -> None:
        """Stop a failed world without disturbing the others: its particles are parked far
        away, spread out, at rest and without gravity."""
        world.failure = failure
        sl = world.particles
        n = world.n_particles
        spacing = 4.0 * self.model.max_outer_radius
        park = np.zeros((n, 3))
        park[:, 0] = np.arange(n) * spacing
        park[:, 1] = 1.0e3 * (world.index + 1)
        park[:, 2] = -1.0e3
        self.write("x", sl, park)
        self.write("v", sl, 0.0)
        if self.model.features.spin:
            self.write("w", sl, 0.0)
        g = self.model.gravity.numpy()
        g[world.index] = 0.0
        self.model.gravity.assign(g)
        self.solver.request_rebuild()

    def _check_all(self) -> None:
        for world in self.worlds:
            if world.failure is None:
                try:
                    world.check()
                except CaseFailure as failure:
                    if len(self.worlds) == 1:
                        raise
                    self._retire(world, failure)

    # -- run ------------------------------------------------------------------------------
    def run_all(self, progress: Optional[Callable[[float, int], None]] = None) -> list:
        """Run every world to the end; a `CaseResult` per world, or its `CaseFailure`."""
        dt = self.dt
        total = self.total_steps
        per_snapshot = self.interval / dt
        snapshot_steps = [int(round(k * per_snapshot)) for k in range(int(math.floor(self.duration / self.interval + 1e-9)) + 1)]
        events: dict = {}
        for world in self.worlds:
            for t in world.setup.events:
                if 0 <= t < self.duration and world.setup.on_event is not None:
                    events.setdefault(int(math.ceil(t / dt - 1e-9)), []).append(world)
        start = _time.perf_counter()
        live = lambda: [w for w in self.worlds if w.failure is None]  # noqa: E731
        with wp.ScopedDevice(self.device):
            step = 0
            for world in events.get(0, []):
                world.setup.on_event(world, 0.0)
            for world in self.worlds:
                world.snapshot()
            stops = sorted(set(snapshot_steps[1:] + list(events) + [total]))
            for stop in stops:
                while step < stop and live():
                    n = min(stop - step, GUARD_STEPS)
                    self.advance(n)
                    step += n
                    if step < stop:
                        self._check_all()
                    if progress is not None:
                        progress(step * dt, step)
                if not live():
                    break
                self._check_all()
                for world in events.get(stop, []):
                    if world.failure is None:
                        world.setup.on_event(world, stop * dt)
                if stop in snapshot_steps[1:]:
                    for world in live():
                        world.snapshot()
            wp.synchronize_device(self.device)
        wall = (_time.perf_counter() - start) / len(self.worlds)
        return [w.failure if w.failure is not None else w.result(wall) for w in self.worlds]

    def run(self, progress: Optional[Callable[[float, int], None]] = None) -> CaseResult:
        """Run a single-world simulation; raises its `CaseFailure`."""
        if len(self.worlds) != 1:
            raise ValueError("run() is for one world; use run_all()")
        out = self.run_all(progress)[0]
        if isinstance(out, CaseFailure):
            raise out
        return out


def _extent(setup: SceneSetup) -> np.ndarray:
    lo, hi = setup.bounds
    span = np.ptp(setup.x, 0)
    return np.where(np.isfinite(hi - lo), np.minimum(hi - lo, span * 3 + 1e-9), span)


def run_case(config: dict, *, device: str = "cpu", progress=None) -> CaseResult:
    """Run one validated case config on `device`."""
    device = resolve_device(device)
    return Simulation(config, device=device).run(progress)


def run_batch(configs: list, *, device: str = "cpu", progress=None) -> list:
    """Run several validated case configs of one scene kind as one multi-world simulation; a
    `CaseResult` or `CaseFailure` per config, in order."""
    device = resolve_device(device)
    return Simulation(configs, device=device).run_all(progress)


def bench_config(particles: int) -> dict:
    """The dense-bed benchmark case (``bed`` scene) as a resolved config."""
    from .config import validate_config

    return validate_config({
        "name": "bench",
        "scene": {"kind": "bed", "particles": int(particles)},
        "solver": {"duration": 1.0},
        "output": {"interval": 1.0, "fields": []},
    })


def bench(device: str = "auto", particles: int = 32000, steps: int = 200, *, warmup: int = 50, repeats: int = 3,
          log=print) -> float:
    """Dense-bed throughput, particle-steps/s: settle `warmup` steps (includes compilation),
    then time `steps` steps `repeats` times with the device synchronised; the median."""
    device = resolve_device(device)
    sim = Simulation(bench_config(particles), device=device)
    with wp.ScopedDevice(device):
        sim.advance(warmup)
        wp.synchronize_device(device)
        rates = []
        for _ in range(repeats):
            t0 = _time.perf_counter()
            sim.advance(steps)
            wp.synchronize_device(device)
            rates.append(particles * steps / (_time.perf_counter() - t0))
        sim.check()
    rate = float(np.median(rates))
    log(f"bench: device={device} particles={particles} steps={steps} dt={sim.dt:.3g} s "
        f"repeats={[f'{r:.3g}' for r in rates]}")
    return rate
