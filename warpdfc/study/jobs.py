"""One case as a job: `Job` (what a worker needs, picklable), `run_job` (run it and write its
case file), `record_outcome` (a result or failure into the file and its sweep row). The engine
is imported on first use, so that the command line starts without Warp."""
from __future__ import annotations

import time
import traceback
from dataclasses import dataclass

import xarray as xr

from warpdfc.errors import CaseFailure, InputError
from warpdfc.result import CaseResult
from warpdfc.study import errorbars, output


def run_case(config: dict, *, device: str, progress=None, writer=None):
    """Run one case on the engine (imported on first use, so the CLI starts without Warp);
    its snapshots go to `writer` (`warpdfc.run.writers`; None: into the result)."""
    from warpdfc.run import simulation

    return simulation.run_case(config, device=device, progress=progress, writer=writer)


def resolve_device(name: str) -> str:
    """The Warp device for a config/CLI device name (``auto`` -> ``cuda:0`` or ``cpu``).

    Raises InputError (key ``device``) for a device this machine does not have.
    """
    from warpdfc.run import simulation

    try:
        return simulation.resolve_device(name)
    except (ValueError, RuntimeError) as exc:
        raise InputError("device", name, f"a device of this machine ({' '.join(str(exc).split())}); "
                                         "auto, cpu, cuda or cuda:N") from None


# ---------------------------------------------------------------------------------------------
# one case


@dataclass(frozen=True)
class Job:
    """One case to run: everything a worker process needs, picklable."""

    case_id: str
    config: dict
    path: str
    device: str
    meta: dict

    @property
    def duration(self) -> float:
        return float((self.config.get("solver") or {}).get("duration") or 0.0)


def failure_status(exc: BaseException) -> str:
    """``failed: <Type>: <message>`` on one line."""
    message = " ".join(str(exc).split())
    return f"failed: {type(exc).__name__}: {message}" if message else f"failed: {type(exc).__name__}"


def run_job(job: Job, engine=None, progress=None) -> dict:
    """Run one case and write ``cases/<id>.nc``; return its sweep row (`output.case_summary`).

    Never raises for a failure of the case: any exception of the engine or of writing its file
    becomes the row's status (and a file holding only the failure, when that can be written).
    The engine of this module (`run_case`) streams the snapshots into the case file as they are
    taken (`output.CaseFileWriter`); another engine (a test's, a script's) returns them in its
    result.
    """
    engine = engine or run_case
    start = time.perf_counter()
    writer = output.CaseFileWriter(job.path) if engine is run_case else None
    try:
        if writer is None:
            outcome = engine(job.config, device=job.device, progress=progress)
        else:
            outcome = engine(job.config, device=job.device, progress=progress, writer=writer)
    except Exception as exc:
        outcome = exc
    bars = companion_bars(job, outcome, engine)
    return record_outcome(job, outcome, start, writer, bars)


def companion_bars(job: Job, outcome, engine) -> errorbars.ErrorBars | None:
    """Run the companions of a finished case (`warpdfc.study.errorbars`) and return its error
    bars; None for a case that failed. Never raises: a fault of the estimate is its status."""
    if not isinstance(outcome, CaseResult):
        return None
    try:
        return errorbars.run_companions(job.config, outcome, engine, job.device)
    except Exception as exc:
        return errorbars.failed_bars(job.config, outcome, f"error bars failed: {failure_status(exc)}")


def record_outcome(job: Job, outcome, start: float, writer=None, bars=None) -> dict:
    """Write the case file of `job` for `outcome` (a CaseResult, the exception that stopped the
    case, or a case dataset made elsewhere: `failed_dataset` on a Dask worker) and return its
    sweep row; never raises. `writer`: the `output.CaseFileWriter` the case streamed its
    snapshots into (the file is then completed from the result), or None. `bars`: the case's
    `errorbars.ErrorBars` (None: a case without companions run, its error bars NaN)."""
    try:
        if isinstance(outcome, BaseException):
            raise outcome
        if isinstance(outcome, xr.Dataset):
            ds = outcome
        else:
            ds = output.case_dataset(outcome, job.case_id, job.config, job.meta, bars)
        if writer is not None and not isinstance(outcome, xr.Dataset):
            writer.finish(ds)
        else:
            output.write_netcdf(ds, job.path)
        return output.case_summary(ds)
    except Exception as exc:
        if writer is not None:
            writer.discard()
        ds = failed_dataset(job, exc, start)
        try:
            output.write_netcdf(ds, job.path)
        except Exception:  # the row in sweep.nc still records the failure
            pass
        return output.case_summary(ds)


def failed_dataset(job: Job, exc: BaseException, start: float) -> xr.Dataset:
    """The case file of `job` stopped by `exc` (call it while handling `exc`: an unexpected
    exception's traceback is kept); picklable, so a worker process can hand it back."""
    failure = isinstance(exc, CaseFailure)
    return output.failed_case_dataset(
        job.case_id, job.config, job.meta, status=failure_status(exc),
        wall_time=time.perf_counter() - start, steps=exc.step if failure else output.INT_FILL,
        traceback=None if failure else traceback.format_exc())
