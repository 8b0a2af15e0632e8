"""Shared fixtures: Warp on the CPU, quiet, with a stable kernel cache; helpers to make small
engine setups without files."""
from __future__ import annotations

import os

import numpy as np
import pytest

os.environ.setdefault("WARP_CACHE_PATH", os.path.join(os.path.dirname(__file__), "..", ".warp-cache"))


@pytest.fixture(scope="session", autouse=True)
def _warp_cpu():
    import warp as wp

    wp.config.log_level = 30  # warnings only: no banner, no per-module load lines on stdout
    wp.init()
    yield


#: CUDA's kernel choices (`warpdfc.engine.policy.CUDA`: a gather instead of the half list, the
#: wall kernel, wp.log strains) run on the CPU, so CI checks that code path against the oracle
CUDA_PATH_ON_CPU = {"half_list": False, "walls_in_pair": False, "series_log": False, "overlap_flag_reads": False}


@pytest.fixture(params=["cpu", "cpu-cuda-path", pytest.param("cuda", marks=pytest.mark.cuda)])
def device(request):
    """Where a law-against-oracle test runs: the CPU with its own kernel choices, the CPU with
    CUDA's (`CUDA_PATH_ON_CPU`), and CUDA where there is one (``pytest -m cuda`` runs only those,
    as a GPU machine's check; they skip elsewhere). See `engine_device`."""
    if request.param == "cuda":
        import warp as wp

        if not wp.is_cuda_available():
            pytest.skip("no CUDA device")
    return request.param


def engine_device(name: str) -> tuple[str, dict]:
    """(Warp device, `Solver` options) of a `device` fixture value."""
    return ("cpu", dict(CUDA_PATH_ON_CPU)) if name == "cpu-cuda-path" else (name, {})


def engine_config(material=None, solver=None, output=None):
    """A resolved config (bed scene as a placeholder: tests hand their own SceneSetup)."""
    from warpdfc.validation.sweep import validate_config

    cfg = {
        "name": "test",
        "device": "cpu",
        "scene": {"kind": "bed", "particles": 1},
        "material": material or {},
        "solver": {"duration": 0.01, **(solver or {})},
        "output": {"interval": 0.01, "fields": ["x", "v"], **(output or {})},
    }
    return validate_config(cfg)


def make_setup(x, r, h, *, v=None, w=None, walls=(), density=2300.0, spin=True, hard_contacts=True):
    from warpdfc.scenes.base import Needs, SceneSetup

    x = np.atleast_2d(np.asarray(x, float))
    n = len(x)
    return SceneSetup(
        x=x,
        aggregate_radius=np.broadcast_to(np.asarray(r, float), (n,)).copy(),
        mortar_thickness=np.broadcast_to(np.asarray(h, float), (n,)).copy(),
        density=density,
        v=None if v is None else np.atleast_2d(np.asarray(v, float)),
        w=None if w is None else np.atleast_2d(np.asarray(w, float)),
        walls=list(walls),
        needs=Needs(spin=spin, hard_contacts=hard_contacts),
    )
