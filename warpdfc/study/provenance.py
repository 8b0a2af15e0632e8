"""Where results come from: the versions of warpdfc and its libraries, and the git commit of
the source tree (for the run metadata and the calibration cache's key)."""
from __future__ import annotations

import importlib.metadata
import platform
import subprocess
from pathlib import Path

import numpy as np
import xarray as xr


def versions() -> dict:
    """warpdfc's version and those of the libraries its results depend on."""
    def dist(name):
        try:
            return importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            return "unknown"

    import netCDF4

    return {"warpdfc": dist("warpdfc"), "warp": dist("warp-lang"), "numpy": np.__version__,
            "xarray": xr.__version__, "netCDF4": netCDF4.__version__, "python": platform.python_version()}


def git_commit() -> str | None:
    """HEAD of the git tree holding this package's source, if it is one (else None)."""
    here = Path(__file__).resolve().parent

    def git(*args):
        return subprocess.run(["git", "-C", str(here), *args], capture_output=True, text=True, timeout=10)

    try:
        # only a tree that tracks this very file: not some repository around a site-packages
        if git("ls-files", "--error-unmatch", Path(__file__).name).returncode != 0:
            return None
        p = git("rev-parse", "HEAD")
    except (OSError, subprocess.SubprocessError):
        return None
    if p.returncode != 0:
        return None
    return p.stdout.strip() or None


