"""The batch runner with a fake engine (fast; no Warp): isolation of cases, statuses, exit codes,
incremental sweep.nc/manifest.yaml, resume, worker processes, a SIGKILL in the middle of a sweep.

The fake engine and the config helpers here are imported by test_cli.py and test_output.py too.
"""
from __future__ import annotations

import io
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from warpdfc.study import executors, jobs, output, runner
from warpdfc.validation.sweep import load_config
from warpdfc.errors import CaseFailure, InputError
from warpdfc.study.progress import Progress
from warpdfc.result import CaseResult, Quantity
from warpdfc.validation.sweep import expand_sweep

N_FAKE = 4
FAIL_TAU0 = 666.0  # the fake engine raises CaseFailure for this yield stress
BUG_TAU0 = 777.0  # ... and a plain ValueError (an engine bug) for this one
FAKE_DT, FAKE_HEIGHT, FAKE_SLOPE = 2.5e-7, 0.05, 2.0e4  # its step for dt: auto (below the bound); centroid_height(dt)


def fake_run_case(config, *, device, progress=None):
    """A deterministic stand-in for `warpdfc.run.simulation.run_case`; WARPDFC_FAKE_DELAY=s sleeps."""
    tau0 = config["material"]["tau0"]
    n_exp = config["material"]["n"]
    if tau0 == FAIL_TAU0:
        raise CaseFailure("NaN in velocity", 1234)
    if tau0 == BUG_TAU0:
        raise ValueError("engine bug")
    delay = float(os.environ.get("WARPDFC_FAKE_DELAY", "0"))
    duration, interval = config["solver"]["duration"], config["output"]["interval"]
    times = np.arange(int(round(duration / interval)) + 1) * interval
    for k, t in enumerate(times):
        if progress is not None:
            progress(float(t), 10 * k)
        if delay:
            time.sleep(delay / len(times))
    # a step the config fixes (an error-bar companion's) or, for dt: auto, a stand-in
    dt = config["solver"]["dt"] if config["solver"]["dt"] != "auto" else FAKE_DT
    rng = np.random.default_rng(config["seed"])
    x = rng.random((len(times), N_FAKE, 3)) * tau0
    x[0, -1] = np.nan  # the last particle is inserted after t = 0
    fields = {"x": x, "v": np.gradient(x, axis=0)}
    return CaseResult(
        times=times,
        fields={k: v for k, v in fields.items() if k in config["output"]["fields"]},
        field_units={"x": ("m", "particle centre position"), "v": ("m s-1", "particle velocity")},
        particle_data={"aggregate_radius": Quantity(np.full(N_FAKE, 0.0015), "m", "aggregate radius")},
        series={"kinetic_energy": Quantity(np.linspace(0, 1, len(times)) * n_exp, "J", "kinetic energy")},
        metrics={"spread_diameter": Quantity(0.1 + tau0 * 1e-4 + n_exp, "m", "spread diameter"),
                 # first order in the step, as symplectic Euler: its error is exactly FAKE_SLOPE dt
                 "centroid_height": Quantity(FAKE_HEIGHT + FAKE_SLOPE * dt, "m", "centre of mass height")},
        steps=10 * (len(times) - 1), dt=dt, n_particles=N_FAKE, wall_time=0.01, device=device)


def base_config(npz: str, **sweep) -> dict:
    cfg = {"name": "t", "device": "cpu", "seed": 1,
           "material": {"aggregate_radius": 0.0015, "mortar_thickness": 0.001},
           "scene": {"kind": "particles", "file": npz,
                     "walls": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "padding": 0.001}]},
           "solver": {"dt": "auto", "duration": 0.01},
           "output": {"interval": 0.005, "fields": ["x", "v"]}}
    if sweep:
        cfg["sweep"] = sweep
    return cfg


def write_config(tmp_path: Path, **sweep) -> Path:
    """A tiny `particles` config (and its .npz) in `tmp_path`; `sweep` blocks as keywords."""
    npz = tmp_path / "p.npz"
    g = np.stack(np.meshgrid(np.arange(3), np.arange(3), np.arange(2), indexing="ij"), -1).reshape(-1, 3)
    np.savez(npz, x=0.01 + g * 0.0052, r=np.full(len(g), 0.0015))
    path = tmp_path / "c.yaml"
    path.write_text(yaml.safe_dump(base_config(str(npz), **sweep)))
    return path


GRID = {"zip": {"material.tau0": [50.0, 500.0], "material.n": [0.8, 1.2]}}


@pytest.fixture(autouse=True)
def fake_engine(monkeypatch):
    """Every test here runs the fake engine; none needs Warp."""
    monkeypatch.setattr(runner, "run_case", fake_run_case)
    monkeypatch.setattr(jobs, "resolve_device", lambda name: "cpu" if name in ("auto", "cpu") else name)


def sweep_of(tmp_path, sweep=GRID, overrides=()):
    cfg = load_config(str(write_config(tmp_path, **sweep)), list(overrides))
    return cfg, expand_sweep(cfg)


def run(tmp_path, sweep=GRID, out=None, **kw):
    cfg, cases = sweep_of(tmp_path, sweep)
    out = out or tmp_path / "out"
    kw.setdefault("quiet", True)
    return runner.run_sweep(cfg, cases, out, device="cpu", **kw), cfg, cases, out


def counting(monkeypatch):
    calls = []

    def engine(config, *, device, progress=None):
        if config["error"]["estimates"]:  # the cases; their error-bar companions run right after each
            calls.append(config["material"]["tau0"])
        return fake_run_case(config, device=device, progress=progress)

    monkeypatch.setattr(runner, "run_case", engine)
    return calls


def no_temporaries(out: Path):
    return [p for p in out.rglob("*") if ".tmp-" in p.name] == []


# --- a sweep ----------------------------------------------------------------------------------

def test_all_ok_writes_three_kinds_of_file(tmp_path):
    rc, cfg, cases, out = run(tmp_path)
    assert rc == 0
    assert (out / "sweep.nc").is_file() and (out / "manifest.yaml").is_file()
    assert sorted(p.name for p in (out / "cases").iterdir()) == sorted(f"{c.id}.nc" for c in cases)
    assert no_temporaries(out)
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert list(ds["case"].values) == [c.id for c in cases]
        assert list(ds["status"].values) == ["ok", "ok"]
        assert ds["tau0"].attrs["config_key"] == "material.tau0" and ds["tau0"].attrs["units"] == "Pa"
        assert list(ds["n"].values) == [0.8, 1.2]
        np.testing.assert_allclose(ds["spread_diameter"].values, [0.1 + 0.005 + 0.8, 0.1 + 0.05 + 1.2])
        # the error bars of the default dt estimate: exact for a metric linear in the step
        np.testing.assert_allclose(ds["centroid_height_error"].values, [FAKE_SLOPE * FAKE_DT] * 2, rtol=1e-9)
        np.testing.assert_allclose(ds["spread_diameter_error"].values, [0.0, 0.0], atol=1e-15)
        assert ds["centroid_height_error"].attrs["units"] == "m"
        assert ds["spread_diameter_error"].attrs["units"] == "m"
        want = FAKE_SLOPE * FAKE_DT / (FAKE_HEIGHT + FAKE_SLOPE * FAKE_DT)
        np.testing.assert_allclose(ds["error"].values, [want, want], rtol=1e-9)  # the largest relative bar
        assert list(ds["error_status"].values) == ["ok", "ok"]
        assert (ds["error_wall_time"].values == 0.01).all()  # one companion each, of the fake's wall time
        assert ds["spread_diameter"].attrs["units"] == "m"
        assert list(ds["steps"].values) == [20, 20] and list(ds["n_particles"].values) == [N_FAKE] * 2
    manifest = yaml.safe_load((out / "manifest.yaml").read_text())
    assert manifest["config"] == cfg
    assert [r["id"] for r in manifest["cases"]] == [c.id for c in cases]
    assert all(r["status"] == "ok" for r in manifest["cases"])
    assert manifest["cases"][0]["params"] == {"material.tau0": 50.0, "material.n": 0.8}
    assert set(manifest["versions"]) >= {"warpdfc", "warp", "numpy", "xarray", "python"}
    assert manifest["device"] == "cpu" and manifest["end_time"] >= manifest["start_time"]


def test_single_case_writes_one_row(tmp_path):
    rc, cfg, cases, out = run(tmp_path, sweep={})
    assert rc == 0 and len(cases) == 1
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert ds.sizes["case"] == 1 and ds["case"].values[0] == cases[0].id
    assert (out / "cases" / f"{cases[0].id}.nc").is_file()


def test_failing_case_is_recorded_and_the_others_kept(tmp_path):
    rc, cfg, cases, out = run(tmp_path, sweep={"grid": {"material.tau0": [50.0, FAIL_TAU0, 500.0, BUG_TAU0]}})
    assert rc == 1
    with xr.open_dataset(out / "sweep.nc") as ds:
        status = list(ds["status"].values)
        assert status[0] == status[2] == "ok"
        assert status[1] == "failed: CaseFailure: NaN in velocity (step 1234)"
        assert status[3] == "failed: ValueError: engine bug"
        assert np.isnan(ds["spread_diameter"].values[[1, 3]]).all()
        assert np.isfinite(ds["spread_diameter"].values[[0, 2]]).all()
        assert ds["steps"].values[1] == 1234 and np.isnan(ds["steps"].values[3])
        assert np.isnan(ds["n_particles"].values[1])
    with xr.open_dataset(out / "cases" / f"{cases[1].id}.nc") as c:
        assert c.attrs["status"].startswith("failed: CaseFailure") and "traceback" not in c.attrs
    with xr.open_dataset(out / "cases" / f"{cases[3].id}.nc") as c:
        assert "ValueError: engine bug" in c.attrs["traceback"]
    manifest = yaml.safe_load((out / "manifest.yaml").read_text())
    assert [r["status"][:6] for r in manifest["cases"]] == ["ok", "failed", "ok", "failed"]


def test_failure_message_on_stderr_even_when_quiet(tmp_path):
    stream = io.StringIO()
    rc, *_ = run(tmp_path, sweep={"grid": {"material.tau0": [FAIL_TAU0, BUG_TAU0]}}, stream=stream)
    text = stream.getvalue()
    assert rc == 1
    assert "failed: CaseFailure: NaN in velocity (step 1234)" in text
    assert "traceback" in text and "ValueError" in text


def test_sweep_and_manifest_are_current_after_every_case(tmp_path, monkeypatch):
    out = tmp_path / "out"
    seen = []

    def engine(config, *, device, progress=None):
        if config["error"]["estimates"]:  # a case, not one of its error-bar companions (which follow it)
            with xr.open_dataset(out / "sweep.nc") as ds:
                seen.append(list(ds["status"].values))
            seen.append([r["status"] for r in yaml.safe_load((out / "manifest.yaml").read_text())["cases"]])
        return fake_run_case(config, device=device, progress=progress)

    monkeypatch.setattr(runner, "run_case", engine)
    assert run(tmp_path, out=out)[0] == 0
    assert seen == [["pending", "pending"]] * 2 + [["ok", "pending"]] * 2


def test_progress_lines(tmp_path):
    stream = io.StringIO()
    rc, *_ = run(tmp_path, quiet=False, stream=stream)
    lines = stream.getvalue().splitlines()
    assert rc == 0
    assert any(line.startswith("[0/2]  case ") and "t=0/0.01 s" in line and "ETA" in line for line in lines), lines
    assert any(line.startswith("[2/2]") for line in lines)
    assert lines[-1].startswith("2 of 2 cases ok")


def test_quiet_prints_nothing(tmp_path):
    stream = io.StringIO()
    assert run(tmp_path, stream=stream)[0] == 0
    assert stream.getvalue() == ""


# --- resume -----------------------------------------------------------------------------------

def test_resume_skips_finished_cases_and_reruns_failed(tmp_path, monkeypatch):
    sweep = {"grid": {"material.tau0": [50.0, FAIL_TAU0, 500.0]}}
    rc, cfg, cases, out = run(tmp_path, sweep=sweep)
    assert rc == 1
    calls = counting(monkeypatch)
    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, quiet=True) == 1
    assert calls == [FAIL_TAU0]
    with xr.open_dataset(out / "sweep.nc") as ds:
        assert list(ds["status"].values[[0, 2]]) == ["ok", "ok"] and ds.sizes["case"] == 3


def test_resume_reruns_missing_and_broken_case_files(tmp_path, monkeypatch):
    rc, cfg, cases, out = run(tmp_path)
    (out / "cases" / f"{cases[0].id}.nc").unlink()
    (out / "cases" / f"{cases[1].id}.nc").write_bytes(b"not netCDF")
    calls = counting(monkeypatch)
    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, quiet=True) == 0
    assert calls == [50.0, 500.0]
    for c in cases:
        assert output.read_case(out / "cases" / f"{c.id}.nc", c.id, c.config) is not None


def test_resume_of_a_finished_sweep_runs_nothing(tmp_path, monkeypatch):
    rc, cfg, cases, out = run(tmp_path)
    calls = counting(monkeypatch)
    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, quiet=True) == 0
    assert calls == []


def test_resume_refuses_a_changed_config(tmp_path):
    rc, cfg, cases, out = run(tmp_path)
    cfg2, cases2 = sweep_of(tmp_path, overrides=["material.eta_inf=40"])
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    with pytest.raises(InputError) as e:
        runner.run_sweep(cfg2, cases2, out, device="cpu", resume=True, quiet=True)
    assert e.value.key == "material.eta_inf" and e.value.value == 40.0 and "--resume" in e.value.allowed
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before


def test_resume_accepts_another_device(tmp_path, monkeypatch):
    rc, cfg, cases, out = run(tmp_path)
    calls = counting(monkeypatch)
    cfg, cases = sweep_of(tmp_path, overrides=["device=cuda:0"])
    assert runner.run_sweep(cfg, cases, out, device="cuda:0", resume=True, quiet=True) == 0
    assert calls == []


def test_resume_needs_a_manifest(tmp_path):
    cfg, cases = sweep_of(tmp_path)
    with pytest.raises(InputError) as e:
        runner.run_sweep(cfg, cases, tmp_path / "nothing", device="cpu", resume=True, quiet=True)
    assert e.value.key == "--resume"
    assert not (tmp_path / "nothing").exists()


def test_resume_ignores_a_case_file_of_another_config(tmp_path, monkeypatch):
    rc, cfg, cases, out = run(tmp_path)
    a, b = (out / "cases" / f"{c.id}.nc" for c in cases)
    a.write_bytes(b.read_bytes())  # right status, wrong case id
    calls = counting(monkeypatch)
    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, quiet=True) == 0
    assert calls == [50.0]


def test_fresh_run_replaces_an_earlier_one(tmp_path):
    out = tmp_path / "out"
    rc, cfg, cases, _ = run(tmp_path, sweep={"grid": {"material.tau0": [1.0, 2.0, 3.0]}}, out=out)
    rc, cfg, cases2, _ = run(tmp_path, out=out)
    assert rc == 0
    assert sorted(p.name for p in (out / "cases").iterdir()) == sorted(f"{c.id}.nc" for c in cases2)


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path):
    rc, cfg, cases, out = run(tmp_path)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = out / "cases" / f".x.nc.tmp-{int(dead.stdout)}"
    stale.write_bytes(b"half")
    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, quiet=True) == 0
    assert not stale.exists()


# --- executors --------------------------------------------------------------------------------

def test_unavailable_executors_are_refused(tmp_path):
    cfg, cases = sweep_of(tmp_path)
    for name in executors.UNAVAILABLE_EXECUTORS:  # none now that dask runs (tests/test_dask.py)
        with pytest.raises(InputError, match=f"--executor {name} is not available yet"):
            runner.run_sweep(cfg, cases, tmp_path / "out", device="cpu", executor=name)
    for kw in ({"executor": "slurm"}, {"workers": 0}, {"scheduler": "tcp://x:8786"}):
        with pytest.raises(InputError):
            runner.run_sweep(cfg, cases, tmp_path / "out", device="cpu", **kw)
    assert not (tmp_path / "out").exists()


def strip_wall_time(ds):
    return ds.drop_vars(["wall_time", "error_wall_time"], errors="ignore")


def test_worker_processes_give_the_same_results(tmp_path):
    """Two spawned workers; `fake_run_case` reaches them by reference to this module."""
    sweep = {"grid": {"material.tau0": [50.0, FAIL_TAU0, 500.0]}}
    rc1, cfg, cases, serial = run(tmp_path, sweep=sweep, out=tmp_path / "serial")
    rc2 = runner.run_sweep(cfg, cases, tmp_path / "pool", device="cpu", workers=2, quiet=True,
                           engine=fake_run_case)
    assert rc1 == rc2 == 1
    with xr.open_dataset(serial / "sweep.nc") as a, xr.open_dataset(tmp_path / "pool" / "sweep.nc") as b:
        xr.testing.assert_identical(strip_wall_time(a), strip_wall_time(b))
    for c in cases:
        if c.params["material.tau0"] != FAIL_TAU0:
            with xr.open_dataset(serial / "cases" / f"{c.id}.nc") as a, \
                    xr.open_dataset(tmp_path / "pool" / "cases" / f"{c.id}.nc") as b:
                xr.testing.assert_equal(a, b)


def test_run_job_survives_a_failing_write(tmp_path, monkeypatch):
    cfg, cases = sweep_of(tmp_path, sweep={})
    job = jobs.Job(cases[0].id, cases[0].config, str(tmp_path / "x.nc"), "cpu", {})
    def full_disk(ds, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(output, "write_netcdf", full_disk)
    summary = jobs.run_job(job, fake_run_case)
    assert summary["status"].startswith("failed: OSError") and "No space left" in summary["status"]
    assert not (tmp_path / "x.nc").exists()


# --- progress ---------------------------------------------------------------------------------

class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_progress_is_throttled_and_estimates():
    clock, stream = Clock(), io.StringIO()
    p = Progress(2, 2.0, stream=stream, clock=clock)
    p.start_case("abc", 1.0)
    for k in range(1, 11):
        clock.t = k * 0.5
        p.step(k * 0.05, 100 * k)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 3  # at t = 0.5, 2.5, 4.5 s of wall clock
    assert lines[-1] == "[0/2]  case abc  t=0.45/1 s  200 steps/s  elapsed 0:00:04  ETA 0:00:16"
    p.finish_case(1.0)  # 0.5 s after the last line: throttled
    assert len(stream.getvalue().splitlines()) == 3
    p.start_case("def", 1.0)
    clock.t = 7.0
    p.step(0.5, 100)
    assert stream.getvalue().splitlines()[-1].startswith("[1/2]  case def  t=0.5/1 s")
    p.finish_case(1.0)  # the last case: always shown
    assert stream.getvalue().splitlines()[-1] == "[2/2]  elapsed 0:00:07  ETA 0:00:00"


def test_progress_on_a_terminal_updates_one_line():
    class Tty(io.StringIO):
        def isatty(self):
            return True

    clock, stream = Clock(), Tty()
    p = Progress(1, 1.0, stream=stream, clock=clock)
    p.start_case("abc", 1.0)
    p.step(0.5, 10)
    p.message("case abc: failed: X")
    p.finish_case(1.0)
    p.close()
    text = stream.getvalue()
    assert text.startswith("\r[0/1]  case abc") and "\ncase abc: failed: X\n" in text
    assert text.endswith("\n") and "\r[1/1]" in text


# --- SIGKILL in the middle of a sweep -----------------------------------------------------------

KILLED_RUN = textwrap.dedent("""
    import sys
    sys.path.insert(0, {tests!r})
    import test_runner
    from warpdfc import cli
    from warpdfc.study import jobs, runner
    runner.run_case = test_runner.fake_run_case
    jobs.resolve_device = lambda name: "cpu"
    sys.exit(cli.main(sys.argv[1:]))
""")


def test_sigkill_mid_sweep_then_resume_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    sweep = {"grid": {"material.tau0": [10.0, 20.0, 30.0, 40.0]}}
    config = write_config(tmp_path, **sweep)
    script = tmp_path / "killed_run.py"
    script.write_text(KILLED_RUN.format(tests=str(Path(__file__).parent)))
    out = tmp_path / "killed"
    env = dict(os.environ, WARPDFC_FAKE_DELAY="1.0")
    # one process: a pool's workers would outlive the SIGKILL of their parent
    proc = subprocess.Popen([sys.executable, str(script), "run", str(config), "--out", str(out), "--quiet",
                             "--workers", "1"],
                            env=env, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while not list(out.glob("cases/*.nc")):
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no case file within 60 s"
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    finished = list((out / "cases").glob("*.nc"))
    assert 1 <= len(finished) < 4
    for f in finished + [out / "sweep.nc"]:
        xr.open_dataset(f).close()  # every file under a final name is complete
    yaml.safe_load((out / "manifest.yaml").read_text())

    cfg = load_config(str(config), [])
    cases = expand_sweep(cfg)
    calls = counting(monkeypatch)
    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, quiet=True) == 0
    assert len(calls) == 4 - len(finished)
    assert no_temporaries(out)

    whole = tmp_path / "whole"
    assert runner.run_sweep(cfg, cases, whole, device="cpu", quiet=True) == 0
    with xr.open_dataset(out / "sweep.nc") as a, xr.open_dataset(whole / "sweep.nc") as b:
        xr.testing.assert_identical(strip_wall_time(a), strip_wall_time(b))
    for c in cases:
        with xr.open_dataset(out / "cases" / f"{c.id}.nc") as a, xr.open_dataset(whole / "cases" / f"{c.id}.nc") as b:
            xr.testing.assert_equal(a, b)
            assert a.attrs["config"] == b.attrs["config"]
