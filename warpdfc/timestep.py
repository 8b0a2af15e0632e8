"""Choosing and checking the time step (``solver.dt``) from the explicit stability bounds."""
from __future__ import annotations

import math

from .errors import InputError
from .solver import stable_dt_bounds
from .sizes import radius_range


def bounds_for(cfg: dict, *, walls: bool = True, spin: bool = True, aggregate_radius: float | None = None) -> dict:
    """Stable-step bounds (s) for a validated case config (smallest particle, see
    `warpdfc.solver.stable_dt_bounds`). `aggregate_radius`: the smallest aggregate radius of
    the scene (`warpdfc.scenes.step_traits`; default: the smallest ``material.aggregate_radius``
    allows)."""
    mat = cfg["material"]
    r_min = radius_range(mat["aggregate_radius"])[0] if aggregate_radius is None else float(aggregate_radius)
    h = float(mat["mortar_thickness"])
    return stable_dt_bounds(
        aggregate_radius=r_min,
        mortar_thickness=h,
        density=float(mat["density"]),
        material=mat,
        coordination=int(cfg["solver"].get("coordination", 12)),
        spin=spin,
        wall_padding=h if walls else None,
        implicit_viscous=cfg["solver"].get("viscous", "explicit") == "implicit",
    )


def choose_dt(cfg: dict, *, walls: bool = True, spin: bool = True, aggregate_radius: float | None = None) -> float:
    """The step to use: ``safety * bound`` for ``dt: auto`` (shortened so that
    ``output.interval`` is a whole number of steps), else the given step."""
    dt = cfg["solver"]["dt"]
    interval = float(cfg["output"]["interval"])
    if dt == "auto":
        raw = float(cfg["solver"].get("safety", 0.5)) * bounds_for(
            cfg, walls=walls, spin=spin, aggregate_radius=aggregate_radius)["bound"]
        return interval / math.ceil(interval / raw - 1e-9)
    return float(dt)


def check_dt(cfg: dict, *, walls: bool = True, spin: bool = True, aggregate_radius: float | None = None) -> None:
    """Refuse a fixed ``solver.dt`` above the stable bound (unless ``solver.check_dt: false``),
    and combinations the integrators do not offer."""
    if cfg["solver"].get("viscous") == "implicit" and cfg["solver"].get("integrator") == "velocity_verlet":
        raise InputError("solver.viscous", "implicit",
                         "implicit viscous stresses go with integrator symplectic_euler only; "
                         "use viscous: explicit with velocity_verlet")
    dt = cfg["solver"]["dt"]
    if dt == "auto" or not cfg["solver"].get("check_dt", True):
        return
    b = bounds_for(cfg, walls=walls, spin=spin, aggregate_radius=aggregate_radius)
    if float(dt) > b["bound"]:
        rule = "viscous" if b["bound"] == b["viscous"] < b["elastic"] else "elastic"
        raise InputError(
            "solver.dt",
            dt,
            f"must be <= {b['bound']:.3g} s, the stable bound ({rule} bound rules: elastic "
            f"{b['elastic']:.3g} s, viscous {b['viscous']:.3g} s); use dt: auto, a smaller step, "
            "or solver.check_dt: false to run anyway",
        )
