"""netCDF and manifest files: layout, units, compression, atomic writes, reading back."""
from __future__ import annotations

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
import yaml

from test_runner import FAKE_DT, FAKE_HEIGHT, FAKE_SLOPE, GRID, fake_run_case, run, sweep_of
from warpdfc.study import errorbars, output, runner


@pytest.fixture(autouse=True)
def fake_engine(monkeypatch):
    monkeypatch.setattr(runner, "run_case", fake_run_case)


def case_file(tmp_path, sweep=None):
    cfg, cases = sweep_of(tmp_path, sweep or {})
    case = cases[0]
    result = fake_run_case(case.config, device="cpu")
    bars = errorbars.run_companions(case.config, result, fake_run_case, "cpu")
    ds = output.case_dataset(result, case.id, case.config, {"warpdfc_version": "0", "git_commit": None}, bars)
    path = tmp_path / f"{case.id}.nc"
    output.write_netcdf(ds, path)
    return path, case, result


def every_variable_has_units(ds):
    return [name for name, v in ds.variables.items() if "units" not in v.attrs or "long_name" not in v.attrs]


# --- cases/<id>.nc ------------------------------------------------------------------------------

def test_case_file_layout(tmp_path):
    path, case, result = case_file(tmp_path)
    with xr.open_dataset(path) as ds:
        assert ds["x"].dims == ("time", "particle", "xyz") and ds["v"].dims == ("time", "particle", "xyz")
        assert list(ds["xyz"].values) == ["x", "y", "z"]
        assert ds["time"].dtype == np.float64 and ds["time"].attrs["units"] == "s"
        np.testing.assert_allclose(ds["time"].values, np.arange(3) * 0.005)
        np.testing.assert_array_equal(ds["x"].values, result.fields["x"])  # NaN where not inserted
        assert np.isnan(ds["x"].values[0, -1]).all()
        assert ds["x"].attrs == {"units": "m", "long_name": "particle centre position"}
        assert ds["aggregate_radius"].dims == ("particle",) and ds["kinetic_energy"].dims == ("time",)
        assert ds["spread_diameter"].dims == () and ds["spread_diameter"].attrs["units"] == "m"
        # beside each metric its error bar, in its units; `error` the largest relative one
        assert ds["centroid_height_error"].dims == () and ds["centroid_height_error"].attrs["units"] == "m"
        assert float(ds["centroid_height_error"]) == pytest.approx(FAKE_SLOPE * FAKE_DT, rel=1e-9)
        assert ds["spread_diameter_error"].attrs["units"] == "m" and float(ds["spread_diameter_error"]) == 0.0
        assert float(ds["error"]) == pytest.approx(FAKE_SLOPE * FAKE_DT / (FAKE_HEIGHT + FAKE_SLOPE * FAKE_DT))
        assert ds["error"].attrs["units"] == "1" and "largest relative error bar" in ds["error"].attrs["long_name"]
        assert ds.attrs["error_status"] == "ok" and ds.attrs["error_wall_time"] == 0.01
        assert str(ds["case"].values) == case.id
        assert every_variable_has_units(ds) == []
        a = ds.attrs
        assert a["case_id"] == case.id and a["status"] == "ok" and a["device"] == "cpu"
        assert a["seed"] == 1 and a["steps"] == 20 and a["dt"] == FAKE_DT and a["n_particles"] == 4
        assert "git_commit" not in a and a["warpdfc_version"] == "0" and a["title"]
        assert yaml.safe_load(a["config"]) == case.config
        for name in ("x", "v", "aggregate_radius", "kinetic_energy"):
            assert ds[name].encoding["zlib"] is True and ds[name].encoding["complevel"] == 4


def test_case_file_without_fields_keeps_the_dimensions(tmp_path, monkeypatch):
    def no_fields(config, *, device, progress=None):
        r = fake_run_case(config, device=device)
        r.fields = {}
        return r

    cfg, cases = sweep_of(tmp_path, {})
    ds = output.case_dataset(no_fields(cases[0].config, device="cpu"), cases[0].id, cases[0].config, {})
    assert set(ds.sizes) == {"time", "particle", "xyz"} and "x" not in ds


def test_a_quaternion_field_gets_its_own_component_dimension(tmp_path):
    cfg, cases = sweep_of(tmp_path, {})
    r = fake_run_case(cases[0].config, device="cpu")
    r.fields["q"] = np.zeros((3, 4, 4))
    r.field_units["q"] = ("1", "orientation quaternion")
    ds = output.case_dataset(r, cases[0].id, cases[0].config, {})
    assert ds["q"].dims == ("time", "particle", "q_component")


def test_engine_names_twice_is_an_error(tmp_path):
    cfg, cases = sweep_of(tmp_path, {})
    r = fake_run_case(cases[0].config, device="cpu")
    r.metrics["x"] = r.metrics["spread_diameter"]
    with pytest.raises(ValueError, match="twice"):
        output.case_dataset(r, cases[0].id, cases[0].config, {})


def test_read_case_checks_status_id_and_config(tmp_path):
    path, case, _ = case_file(tmp_path)
    assert output.read_case(path, case.id, case.config)["status"] == "ok"
    assert output.read_case(path, "other", case.config) is None
    assert output.read_case(path, case.id, dict(case.config, seed=2)) is None
    assert output.read_case(path, case.id, dict(case.config, device="cuda:0")) is not None
    assert output.read_case(tmp_path / "missing.nc", case.id) is None


def test_combine_case_files_along_case(tmp_path):
    rc, cfg, cases, out = run(tmp_path)
    files = [out / "cases" / f"{c.id}.nc" for c in cases]
    ds = xr.combine_nested([xr.open_dataset(f) for f in files], concat_dim="case")
    assert ds["x"].dims == ("case", "time", "particle", "xyz")
    assert list(ds["case"].values) == [c.id for c in cases]


@pytest.mark.skipif(importlib.util.find_spec("dask") is None, reason="xarray.open_mfdataset needs dask")
def test_open_mfdataset_of_case_files(tmp_path):
    rc, cfg, cases, out = run(tmp_path)
    with xr.open_mfdataset(str(out / "cases" / "*.nc"), combine="nested", concat_dim="case") as ds:
        assert ds.sizes["case"] == len(cases) and ds["x"].dims[0] == "case"


# --- sweep.nc ---------------------------------------------------------------------------------

def test_sweep_file_opens_plainly_with_units_everywhere(tmp_path):
    rc, cfg, cases, out = run(tmp_path, sweep={"grid": {"material.tau0": [50.0, 666.0]}})
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert every_variable_has_units(ds) == []
        for name in ("status", "wall_time", "steps", "dt", "n_particles", "error", "spread_diameter"):
            assert ds[name].dims == ("case",)
        assert ds["wall_time"].attrs["units"] == "s" and ds["dt"].attrs["units"] == "s"
        assert ds["status"].values[1].startswith("failed: CaseFailure")
        assert np.isnan(ds["dt"].values[1]) and ds["dt"].values[0] == FAKE_DT
        assert ds["tau0"].attrs == {"config_key": "material.tau0", "units": "Pa",
                                    "long_name": ds["tau0"].attrs["long_name"]} and ds["tau0"].attrs["long_name"]
        for name, v in ds.variables.items():
            assert v.dtype.kind in "fiUO", (name, v.dtype)  # no datetimes, no bytes


def test_grid_sweep_unstacks_into_one_dimension_per_key(tmp_path):
    grid = {"grid": {"material.tau0": [50.0, 100.0, 500.0], "material.n": [0.8, 1.2]}}
    rc, cfg, cases, out = run(tmp_path, sweep=grid)
    with xr.open_dataset(out / "sweep.nc") as ds:
        g = ds.set_index(case=["tau0", "n"]).unstack("case")
    assert g["spread_diameter"].dims == ("tau0", "n")
    assert g["spread_diameter"].sel(tau0=100.0, n=1.2) == pytest.approx(0.1 + 0.01 + 1.2)


def test_param_names():
    assert output.param_names(["material.tau0", "material.n"]) == {"material.tau0": "tau0", "material.n": "n"}
    assert output.param_names(["solver.dt"], reserved={"dt"}) == {"solver.dt": "solver__dt"}
    assert output.param_names(["a.x", "b.x", "c.y"]) == {"a.x": "a__x", "b.x": "b__x", "c.y": "y"}


def test_swept_key_named_like_a_variable(tmp_path):
    rc, cfg, cases, out = run(tmp_path, sweep={"grid": {"solver.dt": [1e-7, "auto"]}})
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert ds["solver__dt"].attrs["config_key"] == "solver.dt"
        assert list(ds["solver__dt"].values) == ["1e-07", "auto"]


def test_parameter_columns():
    assert output._column([1, 2]).dtype == np.int64
    assert output._column([1, 2.5]).dtype == np.float64
    assert np.isnan(output._column([None, 2.0])[0])
    assert output._column([True, False]).dtype == bool
    assert list(output._column(["a", [1, 2]])) == ["a", "[1, 2]"]


def test_pending_and_missing_metrics_are_nan():
    rows = [output.pending_summary(), {"status": "ok", "wall_time": 1.0, "steps": 5, "dt": 0.1, "n_particles": 3,
                                       "scalars": {"error": (0.5, "1", "e"), "slump": (0.1, "m", "slump")}}]
    ds = output.sweep_dataset(["a", "b"], {}, rows, {}, {})
    assert math.isnan(ds["slump"].values[0]) and ds["slump"].attrs["units"] == "m"
    assert list(ds["status"].values) == ["pending", "ok"]


# --- atomic files -----------------------------------------------------------------------------

def test_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "f.nc"
    old = xr.Dataset({"a": ((), 1.0, {"units": "1", "long_name": "a"})})
    output.write_netcdf(old, path)

    def half_then_fail(self, target, *args, **kwargs):
        with open(target, "wb") as f:
            f.write(b"\x89HDF half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", half_then_fail)
    with pytest.raises(OSError):
        output.write_netcdf(xr.Dataset({"a": ((), 2.0)}), path)
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.nc"]
    with xr.open_dataset(path) as ds:
        assert float(ds["a"]) == 1.0


def test_failed_first_write_leaves_nothing(tmp_path, monkeypatch):
    def half_then_fail(self, target, *args, **kwargs):
        with open(target, "wb") as f:
            f.write(b"x")
        raise KeyboardInterrupt

    monkeypatch.setattr(xr.Dataset, "to_netcdf", half_then_fail)
    with pytest.raises(KeyboardInterrupt):
        output.write_netcdf(xr.Dataset(), tmp_path / "f.nc")
    assert list(tmp_path.iterdir()) == []


def test_write_text_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "manifest.yaml"
    output.write_text(path, "a: 1\n")
    def failing_rename(src, dst):
        raise OSError("rename failed")

    monkeypatch.setattr(output.os, "replace", failing_rename)
    with pytest.raises(OSError):
        output.write_text(path, "a: 2\n")
    assert path.read_text() == "a: 1\n" and [p.name for p in tmp_path.iterdir()] == ["manifest.yaml"]


def test_remove_stale_temporaries_keeps_those_of_live_processes(tmp_path):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / f".a.nc.tmp-{int(dead.stdout)}").write_text("x")
        (tmp_path / f".b.nc.tmp-{live.pid}").write_text("x")
        (tmp_path / "c.nc").write_text("x")
        output.remove_stale_temporaries(tmp_path)
        assert sorted(p.name for p in tmp_path.iterdir()) == [f".b.nc.tmp-{live.pid}", "c.nc"]
    finally:
        live.kill()
        live.wait()


def test_canonical_ignores_key_order_and_device():
    a = {"name": "x", "device": "cpu", "material": {"tau0": 1.0, "n": 1.0}}
    b = {"material": {"n": 1.0, "tau0": 1.0}, "device": "cuda:0", "name": "x"}
    assert output.canonical(a) == output.canonical(b)
    assert output.canonical(a) != output.canonical(dict(a, name="y"))
    assert output.plain({"a": (np.float64(1.5), np.int64(2)), "b": np.arange(2)}) == {"a": [1.5, 2], "b": [0, 1]}


def test_manifest_is_yaml_of_plain_data(tmp_path):
    rc, cfg, cases, out = run(tmp_path, sweep=GRID)
    text = (out / "manifest.yaml").read_text()
    assert "!!python" not in text
    m = yaml.safe_load(text)
    assert {"config", "cases", "versions", "device", "start_time", "end_time", "git_commit"} <= set(m)


def test_summary_table_shows_each_metric_with_its_error_bar():
    """The printed table puts ``M_error`` beside ``M`` (``value ± bar``), units in the header; a
    metric without a finite bar prints alone, and the bars get no columns of their own."""
    ds = xr.Dataset(
        {"status": ("case", np.array(["ok", "ok"], dtype=object)),
         "strand_width": ("case", [0.02809, 0.02345], {"units": "m"}),
         "strand_width_error": ("case", [0.0022834, np.nan], {"units": "m"}),
         "area_ratio": ("case", [0.87, 0.95], {"units": "1"}),
         "error": ("case", [0.08, 0.02], {"units": "1"})},
        coords={"case": ["a", "b"]})
    lines = output.summary_table(ds).splitlines()
    assert lines[0].split() == ["case", "strand_width", "[m]", "area_ratio", "[1]", "error", "[1]", "status"]
    assert "0.02809 ± 0.0023" in lines[2] and "±" not in lines[3] and "0.02345" in lines[3]
    assert "strand_width_error" not in lines[0]


def test_summary_table_shows_a_metric_two_scenes_list_once():
    """shear and rheometer both list shear_stress and apparent_viscosity first: one column each."""
    assert len(output.SUMMARY_FIRST) == len(set(output.SUMMARY_FIRST))
    ds = xr.Dataset(
        {"status": ("case", np.array(["ok"], dtype=object)),
         "shear_stress": ("case", [341.5], {"units": "Pa"}),
         "apparent_viscosity": ("case", [34.1], {"units": "Pa s"})},
        coords={"case": ["a"]})
    head = output.summary_table(ds).splitlines()[0].split()
    assert head.count("shear_stress") == 1 and head.count("apparent_viscosity") == 1
