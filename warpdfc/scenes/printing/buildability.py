"""Buildability: the failure criteria of a printed wall (`failed`: bottom layer squeezed or top layer
dropped), the Roussel estimate of the layers it can carry (`roussel_layers`), the creep rate and the
linear build-up of the material. SI."""
from __future__ import annotations

import math

import numpy as np

from warpdfc.physics.material import MaterialParams


#: A layer has collapsed where its height falls below this fraction of the layer height ...
COLLAPSE_HEIGHT = 0.5


#: ... or its width exceeds this multiple of the stadium width of the extruded area.
COLLAPSE_WIDTH = 2.0


#: A station is a gap (the strand is torn) when its area is below this fraction of the expected.
TORN_AREA = 0.1


#: A print has failed once the bottom layer has lost more than this fraction of its height since
#: it was laid ...
FAIL_BOTTOM = 0.1


#: ... or the highest layer laid has sunk by more than this many layer heights since it was laid
#: (docs/buildability.md: what standing and failing walls measured).
FAIL_TOP = 0.2


def failed(bottom_loss: float, top_drop: float, t: float) -> bool:
    """The failure criterion of a print (docs/buildability.md): the bottom layer has lost more
    than `FAIL_BOTTOM` of the layer height `t`, or the highest layer has sunk by more than
    `FAIL_TOP` layer heights since it was laid (m; NaN: not yet laid)."""
    return bool(bottom_loss > FAIL_BOTTOM * t or top_drop > FAIL_TOP * t)


def roussel_layers(tau0: float, A_thix: float, rho: float, grav: float, t: float, t_c: float) -> float:
    """Roussel's (2018) number of layers at failure of a wall of layers of height `t` laid every
    `t_c` seconds: the bottom layer yields when the weight on it, ``rho g n t``, reaches
    ``sqrt(3) (tau0 + A_thix n t_c)``: ``n_max = sqrt(3) tau0 / (rho g t - sqrt(3) A_thix t_c)``
    (inf where the strength grows faster than the load; NaN for a NaN rate)."""
    if math.isnan(A_thix):
        return float("nan")
    den = rho * grav * t - math.sqrt(3.0) * A_thix * t_c
    return math.sqrt(3.0) * tau0 / den if den > 0 else math.inf


def creep_rate(t: np.ndarray, loss: np.ndarray, window: float) -> float:
    """Least-squares slope (m/s) of `loss` (m) over times `t` (s) within `window` of the last;
    NaN unless two distinct times are in it."""
    if not len(t):
        return float("nan")
    sel = t >= t[-1] - window * (1 - 1e-9)
    tt, yy = t[sel], loss[sel]
    var = float(np.sum((tt - tt.mean()) ** 2))
    if var <= (1e-9 * window) ** 2 * len(tt):
        return float("nan")
    return float(np.sum((tt - tt.mean()) * (yy - yy.mean())) / var)


def linear_build_up(mat: MaterialParams) -> tuple[float, float]:
    """(tau0, A) of a material as Roussel's linear build-up ``tau0 + A t`` of a contact at rest,
    Pa and Pa/s: ``A_thix``, plus with ``thixotropy`` of ``m = 0`` (``lambda = lambda0 + t / T``
    at rest) the yield stress ``tau0 (1 + lambda0)`` and ``A = A_thix + tau0 / T``; (tau0, NaN)
    for ``m > 0``, whose build-up is not linear."""
    tau0, A = mat.tau0, mat.A_thix
    th = mat.thixotropy
    if th is not None:
        if th.m > 0.0:
            return tau0, float("nan")
        A += tau0 / th.T
        tau0 *= 1.0 + th.lambda0
    return tau0, A
