"""``--executor dask``: device selection with made-up GPU lists; sweeps on a 2-worker
LocalCluster against the local executor (fake engine and real engine); a worker that dies in the
middle of a case (it exits, or is SIGKILLed from outside); --resume across executors; an existing
cluster through --scheduler; bad input."""
from __future__ import annotations

import functools
import importlib.util
import json
import os
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

pytest.importorskip("distributed")

from test_runner import (BUG_TAU0, FAIL_TAU0, fake_run_case, no_temporaries, strip_wall_time,  # noqa: E402
                         write_config)
from warpdfc import cli
from warpdfc.study import dask as executors_dask
from warpdfc.study import executors, runner
from warpdfc.validation.sweep import load_config
from warpdfc.errors import InputError
from warpdfc.result import Quantity
from warpdfc.study.dask import ClusterPlan, assign_devices, plan_cluster, select_gpus, visible_gpus, worker_device
from warpdfc.validation.sweep import expand_sweep

SWEEP = {"grid": {"material.tau0": [10.0, 20.0, 30.0, 40.0]}}
KILLED_TAU0 = 20.0  # the case whose worker dies on its first try


# --- device selection: pure functions ---------------------------------------------------------

def test_visible_gpus_follow_cuda_visible_devices():
    assert visible_gpus(4, None) == ["0", "1", "2", "3"]
    assert visible_gpus(0, None) == []
    assert visible_gpus(2, "2,3") == ["2", "3"]
    assert visible_gpus(1, "GPU-aaaa, GPU-bbbb") == ["GPU-aaaa"]  # Warp saw one of them
    assert visible_gpus(0, "") == []


def test_select_gpus():
    gpus = ["2", "3"]
    assert select_gpus("auto", gpus) == select_gpus("cuda", gpus) == ["2", "3"]
    assert select_gpus("cuda:1", gpus) == ["3"]
    assert select_gpus("cpu", gpus) == [] and select_gpus("auto", []) == []
    with pytest.raises(InputError) as e:
        select_gpus("cuda:2", gpus)
    assert e.value.key == "device" and "cuda:0..cuda:1" in e.value.allowed
    with pytest.raises(InputError, match="no CUDA device"):
        select_gpus("cuda", [])


def test_assign_devices_one_worker_per_gpu():
    four = ["0", "1", "2", "3"]
    assert assign_devices(None, four) == four  # a LocalCluster on a 4-GPU host: 4 workers
    assert assign_devices(2, four) == ["0", "1"]
    assert assign_devices(1, ["GPU-x"]) == ["GPU-x"]
    assert assign_devices(3, []) == [None, None, None]  # CPU workers
    for n, gpus in ((5, four), (0, four), (None, [])):
        with pytest.raises(ValueError):
            assign_devices(n, gpus)


def test_worker_device():
    assert worker_device("cpu", {}) == "cpu"
    assert worker_device("cuda", {}) == "cuda:0"
    assert worker_device("cuda:1", {}) == "cuda:1"  # a worker we did not pin sees every GPU
    assert worker_device("cuda:1", {executors_dask.PINNED_GPU: "3"}) == "cuda:0"  # pinned: its GPU is cuda:0
    assert worker_device("cuda", {executors_dask.PINNED_GPU: "GPU-x"}) == "cuda:0"


def test_plan_of_a_local_cluster(monkeypatch):
    monkeypatch.delenv("CUDA_VISIBLE_DEVICES", raising=False)
    assert plan_cluster("auto", None, gpu_count=4) == ClusterPlan("cuda", 4, ("0", "1", "2", "3"))
    assert plan_cluster("cuda", 2, gpu_count=4) == ClusterPlan("cuda", 2, ("0", "1"))
    assert plan_cluster("cuda:2", None, gpu_count=4) == ClusterPlan("cuda:2", 1, ("2",))
    assert plan_cluster("auto", 3, gpu_count=0) == ClusterPlan("cpu", 3)
    assert plan_cluster("cpu", 2, gpu_count=4) == ClusterPlan("cpu", 2)
    assert plan_cluster("cpu", None).workers == (os.cpu_count() or 1)
    assert plan_cluster("cuda", None, gpu_count=2).resources == {"GPU": 1}
    assert plan_cluster("cpu", 1).resources is None
    monkeypatch.setenv("CUDA_VISIBLE_DEVICES", "5,7")
    assert plan_cluster("auto", None, gpu_count=2).gpus == ("5", "7")
    assert plan_cluster("cuda:1", None, gpu_count=2).gpus == ("7",)
    with pytest.raises(InputError) as e:
        plan_cluster("cuda", 3, gpu_count=2)
    assert e.value.key == "--workers" and "at most 2" in e.value.allowed
    with pytest.raises(InputError) as e:
        plan_cluster("cuda", None, gpu_count=0)
    assert e.value.key == "device"
    with pytest.raises(InputError):
        plan_cluster("cpu", 0)


def test_gpus_are_counted_without_cuda_here():
    """The count comes from a child process; this one does not even import Warp for it."""
    executors_dask.local_gpu_count.cache_clear()
    assert executors_dask.local_gpu_count() >= 0


# --- a sweep on a LocalCluster ----------------------------------------------------------------

def sweep_of(tmp_path, sweep=SWEEP):
    cfg = load_config(str(write_config(tmp_path, **sweep)), [])
    return cfg, expand_sweep(cfg)


def strip(ds):
    """Without wall_time, nor git_commit (the tree may get a commit between two runs)."""
    ds = strip_wall_time(ds)
    ds.attrs.pop("git_commit", None)
    return ds


def assert_same_results(a_dir: Path, b_dir: Path, cases, skip_files=()):
    with xr.open_dataset(a_dir / "sweep.nc") as a, xr.open_dataset(b_dir / "sweep.nc") as b:
        xr.testing.assert_identical(strip(a), strip(b))
    for c in cases:
        if c.id in skip_files:
            continue
        with xr.open_dataset(a_dir / "cases" / f"{c.id}.nc") as a, xr.open_dataset(b_dir / "cases" / f"{c.id}.nc") as b:
            xr.testing.assert_identical(a.drop_attrs(), b.drop_attrs())
            for key in set(a.attrs) | set(b.attrs):
                if key not in ("wall_time", "error_wall_time", "traceback", "git_commit"):
                    np.testing.assert_equal(a.attrs.get(key), b.attrs.get(key), err_msg=key)


@pytest.fixture(scope="module")
def cluster():
    """A running cluster of 2 CPU workers (what `dask scheduler` + 2 x `dask worker --nthreads 1`
    make), shared by the tests that reach it through ``--scheduler``."""
    from distributed import LocalCluster

    c = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    yield c
    c.close()


@pytest.fixture
def fake_cli(monkeypatch, tmp_path):
    monkeypatch.setattr(runner, "run_case", fake_run_case)
    monkeypatch.chdir(tmp_path)


def test_a_local_cluster_of_two_workers_gives_the_local_results(tmp_path, fake_cli, capsys):
    """``warpdfc run --executor dask --workers 2``: the run's own LocalCluster."""
    config = write_config(tmp_path, grid={"material.tau0": [50.0, FAIL_TAU0, 500.0, BUG_TAU0]})
    assert cli.main(["run", str(config), "--out", "dask", "--executor", "dask", "--workers", "2"]) == 1
    err = capsys.readouterr().err
    assert "running 4 case(s) on a dask LocalCluster of 2 worker(s)" in err and "2 of 4 cases ok" in err
    assert cli.main(["run", str(config), "--out", "local", "--quiet"]) == 1
    cases = expand_sweep(load_config(str(config), []))
    assert_same_results(tmp_path / "local", tmp_path / "dask", cases)
    assert no_temporaries(tmp_path / "dask")
    bug = next(c for c in cases if c.params["material.tau0"] == BUG_TAU0)
    with xr.open_dataset(tmp_path / "dask" / "cases" / f"{bug.id}.nc") as ds:
        assert ds.attrs["status"] == "failed: ValueError: engine bug"
        assert "ValueError: engine bug" in ds.attrs["traceback"] and "fake_run_case" in ds.attrs["traceback"]
    manifest = yaml.safe_load((tmp_path / "dask" / "manifest.yaml").read_text())
    assert manifest["executor"] == "dask" and manifest["workers"] == 2 and manifest["device"] == "cpu"


def gpu_engine(config, *, device, progress=None):
    """Reports the device it was given, the GPU its worker is pinned to, and when it ran."""
    start = time.time()
    time.sleep(0.3)
    result = fake_run_case(config, device=device, progress=progress)
    result.device = f"{device} CUDA_VISIBLE_DEVICES={os.environ.get('CUDA_VISIBLE_DEVICES')}"
    result.metrics["start"] = Quantity(start, "s", "start")
    result.metrics["end"] = Quantity(time.time(), "s", "end")
    return result


def test_gpu_workers_run_one_case_per_gpu(tmp_path, monkeypatch):
    """A LocalCluster on a (pretended) 2-GPU host: a worker per GPU, each pinned to its GPU and
    seeing it as cuda:0, and never two cases at once on one GPU. The fake engine touches no GPU."""
    monkeypatch.delenv("CUDA_VISIBLE_DEVICES", raising=False)
    monkeypatch.setattr(executors_dask, "local_gpu_count", lambda: 2)
    cfg, cases = sweep_of(tmp_path, {"grid": {"material.tau0": [10.0, 20.0, 30.0, 40.0, 50.0, 60.0]}})
    assert runner.run_sweep(cfg, cases, tmp_path / "o", device="cuda", executor="dask", workers=2, quiet=True,
                            engine=gpu_engine) == 0
    runs = {}
    for c in cases:
        with xr.open_dataset(tmp_path / "o" / "cases" / f"{c.id}.nc") as ds:
            device, pinned = ds.attrs["device"].split()
            assert device == "cuda:0"
            runs.setdefault(pinned, []).append((float(ds["start"]), float(ds["end"])))
    assert set(runs) == {"CUDA_VISIBLE_DEVICES=0", "CUDA_VISIBLE_DEVICES=1"} and sum(map(len, runs.values())) == 6
    for spans in runs.values():
        spans.sort()
        assert all(a_end <= b_start for (_, a_end), (b_start, _) in zip(spans, spans[1:])), spans


def statuses(out: Path) -> list:
    with xr.open_dataset(out / "sweep.nc") as ds:
        return list(ds["status"].values)


def dying_engine(config, *, device, progress=None, marker):
    """Exits its worker process on the first try of the KILLED_TAU0 case (`marker` absent)."""
    if config["material"]["tau0"] == KILLED_TAU0 and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os._exit(1)
    return fake_run_case(config, device=device, progress=progress)


def sleepy_engine(config, *, device, progress=None, pid_file):
    """Writes its pid and sleeps on the first try of the KILLED_TAU0 case, to be SIGKILLed."""
    if config["material"]["tau0"] == KILLED_TAU0 and not os.path.exists(pid_file):
        with open(pid_file + ".tmp", "w") as f:
            f.write(str(os.getpid()))
        os.replace(pid_file + ".tmp", pid_file)
        time.sleep(120)
    return fake_run_case(config, device=device, progress=progress)


def test_a_worker_that_exits_mid_case_has_the_case_rerun(tmp_path, cluster):
    marker = tmp_path / "died"
    cfg, cases = sweep_of(tmp_path)
    engine = functools.partial(dying_engine, marker=str(marker))
    rc = runner.run_sweep(cfg, cases, tmp_path / "dask", device="cpu", executor="dask",
                          scheduler=cluster.scheduler_address, quiet=True, engine=engine)
    assert rc == 0, statuses(tmp_path / "dask")
    assert marker.exists() and int(marker.read_text()) != os.getpid()  # a worker did die
    assert runner.run_sweep(cfg, cases, tmp_path / "local", device="cpu", quiet=True, engine=fake_run_case) == 0
    assert_same_results(tmp_path / "local", tmp_path / "dask", cases)
    assert no_temporaries(tmp_path / "dask")


def test_a_sigkilled_worker_has_its_case_rerun(tmp_path, cluster):
    pid_file = tmp_path / "pid"
    killed = []

    def killer():
        deadline = time.monotonic() + 60
        while not pid_file.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        if pid_file.exists():
            pid = int(pid_file.read_text())
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    cfg, cases = sweep_of(tmp_path)
    engine = functools.partial(sleepy_engine, pid_file=str(pid_file))
    start = time.monotonic()
    rc = runner.run_sweep(cfg, cases, tmp_path / "dask", device="cpu", executor="dask",
                          scheduler=cluster.scheduler_address, quiet=True, engine=engine)
    assert rc == 0, statuses(tmp_path / "dask")
    thread.join(5)
    assert killed and killed[0] != os.getpid(), killed
    assert time.monotonic() - start < 100  # the case was not waited for: it ran again elsewhere
    assert runner.run_sweep(cfg, cases, tmp_path / "local", device="cpu", quiet=True, engine=fake_run_case) == 0
    assert_same_results(tmp_path / "local", tmp_path / "dask", cases)
    assert no_temporaries(tmp_path / "dask")


def test_resume_works_across_executors(tmp_path, cluster):
    cfg, cases = sweep_of(tmp_path)
    out = tmp_path / "out"
    assert runner.run_sweep(cfg, cases, out, device="cpu", quiet=True, engine=fake_run_case) == 0
    (out / "cases" / f"{cases[1].id}.nc").unlink()
    (out / "cases" / f"{cases[3].id}.nc").write_bytes(b"broken")
    kept = {c.id: (out / "cases" / f"{c.id}.nc").stat().st_mtime_ns for c in (cases[0], cases[2])}
    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, executor="dask",
                            scheduler=cluster.scheduler_address, quiet=True, engine=fake_run_case) == 0
    assert {c.id: (out / "cases" / f"{c.id}.nc").stat().st_mtime_ns for c in (cases[0], cases[2])} == kept
    assert runner.run_sweep(cfg, cases, tmp_path / "whole", device="cpu", quiet=True, engine=fake_run_case) == 0
    assert_same_results(tmp_path / "whole", out, cases)
    # and back: a dask run resumed by the local executor has nothing left to do
    calls = []

    def counting(config, *, device, progress=None):
        calls.append(config["material"]["tau0"])
        return fake_run_case(config, device=device, progress=progress)

    assert runner.run_sweep(cfg, cases, out, device="cpu", resume=True, quiet=True, engine=counting) == 0
    assert calls == []


# --- an existing cluster: --scheduler ---------------------------------------------------------

def test_cli_on_an_existing_scheduler(tmp_path, cluster, fake_cli, capsys):
    config = write_config(tmp_path, **SWEEP)
    assert cli.main(["run", str(config), "--out", "o", "--executor", "dask", "--scheduler",
                     cluster.scheduler_address, "--quiet"]) == 0
    assert cli.main(["run", str(config), "--out", "local", "--quiet"]) == 0
    cases = expand_sweep(load_config(str(config), []))
    assert_same_results(tmp_path / "local", tmp_path / "o", cases)
    assert capsys.readouterr().err == ""
    # a scheduler file, as `dask scheduler --scheduler-file` writes it; wait for 2 workers
    (tmp_path / "scheduler.json").write_text(json.dumps({"address": cluster.scheduler_address}))
    assert cli.main(["run", str(config), "--out", "o2", "--executor", "dask", "--scheduler",
                     str(tmp_path / "scheduler.json"), "--workers", "2", "--quiet"]) == 0
    assert_same_results(tmp_path / "local", tmp_path / "o2", cases)


def test_device_of_an_existing_cluster(cluster):
    address = cluster.scheduler_address
    assert plan_cluster("auto", None, address) == ClusterPlan("cpu", 1, scheduler=address)
    assert plan_cluster("cpu", 2, address) == ClusterPlan("cpu", 2, scheduler=address)
    with pytest.raises(InputError) as e:  # CPU workers only
        plan_cluster("cuda", None, address)
    assert e.value.key == "device" and "--resources GPU=1" in e.value.allowed


def listing(root: Path):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.mark.parametrize("args,words", [
    (["--scheduler", "tcp://127.0.0.1:9"], ["--scheduler", "tcp://127.0.0.1:9", "could not connect"]),
    (["--workers", "0"], ["--workers", ">= 1"]),
    (["--scheduler", " "], ["--scheduler", "scheduler address"]),
    (["--device", "cuda:9"], ["device", "cuda:9"]),
], ids=["unreachable", "workers 0", "bad address", "no such gpu"])
def test_bad_input_exit_2(tmp_path, fake_cli, capsys, monkeypatch, args, words):
    monkeypatch.setattr(executors_dask, "CONNECT_TIMEOUT", 1)
    monkeypatch.setattr(executors_dask, "local_gpu_count", lambda: 0)
    config = write_config(tmp_path)
    before = listing(tmp_path)
    assert cli.main(["run", str(config), "--out", "o", "--executor", "dask", *args]) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert listing(tmp_path) == before


def test_dask_without_distributed_is_bad_input(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(InputError, match=r"pip install 'warpdfc\[dask\]'"):
        executors.check_executor("dask", 1, None)


# --- the real engine --------------------------------------------------------------------------

NO_CUDA_HERE = """
import sys
from warpdfc import cli
rc = cli.main(sys.argv[1:])
import warp._src.context as context
assert context.runtime is None, "this process initialised Warp (and CUDA, on a GPU host)"
print("runtime none")
sys.exit(rc)
"""


@pytest.mark.skipif(importlib.util.find_spec("warpdfc.run.simulation") is None, reason="no engine")
def test_the_client_never_initialises_warp(tmp_path):
    """`warpdfc run --executor dask` on the real engine: the cases run on the workers, and the
    client process never starts Warp's runtime, so it never creates a CUDA context."""
    import subprocess
    import sys

    config = write_config(tmp_path)
    p = subprocess.run([sys.executable, "-c", NO_CUDA_HERE, "run", str(config), "--out", str(tmp_path / "o"),
                        "--executor", "dask", "--workers", "1", "--quiet"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "runtime none" in p.stdout
    with xr.open_dataset(tmp_path / "o" / "sweep.nc") as ds:
        assert list(ds["status"].values) == ["ok"] and ds["steps"].values[0] > 0


@pytest.mark.skipif(importlib.util.find_spec("warpdfc.run.simulation") is None, reason="no engine")
def test_real_engine_on_two_workers_equals_local(tmp_path, cluster):
    """The tiny `particles` sweep of test_cli's end-to-end test, on the 2-worker cluster."""
    cfg, cases = sweep_of(tmp_path, {"zip": {"material.tau0": [50.0, 500.0], "material.n": [0.8, 1.2]}})
    assert runner.run_sweep(cfg, cases, tmp_path / "local", device="cpu", quiet=True) == 0
    assert runner.run_sweep(cfg, cases, tmp_path / "dask", device="cpu", executor="dask",
                            scheduler=cluster.scheduler_address, quiet=True) == 0
    assert_same_results(tmp_path / "local", tmp_path / "dask", cases)  # the error bars bit for bit
    with xr.open_dataset(tmp_path / "dask" / "cases" / f"{cases[0].id}.nc") as ds:
        assert ds.sizes["particle"] == 18 and np.isfinite(ds["x"].values).all() and ds.attrs["device"] == "cpu"
    with xr.open_dataset(tmp_path / "dask" / "sweep.nc") as ds:  # the companions ran on the workers
        assert list(ds["error_status"].values) == ["ok", "ok"] and (ds["error_wall_time"].values > 0).all()
        assert np.isfinite(ds["centroid_height_error"].values).all() and (ds["centroid_height_error"].values > 0).all()
