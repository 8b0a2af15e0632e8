"""The Warp DFC pair and wall law against the independent float64 NumPy oracle
(`tests/reference_dfc.py`), for random pairs in every regime: force, moment, action-reaction,
and the updated hard-contact shear history."""
from __future__ import annotations

import math

import numpy as np
import pytest

import reference_dfc as ref
from conftest import engine_config, engine_device, make_setup

MATERIALS = {
    "bingham": dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=None, tau0=100, eta_inf=20,
                    n=1.0, mu_a=None),
    "thinning-capped": dict(E_Nm=2e6, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=800, tau0=300,
                            eta_inf=30, n=0.7, mu_a=0.3),
    "thickening-soft": dict(E_Nm=1.5e4, E_Na=3e8, alpha_a=0.4, beta=0.8, kappa0=50, sigma_t=200, tau0=20,
                            eta_inf=15, n=1.4, mu_a=None),
}
REGIMES = ("tension", "soft", "hard", "none")
DT = 1e-6


def _sim(setup, material, device="cpu"):
    from warpdfc.run.simulation import Simulation

    cfg = engine_config(material=material, solver={"dt": DT, "check_dt": False})
    warp_device, solver_options = engine_device(device)
    return Simulation(cfg, device=warp_device, setup=setup, solver_options=solver_options)


def _random_pairs(rng, n_pairs, material):
    """Pairs far apart from each other (some at negative coordinates), each in a chosen regime
    away from regime and viscosity thresholds so that float32 cannot flip a branch."""
    xs, rs, hs, vs, ws, regimes = [], [], [], [], [], []
    mat = ref.Material(**material)
    eta0 = material["kappa0"] * material["eta_inf"]
    k = 0
    while len(regimes) < n_pairs:
        regime = REGIMES[k % 4]
        k += 1
        ri, rj = rng.uniform(1e-3, 5e-3, 2)
        hi, hj = rng.uniform(1e-3, 4e-3, 2)
        Ri, Rj = ri + hi, rj + hj
        L0 = Ri + Rj - 0.5 * (hi + hj)
        lo_hi = {"tension": (L0 * 1.002, (Ri + Rj) * 0.998), "soft": ((ri + rj) * 1.002, L0 * 0.998),
                 "hard": ((ri + rj) * 0.97, (ri + rj) * 0.998), "none": ((Ri + Rj) * 1.001, (Ri + Rj) * 1.05)}[regime]
        if lo_hi[0] >= lo_hi[1]:
            continue
        L = rng.uniform(*lo_hi)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        base = np.array([-3.0 + 0.05 * len(regimes), rng.uniform(-1, 1), rng.uniform(-1, 1)])
        xi, xj = base, base + L * e
        scale = 10 ** rng.uniform(-4, -1)  # m/s: slow (below gdot0) to fast
        vi, vj = rng.normal(size=(2, 3)) * scale
        wi, wj = rng.normal(size=(2, 3)) * scale / 3e-3
        res = ref.pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, mat, np.zeros(3), DT)
        if res["regime"] != regime:
            continue
        if regime != "none" and abs(res["gdot"] - material["tau0"] / eta0) < 0.02 * material["tau0"] / eta0:
            continue  # the viscosity jumps at gdot0; stay clear of it
        xs += [xi, xj]
        rs += [ri, rj]
        hs += [hi, hj]
        vs += [vi, vj]
        ws += [wi, wj]
        regimes.append(regime)
    return (np.array(xs), np.array(rs), np.array(hs), np.array(vs), np.array(ws), regimes)


@pytest.mark.parametrize("name", list(MATERIALS))
def test_pair_law_matches_numpy_reference(name, device):
    material = MATERIALS[name]
    rng = np.random.default_rng(sum(map(ord, name)))
    x, r, h, v, w, regimes = _random_pairs(rng, 80, material)
    sim = _sim(make_setup(x, r, h, v=v, w=w), material, device)
    state = sim.state
    # stored shear strain of hard pairs from "the last step": random, in any direction (the law
    # must turn it into the current tangent plane), owned by each side with opposite signs
    stored = rng.normal(size=(len(regimes), 3)) * 2e-4
    now = 5
    state.step.assign(np.array([now], np.int32))
    hid, heps, hstamp = state.hist_id.numpy(), state.hist_eps.numpy(), state.hist_stamp.numpy()
    for p, regime in enumerate(regimes):
        if regime == "hard":
            i, j = 2 * p, 2 * p + 1
            hid[0, i], heps[0, i], hstamp[0, i] = j, stored[p], now - 1
            hid[0, j], heps[0, j], hstamp[0, j] = i, -stored[p], now - 1
    state.hist_id.assign(hid)
    state.hist_eps.assign(heps)
    state.hist_stamp.assign(hstamp)

    sim.solver.compute_forces()
    F = state.force.numpy().astype(np.float64)
    M = state.torque.numpy().astype(np.float64)
    heps_new = state.hist_eps.numpy()
    hid_new = state.hist_id.numpy()
    mat = ref.Material(**material)
    seen = set()
    for p, regime in enumerate(regimes):
        i, j = 2 * p, 2 * p + 1
        eps_T = stored[p] if regime == "hard" else np.zeros(3)
        exp = ref.pair(x[i], x[j], v[i], v[j], w[i], w[j], r[i], r[j], h[i], h[j], mat, eps_T, DT)
        assert exp["regime"] == regime
        seen.add(regime)
        scale_F = np.linalg.norm(exp["F_i"]) + 1e-12
        scale_M = max(np.linalg.norm(exp["M_i"]), np.linalg.norm(exp["M_j"]), scale_F * 1e-3)
        ctx = f"pair {p} ({regime})"
        np.testing.assert_allclose(F[i], exp["F_i"], rtol=0, atol=2e-4 * scale_F, err_msg=ctx)
        np.testing.assert_allclose(F[j], exp["F_j"], rtol=0, atol=2e-4 * scale_F, err_msg=ctx)
        np.testing.assert_allclose(M[i], exp["M_i"], rtol=0, atol=2e-4 * scale_M, err_msg=ctx)
        np.testing.assert_allclose(M[j], exp["M_j"], rtol=0, atol=2e-4 * scale_M, err_msg=ctx)
        if regime == "none":
            assert np.all(F[i] == 0) and np.all(M[i] == 0)
        if regime == "hard":
            slot = int(np.flatnonzero(hid_new[:, i] == j)[0])
            np.testing.assert_allclose(heps_new[slot, i], exp["eps_T_new"], rtol=0,
                                       atol=1e-4 * np.linalg.norm(exp["eps_T_new"]), err_msg=ctx)
    assert seen == set(REGIMES)


def _closest_cone_point(P, A, B):
    t = np.clip(np.dot(P - A, B - A) / np.dot(B - A, B - A), 0, 1)
    return A + t * (B - A)


def _wall_geometry(spec, x):
    """Distance to the core surface and unit normal particle -> wall, by plain geometry."""
    from warpdfc.walls.base import WallKind

    a = np.asarray(spec.axis, float)
    d = x - spec.origin
    if spec.kind == WallKind.PLANE:
        return [(d @ a, -a)]
    s = d @ a
    radial = d - s * a
    rho = np.linalg.norm(radial)
    u = radial / rho
    if spec.kind == WallKind.CYLINDER:
        return [(spec.radius0 - rho, u)] if spec.inside else [(rho - spec.radius0, -u)]
    if spec.kind == WallKind.CONE:
        A, B = np.array([0.0, spec.radius0]), np.array([spec.length, spec.radius1])
        C = _closest_cone_point(np.array([s, rho]), A, B)
        gap = C - np.array([s, rho])
        L = np.linalg.norm(gap)
        n2 = gap / L
        return [(L, n2[0] * a + n2[1] * u)]  # the particle is on the wall's open side
    if not spec.inside:
        q = np.clip(x, spec.origin - spec.half, spec.origin + spec.half)
        return [(np.linalg.norm(q - x), (q - x) / np.linalg.norm(q - x))]
    out = []
    for k in range(3):
        for sign in (-1.0, 1.0):
            e = np.zeros(3)
            e[k] = sign
            out.append((spec.half[k] - sign * d[k], e))
    return out


def _wall_cases():
    from warpdfc.walls.base import WallKind, WallSpec

    return {
        "plane": WallSpec(kind=WallKind.PLANE, origin=np.array([0.1, -0.2, -0.3]),
                          axis=np.array([0.2, 0.3, 1.0]) / np.linalg.norm([0.2, 0.3, 1.0]), padding=1e-3,
                          velocity=np.array([0.01, 0.0, -0.02])),
        "cylinder-inside": WallSpec(kind=WallKind.CYLINDER, origin=np.array([0.0, 0.0, -0.05]),
                                    axis=np.array([0.0, 0.0, 1.0]), radius0=0.03, inside=True, padding=1.5e-3),
        "cylinder-outside": WallSpec(kind=WallKind.CYLINDER, origin=np.array([0.0, 0.0, -0.05]),
                                     axis=np.array([1.0, 0.0, 0.0]), radius0=0.01, inside=False, padding=1e-3,
                                     velocity=np.array([0.0, 0.02, 0.0])),
        "cone-inside": WallSpec(kind=WallKind.CONE, origin=np.array([0.0, 0.0, 0.0]), axis=np.array([0.0, 0.0, 1.0]),
                                radius0=0.019, radius1=0.0095, length=0.057, inside=True, padding=1e-3,
                                velocity=np.array([0.0, 0.0, 0.01])),
        "box-inside": WallSpec(kind=WallKind.BOX, origin=np.array([0.0, 0.0, 0.0]), half=np.array([0.02, 0.03, 0.04]),
                               inside=True, padding=1e-3),
        "cone-outside": WallSpec(kind=WallKind.CONE, origin=np.array([0.01, 0.0, 0.0]), axis=np.array([0.0, 0.0, 1.0]),
                                 radius0=0.03, radius1=0.012, length=0.05, inside=False, padding=1e-3),
        "box-outside": WallSpec(kind=WallKind.BOX, origin=np.array([0.0, 0.0, -0.01]),
                                half=np.array([0.02, 0.01, 0.03]), inside=False, padding=1e-3,
                                velocity=np.array([0.0, 0.0, -0.03])),
    }


@pytest.mark.parametrize("wall_name", list(_wall_cases()))
def test_wall_law_matches_numpy_reference(wall_name, device):
    """Particles near one wall, each in a regime (tension, soft, hard) against it; the wall
    carries its own material for the cylinder cases."""
    spec = _wall_cases()[wall_name]
    material = MATERIALS["thinning-capped"]
    if wall_name.startswith("cylinder"):
        spec.material = {"tau0": 50.0, "E_Nm": 1e5}
    rng = np.random.default_rng(len(wall_name))
    wall_mat = ref.Material(**{**material, **spec.material})
    xs, rs, hs, vs, ws, want = [], [], [], [], [], []
    for k in range(60):
        regime = ("tension", "soft", "hard")[k % 3]
        r, h = rng.uniform(1.5e-3, 4e-3), rng.uniform(1e-3, 3e-3)
        p = spec.padding
        L0 = r + 0.5 * h + p
        L = rng.uniform(*{"tension": (L0 * 1.01, (r + h + p) * 0.99), "soft": (r * 1.01, L0 * 0.99),
                          "hard": (r * 0.95, r * 0.995)}[regime])
        # a point at distance L from the core surface: walk from a surface point along the normal
        from warpdfc.walls.base import WallKind
        if spec.kind == WallKind.PLANE:
            t1 = np.cross(spec.axis, [1, 0, 0])
            pt = spec.origin + rng.uniform(-0.02, 0.02) * t1 / np.linalg.norm(t1)
            x = pt + L * spec.axis
        elif spec.kind == WallKind.CYLINDER:
            phi, s = rng.uniform(0, 2 * np.pi), rng.uniform(0.0, 0.04)
            e1 = np.cross(spec.axis, [0, 1, 0.3])
            e1 /= np.linalg.norm(e1)
            e2 = np.cross(spec.axis, e1)
            u = math.cos(phi) * e1 + math.sin(phi) * e2
            rho = spec.radius0 - L if spec.inside else spec.radius0 + L
            x = spec.origin + s * spec.axis + rho * u
        elif spec.kind == WallKind.CONE:
            phi, t = rng.uniform(0, 2 * np.pi), rng.uniform(0.2, 0.8)
            u = np.array([math.cos(phi), math.sin(phi), 0.0])
            gen = np.array([spec.length, spec.radius1 - spec.radius0])
            inward = np.array([gen[1], -gen[0]]) / np.linalg.norm(gen)  # towards the axis
            s_rho = np.array([0.0, spec.radius0]) + t * gen + (L if spec.inside else -L) * inward
            x = spec.origin + s_rho[0] * spec.axis + s_rho[1] * u
        else:
            face = rng.integers(6)
            axis_k, sign = face // 2, (1 if face % 2 else -1)
            x = spec.origin + rng.uniform(-0.3, 0.3, 3) * spec.half
            x[axis_k] = spec.origin[axis_k] + sign * (spec.half[axis_k] + (-L if spec.inside else L))
        xs.append(x)
        rs.append(r)
        hs.append(h)
        vs.append(rng.normal(size=3) * 10 ** rng.uniform(-4, -1))
        ws.append(rng.normal(size=3) * 10.0)
        want.append(regime)
    x, r, h, v, w = map(np.array, (xs, rs, hs, vs, ws))
    sim = _sim(make_setup(x, r, h, v=v, w=w, walls=[spec]), material, device)
    # the pair forces between these particles are not the subject: keep only the wall part
    sim.solver._build_neighbours()
    sim.state.neighbour_count.zero_()  # no pairs: wall contact alone
    sim.solver._forces()
    F = sim.state.force.numpy().astype(np.float64)
    M = sim.state.torque.numpy().astype(np.float64)
    for i in range(len(x)):
        expF, expM = np.zeros(3), np.zeros(3)
        regimes = []
        for L, e_N in _wall_geometry(spec, x[i]):
            if L >= r[i] + h[i] + spec.padding:
                continue
            res = ref.wall(x[i], v[i], w[i], r[i], h[i], wall_mat, L, e_N, spec.velocity, spec.padding,
                           np.zeros(3), DT)
            expF += res["F"]
            expM += res["M"]
            regimes.append(res["regime"])
        assert want[i] in regimes, (i, want[i], regimes)
        scale = np.linalg.norm(expF) + 1e-12
        np.testing.assert_allclose(F[i], expF, rtol=0, atol=3e-4 * scale, err_msg=f"particle {i} {regimes}")
        np.testing.assert_allclose(M[i], expM, rtol=0, atol=3e-4 * max(np.linalg.norm(expM), scale * 1e-3),
                                   err_msg=f"particle {i} {regimes}")


@pytest.mark.parametrize("squared", [False, True])
def test_log_ratio_matches_float64_log(squared, device):
    """`law.log_ratio` (ln(a / b)) and `law.half_log_ratio` (ln(sqrt(a / b)), the pair strain
    from L^2) against float64 NumPy, over the series range [1/2, 2], the library fallback beyond
    it and near a = b (where the relative error of ln(a / b) computed from a float32 quotient
    would be of order 1)."""
    import warp as wp

    from warpdfc.physics.law import half_log_ratio, log_ratio

    @wp.kernel
    def eval_log_ratio(a: wp.array(dtype=wp.float32), b: wp.array(dtype=wp.float32),
                       out: wp.array(dtype=wp.float32)):
        i = wp.tid()
        out[i] = log_ratio(a[i], b[i])

    @wp.kernel
    def eval_half_log_ratio(a: wp.array(dtype=wp.float32), b: wp.array(dtype=wp.float32),
                            out: wp.array(dtype=wp.float32)):
        i = wp.tid()
        out[i] = half_log_ratio(a[i], b[i])

    rng = np.random.default_rng(7)
    n = 40000
    b = rng.uniform(1e-3, 1e-2, n).astype(np.float32)
    ratio = np.concatenate([rng.uniform(0.5, 2.0, n // 4), rng.uniform(0.02, 0.5, n // 4),
                            rng.uniform(2.0, 3.0, n // 4), 1.0 + rng.uniform(-1e-3, 1e-3, n // 4)])
    a = (b * ratio).astype(np.float32)
    device = engine_device(device)[0]  # a kernel of its own: the solver's choices do not apply
    out = wp.zeros(n, dtype=wp.float32, device=device)
    wp.launch(eval_half_log_ratio if squared else eval_log_ratio, n,
              inputs=[wp.array(a, device=device), wp.array(b, device=device)], outputs=[out], device=device)
    exact = np.log(a.astype(np.float64) / b.astype(np.float64)) * (0.5 if squared else 1.0)
    err = np.abs(out.numpy().astype(np.float64) - exact)
    assert np.all(err <= 4 * np.finfo(np.float32).eps * np.maximum(np.abs(exact), 1e-30) + 1e-12), err.max()
