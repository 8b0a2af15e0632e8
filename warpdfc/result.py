"""What one finished case hands to the runner: plain NumPy data with units, no Warp objects."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Quantity:
    """A value (scalar or array) with its SI `units` and a `long_name` for netCDF attributes."""

    value: object
    units: str
    long_name: str


@dataclass
class CaseResult:
    """Output of `warpdfc.run.simulation.run_case`.

    Attributes:
        times: snapshot times ``k * output.interval`` from 0, seconds, shape (T,).
        fields: per-particle vector fields named in ``output.fields``, each (T, N, 3) float64,
            NaN where a particle is not yet inserted. Units in `field_units`. Empty when the
            snapshots were streamed to a writer (`warpdfc.run.writers`) instead.
        field_units: name -> (units, long_name) for `fields`.
        particle_data: per-particle constants, each a Quantity of shape (N,) (aggregate radius, ...).
        series: scalar metrics over time on the `times` axis, each a Quantity of shape (T,).
        walls: the scene's walls, empty when it has none; else, for W walls and the T snapshots:
            ``origin`` (T, W, 3) float64, m: each wall's origin at each snapshot time (a plane's
            point, a cylinder's or cone's base centre, a box's centre); ``velocity`` (T, W, 3)
            float64, m/s: its velocity then; and the static description, one entry per wall:
            ``kind`` (list of str: plane, cylinder, cone, box), ``axis`` (W, 3) unit vector (plane
            normal, cylinder/cone axis), ``radius0`` (W,) m (cylinder radius, cone base radius),
            ``radius1`` (W,) m (cone top radius), ``length`` (W,) m (cylinder length, 0 =
            infinite; cone height), ``half`` (W, 3) m (box half extents), ``inside`` (W,) bool
            (particles inside the cylinder/cone/box), ``open_top`` (W,) bool (box without lid),
            ``padding`` (W,) m (contact padding around the core surface).
        metrics: final scalar metrics, each a Quantity holding a float (these become sweep.nc
            variables, e.g. ``strand_width``; a scene's bookkeeping residual is one of them:
            ``energy_residual``, ``mass_residual``, ...). Their error bars and the case's
            ``error`` come from companion runs the runner schedules (`warpdfc.study.errorbars`).
<<<<<<< HEAD
        steps: time steps taken. dt: time step, seconds. viscous_treatment: ``explicit`` or
            ``implicit``, what ``solver.viscous`` (``auto`` included) resolved to.
            n_particles: particles (inserted or not).
=======
        labels: final scalar results that are words, not numbers, each a Quantity holding a str
            (the print scene's ``failure_mode``); sweep.nc columns of strings, no error bars.
        steps: time steps taken. dt: time step, seconds. n_particles: particles (inserted or not).
>>>>>>> pictures
        wall_time: seconds of wall clock spent simulating (kernel compilation not included).
        device: the Warp device that ran it.
    """

    times: np.ndarray
    fields: dict = field(default_factory=dict)
    field_units: dict = field(default_factory=dict)
    particle_data: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    walls: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    labels: dict = field(default_factory=dict)
    steps: int = 0
    dt: float = float("nan")
    viscous_treatment: str = "explicit"
    n_particles: int = 0
    wall_time: float = 0.0
    device: str = "cpu"
