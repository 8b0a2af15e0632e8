"""`World`: one case of a `Simulation` as its scene sees it — host views of its particles,
insertion, wall motion, energies, the run-time guard and its snapshots and result. It reaches
its simulation through the simulation's public host API only."""
from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from warpdfc.engine import kernels_reduce as kr
from warpdfc.errors import CaseFailure
from warpdfc.result import CaseResult, Quantity
from warpdfc.run.guard import check_world
from warpdfc.run.writers import FieldSpec, MemoryWriter, SnapshotWriter
from warpdfc.scenes.base import ClearanceQuery, SceneSetup

#: Per-particle output fields: name -> (state attribute, units, long_name).
FIELDS = {
    "x": ("x", "m", "particle centre position"),
    "v": ("v", "m s-1", "particle velocity"),
    "w": ("w", "s-1", "particle spin (angular velocity)"),
    "f": ("force", "N", "contact force on the particle"),
    "q": ("q", "1", "particle orientation quaternion (x, y, z, w)"),
}

class World:
    """One case (world) of a `Simulation`: its config, scene and particle slice, and the host
    API that scenes use (positions, insertion, wall motion, energies). Every array it returns
    holds this world's particles only.

    Attributes:
        index: world index. config: resolved case config. setup: its `SceneSetup`.
        particles: slice of this world's particles in the model's arrays.
        fields: the per-particle output fields (``output.fields``).
        gravity: this world's gravity, m/s^2, (3,).
        writer: where its snapshots' fields go (`warpdfc.run.writers`).
        failure: the `CaseFailure` that stopped this world, or None.
    """

    def __init__(self, sim, index: int, config: dict, setup: SceneSetup, particles: slice,
                 writer: Optional[SnapshotWriter] = None):
        self.sim, self.index, self.config, self.setup, self.particles = sim, index, config, setup, particles
        self.fields = list(config["output"]["fields"])
        self.failure: Optional[CaseFailure] = None
        self.gravity = np.asarray(config["solver"]["gravity"], float)
        self._e0 = None
        self._scale = 0.0
        self.writer = MemoryWriter() if writer is None else writer
        self.writer.open([FieldSpec(name, *FIELDS[name][1:], self._components(name)) for name in self.fields],
                         self.n_particles)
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

    def field_reads(self) -> set:
        """The state arrays this world's output fields are copied from."""
        return {FIELDS[name][0] for name in self.fields}

    def _components(self, name: str) -> int:
        """Values per particle of output field `name` (3 for a vector, 4 for a quaternion)."""
        return int(getattr(getattr(self.state, FIELDS[name][0]).dtype, "_length_", 1))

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

    def contact_virial(self) -> np.ndarray:
        """Per particle, the time integral of its share of the pair contacts' virial
        ``sum (x_i - x_j) (x) f_ij`` (f_ij the force of j on i), J s, (n, 3, 3) float64 (index
        [particle, branch, force]); needs ``Needs.virial``. Its rate, summed over the particles,
        over the volume is the contact part of the stress, compression positive."""
        if not self.model.features.virial:
            raise RuntimeError("this simulation accumulates no contact virial (Needs.virial)")
        return self.sim.host("virial")[self.particles].astype(np.float64)

    def contact_time(self) -> np.ndarray:
        """Per particle, its share of the time integral of the pair-contact count, s, (n,)
        float64 (summed: twice the contacts' total time; its rate over the particle count is the
        coordination number); needs ``Needs.virial``."""
        if not self.model.features.virial:
            raise RuntimeError("this simulation accumulates no contact virial (Needs.virial)")
        return self.sim.host("contact_time")[self.particles].astype(np.float64)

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
        total = (e["kinetic"] + e["gravitational"] + e.get("stored", 0.0) + e.get("dissipated", 0.0)
                 - e.get("supplied", 0.0))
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
        self.sim.mark_written(self)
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
            if ahead == query and not self.sim.has_unsent_writes(self):
                return lift
            self._answers = []  # the event asks otherwise than it announced: ask afresh
        return self.sim.clearance_lifts([(self, query)])[0]

    def answered_ahead(self, query: ClearanceQuery, lift: float) -> None:
        """`query` of this stop was answered ahead with `lift`, m (`Simulation.answer_ahead`)."""
        self._answers.append((query, lift))

    def forget_answers(self) -> None:
        """Drop the answers given ahead (they do not outlive their stop)."""
        self._answers = []

    def later(self, work: Callable, reads=()) -> None:
        """Run ``work(world)`` on the host state of now, possibly while the device runs the
        next steps (`warpdfc.run.deferred`): for a scene's own bookkeeping that only reads host
        views (``positions``, ``active_mask``, ``time``...) and changes none of the state or
        walls. It runs before this world's next event or snapshot. `reads`: state arrays it
        reads beyond ``x`` and ``active``."""
        self.sim.deferred.add(self, work, "events", reads, nested=True)

    def set_wall_velocity(self, index: int, velocity) -> None:
        """From now on move wall `index` with `velocity` (m/s), continuing from where it is."""
        self.set_wall_motion(index, self.wall_position(index), velocity)

    def set_wall_motion(self, index: int, position, velocity) -> None:
        """Put wall `index`'s origin at `position` (m) now and move it with `velocity` (m/s)."""
        self.sim.ensure_not_deferred("move a wall")
        spec = self.model.wall_specs[self.index][index]
        spec.velocity = np.asarray(velocity, float).copy()
        spec.origin = np.asarray(position, float) - spec.velocity * self.time
        self.sim.walls_changed(self.index)
        # the near-wall masks hold for the walls' motion since the last build: a wall that jumps
        # or changes speed needs new ones
        self.solver.request_rebuild()

    def set_box_height(self, length_z: float) -> None:
        """From now on give this world's periodic cell the height `length_z` (m), about its
        centre, the particles moved affinely along z with it and the Lees-Edwards offset kept
        continuous (a barostat's step; between chunks of steps, not from deferred work)."""
        self.sim.set_box_height(self, length_z)

    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower corner, edge lengths) of this world's periodic box as it stands, m."""
        row = self.model.boxes.numpy()[self.index]
        return row["lower"].astype(np.float64), row["length"].astype(np.float64)

    def wall_position(self, index: int) -> np.ndarray:
        """Where wall `index`'s origin is now, m."""
        return self.model.wall_specs[self.index][index].position_at(self.time)

    # -- guard ----------------------------------------------------------------------------
    def check(self) -> None:
        """Stop the case (CaseFailure) on NaN/Inf, runaway speed, lost particles, or a
        neighbour list or history that overflowed (`warpdfc.run.guard`)."""
        check_world(self)

    # -- output ---------------------------------------------------------------------------
    def snapshot(self) -> None:
        """Hand this stop's output fields to the writer (NaN where a particle is not inserted)
        and record its walls and time series."""
        act = self.active_mask()
        specs = self.model.wall_specs[self.index]  # host side: W is small
        self.wall_origin.append(np.array([s.position_at(self.time) for s in specs], np.float64).reshape(-1, 3))
        self.wall_velocity.append(np.array([s.velocity for s in specs], np.float64).reshape(-1, 3))
        snapshot = {}
        for name in self.fields:
            a = self.sim.host(FIELDS[name][0])[self.particles].astype(np.float64).reshape(self.n_particles, -1)
            a[~act] = np.nan
            snapshot[name] = a
        self.writer.write(snapshot)
        residual, scale = self.energy_residual()
        e = self.energies()
        rows = {
            "kinetic_energy": (e["kinetic"], "J", "kinetic energy (translation and spin)"),
            "dissipated_energy": (e.get("dissipated", np.nan), "J",
                                  "energy dissipated by viscous stresses since t = 0"),
            "energy_residual_t": (residual / scale if scale > 0 else 0.0, "1",
                                  "energy-balance residual over the largest energy moved (time-discretisation "
                                  "error)"),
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
        metrics = dict(self.setup.finish(self)) if self.setup.finish is not None else {}
        labels = {k: q for k, q in metrics.items() if isinstance(q.value, str)}  # words: no error bars
        metrics = {k: q for k, q in metrics.items() if k not in labels}
        scene_data = self.setup.particle_data(self) if self.setup.particle_data is not None else {}
        n_snap = len(next(iter(self.series.values()))[0])
        return CaseResult(
            times=np.arange(n_snap) * self.sim.interval,
            fields=self.writer.fields(),
            field_units={k: FIELDS[k][1:] for k in self.fields},
            particle_data={
                "aggregate_radius": Quantity(self.setup.aggregate_radius.astype(np.float64), "m", "aggregate radius r"),
                "mortar_thickness": Quantity(self.setup.mortar_thickness.astype(np.float64), "m",
                                             "mortar layer thickness h"),
                "mass": Quantity(self.masses().astype(np.float64), "kg", "particle mass"),
                **scene_data,
            },
            series={k: Quantity(np.asarray(vals), u, ln) for k, (vals, u, ln) in self.series.items()},
            walls=self.walls_record(),
            metrics=metrics,
            labels=labels,
            steps=self.sim.total_steps,
            dt=self.dt,
            viscous_treatment=self.sim.viscous_treatment,
            n_particles=self.n_particles,
            wall_time=wall_time,
            device=str(self.sim.device),
        )
