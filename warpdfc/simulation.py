"""`Simulation`: one case from config to `CaseResult` — the scene, the model, the stop time,
snapshots at ``k * output.interval``, the run-time guard, and the scene's metrics.

Public entry points used by the runner and the CLI: `run_case`, `bench`, `resolve_device`.
"""
from __future__ import annotations

import math
import threading
import time as _time
from typing import Callable, Optional

import numpy as np
import warp as wp

from . import kernels_insertion as ki
from . import kernels_reduce as kr
from . import scenes
from .deferred import DeferredWork, HostChunk
from .errors import CaseFailure
from .model import build as build_model, upload_walls
from .result import CaseResult, Quantity
from .scene import ClearanceQuery, SceneSetup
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
        #: clearance queries of the current stop answered ahead, in one launch with the other
        #: worlds' (`SceneSetup.event_queries`): [(query, lift)], in the order the event asks
        self._answers: list = []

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
    def chunk_key(self) -> tuple:
        """What a scene keys its per-chunk host caches on: it changes whenever the host copies
        may (the solver stepped), also for work that runs deferred (`later`)."""
        return self.sim.chunk_key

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

    def energy_ledger(self) -> np.ndarray:
        """Per-particle energy bookkeeping (dissipated, stored elastic, supplied by moving
        walls), J, (n, 3) float64; needs the engine's energy bookkeeping."""
        if not self.model.features.energy:
            raise RuntimeError("this simulation keeps no per-particle energy bookkeeping")
        return self.sim.host("energy")[self.particles].astype(np.float64)

    def masses(self) -> np.ndarray:
        return self.model.mass_np[self.particles]

    def active_mask(self) -> np.ndarray:
        if self.model.features.insertion:
            return self.sim.host("active")[self.particles].astype(bool)
        return np.ones(self.n_particles, bool)

    def energies(self) -> dict:
        """Kinetic, gravitational (relative to the origin along g), stored elastic, dissipated
        and wall-supplied energy over the active particles, J (summed on the device for all
        worlds at once: `Simulation.world_table`)."""
        row = self.sim.world_table()[self.index]
        out = {"kinetic": float(row[kr.KINETIC]), "gravitational": float(row[kr.GRAVITATIONAL])}
        if self.model.features.energy:
            out.update(dissipated=float(row[kr.DISSIPATED]), stored=float(row[kr.STORED]),
                       supplied=float(row[kr.SUPPLIED]))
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
        self.sim._written_worlds.add(self.index)
        self.solver.request_rebuild()

    def clearance_lift(self, new, r_new, gap: float, reach: float, *, lower: bool = False) -> float:
        """How far up (m) spheres about to be inserted at centres `new` (m, (k, 3); aggregate
        radii `r_new`) must go so that none comes closer to an active particle of this world
        (aggregate radius r) than ``r_new + r + gap``, the closest pair then at that distance;
        >= 0 unless `lower`, which also brings them down onto what is under them (a negative
        lift) when nothing is that close. Active particles lower than `reach` below the lowest
        new one are left out; 0 when no pair is within reach. On the device, for the state as
        it stands now (this world's host writes are sent first). A query the scene announced
        for this stop (`SceneSetup.event_queries`) was answered ahead, with every world's, and
        that answer is returned if nothing of this world was written since."""
        return self.clearance(ClearanceQuery(np.asarray(new, np.float64), np.asarray(r_new, np.float64), float(gap),
                                             float(reach), bool(lower)))

    def clearance(self, query: ClearanceQuery) -> float:
        """`clearance_lift` of a `ClearanceQuery` (what a scene announces in `event_queries`)."""
        if self._answers:
            ahead, lift = self._answers.pop(0)
            if ahead == query and self.index not in self.sim._written_worlds:
                return lift
            self._answers = []  # the event asks otherwise than it announced: ask afresh
        return self.sim._clearance_lifts([(self, query)])[0]

    def later(self, work: Callable, reads=()) -> None:
        """Run ``work(world)`` on the host state of now, possibly while the device runs the
        next steps (`warpdfc.deferred`): for a scene's own bookkeeping that only reads host
        views (``positions``, ``active_mask``, ``time``...) and changes none of the state or
        walls. It runs before this world's next event or snapshot. `reads`: state arrays it
        reads beyond ``x`` and ``active``."""
        self.sim.deferred.add(self, work, "events", reads, nested=True)

    def set_wall_velocity(self, index: int, velocity) -> None:
        """From now on move wall `index` with `velocity` (m/s), continuing from where it is."""
        self.set_wall_motion(index, self.wall_position(index), velocity)

    def set_wall_motion(self, index: int, position, velocity) -> None:
        """Put wall `index`'s origin at `position` (m) now and move it with `velocity` (m/s)."""
        self.sim._not_deferred("move a wall")
        spec = self.model.wall_specs[self.index][index]
        spec.velocity = np.asarray(velocity, float).copy()
        spec.origin = np.asarray(position, float) - spec.velocity * self.time
        self.sim.walls_changed(self.index)
        # the near-wall masks hold for the walls' motion since the last build: a wall that jumps
        # or changes speed needs new ones
        self.solver.request_rebuild()

    def wall_position(self, index: int) -> np.ndarray:
        """Where wall `index`'s origin is now, m."""
        return self.model.wall_specs[self.index][index].position_at(self.time)

    # -- guard ----------------------------------------------------------------------------
    def check(self) -> None:
        """Stop the case (CaseFailure) on NaN/Inf, runaway speed, lost particles, or a
        neighbour list or history that overflowed; reads this world's row of the device-side
        table (`Simulation.world_table`), so checking every world costs one copy."""
        step = self.steps
        row = self.sim.world_table()[self.index]
        if row[kr.NONFINITE] > 0:
            raise CaseFailure("NaN or Inf in positions or velocities: the step is unstable; lower solver.dt or solver.safety", step)
        speed = float(row[kr.MAX_SPEED])
        if speed > RUNAWAY_SPEED:
            raise CaseFailure(f"runaway velocity {speed:.3g} m/s > {RUNAWAY_SPEED} m/s: unstable step or overlaps", step)
        if row[kr.OUTSIDE] > 0:
            lo, hi = self.setup.bounds
            raise CaseFailure(f"{int(row[kr.OUTSIDE])} particle(s) left the domain {np.round(lo, 4).tolist()}.."
                              f"{np.round(hi, 4).tolist()} m", step)
        if row[kr.STALE]:
            raise CaseFailure("particles moved more than half the neighbour skin within the "
                              f"{self.solver.window} steps a list rebuild may take (faster than "
                              f"{self.solver.skin / 4 / (self.solver.window * self.dt):.3g} m/s); "
                              "lower solver.dt", step)
        if row[kr.NEIGHBOUR_OVERFLOW]:
            raise CaseFailure(
                f"a particle had {int(row[kr.NEIGHBOUR_OVERFLOW])} neighbours, more than the "
                f"{self.state.neighbours.shape[0]} its list holds (the packing compacted far beyond its start)", step)
        if self.model.features.history and row[kr.HISTORY_OVERFLOW]:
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
        solver_options: keyword arguments for the `Solver` (``use_graph``; for tests and
            benchmarks).
        defer_host_work: run snapshots and the scenes' bookkeeping (`World.later`) while the
            device runs the next steps (`warpdfc.deferred`) rather than at their stop, with the
            same values. None: on CUDA, where the device would otherwise wait for that host work
            (on the CPU the host runs the steps itself, so nothing overlaps).
        deferred_threaded: run that work on a worker thread, or (False) in turn on the main
            thread between chunk launches (`warpdfc.deferred`). None: threaded on CUDA.

    All worlds take the smallest of their time steps, so a world's result equals the same case
    run alone with that ``solver.dt``. With one config, the `World` API is also available on
    the simulation itself (``sim.positions()``, ``sim.check()``, ...).
    """

    def __init__(self, config, *, device: str = "cpu", setup=None, solver_options: Optional[dict] = None,
                 defer_host_work: Optional[bool] = None, deferred_threaded: Optional[bool] = None):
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
        self.device_is_cuda = wp.get_device(device).is_cuda
        # while deferred work runs (in its thread): the host copies of its stop (`_frozen`)
        self._local = threading.local()
        self.deferred = DeferredWork(
            self, enabled=self.device_is_cuda if defer_host_work is None else defer_host_work,
            threaded=self.device_is_cuda if deferred_threaded is None else deferred_threaded)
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
                                 min_neighbours=max(s.max_neighbours or 0 for s in setups), **(solver_options or {}))
        self.worlds, start = [], 0
        for k, (c, s) in enumerate(zip(configs, setups)):
            self.worlds.append(World(self, k, c, s, slice(start, start + s.n_particles)))
            start += s.n_particles
        self._walls_dirty: set = set()
        self._written_worlds: set = set()  # worlds with host writes not sent yet
        self._radius64 = None  # aggregate radii in float64 on the device, made at the first clearance query
        self._query = None  # (host buffer, device buffer, recorded launch, positions it reads): `_make_query`
        self._widest_world = max(w.n_particles for w in self.worlds)  # a query's threads per world
        self._pending: dict = {}  # state array -> [(rows, values)] written by the host, not yet sent
        # what the per-world table needs beyond the state, in float64 as the host had it
        w64 = lambda a: wp.array(np.ascontiguousarray(a, np.float64), dtype=wp.vec3d, device=device)  # noqa: E731
        self._table_inputs = dict(
            mass=wp.array(self.model.mass_np, dtype=wp.float64, device=device),
            inertia=wp.array(self.model.inertia_np, dtype=wp.float64, device=device),
            gravity=w64([w._gravity for w in self.worlds]),
            lo=w64([np.broadcast_to(np.asarray(w.setup.bounds[0], float), 3) for w in self.worlds]),
            hi=w64([np.broadcast_to(np.asarray(w.setup.bounds[1], float), 3) for w in self.worlds]),
        )
        self._table = wp.zeros((len(self.worlds), kr.COLUMNS), dtype=wp.float64, device=device)
        f = self.model.features
        self._sums = kr.world_sums_kernel(spin=f.spin, insertion=f.insertion, energy=f.energy)
        #: host seconds per phase of `run_all` (advance: launching the steps, including the
        #: device syncs of the list-rebuild flag, less deferred work run meanwhile; table:
        #: guard and energy sums; check, snapshot, events: the host work that follows, deferred
        #: or not; hidden: the deferred part of snapshot and events that ran while the device
        #: was busy; prepare: host writes, wall uploads and deferred copies before the steps;
        #: results: the scenes' final metrics and the results; run: all of `run_all`), for
        #: benchmarks
        self.timings = dict.fromkeys(("advance", "table", "check", "snapshot", "events", "hidden", "prepare",
                                      "results", "run"), 0.0)

    # -- shared host access ---------------------------------------------------------------
    @property
    def _frozen(self) -> Optional[HostChunk]:
        """The host copies that deferred work running in this thread reads, or None."""
        return getattr(self._local, "frozen", None)

    @property
    def time(self) -> float:
        return self.solver.time if self._frozen is None else self._frozen.time

    @property
    def steps(self) -> int:
        return self.solver.steps if self._frozen is None else self._frozen.steps

    @property
    def chunk_key(self) -> tuple:
        """(simulation, solver version) of the host copies the host views read now."""
        return id(self), self.solver.version if self._frozen is None else self._frozen.version

    def _cache(self) -> dict:
        """Host copies of this chunk of steps (emptied whenever the solver steps)."""
        if self._host_cache.get("_epoch") != self.solver.version:
            self._host_cache = {"_epoch": self.solver.version}
        return self._host_cache

    def host(self, name: str) -> np.ndarray:
        """A host copy of state array `name`, made once per chunk of steps for all worlds."""
        if self._frozen is not None:
            return self._frozen_entry(name)
        cache = self._cache()
        if name not in cache:
            if name in self._pending:
                self._flush_writes()
            cache[name] = getattr(self.state, name).numpy()
        return cache[name]

    def world_table(self) -> np.ndarray:
        """Per-world energies, counts, largest speed and solver flags, (W, COLUMNS) float64
        (columns in `warpdfc.kernels_reduce`): two launches over all particles and one copy,
        made once per chunk of steps (or after a host write)."""
        if self._frozen is not None:
            return self._frozen_entry("_table")
        cache = self._cache()
        if "_table" not in cache:
            t0 = _time.perf_counter()
            self._flush_writes()
            m, s, a = self.model, self.state, self._table_inputs
            self._table.zero_()
            wp.launch(self._sums, dim=m.n_particles, device=self.device,
                      inputs=[s.x, s.v, s.w, s.active, m.world, a["mass"], a["inertia"], a["gravity"], a["lo"], a["hi"],
                              s.energy, self._table])
            wp.launch(kr.world_flags_kernel, dim=m.n_worlds, device=self.device,
                      inputs=[s.stale, s.neighbour_overflow, s.overflow, self._table])
            cache["_table"] = self._table.numpy()
            self.timings["table"] += _time.perf_counter() - t0
        return cache["_table"]

    def _frozen_entry(self, name: str) -> np.ndarray:
        try:
            return self._frozen.cache[name]
        except KeyError:
            raise RuntimeError(f"deferred host work read {name!r}, which it did not declare (World.later reads=, "
                               "SceneSetup.measure_reads)") from None

    def _clearance_lifts(self, queries: list) -> list[float]:
        """The lifts of (world, `ClearanceQuery`) pairs (`World.clearance_lift`), in one launch,
        one copy each way and one wait, whatever their number."""
        self._not_deferred("query the device")
        out = [0.0] * len(queries)
        live = [(k, world, q) for k, (world, q) in enumerate(queries) if len(q.new)]
        if not live:
            return out
        if any(world.index in self._written_worlds for _, world, _ in live):
            self._flush_writes()
        n_q = len(live)
        starts = n_q + np.cumsum([0] + [ki.SPHERES + 4 * len(q.new) for _, _, q in live])
        size = int(starts[-1])
        if self._query is None or self._query[0].shape[0] < size or self._query[3] is not self.state.x:
            self._make_query(size)
        host, dev, launch, _ = self._query
        buf = host.numpy()
        buf[:n_q] = starts[:-1]
        for (_, world, q), b in zip(live, starts[:-1]):
            buf[b:b + ki.SPHERES] = (-np.inf, 0.0, world.particles.start, world.n_particles, len(q.new), q.gap,
                                     float(q.new[:, 2].min()) - q.reach)
            buf[b + ki.SPHERES:b + ki.SPHERES + 4 * len(q.new)].reshape(-1, 4)[:] = np.column_stack([q.new, q.r_new])
        if dev is not host:
            wp.copy(dev, host, count=size)
        launch.set_dim((n_q, self._widest_world))
        launch.launch()
        if dev is not host:
            wp.copy(host, dev, count=size)
            wp.synchronize_stream(wp.get_stream(self.device))
        for (k, _, q), b in zip(live, starts[:-1]):
            lift, pairs = buf[b + ki.LIFT], buf[b + ki.PAIRS]
            out[k] = 0.0 if pairs == 0 else (float(lift) if q.lower else max(0.0, float(lift)))
        return out

    def answer_ahead(self, worlds: list, t: float) -> None:
        """Answer the clearance queries that `worlds`' events at time `t` will make
        (`SceneSetup.event_queries`), all in one launch; each world's event then takes its
        answers in turn (`World.clearance_lift`). Its state is not changed."""
        asked = []
        for world in worlds:
            world._answers = []
            ask = world.setup.event_queries
            if ask is not None and world.failure is None:
                asked += [(world, q) for q in ask(world, t)]
        if asked:
            for (world, q), lift in zip(asked, self._clearance_lifts(asked)):
                world._answers.append((q, lift))

    def _make_query(self, size: int) -> None:
        """The buffers and the recorded launch of clearance queries of up to `size` values
        (pinned host memory and a device copy on CUDA; one host array on the CPU)."""
        if self._radius64 is None:  # the hosts' radii in float64 (the model's are float32)
            self._radius64 = wp.array(np.concatenate([w.setup.aggregate_radius for w in self.worlds]).astype(np.float64),
                                      dtype=wp.float64, device=self.device)
        size = max(size, 2 * (self._query[0].shape[0] if self._query is not None else 256))
        host = wp.empty(size, dtype=wp.float64, device="cpu", pinned=self.device_is_cuda)
        dev = wp.empty(size, dtype=wp.float64, device=self.device) if self.device_is_cuda else host
        s = self.state
        launch = wp.launch(ki.clearance_kernel, dim=(1, self._widest_world), device=self.device,
                           inputs=[s.x, self._radius64, s.active, dev], record_cmd=True)
        self._query = (host, dev, launch, s.x)

    def _not_deferred(self, what: str) -> None:
        if self._frozen is not None:  # it may run while later steps are in flight
            raise RuntimeError(f"deferred host work (World.later, snapshots) must not {what}")

    def write(self, name: str, index, values) -> None:
        """Set ``state.<name>[index] = values`` (between chunks of steps). A host copy made this
        chunk is updated at once; the device gets the writes of all worlds together, only the
        rows written, in one launch per array before the next step or device-side sum."""
        self._not_deferred("write the state")
        arr = getattr(self.state, name)
        idx = np.arange(arr.shape[0])[index] if isinstance(index, slice) else np.asarray(index, np.int64).ravel()
        if len(idx) == 0:
            return
        length = wp.types.type_size(arr.dtype)
        scalar = wp.dtype_to_numpy(getattr(arr.dtype, "_wp_scalar_type_", arr.dtype))
        vals = np.ascontiguousarray(np.broadcast_to(values, (len(idx),) + ((length,) if length > 1 else ())), scalar)
        self._pending.setdefault(name, []).append((idx, vals))
        cache = self._cache()
        if name in cache:
            cache[name][idx] = vals
        cache.pop("_table", None)

    def _flush_writes(self) -> None:
        for name, parts in self._pending.items():
            idx = np.concatenate([p[0] for p in parts])
            vals = np.concatenate([p[1] for p in parts])
            if len(parts) > 1:  # a row written twice keeps its last value (no race in the scatter)
                _, last = np.unique(idx[::-1], return_index=True)
                keep = len(idx) - 1 - last
                idx, vals = idx[keep], vals[keep]
            arr = getattr(self.state, name)
            wp.launch(kr.scatter_kernel, dim=len(idx), device=self.device,
                      inputs=[wp.array(idx.astype(np.int32), dtype=wp.int32, device=self.device),
                              wp.array(vals, dtype=arr.dtype, device=self.device), arr])
        self._pending = {}
        self._written_worlds.clear()

    def walls_changed(self, world: int) -> None:
        """World `world` changed a wall's motion on the host: upload its walls (with every
        other world's changes) once, before the next step."""
        self._walls_dirty.add(world)

    def advance(self, n_steps: int) -> None:
        t0 = _time.perf_counter()
        for world, failure in self.deferred.take_failures():
            self._retire(world, failure)
        self.deferred.seal()
        self._flush_writes()
        if self._walls_dirty:
            upload_walls(self.model, sorted(self._walls_dirty))
            self._walls_dirty.clear()
        self.timings["prepare"] += _time.perf_counter() - t0
        t0, in_turn0 = _time.perf_counter(), self.deferred.in_turn
        in_turn = len(self.deferred) and not self.deferred.on_worker
        self.deferred.resume()
        self.solver.advance(n_steps, while_busy=self.deferred.while_busy if in_turn else None)
        if in_turn:  # the last chunk still runs
            self.deferred.while_busy(self.solver.busy)
        self.deferred.pause()
        # deferred work run here, in turn, is not time spent advancing
        self.timings["advance"] += _time.perf_counter() - t0 - (self.deferred.in_turn - in_turn0)

    def __getattr__(self, name):  # a single-world simulation speaks for its world
        worlds = self.__dict__.get("worlds")
        if worlds is not None and len(worlds) == 1 and hasattr(World, name):
            return getattr(worlds[0], name)
        raise AttributeError(name)

    # -- failures of one world in a batch --------------------------------------------------
    def _world_failed(self, world: World, failure: CaseFailure) -> None:
        """A scene or the guard stopped `world`: alone, the run stops; in a batch, the world."""
        if len(self.worlds) == 1:
            raise failure
        self._retire(world, failure)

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
        self._written_worlds.add(world.index)
        self.write("x", sl, park)
        self.write("v", sl, 0.0)
        if self.model.features.spin:
            self.write("w", sl, 0.0)
        g = self.model.gravity.numpy()
        g[world.index] = 0.0
        self.model.gravity.assign(g)
        self.solver.request_rebuild()

    def _check_all(self) -> None:
        t0 = _time.perf_counter()
        for world in self.worlds:
            if world.failure is None:
                try:
                    world.check()
                except CaseFailure as failure:
                    self._world_failed(world, failure)
        self.timings["check"] += _time.perf_counter() - t0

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
        timings = self.timings

        deferred = self.deferred

        def run_events(worlds, t):
            for world in worlds:
                deferred.drain(world)  # its bookkeeping comes first
            t0 = _time.perf_counter()
            self.answer_ahead(worlds, t)  # every world's clearance queries in one launch
            timings["events"] += _time.perf_counter() - t0
            for world in worlds:
                t0 = _time.perf_counter()
                if world.failure is None:
                    try:
                        world.setup.on_event(world, t)
                    except CaseFailure as failure:  # a scene stopped its case
                        self._world_failed(world, failure)
                world._answers = []  # answers not taken do not outlive their stop
                timings["events"] += _time.perf_counter() - t0

        # what a snapshot reads: the output fields, the scene's own reads and the energy table
        reads = {"_table"} | {FIELDS[name][0] for w in self.worlds for name in w.fields}
        reads |= {name for w in self.worlds for name in w.setup.measure_reads}

        def snapshot():
            for world in self.worlds:
                deferred.add(world, World.snapshot, "snapshot", reads)

        snapshots = set(snapshot_steps[1:])
        with wp.ScopedDevice(self.device):
            deferred.open()
            try:
                step = 0
                run_events(events.get(0, []), 0.0)
                snapshot()
                stops = sorted(snapshots | set(events) | {total})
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
                    run_events(events.get(stop, []), stop * dt)
                    if stop in snapshots:
                        snapshot()
                deferred.drain()
            finally:
                deferred.close()  # stops its worker, adds its time to the timings
            timings["hidden"] += deferred.hidden
            wp.synchronize_device(self.device)
        t0 = _time.perf_counter()
        wall = (t0 - start) / len(self.worlds)
        out = [w.failure if w.failure is not None else w.result(wall) for w in self.worlds]
        timings["results"] += _time.perf_counter() - t0
        timings["run"] += _time.perf_counter() - start
        return out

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
        sim.check()
    rate = float(np.median(rates))
    log(f"bench: device={device} particles={particles} steps={steps} dt={sim.dt:.3g} s "
        f"repeats={[f'{r:.3g}' for r in rates]}")
    return rate
