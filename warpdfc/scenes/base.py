"""A scene: the `Scene` class each kind subclasses, the registry of kinds, and what a scene hands
to the engine (`SceneSetup`: particles, walls, what it needs, and its hooks).

A scene class (one module per kind in `warpdfc.scenes`) holds its config keys, its checks, what the
pre-run checks need to know of it, and turns a config into a `SceneSetup`. The engine
(`warpdfc.engine.solver.Features.decide`) reads `SceneSetup.needs` and the material to decide which
kernels and arrays to build; nothing else in the engine looks at the scene kind, and nothing
outside a scene's module branches on it: the config, validation, study and export ask its class.

Adding a scene is its module and its line in `warpdfc.scenes.registry`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, ClassVar, Optional

import numpy as np

from warpdfc.config.schema import Spec
from warpdfc.physics.material import MaterialParams
from warpdfc.result import Quantity
from warpdfc.walls.base import WallSpec


@dataclass
class Needs:
    """Engine features a scene declares.

    Attributes:
        spin: integrate particle spin (moments on particles).
        orientation: also track each particle's orientation quaternion.
        hard_contacts: aggregate contacts can happen, so hard-contact shear history is kept
            (when the material's ``alpha_a > 0``).
        insertion: particles are inserted during the run (inactive ones are skipped).
        virial: the engine accumulates the pair contacts' virial per particle (the stress of a
            periodic cell, `World.contact_virial`).
    """

    spin: bool = True
    orientation: bool = False
    hard_contacts: bool = True
    insertion: bool = False
    virial: bool = False


@dataclass(eq=False)
class ClearanceQuery:
    """One `World.clearance_lift` question: new spheres at centres `new` (m, (k, 3)) with
    aggregate radii `r_new` (m, (k,)), the clearance `gap` (m), the `reach` below them (m) and
    whether the lift may be negative (`lower`). Equal when every value is the same."""

    new: np.ndarray
    r_new: np.ndarray
    gap: float
    reach: float
    lower: bool = False

    def __eq__(self, other) -> bool:
        return (isinstance(other, ClearanceQuery)
                and (self.gap, self.reach, self.lower) == (other.gap, other.reach, other.lower)
                and np.array_equal(self.new, other.new) and np.array_equal(self.r_new, other.r_new))


@dataclass
class SceneSetup:
    """Initial particles and walls of one case, in SI units.

    Attributes:
        x: centres, m, (N, 3) float64.
        aggregate_radius: r, m, (N,). mortar_thickness: h, m, (N,).
        density: particle density used for masses, kg/m3 (a scene may rescale the material's).
        v, w: initial velocity (m/s) and spin (1/s), (N, 3); zeros when None.
        active: (N,) bool, False for particles inserted later (requires ``needs.insertion``).
        walls: the walls, in a fixed order (a scene that moves walls keeps references to them).
        needs: the engine features this scene uses.
        bounds: (lo, hi) corners of the region particles must stay in, m; leaving it stops the
            case ("lost particles").
        events: times (s) at which `on_event(sim, t)` must run (insertion, wall motion changes).
        on_event: callback run at each event time with the `Simulation`.
        measure: per-snapshot scalar metrics: ``measure(sim) -> {name: (value, units, long_name)}``.
            It may run after later steps were launched, on another thread (`warpdfc.run.deferred`):
            it must read the state only through the World's host views (``positions``,
            ``velocities``, ``energy_ledger``...), never ``sim.state`` or ``sim.solver``, and
            change nothing but the scene's own records.
        finish: final metrics: ``finish(sim) -> dict of Quantity`` (a scene's bookkeeping
            residual is one of them, named for what it is: ``mass_residual``, ...); their error
            bars come from the runner's companion runs (`warpdfc.study.errorbars`). A Quantity
            holding a str is a label (`CaseResult.labels`), not a metric.
        particle_data: per-particle results at the end, ``particle_data(sim) -> {name: Quantity
            of shape (N,)}`` (the print scene's ``layer``), written beside the radii (optional).
        max_neighbours: room in each particle's neighbour list; None lets the engine size it
            from the initial packing (a scene that inserts particles into an empty domain
            should say how dense it will get).
        measure_reads: state arrays `measure` reads through the host views beyond ``x`` and
            ``active`` (``"v"``, ``"w"``, ``"force"``, ``"energy"``), so that a deferred
            snapshot has their copies of its stop (`warpdfc.run.deferred`).
        event_queries: ``event_queries(sim, t) -> [ClearanceQuery]``, the clearance queries
            `on_event(sim, t)` will make, in order (optional). The engine answers those of every
            world at a stop in one launch, before the events; an event that then asks something
            else, or after writing its world's state, gets a fresh answer. It must change nothing.
        periodic: per axis, whether the world is periodic along it (docs/periodic.md); with
            any, `box_lower` and `box_length` (m, (3,)) give the box, and the centres must lie in it.
        shear_rate: Lees-Edwards simple shear, d v_x / d z, 1/s (None: no sliding images; needs
            x and z periodic).
    """

    x: np.ndarray
    aggregate_radius: np.ndarray
    mortar_thickness: np.ndarray
    density: float
    v: Optional[np.ndarray] = None
    w: Optional[np.ndarray] = None
    active: Optional[np.ndarray] = None
    walls: list = field(default_factory=list)
    needs: Needs = field(default_factory=Needs)
    bounds: tuple = (np.full(3, -np.inf), np.full(3, np.inf))
    events: list = field(default_factory=list)
    on_event: Optional[Callable] = None
    measure: Optional[Callable] = None
    finish: Optional[Callable] = None
    particle_data: Optional[Callable] = None
    max_neighbours: Optional[int] = None
    measure_reads: tuple = ()
    event_queries: Optional[Callable] = None
    periodic: tuple = (False, False, False)
    box_lower: Optional[np.ndarray] = None
    box_length: Optional[np.ndarray] = None
    shear_rate: Optional[float] = None

    @property
    def n_particles(self) -> int:
        return len(self.x)

    @property
    def outer_radius(self) -> np.ndarray:
        return self.aggregate_radius + self.mortar_thickness

    def walls_list(self) -> list[WallSpec]:
        return list(self.walls)


class Scene:
    """One scene kind. Subclasses set the class attributes and override the methods they need;
    every method is a class method of a resolved config (the scene holds no state: a case's
    state lives in the object `build` makes, whose methods are the setup's hooks).

    Attributes:
        kind: its ``scene.kind``.
        schema: its config keys (besides ``kind``), in the order the resolved config has them.
        convergence_metric: the metric a convergence study compares against its finest case
            (`warpdfc.study.convergence`); None: the scene has none.
        summary_metrics: the metrics a sweep's summary table shows first, in order
            (`warpdfc.study.output.summary_table`).
        measures_contact_forces: its metrics are the contact forces themselves (a virial, the
            force on a plate), which the implicit viscous treatment filters per particle after
            they are summed; ``solver.viscous: auto`` then stays explicit.
    """

    kind: ClassVar[str]
    schema: ClassVar[dict[str, Spec]] = {}
    convergence_metric: ClassVar[Optional[str]] = None
    summary_metrics: ClassVar[tuple[str, ...]] = ()
    measures_contact_forces: ClassVar[bool] = False

    @classmethod
    def check_keys(cls, cfg: dict) -> None:
        """Checks across this scene's keys that need no build, run before the checks across
        sections (`warpdfc.validation.case`); raises `InputError`."""

    @classmethod
    def resolve_keys(cls, given: dict, resolved: dict) -> dict:
        """The resolved scene section, after the schema: refuse keys `given` together (the raw
        section, before its defaults were filled) that exclude each other, and leave out the
        keys that the given ones make derived (so that resolving stays idempotent); raises
        `InputError`. Default: `resolved` as it is."""
        return resolved

    @classmethod
    def check(cls, cfg: dict) -> None:
        """Checks of the inputs that need more than the schema (geometry, files), run before the
        step and limit checks; raises `InputError`."""

    @classmethod
    def traits(cls, cfg: dict) -> dict:
        """What the time-step bound needs to know of the scene before it is built (``walls=``,
        ``spin=``, ``aggregate_radius=`` of `warpdfc.physics.stability.choose_dt`): the same
        values `Simulation` takes from the built scene. Default: the walls of `step_walls`,
        spin, and the smallest radius ``material.aggregate_radius`` allows (m)."""
        return {"walls": cls.step_walls(cfg), "spin": True,
                "aggregate_radius": MaterialParams.from_config(cfg["material"]).aggregate_radius.smallest}

    @classmethod
    def step_walls(cls, cfg: dict) -> list[tuple[float, dict]]:
        """(padding m, material overrides) of each wall the scene will make, for the step bound
        (each wall's own padding and material; `tests/test_step_bounds.py` checks them against
        the built scene's walls). Default: one wall with the mortar's padding and material."""
        return [(MaterialParams.from_config(cfg["material"]).mortar_thickness, {})]

    @classmethod
    def particle_data(cls, cfg: dict) -> Optional[dict]:
        """The particle arrays the scene reads from a file (``x``, ``r``, optional ``v``, ``w``;
        SI), None when it makes its own."""
        return None

    @classmethod
    def imposed_speeds(cls, cfg: dict, data: Optional[dict], mortar_thickness: float) -> list[tuple[str, float, str]]:
        """(config key, speed m/s, what it drives: ``"wall"`` or ``"particles"``) of every speed
        the scene imposes beyond ``scene.walls`` (a nozzle, plates, a lift; initial velocities of
        the particle arrays `data`, whose moment arms take `mortar_thickness`, m)."""
        return []

    @classmethod
    def check_start(cls, cfg: dict, max_interpenetration: float) -> None:
        """Refuse a generated start whose aggregates can interpenetrate by more than
        `max_interpenetration` of the radius (a file's start is checked from its arrays)."""

    @classmethod
    def config_walls(cls, cfg: dict, mortar_thickness: Optional[float]) -> Optional[list[WallSpec]]:
        """The walls when the config lists them (drawn without building the scene; a null
        padding takes `mortar_thickness`, m, None when unknown); None: the scene makes its own."""
        return None

    @classmethod
    def build(cls, cfg: dict, rng: np.random.Generator) -> SceneSetup:
        """The `SceneSetup` of a validated case; the random draws of `rng` in a fixed order."""
        raise NotImplementedError


def final_state_metrics(world) -> dict:
    """The end-state metrics of the scenes without a measurement of their own (``bed``,
    ``particles``): the centre of mass's height, the kinetic energy and the energy-balance
    residual of a `World` (duck-typed) at the end."""
    act = world.active_mask()
    m, z = world.masses()[act].astype(np.float64), world.positions()[act, 2].astype(np.float64)
    residual, scale = world.energy_residual()
    return {
        "centroid_height": Quantity(float(np.sum(m * z) / np.sum(m)) if len(m) else float("nan"), "m",
                                    "height (z) of the particles' centre of mass at the end"),
        "final_kinetic_energy": Quantity(float(world.energies()["kinetic"]), "J",
                                         "kinetic energy (translation and spin) at the end"),
        "energy_residual": Quantity(abs(residual) / scale if scale > 0 else 0.0, "1",
                                    "energy-balance residual at the end, |E_kin + E_grav + stored + dissipated - "
                                    "supplied - E_0| over the largest energy moved (bookkeeping of the snapshots, "
                                    "left-endpoint rule; not an error bar)"),
    }
