"""The command line: exit codes, the single `error:` line for bad input, nothing written, dry-run,
validate, bench; and one end-to-end run on the real engine."""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import warpdfc
import warpdfc.run
import warpdfc.study
from test_runner import BUG_TAU0, FAIL_TAU0, GRID, fake_run_case, write_config
from warpdfc import cli
from warpdfc.study import executors, jobs, runner

REAL_RESOLVE_DEVICE = jobs.resolve_device  # before the fixture replaces it
REAL_USABLE_CORES = executors.usable_cores


@pytest.fixture(autouse=True)
def fake_engine(monkeypatch, tmp_path):
    monkeypatch.setattr(runner, "run_case", fake_run_case)
    monkeypatch.setattr(jobs, "resolve_device", lambda name: "cpu" if name in ("auto", "cpu") else name)
    monkeypatch.setattr(executors, "usable_cores", lambda: 1)  # one process unless a test asks for more
    monkeypatch.chdir(tmp_path)  # the default results/<name> lands here


def main(*args):
    return cli.main([str(a) for a in args])


def one_error_line(err: str, *words):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def listing(root: Path):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


# --- run --------------------------------------------------------------------------------------

def test_run_default_out_dir_and_exit_0(tmp_path, capsys):
    config = write_config(tmp_path, **GRID)
    assert main("run", config, "--quiet") == 0
    out = tmp_path / "results" / "t"
    assert (out / "sweep.nc").is_file() and (out / "manifest.yaml").is_file()
    assert len(list((out / "cases").glob("*.nc"))) == 2
    assert capsys.readouterr().err == ""


def test_a_cpu_sweep_uses_every_usable_core_by_default(tmp_path, monkeypatch):
    """Without --workers, the local executor runs a CPU sweep on one process per usable core
    (at most one per case); on a GPU, with --workers, or with --executor batch, as asked or 1."""
    monkeypatch.setattr(executors, "usable_cores", REAL_USABLE_CORES)
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1, 2, 3}, raising=False)
    assert executors.usable_cores() == 4
    assert [executors.default_workers("local", "cpu", n) for n in (1, 3, 9)] == [1, 3, 4]
    assert executors.default_workers("local", "cuda:0", 9) == executors.default_workers("batch", "cpu", 9) == 1
    config = write_config(tmp_path, grid={"material.tau0": [10.0, 20.0, 30.0]})
    pools = []
    real_pool = executors.ProcessPoolExecutor
    monkeypatch.setattr(executors, "ProcessPoolExecutor",
                        lambda **kw: pools.append(kw["max_workers"]) or real_pool(**kw))
    runs = [([], 3, [3]), (["--workers", "1"], 1, []), (["--device", "cuda:1"], 1, []),
            (["--executor", "batch"], 1, [])]
    for k, (args, workers, pool) in enumerate(runs):
        out = tmp_path / f"o{k}"
        pools.clear()
        assert main("run", config, "--out", out, "--quiet", *args) == 0
        manifest = yaml.safe_load((out / "manifest.yaml").read_text())
        assert manifest["workers"] == workers and pools == pool, (args, manifest["workers"], pools)
        assert [c["status"] for c in manifest["cases"]] == ["ok"] * 3


def test_run_exit_1_when_a_case_fails(tmp_path, capsys):
    config = write_config(tmp_path, grid={"material.tau0": [50.0, FAIL_TAU0, BUG_TAU0]})
    assert main("run", config, "--out", tmp_path / "o", "--quiet") == 1
    err = capsys.readouterr().err
    assert "failed: CaseFailure: NaN in velocity (step 1234)" in err and "failed: ValueError: engine bug" in err
    with xr.open_dataset(tmp_path / "o" / "sweep.nc") as ds:
        assert list(ds["status"].values[:1]) == ["ok"]


def test_set_and_device_reach_the_cases(tmp_path, monkeypatch):
    seen = []

    def engine(config, *, device, progress=None):
        seen.append((config["material"]["eta_inf"], config["device"], device))
        return fake_run_case(config, device=device, progress=progress)

    monkeypatch.setattr(runner, "run_case", engine)
    config = write_config(tmp_path)
    assert main("run", config, "--out", tmp_path / "o", "--set", "material.eta_inf=40", "--device", "cuda:1",
                "--quiet") == 0
    assert seen == [(40.0, "cuda:1", "cuda:1")] * 2  # the case and its time-step companion, alike
    manifest = yaml.safe_load((tmp_path / "o" / "manifest.yaml").read_text())
    assert manifest["device"] == "cuda:1" and manifest["config"]["material"]["eta_inf"] == 40.0


def test_dry_run_prints_the_table_and_writes_nothing(tmp_path, capsys):
    config = write_config(tmp_path, **GRID)
    before = listing(tmp_path)
    assert main("run", config, "--dry-run") == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split() == ["id", "material.n", "material.tau0"] and len(out) == 3
    assert listing(tmp_path) == before


def test_dry_run_resume_tells_what_would_be_kept(tmp_path, capsys):
    config = write_config(tmp_path, **GRID)
    assert main("run", config, "--out", "o", "--quiet") == 0
    assert main("run", config, "--out", "o", "--resume", "--dry-run") == 0
    assert "2 of 2 cases are done" in capsys.readouterr().err


def test_validate_prints_the_table_and_writes_nothing(tmp_path, capsys):
    config = write_config(tmp_path, grid={"material.tau0": [1.0, 2.0, 3.0]})
    before = listing(tmp_path)
    assert main("validate", config, "--set", "material.n=0.9") == 0
    assert len(capsys.readouterr().out.splitlines()) == 4
    assert listing(tmp_path) == before


def test_resume_via_cli(tmp_path, capsys):
    config = write_config(tmp_path, **GRID)
    assert main("run", config, "--out", "o", "--quiet") == 0
    assert main("run", config, "--out", "o", "--resume", "--quiet") == 0
    assert main("run", config, "--out", "o", "--resume", "--set", "material.eta_inf=40") == 2
    one_error_line(capsys.readouterr().err, "material.eta_inf", "40", "--resume")
    assert main("run", config, "--out", "fresh", "--resume") == 2
    one_error_line(capsys.readouterr().err, "--resume", "manifest.yaml")
    assert not (tmp_path / "fresh").exists()


# --- bad input: exit 2, one error line, nothing written ---------------------------------------

BAD = [
    (["--set", "material.tau0=-1"], ["material.tau0", "-1"]),
    (["--set", "material.tua0=1"], ["tua0"]),
    (["--set", "material.rest_strain=-0.02"], ["material.rest_strain", "-0.02", ">= 0"]),
    (["--set", "nokey"], ["--set", "nokey"]),
    (["--device", "gpu"], ["--device", "gpu", "cuda:N"]),
    (["--workers", "0"], ["--workers", "0", ">= 1"]),
    (["--workers", "two"], ["--workers", "two"]),
    (["--executor", "dask", "--scheduler", ""], ["--scheduler", "scheduler address"]),  # more in test_dask.py
    (["--executor", "slurm"], ["--executor", "slurm", "local"]),
    (["--scheduler", "tcp://h:8786"], ["--scheduler", "dask"]),
    (["--bogus"], ["--bogus"]),
]


@pytest.mark.parametrize("args,words", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_exit_2(tmp_path, capsys, args, words):
    config = write_config(tmp_path)
    before = listing(tmp_path)
    assert main("run", config, "--out", "o", *args) == 2
    one_error_line(capsys.readouterr().err, *words)
    assert listing(tmp_path) == before


def test_an_invalid_case_deep_in_the_sweep_writes_nothing(tmp_path, capsys):
    config = write_config(tmp_path, grid={"material.tau0": [50.0, 100.0, -5.0]})
    before = listing(tmp_path)
    assert main("run", config) == 2
    one_error_line(capsys.readouterr().err, "tau0", "-5")
    assert listing(tmp_path) == before


def test_bad_config_file(tmp_path, capsys):
    assert main("run", tmp_path / "missing.yaml") == 2
    one_error_line(capsys.readouterr().err, "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    assert main("validate", bad) == 2
    one_error_line(capsys.readouterr().err, "bad.yaml")


def test_bad_data_file(tmp_path, capsys):
    config = write_config(tmp_path)
    (tmp_path / "p.npz").unlink()
    assert main("run", config) == 2
    one_error_line(capsys.readouterr().err, "scene.file", "p.npz")
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("argv", [[], ["run"], ["frobnicate"], ["validate"], ["bench", "--particles", "x"]])
def test_usage_errors_are_one_line(capsys, argv):
    assert cli.main(argv) == 2
    one_error_line(capsys.readouterr().err, "usage: warpdfc")


def test_help_exits_0(capsys):
    assert cli.main(["run", "--help"]) == 0
    assert "--resume" in capsys.readouterr().out


def test_an_unavailable_device_is_bad_input(tmp_path, capsys, monkeypatch):
    def no_such_device(name):
        raise ValueError(f"Invalid device identifier: {name}")

    fake = types.SimpleNamespace(resolve_device=no_such_device)
    monkeypatch.setitem(sys.modules, "warpdfc.run.simulation", fake)
    monkeypatch.setattr(warpdfc.run, "simulation", fake, raising=False)
    monkeypatch.setattr(jobs, "resolve_device", REAL_RESOLVE_DEVICE)
    config = write_config(tmp_path)
    before = listing(tmp_path)
    assert main("run", config, "--device", "cuda:7") == 2
    one_error_line(capsys.readouterr().err, "device", "cuda:7")
    assert listing(tmp_path) == before


def test_interrupt_says_how_to_go_on(tmp_path, capsys, monkeypatch):
    def interrupted(config, *, device, progress=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(runner, "run_case", interrupted)
    assert main("run", write_config(tmp_path), "--quiet") == 130
    assert "--resume" in capsys.readouterr().err


# --- bench ------------------------------------------------------------------------------------

@pytest.fixture
def fake_simulation(monkeypatch):
    calls = []

    def bench(device, particles, steps):
        calls.append((device, particles, steps))
        print("bench: warming up")
        return 1234567.891

    fake = types.SimpleNamespace(bench=bench)
    monkeypatch.setitem(sys.modules, "warpdfc.study.bench", fake)
    monkeypatch.setattr(warpdfc.study, "bench", fake, raising=False)
    monkeypatch.setattr(jobs, "resolve_device", lambda name: "cpu")
    return calls


def test_bench_prints_the_rate_last(capsys, fake_simulation):
    assert cli.main(["bench", "--device", "cpu", "--particles", "100", "--steps", "10"]) == 0
    assert fake_simulation == [("cpu", 100, 10)]
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert (last.startswith("particle_steps_per_s=")
            and float(last.split("=")[1]) == pytest.approx(1234567.891, rel=1e-5))


@pytest.mark.parametrize("args", [["--particles", "0"], ["--steps", "-1"], ["--device", "tpu"]])
def test_bench_bad_input(capsys, fake_simulation, args):
    assert cli.main(["bench", *args]) == 2
    one_error_line(capsys.readouterr().err, args[0])
    assert fake_simulation == []


# --- as a program -----------------------------------------------------------------------------

def test_python_dash_m_validate(tmp_path):
    config = write_config(tmp_path, **GRID)
    p = subprocess.run([sys.executable, "-m", "warpdfc", "validate", str(config)], capture_output=True, text=True)
    assert p.returncode == 0 and len(p.stdout.splitlines()) == 3
    p = subprocess.run([sys.executable, "-m", "warpdfc", "run", str(config), "--set", "material.n=0"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert p.returncode == 2
    one_error_line(p.stderr, "material.n")
    assert not (tmp_path / "results").exists()


@pytest.mark.skipif(importlib.util.find_spec("warpdfc.run.simulation") is None,
                    reason="the engine (warpdfc.run.simulation) is not written yet")
def test_end_to_end_on_the_real_engine(tmp_path):
    """`python -m warpdfc run` of a tiny `particles` scene on the CPU, then --resume."""
    config = write_config(tmp_path, zip={"material.tau0": [50.0, 500.0], "material.n": [0.8, 1.2]})
    out = tmp_path / "out"
    # one fixed step for both cases (their auto steps differ with tau0 and n), so that the batch
    # executor can run them as one two-world launch (`executors.batch_key`)
    base = [sys.executable, "-m", "warpdfc", "run", str(config), "--device", "cpu", "--set", "solver.dt=3.125e-7"]
    cmd = base + ["--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "2 of 2 cases ok" in p.stderr
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert ds.sizes["case"] == 2 and list(ds["status"].values) == ["ok", "ok"]
        assert {ds[c].attrs.get("config_key") for c in ds.coords} >= {"material.tau0", "material.n"}
        assert (ds["steps"].values > 0).all() and (ds["dt"].values > 0).all()
        assert (ds["n_particles"].values == 18).all() and np.isfinite(ds["error"].values).all()
        # the default error bars: one beside every metric, in its units, from a companion each
        metrics = [m for m in ds.data_vars if f"{m}_error" in ds]
        assert set(metrics) >= {"centroid_height", "final_kinetic_energy", "energy_residual"}
        for m in metrics:
            assert ds[f"{m}_error"].attrs["units"] == ds[m].attrs["units"] and ds[f"{m}_error"].attrs["long_name"]
            assert np.isfinite(ds[f"{m}_error"].values).all()
        assert list(ds["error_status"].values) == ["ok", "ok"] and (ds["error_wall_time"].values > 0).all()
        # solver.viscous: auto, resolved per case and recorded
        from warpdfc.physics.stability import viscous_treatment
        from warpdfc.scenes.registry import step_traits
        from warpdfc.validation.sweep import expand_sweep, load_config

        cases = {c.id: c.config for c in expand_sweep(load_config(str(config), ["solver.dt=3.125e-7"]))}
        assert list(ds["viscous_treatment"].values) == [viscous_treatment(cases[k], **step_traits(cases[k]))
                                                        for k in ds["case"].values]
        assert ds["viscous_treatment"].attrs["long_name"]
        first = ds.load()
        ids = list(ds["case"].values)
    for cid in ids:
        with xr.open_dataset(out / "cases" / f"{cid}.nc") as c:
            assert c["x"].dims == ("time", "particle", "xyz") and c.sizes["particle"] == 18
            np.testing.assert_allclose(c["time"].values, np.arange(c.sizes["time"]) * 0.005)
            assert np.isfinite(c["x"].values).all()
            for name, var in c.variables.items():
                assert "units" in var.attrs and "long_name" in var.attrs, name
            assert c.attrs["device"] == "cpu" and c.attrs["status"] == "ok"
    p = subprocess.run(cmd + ["--resume", "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(out / "sweep.nc") as ds:  # the kept cases keep their error bars
        xr.testing.assert_identical(ds[[v for v in first.data_vars if "error" in v]],
                                    first[[v for v in first.data_vars if "error" in v]])

    pool = tmp_path / "pool"
    p = subprocess.run(base + ["--out", str(pool), "--workers", "2", "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(out / "sweep.nc") as a, xr.open_dataset(pool / "sweep.nc") as b:
        xr.testing.assert_identical(a.drop_vars(["wall_time", "error_wall_time"]),
                                    b.drop_vars(["wall_time", "error_wall_time"]))

    # both cases as one two-world launch: the same files and the same numbers
    batched = tmp_path / "batched"
    p = subprocess.run(base + ["--out", str(batched), "--executor", "batch", "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    with xr.open_dataset(out / "sweep.nc") as a, xr.open_dataset(batched / "sweep.nc") as b:
        assert list(a["case"].values) == list(b["case"].values)
        skip = ["wall_time", "status", "error_wall_time", "error_status"]
        xr.testing.assert_allclose(a.drop_vars(skip), b.drop_vars(skip))  # the error bars too
        assert list(b["error_status"].values) == ["ok", "ok"]
        assert list(b["status"].values) == ["ok", "ok"]
    for cid in ids:
        with xr.open_dataset(out / "cases" / f"{cid}.nc") as a, xr.open_dataset(batched / "cases" / f"{cid}.nc") as b:
            np.testing.assert_allclose(a["x"].values, b["x"].values, rtol=0, atol=1e-9)
