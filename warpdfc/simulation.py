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


class Simulation:
    """One case on one device.

    Args:
        config: validated, resolved case config.
        setup: the scene's `SceneSetup` (built from `config` when None).
        device: Warp device name.
    """

    def __init__(self, config: dict, *, device: str = "cpu", setup: Optional[SceneSetup] = None):
        self.config = config
        self.device = device
        self.setup = setup if setup is not None else scenes.build(config)
        sol = config["solver"]
        self.dt = choose_dt(config, walls=bool(self.setup.walls))
        self.duration = float(sol["duration"])
        self.interval = float(config["output"]["interval"])
        self.fields = list(config["output"]["fields"])
        with wp.ScopedDevice(device):
            self.model, self.state = build_model(
                [self.setup],
                [config["material"]],
                [sol["gravity"]],
                self.dt,
                history_slots=int(sol.get("history_slots", 12)),
                device=device,
                integrator=sol.get("integrator", "symplectic_euler"),
            )
            lo, hi = self.setup.bounds
            x0 = self.setup.x
            extent = np.where(np.isfinite(hi - lo), np.minimum(hi - lo, np.ptp(x0, 0) * 3 + 1e-9), np.ptp(x0, 0))
            self.solver = Solver(self.model, self.state, extent=extent)
        self._gravity = np.asarray(sol["gravity"], float)
        self._e0 = None

    # -- host views ---------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.solver.time

    @property
    def steps(self) -> int:
        return self.solver.steps

    def positions(self) -> np.ndarray:
        return self.state.x.numpy()

    def velocities(self) -> np.ndarray:
        return self.state.v.numpy().astype(np.float64)

    def active_mask(self) -> np.ndarray:
        if self.model.features.insertion:
            return self.state.active.numpy().astype(bool)
        return np.ones(self.model.n_particles, bool)

    def energies(self) -> dict:
        """Kinetic, gravitational (relative to z = 0 along g), stored elastic, dissipated and
        wall-supplied energy over the active particles, J."""
        act = self.active_mask()
        m = self.model.mass_np[act]
        v = self.velocities()[act]
        ek = 0.5 * float(np.sum(m * np.sum(v * v, 1)))
        if self.model.features.spin:
            w = self.state.w.numpy().astype(np.float64)[act]
            ek += 0.5 * float(np.sum(self.model.inertia_np[act] * np.sum(w * w, 1)))
        eg = -float(np.sum(m * (self.positions()[act] @ self._gravity)))
        out = {"kinetic": ek, "gravitational": eg}
        if self.model.features.energy:
            e = self.state.energy.numpy()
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
            self._scale = 0.0
        self._scale = max(
            self._scale,
            e["kinetic"] + abs(e["gravitational"] - self._e0[1]) + abs(e.get("stored", 0.0)) + e.get("dissipated", 0.0),
        )
        return total - self._e0[0], self._scale

    # -- host-side changes by scenes (between chunks of steps) ------------------------------
    def activate(self, indices, x, v=None) -> None:
        """Insert particles `indices` at centres `x` (m, (k, 3)) with velocity `v` (m/s)."""
        idx = np.asarray(indices, int)
        pos = self.state.x.numpy()
        vel = self.state.v.numpy()
        act = self.state.active.numpy()
        pos[idx] = np.asarray(x, float)
        vel[idx] = 0.0 if v is None else np.asarray(v, float)
        act[idx] = 1
        self.state.x.assign(pos)
        self.state.v.assign(vel)
        self.state.active.assign(act)
        self.solver.request_rebuild()

    def set_wall_velocity(self, index: int, velocity, *, world: int = 0) -> None:
        """From now on move wall `index` with `velocity` (m/s), continuing from where it is."""
        self.model.wall_specs[world][index].retarget(self.time, velocity)
        upload_walls(self.model)
        self.solver.request_rebuild()  # the near-wall masks assumed the old motion

    def wall_position(self, index: int, *, world: int = 0) -> np.ndarray:
        """Where wall `index`'s origin is now, m."""
        return self.model.wall_specs[world][index].position_at(self.time)

    # -- guard ----------------------------------------------------------------------------
    def check(self) -> None:
        """Stop the case (CaseFailure) on NaN/Inf, runaway speed, lost particles or history
        overflow; cheap enough to run every few thousand steps."""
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
        if self.solver.list_went_stale():
            raise CaseFailure("particles moved more than half the neighbour skin within one chunk of "
                              f"{CHUNK} steps (faster than {self.solver.skin / 4 / (CHUNK * self.dt):.3g} m/s); "
                              "lower solver.dt", step)
        if self.solver.neighbour_overflow():
            raise CaseFailure(
                f"a particle had {self.solver.neighbour_overflow()} neighbours, more than the "
                f"{self.state.neighbours.shape[1]} its list holds (the packing compacted far beyond its start)", step)
        if self.model.features.history and self.solver.history_overflow():
            raise CaseFailure(
                f"a particle had more hard contacts than its {self.state.hist_id.shape[1]} history slots; "
                "raise solver.history_slots", step)

    # -- run ------------------------------------------------------------------------------
    def _snapshot(self, store: dict, series: dict) -> None:
        act = self.active_mask()
        for name in self.fields:
            attr = FIELDS[name][0]
            a = getattr(self.state, attr).numpy().astype(np.float64).reshape(self.model.n_particles, -1)
            a[~act] = np.nan
            store[name].append(a)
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
            series.setdefault(k, ([], units, long_name))[0].append(float(val))

    def run(self, progress: Optional[Callable[[float, int], None]] = None) -> CaseResult:
        dt = self.dt
        total = int(round(self.duration / dt))
        per_snapshot = self.interval / dt
        snapshot_steps = [int(round(k * per_snapshot)) for k in range(int(math.floor(self.duration / self.interval + 1e-9)) + 1)]
        event_steps = sorted({int(math.ceil(t / dt - 1e-9)) for t in self.setup.events if 0 <= t < self.duration})
        store = {name: [] for name in self.fields}
        series: dict = {}
        start = _time.perf_counter()
        with wp.ScopedDevice(self.device):
            step = 0
            if 0 in event_steps and self.setup.on_event is not None:
                self.setup.on_event(self, 0.0)
            self._snapshot(store, series)
            stops = sorted(set(snapshot_steps[1:] + event_steps + [total]))
            for stop in stops:
                while step < stop:
                    n = min(stop - step, GUARD_STEPS)
                    self.solver.advance(n)
                    step += n
                    if step < stop:
                        self.check()
                    if progress is not None:
                        progress(step * dt, step)
                self.check()
                if stop in event_steps and self.setup.on_event is not None:
                    self.setup.on_event(self, stop * dt)
                if stop in snapshot_steps[1:]:
                    self._snapshot(store, series)
            wp.synchronize_device(self.device)
        wall = _time.perf_counter() - start

        metrics, err = {}, None
        if self.setup.finish is not None:
            metrics, err = self.setup.finish(self)
        if err is None:
            residual, scale = self.energy_residual()
            err = (abs(residual) / scale if scale > 0 else 0.0, "1",
                   "relative energy-balance residual at the end (time-discretisation error of the explicit scheme)")
        n = self.model.n_particles
        times = np.arange(len(snapshot_steps)) * self.interval
        fields = {k: np.stack(v) for k, v in store.items()}
        return CaseResult(
            times=times,
            fields=fields,
            field_units={k: FIELDS[k][1:] for k in fields},
            particle_data={
                "aggregate_radius": Quantity(self.setup.aggregate_radius.astype(np.float64), "m", "aggregate radius r"),
                "mortar_thickness": Quantity(self.setup.mortar_thickness.astype(np.float64), "m", "mortar layer thickness h"),
                "mass": Quantity(self.model.mass_np.astype(np.float64), "kg", "particle mass"),
            },
            series={k: Quantity(np.asarray(vals), u, ln) for k, (vals, u, ln) in series.items()},
            metrics=metrics,
            error=float(err[0]),
            error_units=err[1],
            error_description=err[2],
            steps=total,
            dt=dt,
            n_particles=n,
            wall_time=wall,
            device=str(self.device),
        )


def run_case(config: dict, *, device: str = "cpu", progress=None) -> CaseResult:
    """Run one validated case config on `device`."""
    device = resolve_device(device)
    return Simulation(config, device=device).run(progress)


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
        sim.solver.advance(warmup)
        wp.synchronize_device(device)
        rates = []
        for _ in range(repeats):
            t0 = _time.perf_counter()
            sim.solver.advance(steps)
            wp.synchronize_device(device)
            rates.append(particles * steps / (_time.perf_counter() - t0))
        sim.check()
    rate = float(np.median(rates))
    log(f"bench: device={device} particles={particles} steps={steps} dt={sim.dt:.3g} s "
        f"repeats={[f'{r:.3g}' for r in rates]}")
    return rate
