"""The explicit stability bounds of the model page (`stable_dt_bounds`), and choosing and
checking a case's time step (``solver.dt``) from them."""
from __future__ import annotations

import math

from warpdfc.errors import InputError
from warpdfc.physics.material import MaterialParams, particle_mass


def bounds_for(cfg: dict, *, walls: bool = True, spin: bool = True, aggregate_radius: float | None = None) -> dict:
    """Stable-step bounds (s) for a validated case config (smallest particle, see
    `stable_dt_bounds`). `aggregate_radius`: the smallest aggregate radius of
    the scene (`warpdfc.scenes.step_traits`; default: the smallest ``material.aggregate_radius``
    allows)."""
    mat = MaterialParams.from_config(cfg["material"])
    r_min = mat.aggregate_radius.smallest if aggregate_radius is None else float(aggregate_radius)
    return stable_dt_bounds(
        mat,
        aggregate_radius=r_min,
        coordination=int(cfg["solver"].get("coordination", 12)),
        spin=spin,
        wall_padding=mat.mortar_thickness if walls else None,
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


def stable_dt_bounds(
    material: MaterialParams,
    *,
    aggregate_radius: float,
    coordination: int,
    spin: bool = True,
    wall_padding: float | None = None,
    implicit_viscous: bool = False,
) -> dict:
    """Explicit stability bounds (s) of the model page for the smallest particle.

    Pairs are taken at the hard-contact threshold ``L = 2 r`` (largest stiffness before the
    aggregates touch: E_Na acts there), walls at ``L = r``; a particle with `coordination`
    contacts sees that many times the stiffness. Tangential modes use the effective mass that
    includes rotation (``1/m_t = 1/m_i + 1/m_j + a_i^2/j_i + a_j^2/j_j``), which is 3.5 times
    smaller than the normal one for equal particles and so often rules.

    Static friction adds a tangential spring ``k_t A / L``; rolling resistance a rotational
    spring ``k`` and damper ``d = 2 xi sqrt(j* k)`` on the pair inertia ``j* = j/2`` (``j`` at a
    wall), which count in the elastic bound (the implicit viscous treatment does not cover them).

    Returns a dict with ``elastic``, ``viscous`` and ``bound`` (their minimum, or the elastic
    bound alone when the viscous stresses are implicit).
    """
    r, h = float(aggregate_radius), material.mortar_thickness
    R = r + h
    m, j = particle_mass(material.density, R)
    eta0 = material.eta0
    beta = material.beta
    E_a = material.E_Na
    alpha = material.alpha_a
    Z = float(coordination)

    contacts = []
    # particle pair at L = 2r
    L = 2.0 * r
    a = L / 2.0
    area = math.pi * max(R * R - a * a, 0.0)
    m_n = m / 2.0
    m_t = 1.0 / (2.0 / m + (2.0 * a * a / j if spin else 0.0))
    contacts.append((L, area, m_n, m_t))
    if wall_padding is not None:
        L = r
        a = L - wall_padding
        area = math.pi * (R * R if a < 0 else max(R * R - a * a, 0.0))
        contacts.append((L, area, m, 1.0 / (1.0 / m + (a * a / j if spin else 0.0))))

    friction = material.static_friction
    rolling = material.rolling if spin else None
    elastic, viscous = math.inf, math.inf
    for L, area, m_n, m_t in contacts:
        k_n = Z * E_a * area / L
        elastic = min(elastic, 2.0 * math.sqrt(m_n / k_n))
        if alpha > 0:
            elastic = min(elastic, 2.0 * math.sqrt(m_t / (alpha * k_n)))
        if friction is not None:
            elastic = min(elastic, 2.0 * math.sqrt(m_t / (Z * friction.k_t * area / L)))
        c_n = Z * beta * eta0 * area / L
        c_t = Z * eta0 * area / L
        viscous = min(viscous, 2.0 * m_n / c_n, 2.0 * m_t / c_t)
    if rolling is not None:
        k_r = rolling.k
        for j_star in ((j / 2.0, j) if wall_padding is not None else (j / 2.0,)):
            elastic = min(elastic, 2.0 * math.sqrt(j_star / (Z * k_r)))
            d_r = 2.0 * rolling.damping_ratio * math.sqrt(j_star * k_r)
            if d_r > 0:
                elastic = min(elastic, 2.0 * j_star / (Z * d_r))
    return {"elastic": elastic, "viscous": viscous,
            "bound": elastic if implicit_viscous else min(elastic, viscous)}
