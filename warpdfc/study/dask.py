"""``--executor dask``: the cases of a sweep as tasks of a Dask distributed cluster.

Without ``--scheduler`` the run starts a `distributed.LocalCluster` of worker processes (spawned,
one thread each) and closes it at the end; with ``--scheduler ADDRESS`` (or the path of a
scheduler file) it submits to a cluster that is already running (``dask scheduler`` /
``dask worker``, dask-jobqueue on SLURM: see docs/dask.md).

Each case is one task, `run_case_on_worker`: it runs the case and its error-bar companions
(`warpdfc.study.errorbars`) on the worker and hands back the `CaseResult` with its error bars (or,
for a case that failed, the dataset of its failed case file) and writes nothing. The client
(this process) writes ``cases/<id>.nc``, ``sweep.nc`` and the manifest, atomically, as the tasks
finish, through the same `warpdfc.study.jobs.record_outcome` as the local executor: same files,
same case ids, same rows. A worker that dies mid-case loses nothing on disk; the scheduler runs
the task again on another worker (up to
``distributed.scheduler.allowed-failures`` deaths, 3 by default, after which the case is recorded
as failed with ``KilledWorker``), and a task that raises outside the engine is retried
(`RETRIES`).

GPUs. A task of a CUDA device asks for one ``GPU`` resource, so a worker that declares
``--resources GPU=1`` runs one case at a time, one case per GPU. On a GPU host the LocalCluster
starts one worker per GPU (`assign_devices`), each pinned to its GPU through
``CUDA_VISIBLE_DEVICES``, so that it sees it as ``cuda:0`` (`worker_device`). This process never
initialises CUDA: it counts the GPUs in a child process (`local_gpu_count`), and Warp is imported
inside the tasks only, on the workers (spawned processes, never forked).

Kernel cache. The workers inherit this process's environment, so they share one Warp kernel
cache (``WARP_CACHE_PATH``, else Warp's per-user default). Sharing is safe: Warp compiles a
module into a private ``<module>_p<pid>_t<thread>`` directory and renames it into the cache in
one step (a module compiled by two workers at once is kept once), and loads a cached module only
when its binary and its meta file are both there (warp/_src/context.py, ``Module.load``).
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import logging
import os
import subprocess
import sys
import time
import uuid
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass

from warpdfc.errors import InputError
from warpdfc.study import output
from warpdfc.study.jobs import companion_bars, failed_dataset, failure_status, record_outcome

#: Set on the workers of our LocalCluster: the GPU (its ``CUDA_VISIBLE_DEVICES`` entry) the
#: worker is pinned to.
PINNED_GPU = "WARPDFC_DASK_GPU"
#: Resource a GPU worker declares (``dask worker --resources GPU=1``) and a CUDA case asks for.
GPU_RESOURCE = "GPU"
#: Reruns of a task that raised outside the engine (the engine's own failures are recorded).
RETRIES = 1
#: Seconds to reach a scheduler given by ``--scheduler``.
CONNECT_TIMEOUT = 20
#: Seconds for the workers of a LocalCluster to come up.
START_TIMEOUT = 300
DEVICES_ALLOWED = "auto, cpu, cuda or cuda:N"


# ---------------------------------------------------------------------------------------------
# devices (pure functions, tested with made-up GPU lists)


def visible_gpus(count: int, cuda_visible_devices: str | None) -> list[str]:
    """The GPUs that a process of this host sees, as ``CUDA_VISIBLE_DEVICES`` entries.

    Args:
        count: how many CUDA devices Warp sees (`local_gpu_count`).
        cuda_visible_devices: this process's ``CUDA_VISIBLE_DEVICES`` (None: not set).

    With the variable unset the GPUs are ``"0" .. "count-1"``; set, its first `count` entries
    (indices or ``GPU-<uuid>``), so that a worker pinned to one of them sees the device that this
    process would see at that position.
    """
    if cuda_visible_devices is None:
        return [str(i) for i in range(count)]
    entries = [e.strip() for e in cuda_visible_devices.split(",") if e.strip()]
    return entries[:count]


def select_gpus(device: str, gpus: list[str]) -> list[str]:
    """The GPUs among `gpus` that `device` asks for: ``auto`` and ``cuda`` all of them,
    ``cuda:N`` the N-th only, ``cpu`` none. Raises InputError (key ``device``) for a ``cuda``
    device this host does not have."""
    if device == "cpu":
        return []
    if not gpus:
        if device == "auto":
            return []
        raise InputError("device", device, f"a device of this machine (it has no CUDA device); {DEVICES_ALLOWED}")
    if device in ("auto", "cuda"):
        return list(gpus)
    k = int(device.split(":", 1)[1])
    if k >= len(gpus):
        raise InputError("device", device, f"a device of this machine (CUDA devices cuda:0..cuda:{len(gpus) - 1}); "
                                           f"{DEVICES_ALLOWED}")
    return [gpus[k]]


def assign_devices(n_workers: int | None, visible: list[str]) -> list[str | None]:
    """The GPU of each worker of a local cluster: its ``CUDA_VISIBLE_DEVICES`` value, or None
    for a CPU worker.

    Args:
        n_workers: workers to start; None: one per GPU.
        visible: the GPUs to use (`select_gpus`); empty for CPU workers.

    One worker per GPU, one case per worker at a time (the GPU resource), so never more workers
    than GPUs: that raises ValueError.
    """
    visible = list(visible)
    if not visible:
        if n_workers is None or n_workers < 1:
            raise ValueError(f"{n_workers!r} workers: give the number of CPU workers")
        return [None] * n_workers
    n = len(visible) if n_workers is None else n_workers
    if n < 1:
        raise ValueError(f"{n} workers: at least 1")
    if n > len(visible):
        raise ValueError(f"{n} workers for {len(visible)} GPU(s): one worker per GPU at most")
    return visible[:n]


def worker_device(device: str, env=None) -> str:
    """The Warp device on which a worker runs a case of `device` (``cpu``, ``cuda``, ``cuda:N``).

    A worker pinned to one GPU (ours, or one started with ``CUDA_VISIBLE_DEVICES=k``) sees it as
    ``cuda:0``; ``cuda`` means the worker's (first) GPU; ``cuda:N`` on a worker we did not pin is
    taken as it is.
    """
    env = os.environ if env is None else env
    if not device.startswith("cuda"):
        return device
    if env.get(PINNED_GPU) is not None or device == "cuda":
        return "cuda:0"
    return device


_PROBE = ("import warp as wp\n"
          "wp.config.log_level = 40\n"
          "wp.init()\n"
          "print(wp.get_cuda_device_count())\n")


@functools.lru_cache(maxsize=None)
def local_gpu_count() -> int:
    """How many CUDA devices Warp sees on this host, counted in a child process so that this
    process initialises no CUDA (0 when Warp or the driver cannot tell)."""
    try:
        p = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=300)
        return int(p.stdout.split()[-1]) if p.returncode == 0 else 0
    except (OSError, subprocess.SubprocessError, ValueError, IndexError):
        return 0


# ---------------------------------------------------------------------------------------------
# the cluster


@dataclass(frozen=True)
class ClusterPlan:
    """Where the cases of a dask run go.

    Attributes:
        device: the device of every case: ``cpu``, ``cuda`` (each worker's own GPU) or ``cuda:N``.
        workers: LocalCluster: worker processes to start; existing cluster: workers to wait for
            before submitting (1 unless ``--workers`` says more).
        gpus: LocalCluster on GPUs: the ``CUDA_VISIBLE_DEVICES`` value of each worker.
        scheduler: the address or scheduler file of an existing cluster; None: a LocalCluster.
    """

    device: str
    workers: int
    gpus: tuple = ()
    scheduler: str | None = None

    @property
    def resources(self) -> dict | None:
        """What each task asks of its worker."""
        return {GPU_RESOURCE: 1} if self.device.startswith("cuda") else None


def plan_cluster(device: str, workers: int | None = None, scheduler: str | None = None, *,
                 gpu_count: int | None = None, stream=None) -> ClusterPlan:
    """Decide the device and the workers of a dask run; raise InputError if it cannot run.

    Args:
        device: the config's device (``auto``, ``cpu``, ``cuda``, ``cuda:N``).
        workers: ``--workers``; None: one per GPU, or one per CPU core on a CPU host (a
            LocalCluster), or 1 (an existing cluster: the workers to wait for).
        scheduler: ``--scheduler``; None starts a LocalCluster.
        gpu_count: CUDA devices of this host (None: `local_gpu_count`); for tests.
        stream: where to say that the run waits for a worker (stderr).
    """
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("--workers", workers, "an integer >= 1")
    if scheduler is not None:
        return _plan_existing(device, workers, scheduler, stream)
    gpus = []
    if device != "cpu":
        count = local_gpu_count() if gpu_count is None else gpu_count
        gpus = select_gpus(device, visible_gpus(count, os.environ.get("CUDA_VISIBLE_DEVICES")))
    if not gpus:
        return ClusterPlan("cpu", workers if workers is not None else (os.cpu_count() or 1))
    try:
        assigned = assign_devices(workers, gpus)
    except ValueError:
        raise InputError("--workers", workers, f"at most {len(gpus)} with device {device} on this host "
                                               "(one worker per GPU, one case per GPU)") from None
    return ClusterPlan("cuda" if device == "auto" else device, len(assigned), tuple(assigned))


def _plan_existing(device, workers, scheduler, stream) -> ClusterPlan:
    with connect(scheduler) as client:
        info = client.scheduler_info(n_workers=-1)["workers"]
        if device == "auto" and not info:
            print(f"waiting for a dask worker at {scheduler} to decide the device (auto)",
                  file=stream if stream is not None else sys.stderr, flush=True)
            client.wait_for_workers(1)
            info = client.scheduler_info(n_workers=-1)["workers"]
        with_gpu = [w for w in info.values() if (w.get("resources") or {}).get(GPU_RESOURCE, 0) >= 1]
    if device == "cpu":
        return ClusterPlan("cpu", workers or 1, scheduler=scheduler)
    if device == "auto":
        return ClusterPlan("cuda" if with_gpu else "cpu", workers or 1, scheduler=scheduler)
    if info and not with_gpu:
        raise InputError("device", device, f"a device of the cluster's workers: none of the {len(info)} workers at "
                                           f"{scheduler} declares a {GPU_RESOURCE} resource (start GPU workers "
                                           f"with --resources {GPU_RESOURCE}=1); {DEVICES_ALLOWED}")
    return ClusterPlan(device, workers or 1, scheduler=scheduler)


@contextmanager
def connect(scheduler: str):
    """A `distributed.Client` of the scheduler at `scheduler` (an address, or the path of a
    scheduler file written by ``dask scheduler --scheduler-file``); InputError if unreachable."""
    from distributed import Client

    where = {"scheduler_file": scheduler} if os.path.isfile(scheduler) else {"address": scheduler}
    try:
        client = Client(**where, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError("--scheduler", scheduler, "the address of a running dask scheduler (tcp://HOST:8786) or "
                                                   f"its scheduler file; could not connect: {reason}") from None
    try:
        yield client
    finally:
        client.close()


def start_local_cluster(plan: ClusterPlan):
    """A `distributed.LocalCluster` of ``plan.workers`` spawned processes, one thread each, and
    no memory limit (as the local executor); on GPUs each worker is pinned to its GPU and
    declares one ``GPU`` resource. Returns once every worker is up."""
    import dask
    from distributed import LocalCluster

    common = dict(threads_per_worker=1, processes=True, dashboard_address=":0", memory_limit=0,
                  silence_logs=logging.ERROR)
    # spawned workers: a forked one would inherit this process's state (and a CUDA one breaks)
    with dask.config.set({"distributed.worker.multiprocessing-method": "spawn"}):
        if not plan.gpus:
            return LocalCluster(n_workers=plan.workers, **common)
        cluster = LocalCluster(n_workers=0, resources={GPU_RESOURCE: 1}, **common)
        try:
            for i, gpu in enumerate(plan.gpus):
                spec = copy.deepcopy(cluster.new_spec)
                spec["options"] = dict(spec["options"], env={"CUDA_VISIBLE_DEVICES": gpu, PINNED_GPU: gpu})
                cluster.worker_spec[i] = spec
            cluster.scale(len(plan.gpus))
            cluster.wait_for_workers(len(plan.gpus), timeout=START_TIMEOUT)
        except BaseException:
            cluster.close()
            raise
        return cluster


@contextmanager
def cluster_client(plan: ClusterPlan):
    """A client of the plan's cluster, started (and closed at the end) if it is a LocalCluster."""
    from distributed import Client

    if plan.scheduler is not None:
        with connect(plan.scheduler) as client:
            client.wait_for_workers(plan.workers)
            yield client
        return
    cluster = start_local_cluster(plan)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


# ---------------------------------------------------------------------------------------------
# the executor


def run_case_on_worker(job, engine):
    """The task of one case and its error-bar companions, run on a worker: (the `CaseResult`,
    its `warpdfc.study.errorbars.ErrorBars`), or (the dataset of the failed case's file,
    `warpdfc.study.jobs.failed_dataset`, with the traceback of an unexpected exception; None).
    Writes nothing: the client writes."""
    start = time.perf_counter()
    device = worker_device(job.device)
    try:
        result = engine(job.config, device=device, progress=None)
    except Exception as exc:
        return failed_dataset(job, exc, start), None
    return result, companion_bars(dataclasses.replace(job, device=device), result, engine)


def run_on_dask(jobs, *, engine, workers, scheduler, progress, plan: ClusterPlan | None = None):
    """The ``dask`` executor (`warpdfc.study.executors.EXECUTORS`): submit every job, then write each
    case's file as its task finishes and yield ``(job, summary)``.

    Args:
        jobs: the `warpdfc.study.jobs.Job` list; their ``device`` is ``cpu``, ``cuda`` or ``cuda:N``.
        engine: ``engine(config, *, device, progress)`` -> CaseResult; it reaches the workers
            pickled (a module-level function by reference).
        workers, scheduler: as for `plan_cluster`.
        plan: a `ClusterPlan` already made (else made here from the jobs' device).
    """
    from distributed import as_completed

    if not jobs:
        return
    plan = plan or plan_cluster(jobs[0].device, workers, scheduler)
    if plan.scheduler is None and plan.workers > len(jobs):  # no idle workers to start
        plan = dataclasses.replace(plan, workers=len(jobs), gpus=plan.gpus[:len(jobs)])
    if progress.enabled:
        where = (f"the dask cluster at {plan.scheduler}" if plan.scheduler else
                 f"a dask LocalCluster of {plan.workers} worker(s)"
                 + (f" on GPUs {','.join(plan.gpus)}" if plan.gpus else ""))
        progress.message(f"running {len(jobs)} case(s) on {where}")
    stack = ExitStack()
    try:
        client = stack.enter_context(cluster_client(plan))
    except InputError:
        raise
    except Exception as exc:  # the cluster did not start: every case records why
        for job in jobs:
            yield job, output.pending_summary(failure_status(exc))
        return
    with stack:
        pending = {}
        try:
            run = uuid.uuid4().hex[:8]
            for job in jobs:
                future = client.submit(run_case_on_worker, job, engine, key=f"warpdfc-{job.case_id}-{run}",
                                       retries=RETRIES, resources=plan.resources)
                pending[future] = (job, time.perf_counter())
            for future in as_completed(list(pending), loop=client.loop):
                job, start = pending.pop(future)
                try:
                    outcome, bars = future.result()
                except Exception as exc:  # every try failed: workers died running it (KilledWorker), ...
                    summary = output.pending_summary(failure_status(exc))
                else:
                    summary = record_outcome(job, outcome, start, bars=bars)
                future.release()
                yield job, summary
        finally:
            if pending:  # interrupted: the cases not written are dropped from the cluster
                try:
                    client.cancel(list(pending))
                except Exception:
                    pass
