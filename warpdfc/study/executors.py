"""Executors: how the jobs of a sweep run. An executor is a function
``executor(jobs, *, engine, workers, scheduler, progress)`` that runs each `Job` (normally
through `run_job`) and yields ``(job, summary)`` as each finishes; register it in `EXECUTORS`.
``local`` runs cases here or in spawned processes, ``batch`` as multi-world simulations,
``dask`` on a Dask cluster (`warpdfc.study.dask`)."""
from __future__ import annotations

import importlib.util
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

from warpdfc.errors import InputError
from warpdfc.physics.stability import choose_dt, viscous_treatment
from warpdfc.result import CaseResult
from warpdfc.scenes.registry import step_traits
from warpdfc.study import errorbars, output
from warpdfc.study.jobs import Job, failure_status, record_outcome, run_job

UNAVAILABLE_EXECUTORS = ()


def local(jobs, *, engine, workers, scheduler, progress):
    """Run `jobs` here, one after another, or in `workers` spawned processes."""
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            progress.start_case(job.case_id, job.duration)
            yield job, run_job(job, engine, progress.step)
        return
    pool = ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = {pool.submit(run_job, job, engine): job for job in jobs}
        for future in as_completed(futures):
            job = futures[future]
            try:
                summary = future.result()
            except Exception as exc:  # the worker process died (killed, out of memory, crash)
                summary = output.pending_summary(failure_status(exc))
            yield job, summary
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def usable_cores() -> int:
    """CPU cores this process may run on (its affinity set where the OS tells it)."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # not Linux
        return os.cpu_count() or 1


def default_workers(executor: str, device: str, n_cases: int) -> int:
    """``--workers`` when not given: for the ``local`` executor on the CPU, one process per
    usable core (at most one per case), since Warp runs a CPU case on one thread; on a GPU, and
    for the other executors, 1 (``dask`` decides its own, `executors_dask.plan_cluster`)."""
    if executor == "local" and device == "cpu":
        return max(1, min(usable_cores(), n_cases))
    return 1


def batch_key(job: Job) -> tuple:
    """Cases with equal keys can share one multi-world launch (see `warpdfc.run.simulation.Simulation`).
    The step is in the key: worlds of one launch share the smallest step, so a case batched with
    one of a smaller step would no longer equal its case alone (the bound follows each case's
    material: its peak viscosity depends on tau0 and n)."""
    c = job.config
    sol = c["solver"]
    traits = step_traits(c)
    return (job.device, c["scene"]["kind"], sol["duration"], sol["integrator"], sol["history_slots"],
            c["output"]["interval"], len(c["scene"].get("walls") or []), choose_dt(c, **traits),
            viscous_treatment(c, **traits))


def batch(jobs, *, engine, workers, scheduler, progress):
    """Run the cases that share a scene kind (and duration, output interval, ...) as one
    multi-world simulation each: one launch per kernel for all of them. Every case still gets
    its own file and row; a case that fails at run time is recorded and the others go on. Each
    world streams its snapshots into its own case file (`output.CaseFileWriter`)."""
    from warpdfc.run.simulation import run_batch

    groups: dict = {}
    for job in jobs:
        groups.setdefault(batch_key(job), []).append(job)
    for group in groups.values():
        progress.start_case(f"batch of {len(group)}" if len(group) > 1 else group[0].case_id, group[0].duration)
        start = time.perf_counter()
        writers = [output.CaseFileWriter(j.path) for j in group]
        try:
            outcomes = run_batch([j.config for j in group], device=group[0].device, progress=progress.step,
                                 writers=writers)
        except Exception as exc:  # the whole launch failed (e.g. out of memory): every case records it
            outcomes = [exc] * len(group)
        bars = batch_companion_bars(group, outcomes)
        for job, outcome, writer, bar in zip(group, outcomes, writers, bars):
            yield job, record_outcome(job, outcome, start, writer, bar)


def batch_companion_bars(group: list, outcomes: list) -> list:
    """The error bars of a batch's cases: their companions (`warpdfc.study.errorbars.plan`) run
    as multi-world simulations too, one per shared key and step (the worlds of one launch share
    the step); None for a case that failed."""
    from warpdfc.run.simulation import run_batch

    planned = [errorbars.plan(job.config, float(out.dt)) if isinstance(out, CaseResult) else []
               for job, out in zip(group, outcomes)]
    launches: dict = {}  # (batch key, step) -> [(case index, companion index)]
    for i, (job, companions) in enumerate(zip(group, planned)):
        for k, c in enumerate(companions):
            if c.config is not None:
                key = (batch_key(Job(job.case_id, c.config, job.path, job.device, job.meta)), c.config["solver"]["dt"])
                launches.setdefault(key, []).append((i, k))
    results: dict = {}
    for members in launches.values():
        configs = [planned[i][k].config for i, k in members]
        start = time.perf_counter()
        try:
            got = run_batch(configs, device=group[0].device)
        except Exception as exc:  # the launch failed: each of its companions records it
            got = [exc] * len(configs)
        elapsed = (time.perf_counter() - start) / len(configs)
        for (i, k), res in zip(members, got):
            results[(i, k)] = (res, elapsed if isinstance(res, BaseException) else float(res.wall_time))
    bars = []
    for i, (job, out, companions) in enumerate(zip(group, outcomes, planned)):
        if not isinstance(out, CaseResult):
            bars.append(None)
            continue
        outcomes_i, wall = [], 0.0
        for k, c in enumerate(companions):
            if c.config is None:
                outcomes_i.append(c.reason)
                continue
            res, seconds = results[(i, k)]
            wall += seconds
            outcomes_i.append(errorbars.outcome_of(c, res))
        bars.append(errorbars.error_bars(job.config["scene"]["kind"], errorbars.metric_table(out), companions,
                                         outcomes_i, wall))
    return bars


def dask(jobs, *, engine, workers, scheduler, progress):
    """Run `jobs` as tasks of a Dask cluster: a `LocalCluster` of `workers` processes, or the
    one at `scheduler`; the files are written here (`warpdfc.study.dask.run_on_dask`). The
    snapshots are not streamed: a worker may be remote, so each result comes back whole, in
    memory, and its file is written from it."""
    from warpdfc.study import dask as dask_executor

    yield from dask_executor.run_on_dask(jobs, engine=engine, workers=workers, scheduler=scheduler,
                                          progress=progress)


EXECUTORS = {"local": local, "batch": batch, "dask": dask}


def check_executor(name: str, workers: int, scheduler: str | None):
    """Raise InputError unless `name`, `workers` and `scheduler` can run."""
    if name in UNAVAILABLE_EXECUTORS:
        raise InputError("--executor", name, f"--executor {name} is not available yet; allowed: "
                         + ", ".join(EXECUTORS))
    if name not in EXECUTORS:
        raise InputError("--executor", name, "one of " + ", ".join(EXECUTORS))
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError("--workers", workers, "an integer >= 1")
    if scheduler is not None and name != "dask":
        raise InputError("--scheduler", scheduler, "only with --executor dask")
    if name == "dask":
        if importlib.util.find_spec("distributed") is None:
            raise InputError("--executor", name, "needs Dask distributed, an optional extra: "
                                                 "pip install 'warpdfc[dask]'")
        if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
            raise InputError("--scheduler", scheduler, "a dask scheduler address (tcp://HOST:8786) "
                                                       "or the path of a scheduler file")
