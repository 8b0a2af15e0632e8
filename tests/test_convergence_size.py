"""Convergence in particle size: error against the finest case and the observed order
(`warpdfc.study.convergence`, written into sweep.nc by the runner) and the work-precision diagram of
a size sweep (``experiments/work_precision.py``).

No scene converges in particle size at sizes a CPU test affords: the print strand of
``configs/convergence-print-size.yaml`` is 2-3 particles high from r = 2 mm (the coarsest its
16 mm nozzle takes) down to 1 mm, and its width moves by 7-17 % between neighbouring sizes, in
both directions (docs/stability.md, "Particle size"). So the estimator is checked on synthetic
data of a known order, ``Q(s) = Q* + C s^p``, with the refinement ratios of that sweep; a real
size sweep of a tiny print strand checks the bookkeeping end to end (the values sweep.nc holds
follow from its own metrics), not an order.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from warpdfc.study import convergence, output

ROOT = Path(__file__).resolve().parents[1]
#: The radii of configs/convergence-print-size.yaml (ratios 1.14, 1.17, 1.2, 1.25: not constant).
RADII = [2e-3, 1.75e-3, 1.5e-3, 1.25e-3, 1e-3]


def _model(s, p, q_star=0.027, amp=0.3):
    """``Q* + C s^p`` with ``C s^p = amp Q*`` at the coarsest size (differences far above the
    float64 round-off of Q)."""
    s = np.asarray(s, float)
    return q_star * (1.0 + amp * (s / s[0]) ** p)


@pytest.mark.parametrize("p", [0.5, 1.0, 1.7, 2.0, 3.0, -0.5])
@pytest.mark.parametrize("sizes", [RADII, [4e-3, 2e-3, 1e-3, 5e-4]], ids=["print-radii", "halving"])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_observed_and_fitted_order_recover_a_known_order(p, sizes, sign):
    s = np.array(sizes)
    q = _model(s, p, amp=sign * 0.3)
    d = q[:-1] - q[1:]
    for k in range(len(s) - 2):
        assert convergence.observed_order(s[k:k + 3], d[k:k + 2]) == pytest.approx(p, abs=1e-9)
        # distances (positive) give the same order as signed differences
        assert convergence.observed_order(s[k:k + 3], np.abs(d[k:k + 2])) == pytest.approx(p, abs=1e-9)
    pairs = np.c_[s[:-1], s[1:]]
    assert convergence.fitted_order(pairs, d) == pytest.approx(p, abs=1e-6)


def test_the_naive_slope_is_biased_by_unequal_ratios_and_the_fit_is_not():
    """At the print sweep's radii (equal steps of 0.25 mm, so differences scale as s^(p-1)) the
    slope of log|d| against log s gives 1.09 for a known order 2 (the factor 1 - (s_k+1/s_k)^p
    changes from pair to pair); at one ratio the fit is that slope, on noisy data too."""
    s = np.array(RADII)
    d = np.diff(-_model(s, 2.0))
    naive = np.polyfit(np.log(s[:-1]), np.log(np.abs(d)), 1)[0]
    assert naive == pytest.approx(1.087, abs=0.01)
    assert convergence.fitted_order(np.c_[s[:-1], s[1:]], d) == pytest.approx(2.0, abs=1e-6)
    rng = np.random.default_rng(3)
    s = 1e-3 * 0.5 ** np.arange(6)
    d = np.diff(-_model(s, 1.3)) * np.exp(rng.normal(0.0, 0.2, 5))
    slope = np.polyfit(np.log(s[:-1]), np.log(np.abs(d)), 1)[0]
    assert convergence.fitted_order(np.c_[s[:-1], s[1:]], d) == pytest.approx(slope, abs=1e-6)


def test_no_order_where_differences_change_sign_or_vanish():
    s = RADII[:3]
    assert math.isnan(convergence.observed_order(s, (1e-3, -1e-3)))  # oscillating
    assert math.isnan(convergence.observed_order(s, (1e-3, 0.0)))
    assert math.isnan(convergence.observed_order(s, (1e-3, math.nan)))
    assert math.isnan(convergence.observed_order((1e-3, 2e-3, 5e-4), (1e-3, 1e-4)))  # not refining
    assert math.isnan(convergence.fitted_order([(2e-3, 1e-3)], [1e-3]))  # one difference


def _summary(width, error=0.01, status="ok"):
    if status != "ok":
        return {**output.pending_summary(status), "scalars": {}}
    return {"status": "ok", "wall_time": 1.0, "steps": 10, "dt": 1e-6, "n_particles": 100,
            "scalars": {"error": (error, "1", "mass-conservation residual"),
                        "strand_width": (width, "m", "strand width")}}


def _size_table(groups, kind="print", failed=()):
    """A sweep table: radius and mortar thickness zipped, tau0 on a grid; strand widths of
    order p per tau0 (`groups`: tau0 -> p)."""
    radii = RADII[:4]
    ids, params, rows = [], {"material.tau0": [], "material.aggregate_radius": [],
                             "material.mortar_thickness": []}, []
    for tau0, p in groups.items():
        for r, w in zip(radii, _model(radii, p)):
            ids.append(f"t{tau0}r{r}")
            params["material.tau0"].append(tau0)
            params["material.aggregate_radius"].append(r)
            params["material.mortar_thickness"].append(round(r * 2 / 3, 7))
            rows.append(_summary(w, status="failed: CaseFailure: x" if ids[-1] in failed else "ok"))
    meta = {"material.tau0": ("Pa", "yield stress"), "material.aggregate_radius": ("m", "aggregate radius"),
            "material.mortar_thickness": ("m", "mortar thickness")}
    ds = output.sweep_dataset(ids, params, rows, meta, {})
    config = {"scene": {"kind": kind},
              "sweep": {"grid": {"material.tau0": list(groups)},
                        "zip": {"material.aggregate_radius": radii,
                                "material.mortar_thickness": params["material.mortar_thickness"][:4]}}}
    return ds, config


def test_annotate_a_size_sweep_per_group():
    ds, config = _size_table({100: 1.0, 300: 2.5})
    convergence.annotate(ds, config)
    err, order = ds["error_vs_finest"], ds["observed_order"]
    for name in ("error_vs_finest", "observed_order"):
        assert ds[name].attrs["units"] == "1" and "strand_width" in ds[name].attrs["long_name"]
        assert ds[name].attrs["refinement_key"] == "material.aggregate_radius"
    w = ds["strand_width"].values
    for g, p in ((slice(0, 4), 1.0), (slice(4, 8), 2.5)):  # the zipped thickness splits no group
        wg = w[g]
        np.testing.assert_allclose(err.values[g][:3], np.abs(wg[:3] - wg[3]) / wg[3], rtol=1e-12)
        assert math.isnan(err.values[g][3])  # the finest is the reference
        np.testing.assert_allclose(order.values[g][:2], p, atol=1e-9)
        assert np.isnan(order.values[g][2:]).all()
    np.testing.assert_allclose(ds["error"].values, 0.01)  # the scene's own error is left as it is


def test_annotate_skips_failed_cases_and_non_studies():
    ds, config = _size_table({100: 1.0}, failed={f"t100r{RADII[3]}"})
    convergence.annotate(ds, config)
    w = ds["strand_width"].values
    # the finest ok case (r = 1.5 mm) becomes the reference
    np.testing.assert_allclose(ds["error_vs_finest"].values[:2], np.abs(w[:2] - w[2]) / w[2], rtol=1e-12)
    assert np.isnan(ds["error_vs_finest"].values[2:]).all()
    assert ds["observed_order"].values[0] == pytest.approx(1.0, abs=1e-9)
    ds, config = _size_table({100: 1.0}, kind="bed")  # a scene without a convergence metric
    convergence.annotate(ds, config)
    assert "error_vs_finest" not in ds
    ds, config = _size_table({100: 1.0, 300: 2.0})
    ds = ds.isel(case=[0, 4])  # tau0 alone varies: still a size key, but one case per group
    convergence.annotate(ds, config)
    assert np.isnan(ds["error_vs_finest"].values).all()


def _wp():
    from test_convergence import _work_precision

    return _work_precision()


def test_size_sweep_of_a_tiny_strand_through_the_cli(tmp_path):
    """Three coarse radii of a short squeezed strand (about 3 s a case on one CPU core): sweep.nc
    carries the mass-conservation error, the width against the finest case and the observed
    order, all consistent with the file's own widths; work_precision.py reads the size sweep
    (the zipped mortar thickness does not split it) and draws it."""
    cfg = yaml.safe_load((ROOT / "configs" / "convergence-print-size.yaml").read_text())
    cfg["scene"].update(path_length=0.04, stations=2)
    cfg["solver"]["duration"] = 0.4
    cfg["output"]["interval"] = 0.05
    cfg["error"] = {"estimates": []}  # a size study of its own: no companions needed
    radii = [0.002, 0.0019, 0.0018]
    cfg["sweep"] = {"zip": {"material.aggregate_radius": radii,
                            "material.mortar_thickness": [round(r * 2 / 3, 7) for r in radii]}}
    path = tmp_path / "size.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "res"
    p = subprocess.run([sys.executable, "-m", "warpdfc", "run", str(path), "--device", "cpu", "--out", str(out),
                        "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(out / "sweep.nc") as ds:
        rk = next(c for c in ds.coords if ds[c].attrs.get("config_key") == "material.aggregate_radius")
        assert list(ds[rk].values) == radii
        w = ds["strand_width"].values
        assert (w > 0.01).all()
        e = ds["error_vs_finest"].values
        np.testing.assert_allclose(e[:2], np.abs(w[:2] - w[2]) / w[2], rtol=1e-12)
        assert math.isnan(e[2])
        d0, d1 = w[0] - w[1], w[1] - w[2]
        q = ds["observed_order"].values[0]
        if d0 * d1 > 0:  # the order solves (s0^p - s1^p) / (s1^p - s2^p) = d0 / d1
            s0, s1, s2 = radii
            assert (s0 ** q - s1 ** q) / (s1 ** q - s2 ** q) == pytest.approx(d0 / d1, rel=1e-6)
        else:
            assert math.isnan(q)
        assert np.isfinite(ds["mass_residual"].values).all()
        assert "mass-conservation" in ds["mass_residual"].attrs["long_name"]
        assert np.isnan(ds["error"].values).all() and list(ds["error_status"].values) == ["off"] * 3
        assert ds["error_vs_finest"].attrs["units"] == "1"
        widths, mass = w, ds["error"].values
    assert "error_vs_finest" in (out / "summary.txt").read_text()
    png = tmp_path / "wp.png"
    p = subprocess.run([sys.executable, str(ROOT / "experiments" / "work_precision.py"), str(out), "--out", str(png)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert png.is_file() and png.stat().st_size > 10000
    assert "strand_width" in p.stdout
    wp_mod = _wp()
    _, groups = wp_mod.load_sweep(out)
    assert len(groups) == 1 and [c.refinement for c in groups[0].cases] == radii
    g = groups[0]
    wp_mod.evaluate(g)
    np.testing.assert_allclose([c.error for c in g.cases[:2]], e[:2], rtol=1e-12)
    np.testing.assert_allclose([c.scene_error for c in g.cases], mass, rtol=1e-12)
    assert [c.n_particles for c in g.cases] == sorted(c.n_particles for c in g.cases)  # more particles when finer
    assert g.cases[0].order == pytest.approx(q, nan_ok=True)
    assert widths.tolist() == [c.metric for c in g.cases]


def test_annotate_a_time_step_sweep_by_the_steps_taken():
    """``solver.dt: auto`` among the swept steps: the study is ordered by the step each case took
    (sweep.nc's ``dt``), and the metric's order in it is found."""
    dts = [4e-6, 2e-6, 1e-6]
    widths = _model(dts, 1.0)
    rows = [{**_summary(w), "dt": dt} for w, dt in zip(widths, dts)]
    order = [1, 0, 2]  # the config lists "auto" (which took 4e-6 s) second
    values = [2e-6, "auto", 1e-6]
    ds = output.sweep_dataset([f"c{i}" for i in order], {"solver.dt": values}, [rows[i] for i in order],
                              {"solver.dt": ("s", "time step")}, {})
    convergence.annotate(ds, {"scene": {"kind": "print"}, "sweep": {"grid": {"solver.dt": values}}})
    assert ds["error_vs_finest"].attrs["refinement_key"] == "solver.dt"
    err = dict(zip(ds["case"].values, ds["error_vs_finest"].values))
    got = dict(zip(ds["case"].values, ds["observed_order"].values))
    assert err["c0"] == pytest.approx(abs(widths[0] - widths[2]) / widths[2], rel=1e-12)
    assert math.isnan(err["c2"])
    assert got["c0"] == pytest.approx(1.0, abs=1e-9) and math.isnan(got["c1"])
