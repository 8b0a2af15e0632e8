"""warpdfc: discrete-element simulation of fresh concrete (the Discrete Fresh Concrete law) on
NVIDIA Warp, for 3D concrete printing.

The public face, for scripts and notebooks::

    import warpdfc
    cfg = warpdfc.load_config("configs/quickstart.yaml")      # or validate_config(dict)
    result = warpdfc.run_case(cfg, device="cpu")              # one case -> CaseResult
    sim = warpdfc.Simulation(cfg, device="cpu")               # step it yourself
    warpdfc.bench(device="cpu", particles=32000, steps=200)   # particle-steps/s

The package is layered (docs/architecture.md): `physics` (the law, materials, step bounds),
`walls`, `engine` (Warp kernels and the solver), `scenes`, `config` and `validation` (checked
before anything runs; no Warp), `run` (one simulation on the host), `study` (sweeps, files,
executors), and `cli` and `export` on top. Names here load their layer on first use, so that
``import warpdfc`` and `validate_config` do not load Warp.
"""
from importlib import import_module as _import_module
from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("warpdfc")
except _metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

#: public name -> the module that defines it
_PUBLIC = {
    "Simulation": "warpdfc.run.simulation",
    "run_case": "warpdfc.run.simulation",
    "run_batch": "warpdfc.run.simulation",
    "load_config": "warpdfc.validation.sweep",
    "validate_config": "warpdfc.validation.sweep",
    "expand_sweep": "warpdfc.validation.sweep",
    "bench": "warpdfc.study.bench",
    "bench_config": "warpdfc.study.bench",
    "run_sweep": "warpdfc.study.runner",
    "CaseResult": "warpdfc.result",
    "InputError": "warpdfc.errors",
    "CaseFailure": "warpdfc.errors",
}

__all__ = sorted(_PUBLIC) + ["__version__"]


def __getattr__(name):
    if name in _PUBLIC:
        value = getattr(_import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'warpdfc' has no attribute {name!r}")


def __dir__():
    return __all__
