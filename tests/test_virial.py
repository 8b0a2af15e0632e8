"""The engine's contact virial and contact count (`Needs.virial`, `World.contact_virial`,
`World.contact_time`) of a sheared periodic cell against a float64 NumPy virial of the DFC pair
law (tests/reference_dfc.py), pairs across every face and the sliding z face among them; on the
CPU's and on CUDA's kernel choices."""
from __future__ import annotations

import numpy as np
import pytest

import reference_dfc as ref
from conftest import engine_config, engine_device, make_setup

MAT = dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=2500, tau0=100, eta_inf=20, n=1.0,
           mu_a=None)
LOWER = np.array([-0.015, -0.0125, -0.0175])
LENGTH = np.array([0.03, 0.025, 0.035])
R_AGG, H_MORTAR = 1.5e-3, 1.0e-3


def _cell_with_contacts(rng):
    """Particles of a periodic cell, many in contact, pairs across the x, y and the sliding z
    face among them, at the affine velocities of a shear at `RATE` plus noise, with spins."""
    offset = RATE * LENGTH[2] * TIME % LENGTH[0]
    x = LOWER + np.array([[1e-4, 0.3 * LENGTH[1], 0.6 * LENGTH[2]],
                          [LENGTH[0] - 4e-3, 0.3 * LENGTH[1], 0.6 * LENGTH[2]],
                          [0.8 * LENGTH[0], LENGTH[1] - 1e-3, 0.2 * LENGTH[2]],
                          [0.8 * LENGTH[0], 3e-3, 0.2 * LENGTH[2]],
                          [0.2 * LENGTH[0], 0.8 * LENGTH[1], 2e-4],
                          [0.2 * LENGTH[0] + offset - 1e-3, 0.8 * LENGTH[1], LENGTH[2] - 3.5e-3]])
    while len(x) < 90:
        p = LOWER + rng.random(3) * LENGTH
        if np.min(np.linalg.norm(_image(x - p)[0], axis=1)) > 3.4e-3:  # cores apart
            x = np.vstack([x, p])
    v = np.zeros((len(x), 3))
    v[:, 0] = RATE * x[:, 2]
    v += rng.normal(size=v.shape) * 0.01
    w = rng.normal(size=v.shape) * 3.0
    return x, v, w


RATE = 20.0
TIME = 0.0137  # the Lees-Edwards offset is RATE Lz TIME mod Lx, a third of Lx


def _image(d):
    from warpdfc.engine.periodic import minimum_image_np

    return minimum_image_np(d, LOWER, LENGTH, (True, True, True), RATE, TIME)


@pytest.fixture(scope="module")
def cell():
    return _cell_with_contacts(np.random.default_rng(7))


def _sheared_cell(device, x, v, w, lower, length, dt):
    """A Lees-Edwards cell (periodic on every axis, sheared at RATE) that integrates the virial."""
    from warpdfc.run.simulation import Simulation

    wp_device, options = engine_device(device)
    setup = make_setup(x, R_AGG, H_MORTAR, v=v, w=w)
    setup.periodic, setup.box_lower, setup.box_length, setup.shear_rate = (True,) * 3, lower, length, RATE
    setup.needs.virial = True
    return Simulation(engine_config(material=MAT, solver={"dt": dt, "check_dt": False, "gravity": [0, 0, 0]}),
                      device=wp_device, setup=setup, solver_options=options)


def test_contact_virial_equals_numpy_virial_of_the_pair_law(device, cell):

    x, v, w = cell
    dt = 1e-6
    sim = _sheared_cell(device, x, v, w, LOWER, LENGTH, dt)
    sim.state.time.assign(np.array([TIME]))
    sim.solver.request_rebuild()  # the list built at t = 0 saw other sliding images
    sim.advance(1)
    got = sim.world.contact_virial().sum(axis=0) / float(np.float32(dt))
    contacts = sim.world.contact_time().sum() / float(np.float32(dt))

    # float64: every pair by its minimum image (the image's velocity with the Lees-Edwards jump)
    # through the reference law, new contacts (no stored strain)
    mat = ref.Material(**MAT)
    want = np.zeros((3, 3))
    touching = across_z = 0
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            d, dv = _image(x[j] - x[i])
            if np.linalg.norm(d) >= 2 * (R_AGG + H_MORTAR):
                continue
            out = ref.pair(x[i], x[i] + d, v[i], v[j] + [dv, 0, 0], w[i], w[j], R_AGG, R_AGG, H_MORTAR, H_MORTAR,
                           mat, np.zeros(3), dt)
            want += np.outer(-d, out["F_i"])
            touching += 1
            across_z += abs(x[j, 2] - x[i, 2]) > 0.5 * LENGTH[2]
    assert touching > 40 and across_z >= 1  # the test means something: contacts, some across the sliding face
    assert contacts == 2 * touching
    scale = np.abs(want).max()
    np.testing.assert_allclose(got, want, rtol=2e-4, atol=2e-4 * scale)


def test_contact_virial_after_the_cell_height_changed_equals_brute_force_minimum_image(device, cell):
    """A barostat's step (`World.set_box_height`): a cell 8 % taller, sheared since t = 0, is
    brought to the height of `cell` at T_CHANGE; the centres follow affinely (to float64
    round-off), the x velocities with the affine flow, and the Lees-Edwards offset is re-based:
    at TIME the pairs' virial equals the reference law's over the minimum image found image by
    image among all 27 translates, with the sliding shift the integral of RATE Lz(t) dt (not a
    formula of the engine's), pairs across the z faces that moved among them."""

    x, v, w = cell
    t_change, taller = 0.01, 1.08 * LENGTH[2]
    centre = LOWER[2] + 0.5 * LENGTH[2]
    lower0, length0 = LOWER.copy(), LENGTH.copy()
    lower0[2], length0[2] = centre - 0.5 * taller, taller
    x0, v0 = x.copy(), v.copy()
    x0[:, 2] = centre + (x[:, 2] - centre) * (taller / LENGTH[2])
    v0[:, 0] += RATE * (x0[:, 2] - x[:, 2])
    dt = 1e-6
    sim = _sheared_cell(device, x0, v0, w, lower0, length0, dt)
    sim.state.time.assign(np.array([t_change]))
    sim.world.set_box_height(LENGTH[2])
    lower, length = sim.world.box()
    np.testing.assert_allclose(lower, LOWER, rtol=0, atol=1e-15)
    assert np.array_equal(length, LENGTH)
    np.testing.assert_allclose(sim.world.positions(), x, rtol=0, atol=1e-15)
    np.testing.assert_allclose(sim.world.velocities(), v, rtol=0, atol=1e-6)  # float32 velocities
    sim.state.time.assign(np.array([TIME]))
    sim.solver.request_rebuild()
    sim.advance(1)
    got = sim.world.contact_virial().sum(axis=0) / float(np.float32(dt))

    offset = (RATE * taller * t_change + RATE * LENGTH[2] * (TIME - t_change)) % LENGTH[0]
    mat = ref.Material(**MAT)
    want = np.zeros((3, 3))
    touching = across_z = 0
    for i in range(len(x)):
        best = None
        for n in np.ndindex(3, 3, 3):
            n = np.array(n) - 1
            d_all = x + n * LENGTH + np.array([n[2] * offset, 0.0, 0.0]) - x[i]
            dist = np.linalg.norm(d_all, axis=1)
            best = (dist, d_all, n[2]) if best is None else best
            closer = dist < best[0]
            best = (np.where(closer, dist, best[0]), np.where(closer[:, None], d_all, best[1]),
                    np.where(closer, n[2], best[2]))
        for j in range(i + 1, len(x)):
            dist, d, nz = best[0][j], best[1][j], best[2][j]
            if dist >= 2 * (R_AGG + H_MORTAR):
                continue
            out = ref.pair(x[i], x[i] + d, v[i], v[j] + [nz * RATE * LENGTH[2], 0, 0], w[i], w[j], R_AGG, R_AGG,
                           H_MORTAR, H_MORTAR, mat, np.zeros(3), dt)
            want += np.outer(-d, out["F_i"])
            touching += 1
            across_z += nz != 0
    assert touching > 40 and across_z >= 2
    scale = np.abs(want).max()
    np.testing.assert_allclose(got, want, rtol=2e-4, atol=2e-4 * scale)
