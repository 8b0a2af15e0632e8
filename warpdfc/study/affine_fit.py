"""The fitting step of ``warpdfc calibrate`` (docs/calibration.md), pure NumPy.

The rheometer's stress at rate i is taken as affine in the contact parameters p = (tau0,
eta_inf) at a fixed flow index: ``s_i(p) = a_i + J_i . p``. `fit_affine` finds a and J by least
squares over the points measured so far (at least three not on one line); `solve_box` finds
the p in a box (the parameters' bounds, and a trust region around the best point) that
minimises the sum over the rates of the squared relative deviations ``(s_i(p) - T_i) / T_i``.
"""
from __future__ import annotations

import itertools

import numpy as np


def fit_affine(params: np.ndarray, stress: np.ndarray, weights=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a (R,), J (R, 2), rms misfit of the fit per rate (R,)) of ``stress[k, i] ~ a_i + J_i .
    params[k]`` by least squares over the points k.

    Args:
        params: (P, 2) points (tau0 Pa, eta_inf Pa s^n), P >= 3, not all on one line.
        stress: (P, R) the stress measured at each point and rate, Pa.
        weights: (P,) weight of each point's squared misfit (None: equal).
    """
    params, stress = np.asarray(params, float), np.asarray(stress, float)
    root = np.sqrt(np.ones(len(params)) if weights is None else np.asarray(weights, float))[:, None]
    if len(params) < 3:
        raise ValueError(f"an affine fit in 2 parameters needs 3 points, got {len(params)}")
    scale = np.maximum(np.abs(params).max(axis=0), 1e-300)  # columns of comparable size
    design = np.column_stack([np.ones(len(params)), params / scale])
    if np.linalg.matrix_rank(design) < 3:
        raise ValueError("the points lie on one line: the affine fit is not determined")
    coef, *_ = np.linalg.lstsq(root * design, root * stress, rcond=None)
    misfit = np.sqrt(np.mean((design @ coef - stress) ** 2, axis=0))
    return coef[0], (coef[1:] / scale[:, None]).T, misfit


def local_weights(params: np.ndarray, centre, tau_scale: float) -> np.ndarray:
    """Weights 1 / (1 + d^2) of the points around `centre` (tau0, eta_inf), d the distance in
    (tau0 / max(centre tau0, tau_scale), ln eta_inf): the model is fitted where it is used."""
    params = np.asarray(params, float)
    d2 = ((params[:, 0] - centre[0]) / max(centre[0], tau_scale)) ** 2 + np.log(params[:, 1] / centre[1]) ** 2
    return 1.0 / (1.0 + d2)


def objective(p, offset, jacobian, target) -> float:
    """Sum over the rates of the squared relative deviation of the affine model at `p`."""
    return float(np.sum(((offset + jacobian @ np.asarray(p, float) - target) / target) ** 2))


def solve_box(offset, jacobian, target, lower, upper) -> tuple[np.ndarray, tuple]:
    """(p (2,), the bounds it rests on) minimising `objective` with lower <= p <= upper.

    The problem is a convex quadratic in two variables: its minimum is the best of the
    stationary points of every face of the box (each variable free, at its lower or at its
    upper bound), those that lie inside the box.

    Returns the bounds as ``((index, "lower" | "upper"), ...)``, empty when p is inside.
    """
    offset, jacobian, target = (np.asarray(v, float) for v in (offset, jacobian, target))
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    weighted = jacobian / target[:, None]
    rhs = (target - offset) / target
    best, best_value, best_active = None, np.inf, ()
    for state in itertools.product(("free", "lower", "upper"), repeat=2):
        p = np.where(np.array(state) == "lower", lower, upper).astype(float)
        free = [i for i, s in enumerate(state) if s == "free"]
        if free:
            fixed = [i for i in range(2) if i not in free]
            residual = rhs - weighted[:, fixed] @ p[fixed]
            p[free], *_ = np.linalg.lstsq(weighted[:, free], residual, rcond=None)
        if np.any(p < lower * (1 - 1e-12) - 1e-300) or np.any(p > upper * (1 + 1e-12)):
            continue
        value = objective(p, offset, jacobian, target)
        if value < best_value * (1 - 1e-12):
            best, best_value = p, value
            best_active = tuple((i, s) for i, s in enumerate(state) if s != "free")
    return best, best_active
