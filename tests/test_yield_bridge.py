"""The yield bridge (``material.yield_bridge``, docs/contact-extensions.md, issue 20 item 3):
off, every kernel output is bit-identical to the law before it; on, a Bingham mortar's contacts
do not depend on kappa0, and a particle on a padded plane
under a constant tangential load below the contact's yield stress holds at the analytic elastic
offset ``L s / G`` whatever kappa0 (where the published law creeps at ``L s / eta0``), and above
it slides at the published law's terminal speed ``L (s - tau0) / eta_inf``. The law itself is
checked against the float64 oracle in tests/test_law_extensions.py ("bridge" materials); its step
bound in tests/test_step_bounds.py."""
from __future__ import annotations

import math

import numpy as np
import pytest

import law_off_set
import reference_dfc as ref
from conftest import engine_config, make_setup

R_AGG, H, PAD = 2e-3, 1.5e-3, 1e-3
DENSITY = 2300.0
MASS = DENSITY * 4 / 3 * math.pi * (R_AGG + H) ** 3
G_N = 9.81
TAU0, ETA_INF, G_BRIDGE = 100.0, 50.0, 1e5


@pytest.mark.parametrize("device", law_off_set.DEVICES)
def test_off_is_bit_identical_to_the_law_before_it(device):
    """The golden contact set (pairs in every regime, a moving plane, 20 steps; written at the
    commit before the bridge): positions, velocities, spins, forces, torques and stored strains
    equal bit for bit, for the published law (explicit; shear-thinning implicit) and with every
    older extension on."""
    golden = np.load(law_off_set.GOLDEN)
    for case in law_off_set.CASES:
        for name, value in law_off_set.outputs(case, device).items():
            expected = golden[f"{case}/{device}/{name}"]
            assert value.dtype == expected.dtype and np.array_equal(value, expected), (case, name)


def test_the_bridged_law_has_no_kappa0_for_n_1():
    """With the bridge a Bingham mortar (n = 1) has no regularisation left: the contact set
    steps bit-identically at kappa0 100 and 1e7; without it, it does not (at kappa0 100 some of
    its contacts are below the regularisation rate, 0.05 1/s)."""
    for bridge, same in (({"G": 2e5}, True), (None, False)):
        a, b = (law_off_set.outputs_of(dict(law_off_set.BASE, kappa0=kappa0, yield_bridge=bridge), "implicit")
                for kappa0 in (1e2, 1e7))
        assert all(np.array_equal(a[k], b[k]) for k in ("x", "v", "force")) == same, bridge


def _on_plane(load_ratio, *, kappa0, bridge=True, duration=0.06):
    """A particle (no spin) at its equilibrium gap on the plane z = 0 under gravity with a
    tangential part that loads its contact with ``load_ratio * tau0`` of shear stress (+x).
    Returns (gap m, tangential stress Pa, samples of (t, x, v_x))."""
    from warpdfc.run.simulation import Simulation
    from warpdfc.walls.base import WallKind, WallSpec

    mat = dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=kappa0, sigma_t=2500, tau0=TAU0, eta_inf=ETA_INF,
               n=1.0, yield_bridge={"G": G_BRIDGE} if bridge else None)
    gap = ref.static_equilibrium_gap(R_AGG, H, PAD, ref.Material(**{**mat, "yield_bridge": None}), MASS, G_N)
    area = math.pi * ((R_AGG + H) ** 2 - (gap - PAD) ** 2)
    stress = load_ratio * TAU0
    g_t = stress * area / MASS
    plane = WallSpec(kind=WallKind.PLANE, origin=np.zeros(3), axis=np.array([0.0, 0.0, 1.0]), padding=PAD,
                     velocity=np.zeros(3))
    cfg = engine_config(material=mat, solver={"gravity": [g_t, 0.0, -G_N], "viscous": "implicit"})
    sim = Simulation(cfg, device="cpu", setup=make_setup([[0.0, 0.0, gap]], R_AGG, H, walls=[plane], spin=False,
                                                          density=DENSITY))
    n = int(duration / sim.dt) // 6
    samples = []
    for _ in range(6):
        sim.advance(n)
        samples.append((sim.time, sim.world.positions()[0, 0], sim.world.velocities()[0, 0]))
    return gap, stress, np.array(samples)


def test_holds_below_yield_at_the_elastic_offset_whatever_kappa0():
    """0.4 tau0: the suddenly applied load's elastic overshoot (at most twice the static
    stress) stays below the yield stress, so the bridge never slides."""
    offsets = []
    for kappa0 in (1e5, 1e6, 1e7):
        gap, stress, s = _on_plane(0.4, kappa0=kappa0)
        # the bridge strain is s / G: the contact point sits L s / G downhill, and stays there
        assert s[-1, 1] == pytest.approx(gap * stress / G_BRIDGE, rel=1e-3), (kappa0, s)
        assert abs(s[-1, 1] - s[-3, 1]) < 1e-4 * s[-1, 1], (kappa0, s)
        assert abs(s[-1, 2]) < 1e-6 * stress * gap / ETA_INF, (kappa0, s)
        offsets.append(s[-1, 1])
    assert max(offsets) - min(offsets) < 1e-3 * offsets[0]


def test_published_law_creeps_below_yield_at_the_regularisation_viscosity():
    kappa0 = 1e5
    gap, stress, s = _on_plane(0.4, kappa0=kappa0, bridge=False)
    creep = gap * stress / (kappa0 * ETA_INF)  # de_T = s / eta0 below the regularisation rate
    assert s[-1, 2] == pytest.approx(creep, rel=1e-3)


@pytest.mark.parametrize("bridge", [True, False], ids=["bridge", "published"])
def test_slides_above_yield_at_the_published_terminal_speed(bridge):
    gap, stress, s = _on_plane(1.5, kappa0=1e6, bridge=bridge)
    v_terminal = gap * (stress - TAU0) / ETA_INF  # tau0 + eta_inf gdot = s, gdot = v / L
    assert s[-1, 2] == pytest.approx(v_terminal, rel=2e-3)
    assert s[-1, 1] - s[-3, 1] == pytest.approx(v_terminal * (s[-1, 0] - s[-3, 0]), rel=5e-3)
