"""warpdfc: discrete-element simulation of fresh concrete (the Discrete Fresh Concrete law) on
NVIDIA Warp, for 3D concrete printing.

Where things are: the law in `warpdfc.law`, walls in `warpdfc.walls`, the kernels in
`warpdfc.kernels_*` beside the `warpdfc.solver` that launches them, scenes one per file in
`warpdfc.scenes`, and the sweep runner (`warpdfc.runner`, `warpdfc.cli`) apart from the physics,
with the convergence bookkeeping of its sweeps (`warpdfc.convergence`: error against the finest
case, observed order).
"""
from importlib import metadata as _metadata

try:
    __version__ = _metadata.version("warpdfc")
except _metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"
