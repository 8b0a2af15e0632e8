"""Error bars (issue 20, item 1): the estimator where the exact answer is known, the companions
the runner plans, failures, and the ``error:`` block's validation.

(a) a single contact with a linear law (a particle on a padded plane, oscillating about its rest
gap with the mortar's elastic and viscous stresses): its true error at dt, against the float64
reference of the same law, and the estimate from the default companion; (b) a free fall under
gravity, whose symplectic-Euler position error is exactly linear in the step (``-g T dt / 2``) and
whose velocity-Verlet error is zero.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr
import yaml

import reference_dfc as ref
from test_runner import FAKE_DT, fake_run_case, sweep_of
from warpdfc.errors import CaseFailure, InputError
from warpdfc.physics.stability import bounds_for, choose_dt
from warpdfc.scenes.registry import step_traits
from warpdfc.study import errorbars, runner
from warpdfc.validation.sweep import expand_sweep, load_config, validate_config

G = 9.81
U32 = 2.0 ** -24  # unit round-off of float32 (the engine's velocities and forces)


def _particles_config(tmp_path, x, r, material, *, duration, walls=(), sweep=None, **solver):
    npz = tmp_path / "p.npz"
    np.savez(npz, x=np.atleast_2d(x), r=np.full(len(np.atleast_2d(x)), r))
    cfg = {"name": "eb", "device": "cpu", "material": material,
           "scene": {"kind": "particles", "file": str(npz), "walls": list(walls)},
           "solver": {"duration": duration, **solver}, "output": {"interval": duration, "fields": []}}
    if sweep:
        cfg["sweep"] = sweep
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return load_config(str(path))


def _run(tmp_path, cfg):
    cases = expand_sweep(cfg)
    assert runner.run_sweep(cfg, cases, tmp_path / "out", device="cpu", quiet=True) == 0
    return xr.open_dataset(tmp_path / "out" / "sweep.nc").load()


# --- (b) a manufactured case of known order: free fall ----------------------------------------

# a soft material: a stable bound far above the step, so the companion steps at 2 dt (the bound
# is the contacts' even where there are none)
SOFT = {"E_Nm": 100.0, "E_Na": 1000.0, "eta_inf": 0.01, "kappa0": 1.0, "tau0": 0.0}
FALL_DT, FALL_STEPS = 1.2e-4, 40  # T dt small: the fall stays below the neighbour list's speed limit


def test_free_fall_error_is_recovered_exactly(tmp_path):
    """z(T) of a free fall: symplectic Euler gives z0 - g T^2/2 - g T dt/2 exactly (v_n = -g n dt,
    z_N = z0 - g dt^2 N(N+1)/2), so the first-order Richardson estimate is exact; velocity Verlet
    is exact for a constant force, so its estimate is zero. What is left is float32 round-off of
    the velocities: each step rounds v by at most u |v| <= u g T, so z_N is off by at most
    dt sum_n n u g T = u g T^3 / (2 dt) per run (u = 2^-24), and the estimate (M_c - M)/(q - 1)
    by (that of both runs) / (q - 1)."""
    T, z0 = FALL_DT * FALL_STEPS, 1.0
    cfg = _particles_config(tmp_path, [0.0, 0.0, z0], 0.002, SOFT, duration=T, dt=FALL_DT,
                            sweep={"cases": [{"solver.integrator": "symplectic_euler"},
                                             {"solver.integrator": "velocity_verlet"}]})
    ds = _run(tmp_path, cfg)
    assert list(ds["error_status"].values) == ["ok", "ok"]
    exact = z0 - 0.5 * G * T**2
    dt = ds["dt"].values
    companion = [errorbars.dt_companion(c.config, float(d)) for c, d in zip(expand_sweep(cfg), dt)]
    assert all(c.ratio >= errorbars.MIN_AUTO_DT_RATIO for c in companion)  # the default, coarser companion
    se, vv = 0, 1
    true_se = ds["centroid_height"].values[se] - exact
    assert true_se == pytest.approx(-0.5 * G * T * dt[se], rel=1e-3)  # the manufactured error itself
    q = companion[se].ratio
    rounding = U32 * G * T**3 / (2 * dt[se]) * (1 + 1 / q) / (q - 1) + U32 * G * T**3 / (2 * dt[se])
    assert abs(ds["centroid_height_error"].values[se] - abs(true_se)) <= rounding
    assert rounding < 0.01 * abs(true_se)  # the tolerance is small against the error it checks
    assert ds["centroid_height_error"].attrs["units"] == "m"
    assert abs(ds["centroid_height"].values[vv] - exact) <= U32 * G * T**3 / (2 * dt[vv])
    assert ds["centroid_height_error"].values[vv] <= rounding
    # the kinetic energy m v^2 / 2: v_N = -g T exactly in both schemes, so no error to estimate but
    # round-off: two roundings a step, |dv / v| <= 2 N u, twice that in v^2, in both runs
    n_c = round(FALL_STEPS / q)
    ke_tolerance = 4 * U32 * (FALL_STEPS + n_c) / (q - 1) * ds["final_kinetic_energy"].values
    assert (ds["final_kinetic_energy_error"].values <= ke_tolerance).all()


# --- (a) an analytic single contact: a particle oscillating on a padded plane ------------------

R, H, PAD, RHO = 2e-3, 1.5e-3, 1e-3, 2300.0
# a linear law: no yield stress (the viscosity is eta_inf at every rate, kappa0 = 1), no hard
# contact reached (the amplitude is far below the aggregate's gap), E_Na low enough that the
# default companion can step at 1.8 dt (the bound is the hard contact's, with 12 neighbours)
LINEAR = dict(E_Nm=5e4, E_Na=5e5, alpha_a=0.0, beta=0.5, kappa0=1.0, sigma_t=2500.0, tau0=0.0, eta_inf=5.0, n=1.0)
AMPLITUDE = 1e-6  # m: the force's curvature changes it by ~ AMPLITUDE / L = 3e-4 of itself


def _linear_se(k, c, m, u0, dt, steps):
    """Exact symplectic-Euler iterates of m u'' = -k u - c u' (v += dt a(u, v); u += dt v)."""
    step = np.array([[1.0 - dt * dt * k / m, dt * (1.0 - dt * c / m)], [-dt * k / m, 1.0 - dt * c / m]])
    return (np.linalg.matrix_power(step, steps) @ np.array([u0, 0.0]))[0]


def test_single_contact_error_bar_brackets_the_true_error(tmp_path):
    """The particle starts at rest AMPLITUDE above its static gap and rings at omega_0 dt = 0.043
    (dt: auto), lightly damped (zeta = 0.017). Truth: the float64 reference integration of the
    same law (`reference_dfc.integrate`) at dt/8 and dt/16, Richardson-extrapolated. Predicted
    ratio of estimate to true error: from the exact iterates of the linearised scheme at dt and
    at the companion's step (the estimate is first order; the dt^2 part and the phase drift make
    it differ from the true error, by a factor this computes). The engine's ratio must match it
    within 10 % (nonlinearity ~0.03 %, float32 forces, the reference's own error ~0.5 %), and the
    estimate must lie within a factor 1.5 of the true error."""
    mat = ref.Material(**LINEAR)
    m = ref.mass(RHO, R, H)
    gap = ref.static_equilibrium_gap(R, H, PAD, mat, m, G)

    def force(L, vz=0.0):
        return ref.wall(np.zeros(3), np.array([0.0, 0.0, vz]), np.zeros(3), R, H, mat, L, (0.0, 0.0, -1.0),
                        np.zeros(3), PAD, np.zeros(3), 1e-6)["F"][2]

    k = -(force(gap + 1e-9) - force(gap - 1e-9)) / 2e-9
    c = -(force(gap, 1e-6) - force(gap, -1e-6)) / 2e-6
    T = 0.02  # 2.25 periods
    plane = {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "padding": PAD}
    cfg = _particles_config(tmp_path, [0.0, 0.0, gap + AMPLITUDE], R, LINEAR, duration=T, walls=[plane])
    ds = _run(tmp_path, cfg)
    assert ds["error_status"].values[0] == "ok"
    dt = float(ds["dt"].values[0])
    assert 0.03 < math.sqrt(k / m) * dt < 0.06 and 0.01 < c / (2 * math.sqrt(k * m)) < 0.03
    companion = errorbars.dt_companion(cfg, dt)
    q, steps = companion.ratio, int(round(T / dt))
    assert q == pytest.approx(1.8, rel=0.02) and companion.order == 1.0

    def reference(h):
        n = int(round(T / h))
        run = ref.integrate([[0.0, 0.0, gap + AMPLITUDE]], np.zeros((1, 3)), np.zeros((1, 3)), R, H, RHO, mat, h, n,
                            planes=[ref.Plane((0, 0, 0), (0, 0, 1), PAD)], record_every=n)
        return run["x"][-1, 0, 2]

    truth = 2 * reference(dt / 16) - reference(dt / 8)
    true_error = float(ds["centroid_height"].values[0]) - truth
    estimate = float(ds["centroid_height_error"].values[0])
    u_exact = AMPLITUDE * _analytic(k, c, m, T)
    u_dt = _linear_se(k, c, m, AMPLITUDE, dt, steps)
    u_q = _linear_se(k, c, m, AMPLITUDE, dt * q, int(round(steps / q)))
    predicted = abs((u_q - u_dt) / (q - 1)) / abs(u_dt - u_exact)
    assert abs(true_error) > 0.02 * AMPLITUDE  # a time well away from a zero of the error
    assert abs(true_error) == pytest.approx(abs(u_dt - u_exact), rel=0.1)  # the linear model holds
    assert estimate / abs(true_error) == pytest.approx(predicted, rel=0.1)
    assert 1 / 1.5 < estimate / abs(true_error) < 1.5
    # `error`: the largest relative bar of the headline metrics, centroid_height among them
    assert ds["error"].values[0] >= (1 - 1e-12) * estimate / abs(float(ds["centroid_height"].values[0]))


def _analytic(k, c, m, t):
    """u(t)/u(0) of m u'' = -k u - c u' from rest (underdamped)."""
    w0, zeta = math.sqrt(k / m), c / (2 * math.sqrt(k * m))
    wd = w0 * math.sqrt(1 - zeta**2)
    return math.exp(-zeta * w0 * t) * (math.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * math.sin(wd * t))


# --- the estimator and the planner -------------------------------------------------------------

@pytest.mark.parametrize("order, ratio", [(1.0, 1.8), (2.0, 2.0), (1.0, 0.5), (1.5, 1.25)])
def test_richardson_is_exact_for_a_pure_power(order, ratio):
    h, m_star, c = 1e-4, 3.0, 7.0e2
    value = lambda s: m_star + c * s**order  # noqa: E731
    assert errorbars.richardson(value(h), value(ratio * h), ratio, order) == pytest.approx(c * h**order, rel=1e-9)


def _fake_cfg(tmp_path, **error):
    cfg, cases = sweep_of(tmp_path, {}, [f"error.{k}={v}" for k, v in error.items()])
    return cases[0].config


def test_auto_ratio_keeps_the_companion_stable_and_cheap(tmp_path):
    cfg = _fake_cfg(tmp_path)
    bound = bounds_for(cfg, **step_traits(cfg))["bound"]
    dt = 0.5 * bound  # what dt: auto takes (solver.safety 0.5)
    c = errorbars.dt_companion(cfg, dt)
    assert c.config["solver"]["dt"] <= 0.9 * bound and c.ratio == pytest.approx(1.8, rel=1e-3)
    steps = round(cfg["solver"]["duration"] / dt)
    assert round(cfg["solver"]["duration"] / c.config["solver"]["dt"]) <= 0.6 * steps  # <= 60 % of the steps
    assert c.config["error"]["estimates"] == [] and c.config["output"]["fields"] == []
    # a step far below the bound: twice the step
    assert errorbars.dt_companion(cfg, 0.1 * bound).ratio == pytest.approx(2.0, rel=1e-3)
    # no coarser step is stable: the companion runs finer, at dt / 2
    fine = errorbars.dt_companion(cfg, 0.95 * bound)
    assert fine.ratio == pytest.approx(0.5, rel=1e-3)
    # an explicit ratio
    assert errorbars.dt_companion(_fake_cfg(tmp_path, dt_ratio=3), 0.1 * bound).ratio == pytest.approx(3.0, rel=1e-3)
    # velocity Verlet: nominal order 2
    vv = dict(cfg, solver=dict(cfg["solver"], integrator="velocity_verlet"))
    assert errorbars.dt_companion(vv, 0.5 * bounds_for(vv, **step_traits(vv))["bound"]).order == 2.0


def test_a_failing_companion_gives_nan_error_bars_and_the_reason(tmp_path, monkeypatch):
    def engine(config, *, device, progress=None):
        if not config["error"]["estimates"]:  # the companion
            raise CaseFailure("NaN in velocity", 77)
        return fake_run_case(config, device=device, progress=progress)

    monkeypatch.setattr(runner, "run_case", engine)
    cfg, cases = sweep_of(tmp_path)
    assert runner.run_sweep(cfg, cases, tmp_path / "o", device="cpu", quiet=True) == 0  # the cases are ok
    with xr.open_dataset(tmp_path / "o" / "sweep.nc") as ds:
        assert list(ds["status"].values) == ["ok", "ok"]
        assert np.isnan(ds["centroid_height_error"].values).all() and np.isnan(ds["error"].values).all()
        assert all(s.startswith("dt companion failed: CaseFailure: NaN in velocity") for s in ds["error_status"].values)
        assert np.isfinite(ds["centroid_height"].values).all()


def test_no_estimates_runs_no_companion(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(runner, "run_case", lambda config, **kw: calls.append(1) or fake_run_case(config, **kw))
    cfg, cases = sweep_of(tmp_path, overrides=["error.estimates=[]"])
    assert runner.run_sweep(cfg, cases, tmp_path / "o", device="cpu", quiet=True) == 0
    assert len(calls) == len(cases)
    with xr.open_dataset(tmp_path / "o" / "sweep.nc") as ds:
        assert list(ds["error_status"].values) == ["off", "off"] and np.isnan(ds["error"].values).all()
        assert "centroid_height_error" not in ds and (ds["error_wall_time"].values == 0).all()
        assert ds["dt"].values[0] == FAKE_DT


# --- (d) the error: block ----------------------------------------------------------------------

def test_the_default_is_the_time_step_estimate(tmp_path):
    cfg = _fake_cfg(tmp_path)
    assert cfg["error"] == {"estimates": ["dt"], "dt_ratio": "auto", "dt_order": "nominal", "stable_fraction": 0.9,
                            "size_ratio": 1.25, "size_order": 1.0}


@pytest.mark.parametrize("block, key, words", [
    ({"estimate": ["dt"]}, "error.estimate", "unknown key; allowed keys in error: estimates"),
    ({"estimates": "dt"}, "error.estimates", "must be a list of distinct names from dt, size"),
    ({"estimates": ["dt", "dt"]}, "error.estimates[1]", "duplicate estimate"),
    ({"estimates": ["grid"]}, "error.estimates[0]", "must be one of dt, size"),
    ({"dt_ratio": 1.0}, "error.dt_ratio", "'auto' or a number > 1 and <= 4"),
    ({"dt_ratio": "two"}, "error.dt_ratio", "'auto' or a number > 1 and <= 4"),
    ({"dt_order": 0}, "error.dt_order", "'nominal' or 'observed' or a number > 0"),
    ({"size_order": "nominal"}, "error.size_order", "'observed' or a number > 0"),
    ({"stable_fraction": 1.5}, "error.stable_fraction", "a number > 0 and <= 1"),
    ({"size_ratio": 0.8}, "error.size_ratio", "a number > 1 and <= 4"),
    ({"estimates": ["dt", "size"]}, "error.estimates[1]", "bed scene's resolution is not set by material.aggregate"),
    ("dt", "error", "must be a mapping with keys estimates"),
])
def test_bad_error_blocks_are_refused_with_the_key(block, key, words):
    cfg = {"scene": {"kind": "bed", "particles": 8}, "solver": {"duration": 0.01}, "output": {"interval": 0.01},
           "error": block}
    with pytest.raises(InputError) as info:
        validate_config(cfg)
    message = str(info.value)
    assert message.startswith(f"{key}:") and words in message, message
    assert "\n" not in message


def test_the_cli_refuses_a_bad_error_block_with_one_line(tmp_path, capsys):
    from warpdfc import cli
    from test_runner import write_config

    config = write_config(tmp_path)
    assert cli.main(["run", str(config), "--out", str(tmp_path / "o"), "--set", "error.dt_ratio=0.5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: error.dt_ratio: got 0.5;"), err
    assert not (tmp_path / "o").exists()


def test_error_keys_cannot_be_swept_and_do_not_change_the_case_id(tmp_path):
    with pytest.raises(InputError, match="cannot be swept"):
        sweep_of(tmp_path, {"grid": {"error.dt_ratio": [2.0, 3.0]}})
    _, [a] = sweep_of(tmp_path, {})
    _, [b] = sweep_of(tmp_path, {}, ["error.estimates=[]"])
    assert a.id == b.id  # a case is its physics: its error bars are runs beside it


def test_size_estimate_on_a_print_case_scales_radius_and_mortar():
    cfg = validate_config({"scene": {"kind": "print", "nozzle_diameter": 0.016, "nozzle_speed": 0.1,
                                     "extrusion_speed": 0.1, "layer_height": 0.008, "layers": 1,
                                     "path_length": 0.04, "stations": 2},
                           "material": {"aggregate_radius": 0.0015, "mortar_thickness": 0.001, "E_Nm": 5e5,
                                        "tau0": 300, "eta_inf": 5},
                           "solver": {"duration": 0.4}, "output": {"interval": 0.05},
                           "error": {"estimates": ["dt", "size"], "size_ratio": 1.25}})
    dt = choose_dt(cfg, **step_traits(cfg))
    [dt_c, size_c] = errorbars.plan(cfg, dt)
    assert dt_c.estimate == "dt" and size_c.estimate == "size" and size_c.ratio == 1.25
    assert size_c.config["material"]["aggregate_radius"] == pytest.approx(0.0015 * 1.25)
    assert size_c.config["material"]["mortar_thickness"] == pytest.approx(0.001 * 1.25)
    assert size_c.config["solver"]["dt"] == dt  # the case's step: only the size changes
    # two estimates: the parts beside the sum
    bars = errorbars.error_bars("print", {"strand_width": (0.03, "m", "strand width")}, [dt_c, size_c],
                                [{"strand_width": 0.0301}, {"strand_width": 0.0310}], 1.0)
    e_dt, e_size = 0.0001 / (dt_c.ratio - 1), 0.001 / 0.25
    assert bars.scalars["strand_width_error_dt"][0] == pytest.approx(e_dt)
    assert bars.scalars["strand_width_error_size"][0] == pytest.approx(e_size)
    assert bars.scalars["strand_width_error"][0] == pytest.approx(e_dt + e_size)
    assert bars.scalars["error"][0] == pytest.approx((e_dt + e_size) / 0.03)


# --- the observed order: three levels -----------------------------------------------------------

def test_observed_order_recovers_a_pure_power_through_the_runner_path(tmp_path):
    """A fake metric M* + C dt^1.5: with dt_order: observed the two companions (q dt, q^2 dt)
    give the order 1.5 and the error C dt^1.5, exactly (both are exact for a pure power)."""
    cfg = _fake_cfg(tmp_path, dt_order="observed")

    def engine(config, *, device, progress=None):
        res = fake_run_case(config, device=device, progress=progress)
        res.metrics["centroid_height"].value = 0.05 + 3.0e3 * res.dt ** 1.5
        return res

    result = engine(cfg, device="cpu")
    bars = errorbars.run_companions(cfg, result, engine, "cpu")
    assert bars.status == "ok"
    assert bars.scalars["centroid_height_order_dt"][0] == pytest.approx(1.5, rel=1e-6)
    assert bars.scalars["centroid_height_error"][0] == pytest.approx(3.0e3 * FAKE_DT ** 1.5, rel=1e-6)
    assert math.isnan(bars.scalars["spread_diameter_order_dt"][0])  # no dt dependence: no order to observe
    [first, second] = errorbars.plan(cfg, FAKE_DT)
    assert (first.level, second.level) == (1, 2) and second.ratio > first.ratio > errorbars.MIN_OBSERVED_DT_RATIO
    assert second.config["solver"]["dt"] <= 0.9 * bounds_for(cfg, **step_traits(cfg))["bound"]


def test_observed_order_of_a_free_fall_is_one(tmp_path):
    """Symplectic Euler's free fall (error -g T dt / 2, exactly linear): the observed order is 1
    and the error bar the exact error, within the round-off bound of the first test."""
    T, z0 = FALL_DT * FALL_STEPS, 1.0
    cfg = _particles_config(tmp_path, [0.0, 0.0, z0], 0.002, SOFT, duration=T, dt=FALL_DT)
    # q = 1.5: the coarsest level (2.25 dt) keeps the fall below the neighbour list's speed limit
    cfg["error"].update(dt_order="observed", dt_ratio=1.5)
    ds = _run(tmp_path, cfg)
    assert ds["error_status"].values[0] == "ok"
    true = abs(ds["centroid_height"].values[0] - (z0 - 0.5 * G * T**2))
    assert true == pytest.approx(0.5 * G * T * FALL_DT, rel=1e-3)
    assert ds["centroid_height_order_dt"].values[0] == pytest.approx(1.0, abs=1e-3)
    assert ds["centroid_height_error"].values[0] == pytest.approx(true, rel=1e-3)


def test_observed_order_refused_without_room_below_the_bound(tmp_path):
    cfg = _fake_cfg(tmp_path, dt_order="observed")
    bound = bounds_for(cfg, **step_traits(cfg))["bound"]
    [refused] = errorbars.plan(cfg, 0.8 * bound)
    assert refused.config is None and refused.reason.startswith("dt companion refused: error.dt_order: got")


@pytest.mark.parametrize("m1, m2, order_finite", [(1.01, 1.005, False), (1.01, 1.011, True)])
def test_observed_levels_outside_the_asymptotic_range_give_no_bar(m1, m2, order_finite):
    """Differences that change sign (no order) or that grow as the step shrinks (order < 0):
    the bar is NaN, not a number made up from them."""
    levels = [errorbars.Companion("dt", 1.5, math.nan, {}, level=1), errorbars.Companion("dt", 2.25, math.nan, {},
                                                                                       level=2)]
    bars = errorbars.error_bars("particles", {"centroid_height": (1.0, "m", "h")}, levels,
                                [{"centroid_height": m1}, {"centroid_height": m2}], 0.0)
    assert math.isnan(bars.scalars["centroid_height_error"][0]) and math.isnan(bars.scalars["error"][0])
    order = bars.scalars["centroid_height_order_dt"][0]
    assert (math.isfinite(order) and order < 0) if order_finite else math.isnan(order)


def test_size_and_dt_estimates_of_a_slump_through_the_runner(tmp_path):
    """A short mini-cone slump with both estimates on the real engine: a coarser fill (r x 1.25,
    fewer particles) at the case's step and a coarser step, summed into each bar."""
    cfg = validate_config({
        "name": "eb-slump", "device": "cpu",
        "scene": {"kind": "slump", "cone": "mini", "lift_speed": 0.5, "settle_time": 0.02, "spread_time": 0.05},
        "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.001, "eta_inf": 5.0, "sigma_t": 200.0},
        # 0.22 s: the coarser fill's lift ends later (lift height: cone + two particle diameters)
        "solver": {"duration": 0.22}, "output": {"interval": 0.02, "fields": []},
        "error": {"estimates": ["dt", "size"]}})
    ds = _run(tmp_path, cfg)
    assert ds["error_status"].values[0] == "ok"
    for m in ("slump", "spread_diameter"):
        dt_part, size_part = ds[f"{m}_error_dt"].values[0], ds[f"{m}_error_size"].values[0]
        assert np.isfinite([dt_part, size_part]).all() and size_part > 0
        assert ds[f"{m}_error"].values[0] == pytest.approx(dt_part + size_part, rel=1e-12)
        assert ds[f"{m}_error"].attrs["units"] == ds[f"{m}_error_size"].attrs["units"] == "m"
    rel = [ds[f"{m}_error"].values[0] / abs(ds[m].values[0]) for m in ("slump", "spread_diameter")]
    assert ds["error"].values[0] == pytest.approx(max(rel), rel=1e-12)
