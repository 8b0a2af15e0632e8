"""Snapshots streamed to the case file (`warpdfc.run.writers`, `warpdfc.study.output.CaseFileWriter`):
the file equals the one written from the result in memory, and the host holds a snapshot only
while it is written."""
from __future__ import annotations

import weakref

import numpy as np
import pytest
import xarray as xr

from warpdfc.run import simulation
from warpdfc.run.writers import MemoryWriter
from warpdfc.study import executors, output
from warpdfc.study.jobs import Job, run_job
from warpdfc.study.progress import Progress
from warpdfc.validation.sweep import validate_config

META = {"warpdfc_version": "test", "git_commit": "0" * 7}


def _slump_case(tau0=100.0, fields=("x", "v", "w")):
    """A short slump: walls that move, spin, 15 snapshots."""
    return validate_config({
        "scene": {"kind": "slump", "cone": "mini", "lift_speed": 0.5, "settle_time": 0.02, "spread_time": 0.05},
        "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.001, "eta_inf": 5.0, "sigma_t": 200.0,
                     "tau0": tau0},
        "solver": {"duration": 0.21, "safety": 1.0}, "output": {"interval": 0.015, "fields": list(fields)},
        "error": {"estimates": []},  # streaming only: the error bars are test_cli's and test_errorbars'
    })


def _from_memory(config, path, case_id):
    res = simulation.run_case(config, device="cpu")
    output.write_netcdf(output.case_dataset(res, case_id, config, META), path)
    return res


def assert_same_case_file(streamed, memory):
    with xr.open_dataset(streamed) as a, xr.open_dataset(memory) as b:
        assert a.attrs.pop("wall_time") >= 0 and b.attrs.pop("wall_time") >= 0
        assert a.identical(b)
        assert set(a.variables) == set(b.variables) and dict(a.sizes) == dict(b.sizes)
        for name in b.variables:
            kept = ("dtype", "zlib", "complevel", "shuffle", "_FillValue", "units")
            got = {k: a[name].encoding.get(k) for k in kept}
            want = {k: b[name].encoding.get(k) for k in kept}
            assert got == want or (np.isnan(want["_FillValue"] or 0.0) and
                                   {**got, "_FillValue": None} == {**want, "_FillValue": None}), name


@pytest.mark.parametrize("fields", [("x", "v", "w"), ()], ids=["fields", "metrics only"])
def test_the_streamed_case_file_equals_the_one_written_from_memory(tmp_path, fields):
    config = _slump_case(fields=fields)
    summary = run_job(Job("c0", config, str(tmp_path / "c0.nc"), "cpu", META))
    assert summary["status"] == "ok"
    res = _from_memory(config, tmp_path / "memory.nc", "c0")
    assert len(res.times) == 15 and res.fields.keys() == set(fields)
    assert_same_case_file(tmp_path / "c0.nc", tmp_path / "memory.nc")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c0.nc", "memory.nc"]  # no temporary left


def test_the_batch_executor_streams_each_world_to_its_own_file(tmp_path):
    configs = [_slump_case(100.0), _slump_case(300.0, fields=("x",))]
    jobs = [Job(f"c{k}", c, str(tmp_path / f"c{k}.nc"), "cpu", META) for k, c in enumerate(configs)]
    rows = {job.case_id: row for job, row in executors.batch(jobs, engine=None, workers=1, scheduler=None,
                                                             progress=Progress(2, 0.21, enabled=False))}
    assert [rows[j.case_id]["status"] for j in jobs] == ["ok", "ok"]
    for k, c in enumerate(configs):  # a batched world equals its case alone
        _from_memory(c, tmp_path / f"memory{k}.nc", f"c{k}")
        assert_same_case_file(tmp_path / f"c{k}.nc", tmp_path / f"memory{k}.nc")


def test_a_failed_streamed_case_leaves_only_its_failure_file(tmp_path, monkeypatch):
    def fail_measure(world):
        raise RuntimeError("measure broke")

    real_build = simulation.scenes.build

    def build(config):
        setup = real_build(config)
        setup.measure = fail_measure  # fails at the first snapshot, with the stream file open
        return setup

    monkeypatch.setattr(simulation.scenes, "build", build)
    summary = run_job(Job("c0", _slump_case(), str(tmp_path / "c0.nc"), "cpu", META))
    assert summary["status"].startswith("failed: RuntimeError: measure broke")
    assert [p.name for p in tmp_path.iterdir()] == ["c0.nc"]
    with xr.open_dataset(tmp_path / "c0.nc") as ds:
        assert "x" not in ds and np.isnan(ds["error"].values)


class Counting:
    """Wraps a writer and counts the snapshots whose arrays are alive when one is written."""

    def __init__(self, writer):
        self.writer, self.alive, self.most_alive = writer, [], 0

    def open(self, specs, n_particles):
        self.writer.open(specs, n_particles)

    def write(self, snapshot):
        self.alive = [refs for refs in self.alive if any(r() is not None for r in refs)]
        self.alive.append([weakref.ref(a) for a in snapshot.values()])
        self.most_alive = max(self.most_alive, len(self.alive))
        self.writer.write(snapshot)

    def fields(self):
        return self.writer.fields()

    def finish(self, ds):
        self.writer.finish(ds)

    def discard(self):
        self.writer.discard()


LIMIT = 2  # snapshots the host may hold at once while streaming


def test_the_host_holds_at_most_a_few_snapshots_while_streaming(tmp_path):
    config = _slump_case()
    streamed = Counting(output.CaseFileWriter(tmp_path / "c0.nc"))
    res = simulation.run_case(config, device="cpu", writer=streamed)
    assert res.fields == {} and streamed.writer.snapshots == 15 > LIMIT
    assert streamed.most_alive <= LIMIT
    streamed.finish(output.case_dataset(res, "c0", config, META))
    kept = Counting(MemoryWriter())  # the count sees what a writer keeps
    simulation.run_case(config, device="cpu", writer=kept)
    assert kept.most_alive == 15
