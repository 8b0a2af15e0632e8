"""Scene ``shear``: a plane-shear rheometer, the material sheared between two rough plates.

Geometry (gap along z, shear along x):

- The material fills ``length`` (x) by ``width`` (y) by ``gap`` (z), the gap measured between the
  padded plate surfaces. It starts on a jittered face-centred cubic lattice with neighbours at the
  zero-stress distance ``2 r + h``, its layers spaced so that the bottom and top ones sit at the
  plates' zero-stress distance (the lattice is stretched or squeezed along z by at most half a
  layer over the gap).
- The plates are padded planes (``plate_padding``, default the mortar thickness) moving in
  opposite directions along x at ``-/+ shear_rate * gap / 2``: the nominal shear rate of the
  material is ``shear_rate``. They are *rough*: their contact has its own yield stress
  ``plate_tau0`` (default 5 kPa, above the stresses of any test here) so that the contact
  layer does not slip; below that stress the contact is in the law's regularised branch, where
  it creeps at ``stress / (kappa0 eta_inf)``. Their viscosity is the mortar's (the explicit
  step bound assumes no stiffer contact).
- The engine has no periodic boundaries (``periodic: true`` is refused): the cell is open at its
  x ends, which shear into a parallelogram, and the plates are infinite. The stress is measured
  in the central part of each plate (``central_fraction`` of the length, in the frame that moves
  with that plate), away from the free ends. Along y the material is held by two smooth side
  walls (``side_walls``; yield stress 0, 1 % of the mortar's viscosity, no tensile strength to
  speak of, no hard-contact friction) that stand still and so do no work.
- Mass: as in the slump scene, the particle density is rescaled so that the particles weigh
  ``material.density`` times the cell volume ``length * width * gap``.
- The particles start in the steady velocity field (linear profile, spin ``shear_rate / 2``).

Measurement (the plates are the only walls that move, so the power that the wall contacts supply
to particle i, which the engine accumulates as it computes the forces, is ``F_i . v_plate``):

- each snapshot interval, the x force of its plate on each particle is its supplied energy
  increment over ``dt * v_plate_x``; the traction of a plate is the mean force on its contact
  particles in the central region, divided by the plate area per contact particle
  (``length * width / contact particles``);
- ``shear_stress``: the mean of the two plates' tractions over the snapshot intervals after the
  shear strain ``steady_strain`` (the steady part), Pa; ``apparent_viscosity`` = that stress /
  ``shear_rate``, Pa s; ``bulk_shear_rate``: slope of the velocity profile of the central
  particles away from the plates (1/s; below ``shear_rate`` where the plates slip);
- error: the relative difference of the two plates' mean tractions, ``|top - bottom| / mean``:
  they must be equal in steady state (the momentum balance of the sheared layer), so it measures
  how steady and how well sampled the stress is.

Uses: pair kernel, wall kernel (two plates, two side walls), spin, hard-contact history; energy
bookkeeping (the plate power) is on by default in the engine.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..result import Quantity
from ..scene import Needs, SceneSetup
from ..sizes import radius_range, sample_radii
from ..walls import WallKind, WallSpec
from .slump import fcc_lattice

#: Wall indices in `SceneSetup.walls`.
BOTTOM, TOP = 0, 1


def geometry(cfg: dict) -> dict:
    sc, mat = cfg["scene"], cfg["material"]
    h = float(mat["mortar_thickness"])
    r_max = radius_range(mat["aggregate_radius"])[1]
    p = h if sc["plate_padding"] is None else float(sc["plate_padding"])
    G, L, W = float(sc["gap"]), float(sc["length"]), float(sc["width"])
    rate = float(sc["shear_rate"])
    return dict(h=h, r_max=r_max, padding=p, gap=G, length=L, width=W, rate=rate,
                speed=rate * G, steady_start=float(sc["steady_strain"]) / rate)


def check(cfg: dict) -> None:
    sc = cfg["scene"]
    g = geometry(cfg)
    if sc["periodic"]:
        raise InputError("scene.periodic", True, "must be false: the engine has no periodic boundaries; the shear "
                         "cell is open at its ends and measured in its central part (see the scene's docs)")
    if sc["normal_stress"] != 0.0:
        raise InputError("scene.normal_stress", sc["normal_stress"],
                         "must be 0: the plates are moved at a prescribed velocity (no servo-controlled normal load)")
    s = 2 * g["r_max"] + g["h"]
    if g["gap"] < 2 * s:
        raise InputError("scene.gap", sc["gap"], f"must be >= two zero-stress spacings 2(2r+h) = {2 * s:.4g} m: "
                         "a particle must not touch both plates")
    for key in ("length", "width"):
        if g[key] < s:
            raise InputError(f"scene.{key}", sc[key], f"must be >= one zero-stress spacing 2r+h = {s:.4g} m")
    interval = float(cfg["output"]["interval"])
    need = g["steady_start"] + 2 * interval
    if cfg["solver"]["duration"] < need * (1 - 1e-9):
        raise InputError("solver.duration", cfg["solver"]["duration"],
                         f"must be >= scene.steady_strain / scene.shear_rate + 2 output.interval = "
                         f"{sc['steady_strain']:g} / {sc['shear_rate']:g} + 2 * {interval:g} = {need:.6g} s "
                         "(at least two snapshot intervals of steady shear)")


def lattice(g: dict, r: float, h: float, jitter: float, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """FCC centres filling the cell, z from ``p + c`` to ``p + gap - c`` (c = r + h/2) with the
    layer spacing adjusted to fit exactly; returns (centres, z of the top plate's core)."""
    s = 2.0 * r + h
    c = r + 0.5 * h
    dz = s / math.sqrt(2.0)
    span = g["gap"] - 2.0 * c
    layers = max(2, int(round(span / dz)) + 1)
    hx, hy = 0.5 * g["length"] - c, 0.5 * g["width"] - c
    pts = fcc_lattice(np.array([-hx, -hy, 0.0]), np.array([hx, hy, (layers - 1) * dz]), s)
    k = np.rint(pts[:, 2] / dz)
    pts[:, 2] = g["padding"] + c + k * (span / (layers - 1))
    pts = pts + rng.uniform(-jitter, jitter, pts.shape) * s
    return pts, g["gap"] + 2.0 * g["padding"]


def build(cfg: dict, rng: np.random.Generator) -> SceneSetup:
    sc, mat = cfg["scene"], cfg["material"]
    g = geometry(cfg)
    r_max, h, p = g["r_max"], g["h"], g["padding"]
    x, z_top = lattice(g, r_max, h, float(sc["jitter"]), rng)
    n = len(x)
    r = sample_radii(mat["aggregate_radius"], n, rng)
    hh = np.full(n, h)
    R = r + hh
    density = float(mat["density"]) * g["length"] * g["width"] * g["gap"] / float(np.sum(4.0 / 3.0 * math.pi * R**3))
    rate, V = g["rate"], g["speed"]
    z_mid = 0.5 * z_top
    v0 = np.zeros((n, 3))
    v0[:, 0] = rate * (x[:, 2] - z_mid)
    w0 = np.zeros((n, 3))
    w0[:, 1] = 0.5 * rate

    plate = {"tau0": float(sc["plate_tau0"])}
    bottom = WallSpec(kind=WallKind.PLANE, origin=np.zeros(3), axis=np.array([0.0, 0.0, 1.0]),
                      velocity=np.array([-0.5 * V, 0.0, 0.0]), padding=p, material=dict(plate), name="bottom plate")
    top = WallSpec(kind=WallKind.PLANE, origin=np.array([0.0, 0.0, z_top]), axis=np.array([0.0, 0.0, -1.0]),
                   velocity=np.array([0.5 * V, 0.0, 0.0]), padding=p, material=dict(plate), name="top plate")
    walls = [bottom, top]
    if sc["side_walls"]:
        smooth = {"tau0": 0.0, "eta_inf": 0.01 * float(mat["eta_inf"]), "sigma_t": 1.0e-3 * float(mat["E_Nm"]),
                  "alpha_a": 0.0}
        y_side = 0.5 * g["width"] + h  # the outer rows at the zero-stress distance r + h/2 + h (padding h)
        for sign in (-1.0, 1.0):
            walls.append(WallSpec(kind=WallKind.PLANE, origin=np.array([0.0, sign * y_side, 0.0]),
                                  axis=np.array([0.0, -sign, 0.0]), padding=h, material=dict(smooth),
                                  name="side wall"))

    L, W = g["length"], g["width"]
    ell = float(sc["central_fraction"]) * L
    plate_v = {BOTTOM: -0.5 * V, TOP: 0.5 * V}
    record = {"t": [], "supplied": [], "x": []}
    samples = []  # per snapshot interval: (t_end, tau_bottom, tau_top, n_bottom, n_top)

    def supplied(sim) -> np.ndarray:
        e = sim.state.energy
        if e.shape[0] != n:
            raise RuntimeError("the shear scene needs the engine's energy bookkeeping (plate power)")
        return e.numpy()[:, 2].astype(np.float64)

    def tractions(t0, t1, e0, e1, x0, x1):
        """Tractions (Pa) of the bottom and top plates over [t0, t1], and their contact counts."""
        dE = e1 - e0
        dt = t1 - t0
        zc = 0.5 * (x0[:, 2] + x1[:, 2])
        xc = 0.5 * (x0[:, 0] + x1[:, 0])
        tm = 0.5 * (t0 + t1)
        out = []
        for k, side in ((BOTTOM, zc < z_mid), (TOP, zc >= z_mid)):
            touching = side & (dE != 0.0)
            n_layer = int(touching.sum())
            if n_layer == 0:
                out.append((0.0, 0))
                continue
            fx = dE / (dt * plate_v[k])  # x force of the plate on each particle, N
            x_frame = xc - plate_v[k] * tm
            central = touching & (np.abs(x_frame) <= 0.5 * ell)
            if not central.any():
                out.append((float("nan"), n_layer))
                continue
            mean_f = float(fx[central].mean())
            tau = mean_f * n_layer / (L * W)
            out.append((tau if k == TOP else -tau, n_layer))
        return out

    def measure(sim):
        t = sim.time
        e = supplied(sim)
        x = sim.positions()
        tau_b = tau_t = float("nan")
        if record["t"]:
            (tau_b, nb), (tau_t, nt) = tractions(record["t"][-1], t, record["supplied"][-1], e, record["x"][-1], x)
            samples.append((t, tau_b, tau_t, nb, nt))
        record["t"].append(t)
        record["supplied"].append(e)
        record["x"].append(x.copy())
        return {
            "plate_stress": (0.5 * (tau_b + tau_t), "Pa", "shear stress on the plates (mean of the two) over the last "
                                                          "snapshot interval"),
            "bottom_plate_stress": (tau_b, "Pa", "shear traction of the bottom plate over the last snapshot interval"),
            "top_plate_stress": (tau_t, "Pa", "shear traction of the top plate over the last snapshot interval"),
            "shear_strain": (rate * t, "1", "nominal shear strain (shear_rate * time)"),
        }

    def bulk_rate(sim) -> float:
        x = sim.positions()
        v = sim.velocities()
        s = 2.0 * r_max + h
        sel = (np.abs(x[:, 0]) <= 0.5 * ell) & (x[:, 2] > p + s) & (x[:, 2] < z_top - p - s)
        if sel.sum() < 3 or np.ptp(x[sel, 2]) <= 0:
            return float("nan")
        return float(np.polyfit(x[sel, 2], v[sel, 0], 1)[0])

    def finish(sim):
        interval = float(cfg["output"]["interval"])
        steady = [row for row in samples if row[0] - interval >= g["steady_start"] - 1e-9]
        tb = tt = float("nan")
        if steady:
            arr = np.array([(b, t) for _, b, t, _, _ in steady], float)
            tb, tt = float(np.nanmean(arr[:, 0])), float(np.nanmean(arr[:, 1]))
        tau = 0.5 * (tb + tt)
        metrics = {
            "shear_stress": Quantity(tau, "Pa", "steady shear stress on the plates (mean of both, central region)"),
            "apparent_viscosity": Quantity(tau / rate, "Pa s", "apparent viscosity: shear_stress / shear_rate"),
            "bottom_plate_stress": Quantity(tb, "Pa", "steady shear traction of the bottom plate"),
            "top_plate_stress": Quantity(tt, "Pa", "steady shear traction of the top plate"),
            "bulk_shear_rate": Quantity(bulk_rate(sim), "s-1", "slope of the velocity profile of the central particles "
                                                             "at the end, away from the plates"),
            "steady_samples": Quantity(float(len(steady)), "1", "snapshot intervals averaged in shear_stress"),
        }
        err = abs(tt - tb) / abs(tau) if tau else float("nan")
        return metrics, (err, "1", "relative difference of the two plates' steady tractions |top - bottom| / mean "
                                   "(equal in steady state: momentum balance and sampling)")

    travel = 0.5 * V * float(cfg["solver"]["duration"])
    margin = 0.5 * g["length"] + travel + 10 * (2 * r_max + h)
    return SceneSetup(
        x=x, aggregate_radius=r, mortar_thickness=hh, density=density, v=v0, w=w0, walls=walls,
        needs=Needs(spin=True, orientation="q" in cfg["output"]["fields"], hard_contacts=True),
        bounds=(np.array([-margin, -0.5 * g["width"] - 0.1, -0.5 * z_top]),
                np.array([margin, 0.5 * g["width"] + 0.1, 1.5 * z_top])),
        measure=measure, finish=finish,
    )
