"""Single-contact physics of issue 8 against analytic answers: a particle on an inclined padded
plane sticks below the friction angle and slides above it (at the analytic terminal speed); with
rolling resistance it holds below ``tan(theta) = mu_roll`` and rolls above it (at the analytic
acceleration); a resting pair gains strength at the rate ``A_thix`` and flow resets it (with
``rest_strain``, only flow through that strain)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import reference_dfc as ref
from conftest import engine_config, make_setup

R_AGG, H, PAD = 2e-3, 1.5e-3, 1e-3
ETA_INF = 20.0
G = 9.81
MASS = 2300 * 4 / 3 * math.pi * (R_AGG + H) ** 3


def _material(mu, mu_roll):
    # tau0 = 0: a sliding contact resists by eta_inf alone (Newtonian), so its speed is analytic
    return dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=2500, tau0=0.0, eta_inf=ETA_INF,
                n=1.0, static_friction={"mu": mu, "k_t": 1e7},
                rolling={"k": 1e-3, "damping_ratio": 0.5, "mu": mu_roll})


def _incline(theta_deg, mu, mu_roll, duration):
    """A particle at rest at its equilibrium gap on the plane z = 0, gravity tilted by theta
    about y (downhill is +x). Returns (simulation, gap, samples of (t, x, v_x))."""
    from warpdfc.run.simulation import Simulation
    from warpdfc.walls.base import WallKind, WallSpec

    th = math.radians(theta_deg)
    mat = _material(mu, mu_roll)
    gap = ref.static_equilibrium_gap(R_AGG, H, PAD, ref.Material(**mat), MASS, G * math.cos(th))
    plane = WallSpec(kind=WallKind.PLANE, origin=np.zeros(3), axis=np.array([0.0, 0.0, 1.0]), padding=PAD,
                     velocity=np.zeros(3))
    cfg = engine_config(material=mat, solver={"gravity": [G * math.sin(th), 0.0, -G * math.cos(th)]})
    sim = Simulation(cfg, device="cpu", setup=make_setup([[0.0, 0.0, gap]], R_AGG, H, walls=[plane]))
    n = int(duration / sim.dt) // 10
    samples = []
    for _ in range(10):
        sim.advance(n)
        samples.append((sim.time, sim.world.positions()[0, 0], sim.world.velocities()[0, 0]))
    return sim, gap, np.array(samples)


FRICTION_ANGLE = math.degrees(math.atan(0.5))  # 26.6 degrees


def test_sticks_below_the_friction_angle():
    sim, _, s = _incline(FRICTION_ANGLE - 2.0, mu=0.5, mu_roll=1.0, duration=0.15)
    # after the spring has loaded (a few ms) the particle stands: no drift at all
    assert abs(s[-1, 2]) < 1e-8, s
    assert abs(s[-1, 1] - s[4, 1]) < 1e-9, s
    assert np.all(np.abs(sim.world.spins()) < 1e-5)


def test_slides_above_the_friction_angle_at_the_analytic_speed():
    theta = FRICTION_ANGLE + 2.0
    sim, gap, s = _incline(theta, mu=0.5, mu_roll=1.0, duration=0.15)
    th = math.radians(theta)
    # steady sliding: weight along the slope = Coulomb cap + viscous drag A eta_inf v / L
    area = math.pi * ((R_AGG + H) ** 2 - (gap - PAD) ** 2)
    v_terminal = gap * MASS * G * (math.sin(th) - 0.5 * math.cos(th)) / (area * ETA_INF)
    assert s[-1, 2] == pytest.approx(v_terminal, rel=3e-3)
    assert s[-1, 1] - s[4, 1] == pytest.approx(v_terminal * (s[-1, 0] - s[4, 0]), rel=1e-2)
    residual, scale = sim.world.energy_residual()
    assert abs(residual) < 1e-3 * scale  # the friction work is booked in the energy balance


ROLLING_ANGLE = math.degrees(math.atan(0.4))  # 21.8 degrees


def test_rolling_resistance_holds_below_its_angle():
    sim, _, s = _incline(ROLLING_ANGLE - 2.0, mu=2.0, mu_roll=0.4, duration=0.15)
    assert abs(s[-1, 2]) < 1e-8, s
    assert np.all(np.abs(sim.world.spins()) < 1e-5)


def test_rolls_above_its_angle_with_the_analytic_acceleration():
    theta = ROLLING_ANGLE + 2.0
    sim, gap, s = _incline(theta, mu=2.0, mu_roll=0.4, duration=0.15)
    th = math.radians(theta)
    # rolling without slip about the contact at arm a, against the slider moment mu_roll a N:
    # (j + m a^2) alpha = a m g (sin - mu_roll cos), centre acceleration a alpha
    arm = gap - PAD
    j = 0.4 * MASS * (R_AGG + H) ** 2
    accel = arm**2 * MASS * G * (math.sin(th) - 0.4 * math.cos(th)) / (j + MASS * arm**2)
    measured = np.polyfit(s[3:, 0], s[3:, 2], 1)[0]
    assert measured == pytest.approx(accel, rel=2e-2)
    w = sim.world.spins()[0]
    assert w[1] == pytest.approx(s[-1, 2] / arm, rel=2e-2)  # it rolls: v = w a
    residual, scale = sim.world.energy_residual()
    assert abs(residual) < 1e-3 * scale


def _pair(material, *, dt):
    """Two very heavy particles (they do not move measurably) whose mortar bridge is stretched
    beyond its tensile strength, so the normal force is the strength times the contact area."""
    from warpdfc.run.simulation import Simulation

    Rsum = 2 * (R_AGG + H)
    L0 = Rsum - H
    L = L0 * math.exp(0.05)  # eps_N = 0.05: E_Nm eps_N = 2500 Pa, above the strength
    x = np.array([[0.0, 0.0, 0.0], [L, 0.0, 0.0]])
    cfg = engine_config(material=material, solver={"dt": dt, "check_dt": False, "gravity": [0.0, 0.0, 0.0]})
    return Simulation(cfg, device="cpu", setup=make_setup(x, R_AGG, H, density=1e12)), L


BUILD = dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=200.0, tau0=100.0, eta_inf=20.0,
             n=1.0, A_thix=50.0)


def test_resting_pair_gains_strength_at_the_rate_a_thix():
    dt = 1e-4
    sim, L = _pair(BUILD, dt=dt)
    mat = ref.Material(**BUILD)
    times, pulls, expected = [], [], []
    for _ in range(8):
        sim.advance(2500)
        sim.solver._forces()  # the force of the current state (t_rest = steps * dt so far)
        x = sim.world.positions()
        times.append(sim.steps * dt)
        pulls.append(sim.state.force.numpy()[0, 0])
        exp = ref.pair(x[0], x[1], np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), R_AGG, R_AGG, H, H, mat,
                       np.zeros(3), dt, t_rest=sim.steps * dt)
        expected.append(exp["F_i"][0])
        area = exp["A"]
    np.testing.assert_allclose(pulls, expected, rtol=2e-4)
    rate = np.polyfit(times, np.array(pulls) / area, 1)[0]
    assert rate == pytest.approx(BUILD["A_thix"], rel=1e-3)  # Pa/s: strength grows at A_thix
    assert pulls[-1] / area == pytest.approx(BUILD["sigma_t"] + BUILD["A_thix"] * times[-1], rel=1e-3)


def test_built_up_contact_resists_a_stress_that_makes_a_fresh_one_flow_and_flow_resets_it():
    dt = 1e-4
    sim, L = _pair(BUILD, dt=dt)
    sim.advance(20000)  # 2 s at rest: yield stress 100 + 50 * 2 = 200 Pa
    t_rest = sim.steps * dt
    eta0 = BUILD["kappa0"] * BUILD["eta_inf"]
    gdot0_built = (BUILD["tau0"] + BUILD["A_thix"] * t_rest) / eta0
    # a shear rate between the fresh contact's yield rate (0.05 1/s) and the built-up one's
    gdot = 0.8 * gdot0_built
    assert gdot > BUILD["tau0"] / eta0
    sim.write("v", 1, [0.0, gdot * L, 0.0])
    sim.advance(10)
    rest = sim.state.hist_rest.numpy()
    slot = int(np.flatnonzero(sim.state.hist_id.numpy()[:, 0] == 1)[0])
    assert (sim.steps - rest[slot, 0]) * dt == pytest.approx(t_rest + 10 * dt)  # still at rest
    sim.solver._forces()
    area = math.pi * ((R_AGG + H) ** 2 - (L / 2) ** 2)
    shear = sim.state.force.numpy()[0, 1] / area
    assert shear == pytest.approx(eta0 * gdot, rel=1e-3)  # 160 Pa, held by the regularised branch
    assert shear > BUILD["tau0"]  # beyond what a fresh contact holds before it flows
    # faster than the built-up yield rate: the contact flows and its time at rest restarts
    sim.write("v", 1, [0.0, 3.0 * gdot0_built * L, 0.0])
    sim.advance(1)
    rest = sim.state.hist_rest.numpy()
    assert rest[slot, 0] == sim.steps  # t_rest = 0 at this step
    sim.solver._forces()
    normal = sim.state.force.numpy()[0, 0] / area
    assert normal == pytest.approx(BUILD["sigma_t"], rel=1e-2)  # back to the fresh strength


def _slot(sim):
    return int(np.flatnonzero(sim.state.hist_id.numpy()[:, 0] == 1)[0])


def _shear(sim, gdot, steps):
    """Shear the stretched pair at the equivalent rate `gdot` (1/s) for `steps` steps, then stop:
    particle 1 spins about z at 2 gdot, its contact point (arm L/2) moving across the contact at
    gdot L; both centres stay put (the particles are very heavy)."""
    sim.write("w", 1, [0.0, 0.0, 2.0 * gdot])
    sim.advance(steps)
    sim.write("w", 1, [0.0, 0.0, 0.0])


def _strength(sim, L):
    """The pair's tensile stress now, Pa: its strength, as the bridge is stretched beyond it."""
    sim.solver._forces()
    return sim.state.force.numpy()[0, 0] / (math.pi * ((R_AGG + H) ** 2 - (L / 2) ** 2))


STRAINED = dict(BUILD, rest_strain=0.01)


def test_flow_below_the_critical_strain_keeps_the_build_up_and_beyond_it_restarts_it():
    """``rest_strain``: a resting pair sheared (faster than its yield rate: it flows) through 0.585
    of the critical strain keeps its time at rest, and its strength goes on rising at A_thix from
    where it was; sheared as much again, the time at rest restarts at the step the flowed strain
    passes rest_strain (the 93rd), and the strain counts again from zero."""
    dt, gdot, n = 1e-4, 0.45, 130  # gdot dt = 4.5e-5 a step: 130 steps = 0.00585
    sim, L = _pair(STRAINED, dt=dt)
    sim.advance(10000)  # 1 s at rest
    eta0 = BUILD["kappa0"] * BUILD["eta_inf"]
    assert gdot > (BUILD["tau0"] + BUILD["A_thix"] * 2.0) / eta0  # it flows throughout
    _shear(sim, gdot, n)
    slot = _slot(sim)
    assert sim.state.hist_rest.numpy()[slot, 0] == 0  # at rest since the start
    assert sim.state.hist_strain.numpy()[slot, 0] == pytest.approx(n * gdot * dt, rel=1e-5)
    times, pulls = [], []
    for _ in range(5):
        sim.advance(1000)
        times.append(sim.steps * dt)
        pulls.append(_strength(sim, L))
    rate = np.polyfit(times, pulls, 1)[0]
    assert rate == pytest.approx(BUILD["A_thix"], rel=1e-3)
    np.testing.assert_allclose(pulls, BUILD["sigma_t"] + BUILD["A_thix"] * np.array(times), rtol=1e-3)
    # as much again: 0.00585 + m 4.5e-5 > 0.01 first at m = 93
    start = sim.steps
    _shear(sim, gdot, n)
    assert sim.state.hist_rest.numpy()[slot, 0] == start + 93  # t_rest = 0 from the 93rd step
    assert sim.state.hist_strain.numpy()[slot, 0] == pytest.approx((n - 93) * gdot * dt, rel=1e-5)
    sim.advance(2000)
    t_rest = (sim.steps - (start + 93)) * dt
    assert _strength(sim, L) == pytest.approx(BUILD["sigma_t"] + BUILD["A_thix"] * t_rest, rel=1e-3)


def test_without_a_critical_strain_the_first_flowing_step_restarts_the_build_up():
    """``rest_strain`` 0 (the default) is the old rule: the same sub-critical shear restarts the
    time at rest at every flowing step, and allocates no flow-strain array."""
    dt, gdot, n = 1e-4, 0.45, 130
    sim, L = _pair(BUILD, dt=dt)
    assert sim.state.hist_strain.size == 0 and not sim.model.features.rest_strain
    sim.advance(10000)
    start = sim.steps
    _shear(sim, gdot, n)
    assert sim.state.hist_rest.numpy()[_slot(sim), 0] == start + n  # reset by the last flowing step
    sim.advance(2000)
    assert _strength(sim, L) == pytest.approx(BUILD["sigma_t"] + BUILD["A_thix"] * 2000 * dt, rel=1e-3)


@pytest.mark.parametrize("extra, fixed_dt", [
    ({"static_friction": {"mu": 0.5, "k_t": 1e11}}, 1e-6),
    ({"rolling": {"k": 1000.0, "damping_ratio": 0.0, "mu": 0.5}}, 1e-6),
    ({"rolling": {"k": 1e-3, "damping_ratio": 1e4, "mu": 0.5}}, 1e-6),
])
def test_stiff_friction_or_rolling_lowers_the_stable_step(extra, fixed_dt):
    """The spring (or damper) of the new contact terms enters the elastic bound: `dt: auto`
    shrinks below the plain material's, and the old step is refused."""
    from warpdfc.validation.sweep import validate_config
    from warpdfc.errors import InputError
    from warpdfc.physics.stability import bounds_for

    base = {"scene": {"kind": "bed", "particles": 8}, "solver": {"duration": 0.01}, "output": {"interval": 0.01}}
    plain = bounds_for(validate_config(base))["bound"]
    assert plain > fixed_dt
    stiff = {**base, "material": extra}
    assert bounds_for(validate_config(stiff))["elastic"] < fixed_dt
    with pytest.raises(InputError, match="solver.dt.*elastic"):
        validate_config({**stiff, "solver": {"duration": 0.01, "dt": fixed_dt}})


THIX = dict(BUILD, A_thix=0.0, thixotropy={"T": 2.0, "m": 1.0, "beta_f": 0.5, "lambda0": 0.3})


def test_resting_contact_flocculates_as_the_analytic_structure():
    """At rest ``dlambda/dt = 1/(T lambda^m)``: ``lambda^(m+1) = lambda0^(m+1) + (m+1) t / T``;
    the mortar bridge's tensile strength is ``sigma_t (1 + lambda)``."""
    dt = 1e-4
    sim, L = _pair(THIX, dt=dt)
    th = THIX["thixotropy"]
    area = math.pi * ((R_AGG + H) ** 2 - (L / 2) ** 2)
    for k in range(4):
        sim.advance(5000)
        # the contact formed at step 0 with lambda0; each force evaluation below is one more update
        t = (sim.steps + k) * dt
        lam = (th["lambda0"] ** (th["m"] + 1) + (th["m"] + 1) * t / th["T"]) ** (1 / (th["m"] + 1))
        slot = int(np.flatnonzero(sim.state.hist_id.numpy()[:, 0] == 1)[0])
        assert sim.state.hist_lambda.numpy()[slot, 0] == pytest.approx(lam, rel=1e-6)
        assert sim.state.structure_mean.numpy()[0] == pytest.approx(lam, rel=1e-3)  # one contact: its own
        sim.solver._forces()
        strength = sim.state.force.numpy()[0, 0] / area
        assert strength == pytest.approx(THIX["sigma_t"] * (1 + lam), rel=2e-3)


def test_sheared_contact_reaches_the_structural_equilibrium():
    """At a steady rate ``gdot`` the structure settles where flocculation balances
    destructuration, ``lambda_eq = (1 / (T beta_f gdot))^(1/(m+1))``. The rate is imposed by
    spinning one very heavy particle, so the centres do not move."""
    dt = 1e-4
    sim, L = _pair(THIX, dt=dt)
    spin = 2.0  # rad/s about z: contact-point speed a_j w across the contact
    sim.write("w", 1, [0.0, 0.0, spin])
    sim.advance(100000)  # 10 s: 5 flocculation times
    arm = L / 2
    gdot = spin * arm / L
    th = THIX["thixotropy"]
    lam_eq = (1.0 / (th["T"] * th["beta_f"] * gdot)) ** (1.0 / (th["m"] + 1.0))
    slot = int(np.flatnonzero(sim.state.hist_id.numpy()[:, 0] == 1)[0])
    assert sim.state.hist_lambda.numpy()[slot, 0] == pytest.approx(lam_eq, rel=1e-3)
    assert abs(sim.world.spins()[1, 2] - spin) < 1e-6 * spin  # the rate stayed as imposed
