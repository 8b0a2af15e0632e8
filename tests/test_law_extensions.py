"""Structural build-up, static friction, rolling resistance (issue 8) and the yield bridge
(issue 20) in the Warp pair and wall kernels, against the float64 oracle
(`tests/reference_dfc.py`), for random contacts with random stored history (tangential strain,
time at rest and the strain flowed since, rolling spring, bridge strain)."""
from __future__ import annotations


import numpy as np
import pytest

import reference_dfc as ref
from conftest import engine_config, engine_device, make_setup

DT = 1e-6
BASE = dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=800.0, tau0=100.0, eta_inf=20.0,
            n=1.0, mu_a=0.4)
EXTENDED = {
    "build-up": dict(BASE, A_thix=5.0),
    "build-up-rate": dict(BASE, A_thix=5.0, rest_rate=0.3),
    # a critical flow strain of the order of one step's gdot dt here (1e-9 .. 3e-6), so that
    # flowing contacts both keep their time at rest and lose it
    "build-up-strain": dict(BASE, A_thix=5.0, rest_strain=1e-6),
    "friction": dict(BASE, static_friction={"mu": 0.5, "k_t": 2e5}),
    "rolling": dict(BASE, rolling={"k": 2e-4, "damping_ratio": 0.3, "mu": 0.2}),
    "thixotropy": dict(BASE, thixotropy={"T": 20.0, "m": 1.0, "beta_f": 0.5, "lambda0": 0.2}),
    "all": dict(BASE, A_thix=3.0, rest_strain=2e-6, static_friction={"mu": 0.3, "k_t": 5e5},
                rolling={"k": 1e-4, "damping_ratio": 0.5, "mu": 0.1},
                thixotropy={"T": 5.0, "m": 0.0, "beta_f": 2.0, "lambda0": 0.0}),
    "bridge": dict(BASE, yield_bridge={"G": 3e4}),
    # shear-thinning (the tangential viscosity held at the regularisation rate below it), with
    # build-up and structure in the bridge's cap and a critical flow strain counting its slides
    "bridge-all": dict(BASE, n=0.6, A_thix=3.0, rest_strain=2e-6, yield_bridge={"G": 1e5},
                       static_friction={"mu": 0.3, "k_t": 5e5},
                       thixotropy={"T": 5.0, "m": 0.0, "beta_f": 2.0, "lambda0": 0.0}),
}
REGIMES = ("tension", "soft", "hard")
DENSITY = 2300.0
#: Step count at the evaluated step: 1e8 steps of 1e-6 s, so times at rest up to 100 s fit.
NOW = 100_000_000


def _inertia(r, h):
    return ref.inertia(DENSITY, r, h)


def _sim(setup, material, device="cpu"):
    from warpdfc.run.simulation import Simulation

    cfg = engine_config(material=material, solver={"dt": DT, "check_dt": False})
    warp_device, solver_options = engine_device(device)
    return Simulation(cfg, device=warp_device, setup=setup, solver_options=solver_options)


def _random_history(rng, res, mat):
    """Stored history of a contact 'from the last step': a tangential strain of about the size
    its cap allows (some beyond it), a time at rest, the strain flowed since (below the
    critical one), a rolling spring and a bridge strain likewise (the bridge's cap: the contact's
    current yield stress)."""
    s_N = res["s_N"]
    eps = rng.normal(size=3)
    eps *= rng.uniform(0.2, 2.0) * 1e-3 / np.linalg.norm(eps)
    if res["regime"] == "soft" and mat.static_friction is not None and s_N < 0:
        sf = mat.static_friction
        eps *= sf["mu"] * abs(s_N) / sf["k_t"] / 1e-3
    t_rest = round(rng.uniform(0.0, 60.0) / DT) * DT if mat.A_thix > 0 else 0.0  # whole steps
    flowed = rng.uniform(0.0, mat.rest_strain)
    spring = np.zeros(3)
    if mat.rolling is not None and s_N < 0:
        cap = mat.rolling["mu"] * res["a_i"] * res["a_j"] / res["L"] * res["A"] * abs(s_N)
        spring = rng.normal(size=3)
        spring *= rng.uniform(0.2, 1.8) * cap / np.linalg.norm(spring)
    # structure: stored (>= 0) or, for a new contact (None), inherited from the particles
    lam = None if (mat.thixotropy is not None and rng.uniform() < 0.3) else (
        rng.uniform(0.0, 3.0) if mat.thixotropy is not None else 0.0)
    bridge = np.zeros(3)
    if mat.yield_bridge is not None:
        bridge = rng.normal(size=3)
        cap, _ = ref.strengths(mat, t_rest, lam or 0.0)
        bridge *= rng.uniform(0.3, 2.0) * cap / mat.yield_bridge["G"] / np.linalg.norm(bridge)
    return eps, t_rest, flowed, spring, lam, bridge


def _near_threshold(res, mat, t_rest, lam=0.0, flowed=0.0):
    """True where float32 could flip a branch: the rate at the yield rate, a cap just reached,
    the flowed strain at the critical one, the bridge at its yield stress."""
    tau0, _ = ref.strengths(mat, t_rest, lam)
    if mat.yield_bridge is not None and abs(res["bridge_trial"] - tau0) < 1e-4 * tau0:
        return True
    gdot0 = tau0 / (mat.kappa0 * mat.eta_inf)
    near = [abs(res["gdot"] - g) < 0.02 * g for g in (gdot0, mat.rest_rate) if g]
    step = res["gdot"] * DT
    near.append(mat.rest_strain > 0 and abs(flowed + step - mat.rest_strain) < 1e-4 * step + 1e-12)
    return any(near)


def _count_rest(counts, res, flowed):
    """Tally how a contact's time at rest went: restarted, kept while flowing, kept at rest."""
    if res["t_rest_new"] == 0.0:
        counts["reset"] += 1
    elif res["flowed_new"] > flowed:
        counts["flowed"] += 1
    else:
        counts["aged"] += 1


@pytest.mark.parametrize("name", list(EXTENDED))
def test_pair_extensions_match_numpy_reference(name, device):
    material = EXTENDED[name]
    mat = ref.Material(**material)
    rng = np.random.default_rng(sum(map(ord, name)))
    pairs = []
    while len(pairs) < 60:
        regime = REGIMES[len(pairs) % 3]
        ri, rj = rng.uniform(1e-3, 4e-3, 2)
        hi, hj = rng.uniform(1e-3, 3e-3, 2)
        Ri, Rj = ri + hi, rj + hj
        L0 = Ri + Rj - 0.5 * (hi + hj)
        lo, hi_ = {"tension": (L0 * 1.002, (Ri + Rj) * 0.998), "soft": ((ri + rj) * 1.002, L0 * 0.998),
                   "hard": ((ri + rj) * 0.97, (ri + rj) * 0.998)}[regime]
        if lo >= hi_:
            continue
        L = rng.uniform(lo, hi_)
        e = rng.normal(size=3)
        e /= np.linalg.norm(e)
        xi = np.array([-2.0 + 0.05 * len(pairs), rng.uniform(-1, 1), rng.uniform(-1, 1)])
        xj = xi + L * e
        scale = 10 ** rng.uniform(-5, -2)
        vi, vj = rng.normal(size=(2, 3)) * scale
        wi, wj = rng.normal(size=(2, 3)) * scale / 3e-3
        ji, jj = _inertia(ri, hi), _inertia(rj, hj)
        probe = ref.pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, mat, np.zeros(3), DT, ji=ji, jj=jj)
        eps, t_rest, flowed, spring, lam, bridge = _random_history(rng, probe, mat)
        means = rng.uniform(0.0, 2.0, 2)  # the particles' mean structure, inherited when new
        new = lam is None
        if new:  # a new contact: nothing stored, the structure is the particles' mean
            eps, t_rest, flowed, spring, lam = np.zeros(3), 0.0, 0.0, np.zeros(3), 0.5 * (means[0] + means[1])
            bridge = np.zeros(3)
        res = ref.pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, mat, eps, DT, t_rest=t_rest, roll_spring=spring,
                       ji=ji, jj=jj, lam=lam, flowed=flowed, bridge=bridge)
        if res["regime"] != regime or _near_threshold(res, mat, t_rest, lam, flowed):
            continue
        pairs.append(dict(x=(xi, xj), r=(ri, rj), h=(hi, hj), v=(vi, vj), w=(wi, wj), eps=eps, t_rest=t_rest,
                          flowed=flowed, spring=spring, lam=lam, bridge=bridge, new=new, means=means, res=res))
    x = np.array([p["x"][k] for p in pairs for k in (0, 1)])
    cols = {key: np.array([p[key][k] for p in pairs for k in (0, 1)]) for key in ("r", "h", "v", "w")}
    sim = _sim(make_setup(x, cols["r"], cols["h"], v=cols["v"], w=cols["w"]), material, device)
    state, f = sim.state, sim.model.features
    assert f.all_contacts and f.history
    assert f.build_up == (mat.A_thix > 0) and f.rolling == (mat.rolling is not None)
    assert f.thixotropy == (mat.thixotropy is not None) and f.rest_strain == (mat.rest_strain > 0)
    assert (state.hist_strain.size > 0) == f.rest_strain
    assert f.yield_bridge == (mat.yield_bridge is not None) and (state.hist_bridge.size > 0) == f.yield_bridge
    now = NOW
    state.step.assign(np.array([now], np.int32))
    tables = {k: getattr(state, k).numpy()
              for k in ("hist_id", "hist_eps", "hist_stamp", "hist_rest", "hist_strain", "hist_roll", "hist_lambda",
                        "hist_bridge")}
    if f.thixotropy:
        state.structure_mean.assign(np.array([pr["means"][k] for pr in pairs for k in (0, 1)], np.float32))
    # the lower index owns the pair with a half list (the CPU's); a gather (CUDA's) evaluates it
    # from both sides, each from its own slot: the other side holds the mirror of the history
    # (tangential strain and rolling spring of opposite sign, the same time at rest, flow strain
    # and structure)
    owners = ((0, 1, 1.0),) if sim.solver.half_list else ((0, 1, 1.0), (1, 0, -1.0))
    for p, pair in enumerate(pairs):
        if pair["new"]:
            continue
        for own, other, sign in owners:
            i, j = 2 * p + own, 2 * p + other
            tables["hist_id"][0, i], tables["hist_stamp"][0, i] = j, now - 1
            tables["hist_eps"][0, i] = sign * np.asarray(pair["eps"])
            if f.build_up:
                tables["hist_rest"][0, i] = now - round(pair["t_rest"] / DT)  # the step it came to rest
            if f.rest_strain:
                tables["hist_strain"][0, i] = pair["flowed"]
            if f.rolling:
                tables["hist_roll"][0, i] = sign * np.asarray(pair["spring"])
            if f.thixotropy:
                tables["hist_lambda"][0, i] = pair["lam"]
            if f.yield_bridge:
                tables["hist_bridge"][0, i] = sign * np.asarray(pair["bridge"])
    for k, table in tables.items():
        if table.size:
            getattr(state, k).assign(table)

    sim.solver.compute_forces()
    F = state.force.numpy().astype(np.float64)
    M = state.torque.numpy().astype(np.float64)
    hid = state.hist_id.numpy()
    new = {k: getattr(state, k).numpy()
           for k in ("hist_eps", "hist_rest", "hist_strain", "hist_roll", "hist_lambda", "hist_bridge")}
    sums = (state.structure_sum.numpy(), state.structure_count.numpy()) if f.thixotropy else None
    counts = {"capped": 0, "rolling": 0, "reset": 0, "aged": 0, "flowed": 0, "new": 0, "slid": 0, "held": 0}
    for p, pair in enumerate(pairs):
        i, j = 2 * p, 2 * p + 1
        exp = pair["res"]
        ctx = f"pair {p} ({exp['regime']})"
        scale_F = np.linalg.norm(exp["F_i"]) + 1e-12
        scale_M = max(np.linalg.norm(exp["M_i"]), np.linalg.norm(exp["M_j"]), scale_F * 1e-3)
        np.testing.assert_allclose(F[i], exp["F_i"], rtol=0, atol=2e-4 * scale_F, err_msg=ctx)
        np.testing.assert_allclose(F[j], exp["F_j"], rtol=0, atol=2e-4 * scale_F, err_msg=ctx)
        np.testing.assert_allclose(M[i], exp["M_i"], rtol=0, atol=2e-4 * scale_M, err_msg=ctx)
        np.testing.assert_allclose(M[j], exp["M_j"], rtol=0, atol=2e-4 * scale_M, err_msg=ctx)
        slot = int(np.flatnonzero(hid[:, i] == j)[0])
        np.testing.assert_allclose(new["hist_eps"][slot, i], exp["eps_T_new"], rtol=0,
                                   atol=1e-4 * np.linalg.norm(exp["eps_T_new"]) + 1e-12, err_msg=ctx)
        if f.build_up:
            t_new = (now + 1 - new["hist_rest"][slot, i]) * DT  # time at rest at the next step
            assert t_new == pytest.approx(exp["t_rest_new"], rel=1e-12, abs=1e-12), ctx
            _count_rest(counts, exp, pair["flowed"])
        if f.rest_strain:
            assert new["hist_strain"][slot, i] == pytest.approx(exp["flowed_new"], rel=0,
                                                               abs=1e-5 * exp["gdot"] * DT + 1e-18), ctx
        if f.rolling:
            np.testing.assert_allclose(new["hist_roll"][slot, i], exp["roll_new"], rtol=0,
                                       atol=2e-4 * np.linalg.norm(exp["roll_new"]) + 1e-18, err_msg=ctx)
            if np.linalg.norm(exp["M_roll"]) > 0:
                counts["rolling"] += 1
        if f.thixotropy:
            assert new["hist_lambda"][slot, i] == pytest.approx(exp["lam_new"], rel=1e-6), ctx
            # each particle sums its contacts' new structure for the next step's mean
            for k in (i, j):
                assert sums[1][k] == 1 and sums[0][k] == pytest.approx(exp["lam_new"], rel=1e-6), ctx
            counts["new"] += pair["new"]
        if mat.static_friction is not None and exp["regime"] == "soft":
            cap = mat.static_friction["mu"] * abs(exp["s_N"])
            counts["capped"] += bool(np.isclose(np.linalg.norm(exp["s_T"]), cap, rtol=1e-9))
        if f.yield_bridge:
            _check_bridge(new["hist_bridge"][slot, i], exp, counts, ctx)
    # the random history reaches every branch it is meant to
    if mat.A_thix > 0:
        assert counts["reset"] > 0 and counts["aged"] > 0, counts
    if mat.rest_strain > 0:
        assert counts["flowed"] > 0, counts
    if mat.rolling is not None:
        assert counts["rolling"] > 10, counts
    if mat.static_friction is not None:
        assert counts["capped"] > 0, counts
    if mat.thixotropy is not None:
        assert 5 < counts["new"] < 55, counts
    if mat.yield_bridge is not None:
        assert counts["slid"] > 5 and counts["held"] > 5, counts


def _check_bridge(stored, exp, counts, ctx):
    """The bridge strain a kernel stored against the oracle's; tally slid and held bridges."""
    np.testing.assert_allclose(stored, exp["bridge_new"], rtol=0, atol=1e-4 * np.linalg.norm(exp["bridge_new"]) + 1e-12,
                               err_msg=ctx)
    counts["slid" if exp["slid"] else "held"] += 1


@pytest.mark.parametrize("name", list(EXTENDED))
def test_wall_extensions_match_numpy_reference(name, device):
    """Particles on a padded plane, each with stored wall history, in every regime."""
    from warpdfc.walls.base import WallKind, WallSpec

    material = EXTENDED[name]
    axis = np.array([0.1, -0.2, 1.0]) / np.linalg.norm([0.1, -0.2, 1.0])
    spec = WallSpec(kind=WallKind.PLANE, origin=np.array([0.0, 0.0, -0.1]), axis=axis, padding=1e-3,
                    velocity=np.array([0.002, -0.001, 0.0]))
    mat = ref.Material(**material)
    rng = np.random.default_rng(len(name) + 100)
    rows = []
    t1 = np.cross(axis, [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(axis, t1)
    while len(rows) < 45:
        regime = REGIMES[len(rows) % 3]
        r, h = rng.uniform(1.5e-3, 4e-3), rng.uniform(1e-3, 3e-3)
        p = spec.padding
        L0 = r + 0.5 * h + p
        L = rng.uniform(*{"tension": (L0 * 1.01, (r + h + p) * 0.99), "soft": (r * 1.01, L0 * 0.99),
                          "hard": (r * 0.95, r * 0.995)}[regime])
        x = spec.origin + 0.02 * (len(rows) % 7 - 3) * t1 + 0.02 * (len(rows) // 7 - 3) * t2 + L * axis
        v = rng.normal(size=3) * 10 ** rng.uniform(-5, -2)
        w = rng.normal(size=3) * 10 ** rng.uniform(-3, 0)
        j = _inertia(r, h)
        probe = ref.wall(x, v, w, r, h, mat, L, -axis, spec.velocity, p, np.zeros(3), DT, j=j)
        probe = dict(probe, a_i=probe["a"], a_j=1.0, L=1.0)  # rolling radius a_i a_j / L = a
        eps, t_rest, flowed, spring, lam, bridge = _random_history(rng, probe, mat)
        mean = rng.uniform(0.0, 2.0)
        new = lam is None
        if new:
            eps, t_rest, flowed, spring, lam, bridge = np.zeros(3), 0.0, 0.0, np.zeros(3), mean, np.zeros(3)
        res = ref.wall(x, v, w, r, h, mat, L, -axis, spec.velocity, p, eps, DT, t_rest=t_rest,
                       roll_spring=spring, j=j, lam=lam, flowed=flowed, bridge=bridge)
        if res["regime"] != regime or _near_threshold(res, mat, t_rest, lam, flowed):
            continue
        rows.append(dict(x=x, r=r, h=h, v=v, w=w, eps=eps, t_rest=t_rest, flowed=flowed, spring=spring, lam=lam,
                         bridge=bridge, new=new, mean=mean, res=res))
    col = {k: np.array([row[k] for row in rows]) for k in ("x", "r", "h", "v", "w")}
    sim = _sim(make_setup(col["x"], col["r"], col["h"], v=col["v"], w=col["w"], walls=[spec]), material, device)
    state, f = sim.state, sim.model.features
    state.wall_hist.assign(np.array([row["eps"] for row in rows], np.float64)[None])
    state.step.assign(np.array([NOW], np.int32))
    if f.build_up:  # stored: the step the contact came to rest, plus one
        state.wall_rest.assign(np.array([NOW - round(row["t_rest"] / DT) + 1 for row in rows], np.int32)[None])
    assert (state.wall_strain.size > 0) == f.rest_strain
    if f.rest_strain:
        state.wall_strain.assign(np.array([row["flowed"] for row in rows], np.float64)[None])
    if f.rolling:
        state.wall_roll.assign(np.array([row["spring"] for row in rows], np.float64)[None])
    if f.thixotropy:
        state.wall_lambda.assign(np.array([-1.0 if row["new"] else row["lam"] for row in rows], np.float64)[None])
        state.structure_mean.assign(np.array([row["mean"] for row in rows], np.float32))
    assert (state.wall_bridge.size > 0) == f.yield_bridge
    if f.yield_bridge:
        state.wall_bridge.assign(np.array([row["bridge"] for row in rows], np.float64)[None])
    sim.solver._build_neighbours()
    state.neighbour_count.zero_()  # the wall alone
    sim.solver._forces()
    F, M = state.force.numpy().astype(np.float64), state.torque.numpy().astype(np.float64)
    counts = {"reset": 0, "aged": 0, "flowed": 0, "slid": 0, "held": 0}
    for k, row in enumerate(rows):
        exp = row["res"]
        ctx = f"particle {k} ({exp['regime']})"
        scale = np.linalg.norm(exp["F"]) + 1e-12
        np.testing.assert_allclose(F[k], exp["F"], rtol=0, atol=3e-4 * scale, err_msg=ctx)
        np.testing.assert_allclose(M[k], exp["M"], rtol=0, atol=3e-4 * max(np.linalg.norm(exp["M"]), scale * 1e-3),
                                   err_msg=ctx)
        np.testing.assert_allclose(state.wall_hist.numpy()[0, k], exp["eps_T_new"], rtol=0,
                                   atol=1e-4 * np.linalg.norm(exp["eps_T_new"]) + 1e-12, err_msg=ctx)
        if f.build_up:
            t_new = (NOW + 1 - (state.wall_rest.numpy()[0, k] - 1)) * DT
            assert t_new == pytest.approx(exp["t_rest_new"], rel=1e-12, abs=1e-12), ctx
            _count_rest(counts, exp, row["flowed"])
        if f.rest_strain:
            assert state.wall_strain.numpy()[0, k] == pytest.approx(exp["flowed_new"], rel=0,
                                                                   abs=1e-5 * exp["gdot"] * DT + 1e-18), ctx
        if f.rolling:
            np.testing.assert_allclose(state.wall_roll.numpy()[0, k], exp["roll_new"], rtol=0,
                                       atol=2e-4 * np.linalg.norm(exp["roll_new"]) + 1e-18, err_msg=ctx)
        if f.thixotropy:
            assert state.wall_lambda.numpy()[0, k] == pytest.approx(exp["lam_new"], rel=1e-6), ctx
        if f.yield_bridge:
            _check_bridge(state.wall_bridge.numpy()[0, k], exp, counts, ctx)
    if mat.yield_bridge is not None:
        assert counts["slid"] > 5 and counts["held"] > 5, counts
    if mat.rest_strain > 0:  # the moving wall makes every contact flow: some keep their time at rest
        assert counts["flowed"] > 0 and counts["reset"] > 0, counts


def test_plain_material_compiles_none_of_it():
    """Without the extensions only hard contacts keep history, and no extra arrays exist."""
    x = np.array([[0.0, 0.0, 0.0], [0.006, 0.0, 0.0]])
    sim = _sim(make_setup(x, 0.002, 0.0015), dict(BASE))
    f, s = sim.model.features, sim.state
    assert not (f.all_contacts or f.build_up or f.rolling)
    assert s.hist_rest.size == 0 and s.hist_roll.size == 0 and s.hist_id.shape[0] == 12
    assert s.hist_strain.size == 0 and s.wall_strain.size == 0


def test_rest_strain_without_build_up_allocates_nothing():
    """A critical flow strain alone (A_thix 0) or build-up without one: no flow-strain arrays."""
    x = np.array([[0.0, 0.0, 0.0], [0.006, 0.0, 0.0]])
    for material, used in ((dict(BASE, rest_strain=0.02), False), (dict(BASE, A_thix=5.0), False),
                           (dict(BASE, A_thix=5.0, rest_strain=0.02), True)):
        sim = _sim(make_setup(x, 0.002, 0.0015), material)
        assert sim.model.features.rest_strain == used and (sim.state.hist_strain.size > 0) == used, material
