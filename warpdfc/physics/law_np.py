"""The DFC law in float64 NumPy, the one host-side mirror of `warpdfc.physics.law`: what the
step bounds and the pre-run checks need of it (the normal stress, a pair's stored elastic
energy, the regularised viscosity). The tests' independent oracle is `tests/reference_dfc.py`."""
from __future__ import annotations

import math

import numpy as np

from warpdfc.physics.material import MaterialParams

def normal_stress(eps, eps_a, mat: MaterialParams):
    """Elastic normal stress (Pa) at normal strain `eps` with hard-contact threshold `eps_a`:
    the mortar's ``E_Nm eps`` capped at ``sigma_t`` in tension, and beyond the threshold the
    aggregates' ``E_Na``."""
    s = mat.E_Nm * eps
    if mat.sigma_t is not None:
        s = np.where(eps >= 0, np.minimum(s, mat.sigma_t), s)
    return np.where(eps < eps_a, mat.E_Nm * eps_a + mat.E_Na * (eps - eps_a), s)


def pair_elastic_energy(L, ri, rj, h, mat: MaterialParams) -> np.ndarray:
    """Elastic energy (J) stored in compressed pairs at distance L (equal mortar h): the model
    page's normal force ``-A(L) s_N(L)`` integrated from L to the zero-stress distance L0 (0 for
    pairs at or beyond L0); Gauss-Legendre on the hard and the soft piece."""
    L, ri, rj = (np.asarray(a, float) for a in (L, ri, rj))
    Ri, Rj = ri + h, rj + h
    L0 = Ri + Rj - h
    nodes, weights = np.polynomial.legendre.leggauss(16)

    def force(Lq):
        a = (Ri * Ri - Rj * Rj + Lq * Lq) / (2.0 * Lq)
        A = math.pi * np.maximum(Ri * Ri - a * a, 0.0)
        return -A * normal_stress(np.log(Lq / L0), np.log((ri + rj) / L0), mat)

    total = np.zeros_like(L)
    for lo, hi in ((np.minimum(L, ri + rj), ri + rj), (np.maximum(L, ri + rj), L0)):
        hi = np.maximum(hi, lo)
        half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
        for xk, wk in zip(nodes, weights):
            total = total + wk * half * force(mid + half * xk)
    return np.where(L < L0, total, 0.0)


def viscosity(mat: MaterialParams, rate: float) -> float:
    """The regularised Herschel-Bulkley viscosity of the model page at strain rate `rate` (s-1),
    Pa s: eta0 below the regularisation rate, ``tau0 / rate + eta_inf rate^(n - 1)`` above."""
    if rate <= mat.regularisation_rate:
        return mat.eta0
    return mat.tau0 / rate + mat.eta_inf * rate ** (mat.n - 1.0)
