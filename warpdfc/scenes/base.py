"""What a scene hands to the engine: particles, walls, what it needs, and its hooks.

A scene (one module per kind in `warpdfc.scenes`) turns the config into a `SceneSetup`. The
engine (`warpdfc.engine.solver.Features.decide`) reads `SceneSetup.needs` and the material to decide
which kernels and arrays to build; nothing else in the engine looks at the scene kind.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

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
    """

    spin: bool = True
    orientation: bool = False
    hard_contacts: bool = True
    insertion: bool = False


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
        return (isinstance(other, ClearanceQuery) and (self.gap, self.reach, self.lower) == (other.gap, other.reach, other.lower)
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
        finish: final metrics and error: ``finish(sim) -> (metrics dict of Quantity,
            (error, units, description) or None)``.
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
    max_neighbours: Optional[int] = None
    measure_reads: tuple = ()
    event_queries: Optional[Callable] = None

    @property
    def n_particles(self) -> int:
        return len(self.x)

    @property
    def outer_radius(self) -> np.ndarray:
        return self.aggregate_radius + self.mortar_thickness

    def walls_list(self) -> list[WallSpec]:
        return list(self.walls)
