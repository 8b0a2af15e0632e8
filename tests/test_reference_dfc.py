"""Self-consistency of the NumPy DFC oracle (tests/reference_dfc.py) against the model page.

Hand-computed numbers come from formulas written out here again, not from the oracle."""

import math

import numpy as np
import pytest

from tests import reference_dfc as ref
from tests.reference_dfc import Material, Plane

MAT = Material(E_Nm=1.0e5, E_Na=1.0e8, alpha_a=0.25, beta=0.5, kappa0=100.0, sigma_t=None,
               tau0=100.0, eta_inf=20.0, n=1.0, mu_a=None)
R_AGG, H_MORT = 3.5e-3, 2.0e-3
Z3 = np.zeros(3)


def _axial_pair(L, mat=MAT, vi=Z3, vj=Z3, wi=Z3, wj=Z3, eps_T=Z3, dt=1e-5,
                ri=R_AGG, rj=R_AGG, hi=H_MORT, hj=H_MORT):
    return ref.pair(Z3, np.array([L, 0.0, 0.0]), vi, vj, wi, wj, ri, rj, hi, hj, mat, eps_T, dt)


def _random_contact(rng, regime, ri=3e-3, rj=4e-3, hi=2e-3, hj=1.5e-3):
    """Random pair state whose centre distance lies in the requested regime."""
    Ri, Rj = ri + hi, rj + hj
    L0 = Ri + Rj - 0.5 * (hi + hj)
    lo, hi_ = {"tension": (L0, Ri + Rj), "soft": (ri + rj, L0),
               "hard": (0.9 * (ri + rj), ri + rj)}[regime]
    L = rng.uniform(lo, hi_)
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    xi = rng.normal(size=3) * 0.01
    xj = xi + L * d
    vi, vj = rng.normal(size=3) * 0.05, rng.normal(size=3) * 0.05
    wi, wj = rng.normal(size=3) * 5.0, rng.normal(size=3) * 5.0
    eps_T = rng.normal(size=3) * 1e-4 if regime == "hard" else Z3
    return xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, eps_T


# --------------------------------------------------------------------------------------------
# viscosity
# --------------------------------------------------------------------------------------------
def test_viscosity_branches_by_hand():
    mat = Material(tau0=100.0, eta_inf=20.0, kappa0=100.0, n=1.0)
    eta0 = 2000.0
    gdot0 = 100.0 / 2000.0  # 0.05 1/s
    assert ref.viscosity(mat, 0.0) == eta0
    assert ref.viscosity(mat, 0.01) == eta0
    assert ref.viscosity(mat, gdot0) == eta0  # gdot <= gdot0 branch
    # above gdot0: tau0/gdot + eta_inf * gdot^(n-1)
    assert ref.viscosity(mat, 2.0) == pytest.approx(100.0 / 2.0 + 20.0, rel=1e-15)
    # shear-thinning and shear-thickening
    thin = Material(tau0=50.0, eta_inf=10.0, kappa0=100.0, n=0.5)
    assert ref.viscosity(thin, 4.0) == pytest.approx(50.0 / 4.0 + 10.0 * 4.0**-0.5, rel=1e-15)
    assert ref.viscosity(thin, 0.04) == 1000.0  # gdot0 = 0.05
    thick = Material(tau0=50.0, eta_inf=10.0, kappa0=100.0, n=1.5)
    assert ref.viscosity(thick, 9.0) == pytest.approx(50.0 / 9.0 + 10.0 * 3.0, rel=1e-15)


def test_viscosity_jump_at_gdot0_is_what_the_page_says():
    # The page's law is not continuous at gdot0: just above it eta = eta0 + eta_inf gdot0^(n-1).
    for n in (0.5, 1.0, 1.7):
        mat = Material(tau0=200.0, eta_inf=30.0, kappa0=100.0, n=n)
        eta0 = 3000.0
        gdot0 = 200.0 / eta0
        below = ref.viscosity(mat, gdot0)
        above = ref.viscosity(mat, gdot0 * (1.0 + 1e-12))
        assert below == eta0
        assert above - below == pytest.approx(30.0 * gdot0 ** (n - 1.0), rel=1e-6)


# --------------------------------------------------------------------------------------------
# pair: geometry, regimes, stresses by hand
# --------------------------------------------------------------------------------------------
def test_no_contact_gives_zero():
    Rsum = 2 * (R_AGG + H_MORT)
    for L in (Rsum, Rsum * 1.01, 1.0):
        res = _axial_pair(L, vi=np.array([1.0, 2, 3]), wj=np.array([5.0, 0, 0]))
        assert res["regime"] == "none"
        for k in ("F_i", "F_j", "M_i", "M_j", "eps_T_new"):
            assert np.all(res[k] == 0.0)


def test_regime_thresholds():
    r, h = R_AGG, H_MORT
    L0 = 2 * r + h  # equal h: L0 = r_i + r_j + h
    assert _axial_pair(2 * (r + h) * (1 - 1e-9))["regime"] == "tension"
    assert _axial_pair(L0)["regime"] == "tension"  # eps_N = 0 belongs to tension
    assert _axial_pair(L0 * (1 - 1e-9))["regime"] == "soft"
    assert _axial_pair(2 * r * (1 + 1e-9))["regime"] == "soft"
    assert _axial_pair(2 * r * (1 - 1e-9))["regime"] == "hard"


def test_axial_soft_pair_by_hand():
    r, h = R_AGG, H_MORT
    R = r + h
    L = 2 * r + 0.6 * h
    res = _axial_pair(L)
    L0 = 2 * R - h
    eps_N = math.log(L / L0)
    a_i = L / 2  # equal spheres
    A = math.pi * (R**2 - a_i**2)
    assert res["L0"] == pytest.approx(L0, rel=1e-15)
    assert res["eps_N"] == pytest.approx(eps_N, rel=1e-14)
    assert res["eps_a"] == pytest.approx(math.log(2 * r / L0), rel=1e-14)
    assert res["a_i"] == pytest.approx(a_i, rel=1e-14)
    assert res["a_j"] == pytest.approx(a_i, rel=1e-14)
    assert res["A"] == pytest.approx(A, rel=1e-12)
    assert res["regime"] == "soft"
    s_N = 1.0e5 * eps_N  # negative: compression pushes i away from j (-x)
    np.testing.assert_allclose(res["F_i"], [A * s_N, 0, 0], rtol=1e-12)
    assert res["F_i"][0] < 0.0
    np.testing.assert_allclose(res["M_i"], 0.0, atol=1e-30)


def test_unequal_contact_circle_by_hand():
    ri, rj, hi, hj = 2e-3, 4e-3, 1e-3, 3e-3
    Ri, Rj = ri + hi, rj + hj
    L = 9.0e-3
    res = _axial_pair(L, ri=ri, rj=rj, hi=hi, hj=hj)
    a_i = (Ri**2 - Rj**2 + L**2) / (2 * L)
    assert res["a_i"] == pytest.approx(a_i, rel=1e-14)
    assert res["a_j"] == pytest.approx(L - a_i, rel=1e-14)
    assert res["A"] == pytest.approx(math.pi * (Ri**2 - a_i**2), rel=1e-12)
    # the circle lies on both spheres
    assert res["a_i"] ** 2 + res["A"] / math.pi == pytest.approx(Ri**2, rel=1e-12)
    assert res["a_j"] ** 2 + res["A"] / math.pi == pytest.approx(Rj**2, rel=1e-12)
    assert res["L0"] == pytest.approx(Ri + Rj - 0.5 * (hi + hj), rel=1e-15)


def test_tension_and_cap():
    r, h = R_AGG, H_MORT
    L0 = 2 * r + h
    L = L0 * 1.02
    eps_N = math.log(1.02)
    res = _axial_pair(L)
    assert res["regime"] == "tension"
    assert res["s_N"] == pytest.approx(1.0e5 * eps_N, rel=1e-12)
    assert res["F_i"][0] > 0.0  # tension pulls i toward j
    capped = Material(E_Nm=1.0e5, sigma_t=500.0)
    assert _axial_pair(L, mat=capped)["s_N"] == 500.0  # E eps = 1980 Pa > 500
    assert _axial_pair(L0 * 1.001, mat=capped)["s_N"] == pytest.approx(1e5 * math.log(1.001))
    # the cap acts in tension only
    assert _axial_pair(L0 * 0.98, mat=capped)["s_N"] == pytest.approx(1e5 * math.log(0.98))


def test_normal_stress_continuity():
    r, h = R_AGG, H_MORT
    Lh = 2 * r
    below = _axial_pair(Lh * (1 - 1e-12))
    above = _axial_pair(Lh * (1 + 1e-12))
    assert below["regime"] == "hard" and above["regime"] == "soft"
    # E_Na eps jump would be 1e8 * 1e-12 at most; s_N is ~ -1e5 * 0.25
    assert below["s_N"] == pytest.approx(above["s_N"], rel=1e-8)
    assert below["s_N"] == pytest.approx(1e5 * below["eps_a"], rel=1e-8)
    # hard branch slope is E_Na
    deep = _axial_pair(Lh * 0.99)
    assert deep["s_N"] == pytest.approx(1e5 * deep["eps_a"] + 1e8 * (math.log(0.99)), rel=1e-10)
    # continuity at eps_N = 0
    L0 = 2 * r + h
    assert abs(_axial_pair(L0 * (1 - 1e-12))["s_N"]) < 1e-6
    assert abs(_axial_pair(L0 * (1 + 1e-12))["s_N"]) < 1e-6


def test_kinematics_sign_conventions():
    # du = u_j - u_i with arms a_i e_N (from i) and -a_j e_N (from j), misprint 2 fixed
    L = 2 * R_AGG + 0.5 * H_MORT
    wi = np.array([0.0, 0.0, 3.0])
    wj = np.array([0.0, 0.0, -2.0])
    vj = np.array([0.1, 0.2, 0.0])
    res = _axial_pair(L, vj=vj, wi=wi, wj=wj)
    a = L / 2
    u_i = np.cross(wi, [a, 0, 0])
    u_j = vj + np.cross(wj, [-a, 0, 0])
    np.testing.assert_allclose(res["du"], u_j - u_i, rtol=1e-14)
    de = (u_j - u_i) / L
    assert res["deps_N"] == pytest.approx(de[0], rel=1e-14)
    np.testing.assert_allclose(res["de_T"], [0.0, de[1], de[2]], rtol=1e-14, atol=1e-300)
    gdot = math.sqrt(0.5 * de[0] ** 2 + de[1] ** 2 + de[2] ** 2)
    assert res["gdot"] == pytest.approx(gdot, rel=1e-14)
    eta = 100.0 / gdot + 20.0 if gdot > 0.05 else 2000.0
    assert res["eta"] == pytest.approx(eta, rel=1e-14)
    np.testing.assert_allclose(res["s_v"], eta * np.array([0.5 * de[0], de[1], de[2]]),
                               rtol=1e-13)


@pytest.mark.parametrize("regime", ["tension", "soft", "hard"])
def test_action_reaction_and_moments(regime):
    rng = np.random.default_rng({"tension": 1, "soft": 2, "hard": 3}[regime])
    mat = Material(mu_a=0.4, sigma_t=2000.0)
    for _ in range(20):
        args = _random_contact(rng, regime)
        xi, xj = args[0], args[1]
        res = ref.pair(*args[:10], mat, args[10], 1e-5)
        assert res["regime"] == regime
        np.testing.assert_array_equal(res["F_j"], -res["F_i"])
        e = res["e_N"]
        np.testing.assert_allclose(res["M_i"], np.cross(res["a_i"] * e, res["F_i"]), rtol=1e-14)
        np.testing.assert_allclose(res["M_j"], np.cross(res["a_j"] * e, res["F_i"]), rtol=1e-14)
        # torque about the origin balances: angular momentum is conserved by every contact
        total = (np.cross(xi, res["F_i"]) + np.cross(xj, res["F_j"]) + res["M_i"] + res["M_j"])
        scale = np.linalg.norm(res["F_i"]) * (np.linalg.norm(xi) + np.linalg.norm(xj) + 1e-2)
        assert np.linalg.norm(total) <= 1e-12 * scale
        # moments of both bodies are normal to e_N (no twisting torque)
        assert abs(np.dot(res["M_i"], e)) <= 1e-12 * np.linalg.norm(res["M_i"]) + 1e-300


@pytest.mark.parametrize("regime", ["tension", "soft", "hard"])
def test_swapping_i_and_j_mirrors_the_result(regime):
    rng = np.random.default_rng(10)
    for _ in range(10):
        xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, eps = _random_contact(rng, regime)
        a = ref.pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, MAT, eps, 1e-5)
        b = ref.pair(xj, xi, vj, vi, wj, wi, rj, ri, hj, hi, MAT, -eps, 1e-5)
        np.testing.assert_allclose(b["F_i"], a["F_j"], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(b["M_i"], a["M_j"], rtol=1e-10, atol=1e-17)
        np.testing.assert_allclose(b["M_j"], a["M_i"], rtol=1e-10, atol=1e-17)
        np.testing.assert_allclose(b["eps_T_new"], -a["eps_T_new"], rtol=1e-10, atol=1e-20)


def test_viscous_stress_dissipates():
    # elastic moduli zero: only s_v acts. Power of the contact forces on both bodies,
    # F_i.v_i + M_i.w_i + F_j.v_j + M_j.w_j = -F_i.du = F_j.du = -A eta L gdot^2 <= 0.
    mat = Material(E_Nm=0.0, E_Na=0.0, tau0=100.0, eta_inf=20.0, n=0.7)
    rng = np.random.default_rng(5)
    for regime in ("tension", "soft", "hard"):
        for _ in range(20):
            xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, _e = _random_contact(rng, regime)
            res = ref.pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, mat, Z3, 1e-5)
            power = (res["F_i"] @ vi + res["M_i"] @ wi + res["F_j"] @ vj + res["M_j"] @ wj)
            expected = -res["A"] * res["eta"] * res["L"] * res["gdot"] ** 2
            assert power <= 0.0
            assert res["F_j"] @ res["du"] <= 0.0
            assert power == pytest.approx(expected, rel=1e-9, abs=1e-300)


# --------------------------------------------------------------------------------------------
# hard-contact tangential history
# --------------------------------------------------------------------------------------------
def test_hard_history_increment_and_reset():
    L = 2 * R_AGG * 0.999
    vj = np.array([0.0, 0.02, 0.0])
    dt = 1e-5
    res = _axial_pair(L, vj=vj, dt=dt)
    assert res["regime"] == "hard"
    de_T = np.array([0.0, 0.02 / L, 0.0])
    np.testing.assert_allclose(res["eps_T_new"], de_T * dt, rtol=1e-14)
    np.testing.assert_allclose(res["s_T"], 0.25 * 1e8 * de_T * dt, rtol=1e-14)
    # stored strain drags i along with j (force on i along +y: elastic + viscous)
    assert res["F_i"][1] > 0.0
    # out of hard contact the stored strain is dropped and s_T vanishes
    soft = _axial_pair(2 * R_AGG * 1.01, vj=vj, eps_T=np.array([0, 1e-3, 0]))
    assert soft["regime"] == "soft"
    assert np.all(soft["eps_T_new"] == 0.0) and np.all(soft["s_T"] == 0.0)


def test_hard_history_rotation_keeps_length():
    L = 2 * R_AGG * 0.995
    eps_old = np.array([3e-4, 4e-4, 0.0])  # has a normal (x) component of 3e-4
    res = _axial_pair(L, eps_T=eps_old)  # no motion: de_T = 0
    np.testing.assert_allclose(res["eps_T_new"], [0.0, 5e-4, 0.0], rtol=1e-14, atol=1e-20)
    # purely normal stored strain: projection vanishes, it is dropped
    res = _axial_pair(L, eps_T=np.array([2e-4, 0.0, 0.0]))
    assert np.all(res["eps_T_new"] == 0.0)
    # random: new vector is tangent, with the old length (+ increment)
    rng = np.random.default_rng(7)
    for _ in range(10):
        xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, eps = _random_contact(rng, "hard")
        r0 = ref.pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, MAT, eps, 0.0)
        assert abs(r0["eps_T_new"] @ r0["e_N"]) < 1e-15 * np.linalg.norm(eps)
        assert np.linalg.norm(r0["eps_T_new"]) == pytest.approx(np.linalg.norm(eps), rel=1e-13)
        r1 = ref.pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, MAT, eps, 2e-5)
        np.testing.assert_allclose(r1["eps_T_new"], r0["eps_T_new"] + r1["de_T"] * 2e-5,
                                   rtol=1e-12, atol=1e-20)


def test_coulomb_cap():
    mat = Material(mu_a=0.3)
    L = 2 * R_AGG * 0.999
    eps_old = np.array([0.0, 0.0, 5e-2])  # far above the cap
    res = _axial_pair(L, mat=mat, eps_T=eps_old, dt=0.0)
    s_T = np.linalg.norm(res["s_T"])
    assert s_T == pytest.approx(0.3 * abs(res["s_N"]), rel=1e-13)
    np.testing.assert_allclose(res["eps_T_new"] / np.linalg.norm(res["eps_T_new"]), [0, 0, 1])
    assert np.linalg.norm(res["eps_T_new"]) == pytest.approx(s_T / (0.25 * 1e8), rel=1e-13)
    # below the cap nothing changes
    small = np.array([0.0, 0.0, 1e-6])
    res = _axial_pair(L, mat=mat, eps_T=small, dt=0.0)
    np.testing.assert_allclose(res["eps_T_new"], small, rtol=1e-15)


# --------------------------------------------------------------------------------------------
# walls
# --------------------------------------------------------------------------------------------
def _floor(L, v=Z3, w=Z3, u_wall=Z3, p=1e-3, eps_T=Z3, mat=MAT, dt=1e-5, r=R_AGG, h=H_MORT):
    x = np.array([0.0, 0.0, L])
    return ref.wall(x, v, w, r, h, mat, L, np.array([0.0, 0.0, -1.0]), u_wall, p, eps_T, dt)


def test_plane_distance():
    L, e = ref.plane_distance([1.0, 2.0, 0.3], [0, 0, 0.1], [0, 0, 2.0])
    assert L == pytest.approx(0.2, rel=1e-15)
    np.testing.assert_array_equal(e, [0, 0, -1.0])


def test_wall_geometry_and_regimes_by_hand():
    r, h, p = R_AGG, H_MORT, 1e-3
    R = r + h
    L0 = r + h / 2 + p
    assert _floor(R + p)["regime"] == "none"
    assert np.all(_floor(R + p)["F"] == 0.0)
    assert _floor(L0)["regime"] == "tension"
    assert _floor(L0 * 0.999)["regime"] == "soft"
    assert _floor(r * 1.0001)["regime"] == "soft"
    assert _floor(r * 0.9999)["regime"] == "hard"
    L = 0.5 * (r + L0)
    res = _floor(L)
    a = L - p
    A = math.pi * (R**2 - a**2)
    assert res["L0"] == pytest.approx(L0, rel=1e-15)
    assert res["eps_a"] == pytest.approx(math.log(r / L0), rel=1e-14)
    assert res["A"] == pytest.approx(A, rel=1e-12)
    s_N = 1e5 * math.log(L / L0)
    np.testing.assert_allclose(res["F"], [0, 0, -A * s_N], rtol=1e-12)  # pushes up
    assert res["F"][2] > 0
    # centre inside the padding: a < 0 uses the full disc
    deep = _floor(0.3e-3, p=p, r=0.4e-3, h=0.2e-3)
    assert deep["A"] == pytest.approx(math.pi * 0.6e-3**2, rel=1e-14)
    assert deep["regime"] == "hard"
    # tension toward the wall (adhesion)
    assert _floor(L0 * 1.01)["F"][2] < 0


def test_wall_kinematics_moment_and_drag():
    L = R_AGG + 0.3 * H_MORT + 1e-3
    p = 1e-3
    a = L - p
    v = np.array([0.01, 0.0, -0.002])
    w = np.array([0.0, 4.0, 0.0])
    u_wall = np.array([0.05, 0.0, 0.0])
    res = _floor(L, v=v, w=w, u_wall=u_wall, p=p)
    u_p = v + np.cross(w, [0, 0, -a])
    np.testing.assert_allclose(res["du"], u_wall - u_p, rtol=1e-14)
    np.testing.assert_allclose(res["M"], np.cross([0, 0, -a], res["F"]), rtol=1e-14)
    # a wall sliding in +x drags the particle along +x
    still = _floor(L, u_wall=u_wall, p=p)
    assert still["F"][0] > 0
    # and the wall viscous force dissipates: F.du >= 0 for the force on the particle
    mat0 = Material(E_Nm=0.0, E_Na=0.0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        rr = _floor(rng.uniform(0.8 * R_AGG, R_AGG + H_MORT + p), v=rng.normal(size=3),
                    w=rng.normal(size=3) * 10, u_wall=rng.normal(size=3), p=p, mat=mat0)
        assert rr["F"] @ rr["du"] >= 0.0


def test_wall_hard_history():
    L = 0.99 * R_AGG
    res = _floor(L, u_wall=np.array([0.0, 0.01, 0.0]), dt=1e-5)
    assert res["regime"] == "hard"
    np.testing.assert_allclose(res["eps_T_new"], [0.0, 0.01 / L * 1e-5, 0.0], rtol=1e-14)
    assert np.all(_floor(1.01 * R_AGG, eps_T=np.array([1e-3, 0, 0]))["eps_T_new"] == 0.0)


@pytest.mark.parametrize("E_Nm, rho", [(1.0e5, 2200.0), (1.5e4, 2300.0), (2.0e3, 2.0e5)])
def test_static_equilibrium_gap_force_balance(E_Nm, rho):
    r, h, p = R_AGG, H_MORT, 1.5e-3
    mat = Material(E_Nm=E_Nm)
    m = ref.mass(rho, r, h)
    L = ref.static_equilibrium_gap(r, h, p, mat, m, 9.81)
    res = _floor(L, p=p, mat=mat)
    assert res["eps_N"] < 0.0
    assert res["F"][2] == pytest.approx(m * 9.81, rel=1e-10)
    assert L < r + h / 2 + p
    if E_Nm == 2.0e3 and rho == 2.0e5:
        assert res["regime"] == "hard"  # a heavy, soft-mortar case reaches the aggregate


# --------------------------------------------------------------------------------------------
# integrator
# --------------------------------------------------------------------------------------------
def test_masses():
    assert ref.mass(2000.0, 3e-3, 2e-3) == pytest.approx(2000 * 4 / 3 * math.pi * 5e-3**3)
    assert ref.inertia(2000.0, 3e-3, 2e-3) == pytest.approx(
        0.4 * ref.mass(2000.0, 3e-3, 2e-3) * 25e-6)


def test_integrator_one_step_by_hand():
    x = np.array([[0.0, 0.0, 0.0], [2 * R_AGG + 0.5 * H_MORT, 0.0, 0.0]])
    v = np.array([[0.01, 0.0, 0.0], [-0.01, 0.002, 0.0]])
    w = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]])
    dt = 1e-5
    g = np.array([0.0, 0.0, -9.81])
    out = ref.integrate(x, v, w, R_AGG, H_MORT, 2200.0, MAT, dt, 1, g=g)
    res = ref.pair(x[0], x[1], v[0], v[1], w[0], w[1], R_AGG, R_AGG, H_MORT, H_MORT, MAT, Z3, dt)
    m = ref.mass(2200.0, R_AGG, H_MORT)
    jr = ref.inertia(2200.0, R_AGG, H_MORT)
    v1 = v + dt * (np.array([res["F_i"], res["F_j"]]) / m + g)
    w1 = w + dt * np.array([res["M_i"], res["M_j"]]) / jr
    x1 = x + dt * v1
    np.testing.assert_allclose(out["v"][-1], v1, rtol=1e-15)
    np.testing.assert_allclose(out["w"][-1], w1, rtol=1e-15)
    np.testing.assert_allclose(out["x"][-1], x1, rtol=1e-15)
    assert out["t"].tolist() == [0.0, dt]


def test_two_particle_collision_conserves_momentum():
    # head-on-ish collision with an offset (spins up both), no gravity: linear and angular
    # momentum are conserved by the contact law to round-off; the particles reach hard contact.
    r, h = R_AGG, H_MORT
    x = np.array([[0.0, 0.0, 0.0], [2 * r + 0.3 * h, 1e-3, 0.0]])
    v = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    w = np.zeros((2, 3))
    mat = Material(E_Nm=1e5, E_Na=1e8, tau0=20.0, eta_inf=0.05, mu_a=0.5)
    out = ref.integrate(x, v, w, r, h, 2200.0, mat, 2e-6, 600, g=(0, 0, 0), record_every=50)
    m, jr = out["m"], out["j"]
    P = (m[None, :, None] * out["v"]).sum(axis=1)
    Lang = (m[None, :, None] * np.cross(out["x"], out["v"]) + jr[None, :, None] * out["w"]
            ).sum(axis=1)
    np.testing.assert_allclose(P, P[0][None, :].repeat(len(P), 0), atol=1e-15)
    # symplectic Euler keeps it exactly: x_{n+1} x v_{n+1} = x_n x v_{n+1}, and the contact
    # torques balance about the origin at x_n
    assert np.abs(Lang - Lang[0]).max() < 1e-12 * np.abs(Lang).max()
    assert np.abs(out["w"]).max() > 0.0
    gaps = np.linalg.norm(out["x"][:, 1] - out["x"][:, 0], axis=1)
    assert gaps.min() < 2 * r  # went hard


def test_settling_on_padded_plane_reaches_equilibrium_gap():
    r, h, p = R_AGG, H_MORT, 1e-3
    mat = Material(E_Nm=1e5, tau0=100.0, eta_inf=5.0)
    L0 = r + h / 2 + p
    x = np.array([[0.0, 0.0, L0]])  # dropped at the zero-stress distance, at rest
    out = ref.integrate(x, np.zeros((1, 3)), np.zeros((1, 3)), r, h, 2200.0, mat, 1e-4, 1500,
                        g=(0, 0, -9.81), planes=[Plane(point=(0, 0, 0), normal=(0, 0, 1),
                                                       padding=p)], record_every=100)
    m = ref.mass(2200.0, r, h)
    L_eq = ref.static_equilibrium_gap(r, h, p, mat, m, 9.81)
    assert out["x"][-1, 0, 2] == pytest.approx(L_eq, rel=1e-10)
    assert abs(out["v"][-1, 0, 2]) < 1e-8
    assert out["wall_regime"][(0, 0)] == "soft"
