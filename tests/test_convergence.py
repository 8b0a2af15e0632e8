"""Convergence in the time step and the run-time guard.

- A particle settling into a padded plane (the setup of ``configs/convergence-settle.yaml``):
  the observed order from successive differences at a coarse, a middle and a fine step is the
  integrator's (1 for symplectic Euler, with explicit or implicit viscous stresses; 2 for
  velocity Verlet), and the resting height equals the analytic equilibrium
  ``A(L) (-s_N(L)) = m g`` at the coarsest and the finest step, to the float32 resolution of the law.
- A deliberately unstable fixed step (``solver.check_dt: false``) trips the run-time guard: the
  CLI exits 1, the failed case's status in sweep.nc names the cause and its step, the stable
  case of the same sweep still runs.
- ``experiments/work_precision.py``: its equilibrium height equals the float64 oracle's, and it
  turns a small convergence sweep into orders and a PNG.
"""
from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import reference_dfc as ref
from conftest import engine_config, make_setup

ROOT = Path(__file__).resolve().parents[1]

# The particle of configs/convergence-settle.yaml: smooth law along its path (Newtonian mortar,
# no tensile cap), the aggregate never touches the plane, so E_Na only sets the step bound.
MAT = dict(E_Nm=5e4, E_Na=1e6, alpha_a=0.25, beta=0.5, kappa0=1.0, sigma_t=None, tau0=0.0, eta_inf=20.0, n=1.0,
           mu_a=None)
R_AGG, H, PAD = 2e-3, 1.5e-3, 1e-3
Z0 = 0.00425  # 0.5 mm above the zero-stress height r + h/2 + p, inside the mortar contact
METHODS = [("symplectic_euler", "explicit", 1), ("symplectic_euler", "implicit", 1), ("velocity_verlet", "explicit", 2)]
#: An observed order within this of the nominal one counts as the integrator's.
ORDER_TOLERANCE = 0.1


def _work_precision():
    """experiments/work_precision.py as a module (registered: its dataclasses need that)."""
    if "work_precision" not in sys.modules:
        spec = importlib.util.spec_from_file_location("work_precision", ROOT / "experiments" / "work_precision.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules["work_precision"] = mod
        spec.loader.exec_module(mod)
    return sys.modules["work_precision"]


def _plane():
    from warpdfc.walls.base import WallKind, WallSpec

    return WallSpec(kind=WallKind.PLANE, origin=np.zeros(3), axis=np.array([0.0, 0.0, 1.0]), padding=PAD)


def _settle(dt, integrator, viscous, duration, interval):
    from warpdfc.run.simulation import Simulation

    cfg = engine_config(material=MAT, output={"interval": interval, "fields": ["x", "v"]},
                        solver={"dt": dt, "integrator": integrator, "viscous": viscous, "duration": duration,
                                "coordination": 1})
    sim = Simulation(cfg, device="cpu", setup=make_setup([[0.0, 0.0, Z0]], R_AGG, H, walls=[_plane()]))
    return sim.run()


def _mass():
    return 2300.0 * 4.0 / 3.0 * math.pi * (R_AGG + H) ** 3


@pytest.mark.parametrize("integrator,viscous,nominal", METHODS)
def test_observed_order_of_a_settling_particle(integrator, viscous, nominal):
    """Successive differences of the trajectory (41 snapshots over 40 ms) at dt = 1.25e-4,
    6.25e-5 and 3.125e-5 s, well above the float32 round-off of the positions (~1e-8 m)."""
    dts = [1.25e-4, 6.25e-5, 3.125e-5]
    runs = [_settle(dt, integrator, viscous, 0.04, 1e-3) for dt in dts]
    z = [r.fields["x"][:, 0, 2] for r in runs]
    assert all(r.steps == round(0.04 / dt) for r, dt in zip(runs, dts))
    # a real transient: the particle moves by more than 0.5 mm and is still ringing at the end
    assert z[-1].max() - z[-1].min() > 5e-4
    d_coarse = np.abs(z[0] - z[1]).max()
    d_fine = np.abs(z[1] - z[2]).max()
    assert d_fine > 1e-7, "differences must be far above the float32 round-off"
    order = math.log(d_coarse / d_fine) / math.log(2.0)
    assert abs(order - nominal) < ORDER_TOLERANCE, (integrator, viscous, order, d_coarse, d_fine)


def test_velocity_verlet_is_more_accurate_at_the_same_step():
    euler = _settle(6.25e-5, "symplectic_euler", "explicit", 0.04, 1e-3).fields["x"][:, 0, 2]
    verlet = _settle(6.25e-5, "velocity_verlet", "explicit", 0.04, 1e-3).fields["x"][:, 0, 2]
    fine = _settle(3.90625e-6, "velocity_verlet", "explicit", 0.04, 1e-3).fields["x"][:, 0, 2]
    assert np.abs(verlet - fine).max() < 0.1 * np.abs(euler - fine).max()


@pytest.mark.parametrize("integrator,viscous,nominal", METHODS)
def test_resting_height_is_the_analytic_equilibrium_at_coarse_and_fine_dt(integrator, viscous, nominal):
    """A resting state is a fixed point of every scheme, so at any stable step the height is the
    analytic one; what is left is the float32 evaluation of the law at the gap (a few float32
    spacings of L = 3.7 mm, 2.3e-10 m each)."""
    gap = ref.static_equilibrium_gap(R_AGG, H, PAD, ref.Material(**MAT), _mass(), 9.81)
    ulp = float(np.spacing(np.float32(gap)))
    for dt in (3.125e-5, 3.90625e-6):
        res = _settle(dt, integrator, viscous, 0.4, 0.05)
        assert abs(res.fields["v"][-1, 0, 2]) < 1e-6  # at rest
        z = res.fields["x"][-1, 0, 2]
        assert abs(z - gap) < 2 * ulp, (dt, z - gap, ulp)
        assert abs(res.fields["x"][0, 0, 2] - gap) > 5e-4  # it did move there


def test_work_precision_equilibrium_equals_the_oracle():
    wp_mod = _work_precision()
    m = _mass()
    cases = [
        (MAT, 1.0),                                           # soft compression
        ({**MAT, "E_Nm": 150.0}, 1.0),                        # so soft the aggregate core is reached
        ({**MAT, "E_Nm": 2e6, "sigma_t": 2500.0}, 1.0),
        ({**MAT, "E_Nm": 1e3, "E_Na": 1e8}, 30.0),            # a heavy load on hard contact
    ]
    for mat, load in cases:
        want = ref.static_equilibrium_gap(R_AGG, H, PAD, ref.Material(**mat), load * m, 9.81)
        got = wp_mod.equilibrium_gap(R_AGG, H, PAD, mat, load * m * 9.81)
        assert got == pytest.approx(want, rel=1e-12, abs=1e-15)
    hard = ref.static_equilibrium_gap(R_AGG, H, PAD, ref.Material(**cases[1][0]), m, 9.81)
    assert hard < R_AGG  # the second case really rests in hard contact


def _small_settle_sweep(tmp_path, duration, interval, dts):
    cfg = yaml.safe_load((ROOT / "configs" / "convergence-settle.yaml").read_text())
    cfg["scene"]["file"] = str(ROOT / "configs" / "convergence-settle.npz")
    cfg["solver"]["duration"] = duration
    cfg["output"]["interval"] = interval
    cfg["error"] = {"estimates": []}  # a time-step study of its own: no companions needed
    cfg["sweep"] = {"grid": {"solver.dt": dts},
                    "cases": [{"solver.integrator": "symplectic_euler"}, {"solver.integrator": "velocity_verlet"}]}
    path = tmp_path / "conv.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_work_precision_script_on_a_convergence_sweep(tmp_path):
    config = _small_settle_sweep(tmp_path, 0.04, 1e-3, [1.25e-4, 6.25e-5, 3.125e-5, 1.5625e-5])
    out = tmp_path / "res"
    p = subprocess.run([sys.executable, "-m", "warpdfc", "run", str(config), "--device", "cpu", "--out", str(out),
                        "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    png = tmp_path / "wp.png"
    p = subprocess.run([sys.executable, str(ROOT / "experiments" / "work_precision.py"), str(out), "--out", str(png)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert png.is_file() and png.stat().st_size > 10000
    wp_mod = _work_precision()
    _, groups = wp_mod.load_sweep(out)
    orders = {}
    for g in groups:
        wp_mod.evaluate(g)
        assert g.reference.startswith("finest")  # not at rest after 40 ms
        assert [c.refinement for c in g.cases] == sorted((c.refinement for c in g.cases), reverse=True)
        errors = [c.error for c in g.cases[:-1]]
        assert all(a > b for a, b in zip(errors, errors[1:]))  # the error falls with the step
        orders[g.method.split("/")[0]] = g.fitted_order
    assert abs(orders["symplectic_euler"] - 1) < ORDER_TOLERANCE, orders
    assert abs(orders["velocity_verlet"] - 2) < ORDER_TOLERANCE, orders
    assert "fitted order" in p.stdout


def test_work_precision_uses_the_analytic_height_once_at_rest(tmp_path):
    config = _small_settle_sweep(tmp_path, 0.4, 0.05, [3.125e-5, 1.5625e-5])
    out = tmp_path / "res"
    p = subprocess.run([sys.executable, "-m", "warpdfc", "run", str(config), "--device", "cpu", "--out", str(out),
                        "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    wp_mod = _work_precision()
    _, groups = wp_mod.load_sweep(out)
    gap = ref.static_equilibrium_gap(R_AGG, H, PAD, ref.Material(**MAT), _mass(), 9.81)
    for g in groups:
        wp_mod.evaluate(g)
        assert g.reference.startswith("analytic")
        for c in g.cases:
            assert c.analytic[2] == pytest.approx(gap, rel=1e-12)
            assert c.error < 2 * float(np.spacing(np.float32(gap)))


# ----------------------------------------------------------------------------- run-time guard


def test_unstable_fixed_dt_trips_the_guard_through_the_cli(tmp_path):
    """A stiff mortar bed at a fixed step 100 times its stable bound, forced past the dt check:
    the run exits 1, the failed case records its cause and step, the stable case runs."""
    from warpdfc.validation.sweep import validate_config
    from warpdfc.physics.stability import bounds_for

    base = {
        "name": "guard",
        "device": "cpu",
        "material": {"E_Nm": 2e6, "sigma_t": None},
        "scene": {"kind": "bed", "particles": 27},
        "solver": {"duration": 0.01, "check_dt": False},
        "output": {"interval": 0.0025, "fields": ["x"]},
    }
    bound = bounds_for(validate_config(base))["bound"]
    stable, unstable = 0.5 * bound, 100 * bound
    cfg = {**base, "sweep": {"grid": {"solver.dt": [stable, unstable]}}}
    path = tmp_path / "guard.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "out"
    # without check_dt: false the same step is refused before anything runs
    refused = {**base, "solver": {"duration": 0.01, "dt": unstable}}
    (tmp_path / "refused.yaml").write_text(yaml.safe_dump(refused))
    p = subprocess.run([sys.executable, "-m", "warpdfc", "run", str(tmp_path / "refused.yaml"), "--out",
                        str(tmp_path / "nothing")], capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.strip().startswith("error: solver.dt") and "stable bound" in p.stderr
    assert not (tmp_path / "nothing").exists()

    p = subprocess.run([sys.executable, "-m", "warpdfc", "run", str(path), "--out", str(out), "--quiet"],
                       capture_output=True, text=True)
    assert p.returncode == 1, p.stderr
    with xr.open_dataset(out / "sweep.nc") as ds:
        dt_name = next(c for c in ds.coords if ds[c].attrs.get("config_key") == "solver.dt")
        rows = {("stable" if math.isclose(v, stable) else "unstable"): (str(s), int(n))
                for v, s, n in zip(ds[dt_name].values, ds["status"].values, ds["steps"].values)}
        cases = list(ds["case"].values)
    assert rows["stable"][0] == "ok" and rows["stable"][1] == round(0.01 / stable)
    status, step = rows["unstable"]
    assert status.startswith("failed: CaseFailure:"), status
    assert any(word in status for word in ("NaN", "runaway", "left the domain", "neighbour skin")), status
    # the step is recorded, in the status and in `steps`, and it came within a bounded number
    # of steps: the first guard check after the blow-up (one at every 0.0025 s snapshot)
    assert f"(step {step})" in status
    assert 0 < step <= round(0.0025 / unstable) * 2, (step, status)
    for cid in cases:
        with xr.open_dataset(out / "cases" / f"{cid}.nc") as c:
            assert c.attrs["status"] in (rows["stable"][0], status)
