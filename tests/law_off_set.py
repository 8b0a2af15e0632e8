"""A fixed contact set (pairs in every regime and particles on a moving padded plane, with
velocities and spins), stepped a few times: the outputs with which `test_yield_bridge` checks
that the yield bridge, when off, leaves every kernel output bit-identical to the code before it
(`tests/golden/law_off.npz`, written by ``python tests/law_off_set.py`` at that commit)."""
from __future__ import annotations

import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))

from conftest import engine_config, engine_device, make_setup  # noqa: E402

GOLDEN = os.path.join(os.path.dirname(__file__), "golden", "law_off.npz")
DT = 1e-6
STEPS = 20
BASE = dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=1e5, sigma_t=800.0, tau0=100.0, eta_inf=20.0,
            n=1.0, mu_a=0.4)
#: (material, solver.viscous) of each case: the published law, and every older extension
CASES = {
    "published": (dict(BASE), "explicit"),
    "published-n": (dict(BASE, n=0.6, kappa0=100.0), "implicit"),
    "extensions": (dict(BASE, A_thix=300.0, rest_strain=1e-6, static_friction={"mu": 0.3, "k_t": 5e5},
                        rolling={"k": 1e-4, "damping_ratio": 0.5, "mu": 0.1},
                        thixotropy={"T": 5.0, "m": 0.0, "beta_f": 2.0, "lambda0": 0.1}), "implicit"),
}
DEVICES = ("cpu", "cpu-cuda-path")


def contact_set():
    """(x, r, h, v, w, wall spec): 24 pairs (tension, soft, hard in turn) and 12 particles on a
    tilted moving plane, from a fixed seed."""
    from warpdfc.walls.base import WallKind, WallSpec

    rng = np.random.default_rng(20)
    xs, rs, hs = [], [], []
    for k in range(24):
        ri, rj = rng.uniform(1.5e-3, 3e-3, 2)
        hi, hj = rng.uniform(1e-3, 2e-3, 2)
        L0 = ri + rj + 0.5 * (hi + hj)
        L = {0: rng.uniform(L0 * 1.002, (ri + rj + hi + hj) * 0.998), 1: rng.uniform((ri + rj) * 1.002, L0 * 0.998),
             2: rng.uniform((ri + rj) * 0.98, (ri + rj) * 0.998)}[k % 3]
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        xi = np.array([-0.5 + 0.04 * k, 0.3, 0.3])
        xs += [xi, xi + L * e]
        rs += [ri, rj]
        hs += [hi, hj]
    axis = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    spec = WallSpec(kind=WallKind.PLANE, origin=np.array([0.0, 0.0, -0.1]), axis=axis, padding=1e-3,
                    velocity=np.array([0.002, -0.001, 0.0]))
    t1 = np.cross(axis, [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    for k in range(12):
        r, h = rng.uniform(1.5e-3, 3e-3), rng.uniform(1e-3, 2e-3)
        L = {0: rng.uniform(r + 0.5 * h + 1.1e-3, r + h + 0.9e-3), 1: rng.uniform(r * 1.01, r + 0.5 * h + 0.9e-3),
             2: rng.uniform(r * 0.97, r * 0.995)}[k % 3]
        xs.append(spec.origin + 0.03 * (k - 6) * t1 + L * axis)
        rs.append(r)
        hs.append(h)
    n = len(xs)
    v = rng.normal(size=(n, 3)) * 10 ** rng.uniform(-5, -2, (n, 1))
    w = rng.normal(size=(n, 3)) * 10 ** rng.uniform(-3, 0, (n, 1))
    return np.array(xs), np.array(rs), np.array(hs), v, w, spec


def outputs(case: str, device: str) -> dict:
    """Positions, velocities, spins, forces, torques and stored tangential strains after `STEPS`
    steps of `case` on `device` (a `conftest.device` name)."""
    return outputs_of(*CASES[case], device)


def outputs_of(material: dict, viscous: str, device: str = "cpu") -> dict:
    """`outputs` of the contact set for `material` and ``solver.viscous``."""
    from warpdfc.run.simulation import Simulation

    x, r, h, v, w, spec = contact_set()
    cfg = engine_config(material=material, solver={"dt": DT, "check_dt": False, "viscous": viscous,
                                                   "gravity": [0.0, 0.0, -9.81]})
    warp_device, options = engine_device(device)
    sim = Simulation(cfg, device=warp_device, setup=make_setup(x, r, h, v=v, w=w, walls=[spec]),
                     solver_options=options)
    sim.solver.advance(STEPS)
    s = sim.state
    return {"x": s.x.numpy(), "v": s.v.numpy(), "w": s.w.numpy(), "force": s.force.numpy(),
            "torque": s.torque.numpy(), "hist_eps": s.hist_eps.numpy(), "wall_hist": s.wall_hist.numpy()}


if __name__ == "__main__":
    import warp as wp

    wp.config.log_level = 30
    wp.init()
    data = {f"{case}/{device}/{k}": a for case in CASES for device in DEVICES for k, a in outputs(case, device).items()}
    os.makedirs(os.path.dirname(GOLDEN), exist_ok=True)
    np.savez_compressed(GOLDEN, **data)
    print(f"wrote {GOLDEN}: {len(data)} arrays")
