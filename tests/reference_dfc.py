"""Independent NumPy float64 reference of the DFC contact law (the test oracle).

This module follows /work/shared/DFC-MODEL.md ("the model page") literally. It is written for
clarity, not speed: one pair or one particle-wall contact at a time, plain float64 NumPy, no
Warp. The Warp engine is checked against it; it must not share code with the engine.

Conventions (all from the model page; SI units):
- outer radius R = r + h; mass m = rho 4/3 pi R^3; rotational inertia j = 2/5 m R^2
- pair: e_N points from i to j; du = u_j - u_i; stress s positive = tension (pulls i toward j);
  F_i = A s, F_j = -F_i, M_i = (a_i e_N) x F_i, M_j = (a_j e_N) x F_i
- wall: e_N points from the particle to the wall; du = u_wall - u_particle; F = A s,
  M = (a e_N) x F. The strain rate is de = du / L with L the centre-to-core-surface distance
  (the wall analogue of the pair's centre distance).
- hard-contact tangential strain eps_T is stored per contact (for a pair: as seen from i, i.e.
  built from de_T computed with e_N from i to j). Each hard step: rotate the stored vector into
  the current tangent plane keeping its length (drop it if its projection vanishes), add
  de_T dt, s_T = alpha_a E_Na eps_T, then, if mu_a is given and |s_T| > mu_a |s_N|, rescale
  eps_T so that |s_T| = mu_a |s_N|. Outside hard contact eps_T is reset to zero.
- time integration (symplectic Euler, as the page): v += dt (F/m + g); w += dt M/j; x += dt v.

Extensions of issue 8 (not on the model page; as documented in docs/buildability.md):
- structural build-up A_thix (Pa/s): a contact at rest for t_rest has yield stress
  tau0 + A_thix t_rest and tensile strength sigma_t + A_thix t_rest (eta0 unchanged, so its
  regularisation rate is (tau0 + A_thix t_rest) / eta0). After the step t_rest becomes 0 if the
  equivalent rate exceeded that rate (the contact flows), else t_rest + dt.
  With a critical flow strain rest_strain > 0 (docs/contact-extensions.md) the contact also
  carries the strain it has flowed through since t_rest last became 0: a flowing step adds
  gdot dt to it, and only when the sum exceeds rest_strain do t_rest and the sum become 0; else
  t_rest + dt (a step at rest keeps the sum).
- static friction {mu, k_t}: in soft compression the stored tangential strain works like the
  hard one, with modulus k_t and cap mu |s_N|; in tension it is reset to zero.
- rolling {k, damping_ratio, mu}: spring moment M_s (stored per contact, as seen from i) is
  turned into the tangent plane keeping its length, then M_s -= k dt w_r, where w_r is w_i - w_j
  without its component along e_N (a wall: w_i). If |M_s| > mu R_roll N (N = max(-A s_N, 0),
  R_roll = max(a_i a_j / L, 0), a wall: max(a, 0)), M_s is scaled down to that and the moment is
  M_s; else it is M_s - 2 damping_ratio sqrt(j* k) w_r with j* = j_i j_j / (j_i + j_j) (a wall:
  j_i). The moment acts on i; -moment on j.
- thixotropy {T, m, beta_f, lambda0}: per contact a structural parameter lambda (a new contact:
  the mean of its particles' contacts, given by the caller) scales the yield stress and the
  tensile strength by (1 + lambda), before A_thix adds to them. After the step lambda is advanced
  by dlambda/dt = 1/(T lambda^m) - beta_f gdot lambda, split exactly: first
  lambda^(m+1) += (m+1) dt / T, then lambda *= exp(-beta_f gdot dt).
- yield bridge {G} (docs/contact-extensions.md): every contact (any regime) stores a bridge
  strain b (as seen from i). Each step b is turned into the tangent plane keeping its length, plus
  de_T dt; its stress G b is scaled down to the contact's current yield stress (tau0 (1 + lam) +
  A_thix t_rest) where it exceeds it (the bridge slides). The viscous stress becomes
  eta_p (beta deps_N e_N + de_T) with eta_p = eta_inf max(gdot, gdot0)^(n-1) (gdot0 the current
  tau0 / eta0); the total adds G b. The contact flows (for t_rest) when the bridge slid and gdot
  exceeds rest_rate (0 when not given), instead of gdot > max(gdot0, rest_rate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

__all__ = [
    "Material",
    "Plane",
    "outer_radius",
    "mass",
    "inertia",
    "viscosity",
    "normal_stress",
    "pair",
    "wall",
    "plane_distance",
    "static_equilibrium_gap",
    "integrate",
]


# ---------------------------------------------------------------------------------------------
# material and particle properties
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Material:
    """DFC mortar parameters (SI). Defaults are typical values from the model page."""

    E_Nm: float = 1.0e5        # mortar normal modulus [Pa]
    E_Na: float = 1.0e8        # aggregate (hard-contact) normal modulus [Pa]
    alpha_a: float = 0.25      # hard-contact shear/normal modulus ratio
    beta: float = 0.5          # normal weight in the equivalent rate / viscous stress
    kappa0: float = 100.0      # eta0 = kappa0 * eta_inf
    sigma_t: Optional[float] = None  # tensile strength [Pa]; None = infinite
    tau0: float = 100.0        # yield stress [Pa]
    eta_inf: float = 20.0      # plastic viscosity [Pa s]
    n: float = 1.0             # Herschel-Bulkley exponent (1 = Bingham)
    mu_a: Optional[float] = None  # Coulomb cap on |s_T| / |s_N| in hard contact; None = no cap
    A_thix: float = 0.0        # structural build-up rate [Pa/s]
    rest_rate: Optional[float] = None  # rate above which t_rest restarts [1/s]; None: gdot0
    rest_strain: float = 0.0   # flow strain after which t_rest restarts; 0: at the first flowing step
    static_friction: Optional[dict] = None  # {"mu": ..., "k_t": [Pa]} or None
    rolling: Optional[dict] = None  # {"k": [N m/rad], "damping_ratio": ..., "mu": ...} or None
    thixotropy: Optional[dict] = None  # {"T": [s], "m": ..., "beta_f": ..., "lambda0": ...} or None
    yield_bridge: Optional[dict] = None  # {"G": [Pa]} or None

    def __hash__(self):
        return id(self)


def outer_radius(r: float, h: float) -> float:
    return float(r) + float(h)


def mass(rho: float, r: float, h: float) -> float:
    R = outer_radius(r, h)
    return float(rho) * 4.0 / 3.0 * math.pi * R**3


def inertia(rho: float, r: float, h: float) -> float:
    R = outer_radius(r, h)
    return 2.0 / 5.0 * mass(rho, r, h) * R**2


def _vec(a) -> np.ndarray:
    out = np.array(a, dtype=np.float64).reshape(3)
    return out


# ---------------------------------------------------------------------------------------------
# constitutive pieces
# ---------------------------------------------------------------------------------------------
def viscosity(mat: Material, gdot: float, tau0: Optional[float] = None) -> float:
    """Regularised Herschel-Bulkley viscosity (yield stress `tau0`, default the material's).

    eta0 = kappa0 eta_inf, gdot0 = tau0 / eta0;
    eta = eta0 if gdot <= gdot0 else tau0 / gdot + eta_inf gdot^(n-1).
    (Not continuous at gdot0 in general: the second branch gives eta0 + eta_inf gdot0^(n-1).)
    """
    gdot = float(gdot)
    tau0 = mat.tau0 if tau0 is None else float(tau0)
    eta0 = mat.kappa0 * mat.eta_inf
    gdot0 = tau0 / eta0
    if gdot <= gdot0:
        return eta0
    return tau0 / gdot + mat.eta_inf * gdot ** (mat.n - 1.0)


def strengths(mat: Material, t_rest: float, lam: float = 0.0) -> tuple[float, Optional[float]]:
    """Yield stress and tensile strength (Pa) of a contact at rest for `t_rest` seconds with
    structural parameter `lam`."""
    gain = mat.A_thix * float(t_rest)
    scale = 1.0 + float(lam)
    return mat.tau0 * scale + gain, (None if mat.sigma_t is None else mat.sigma_t * scale + gain)


def next_rest_state(mat: Material, t_rest: float, flowed: float, gdot: float, dt: float,
                    lam: float = 0.0, slid: bool = False) -> tuple[float, float]:
    """(t_rest, flow strain) after one step of a contact at rest for `t_rest` (s) that has
    flowed through the strain `flowed` since t_rest was last 0 (`slid`: its yield bridge slid)."""
    tau0, _ = strengths(mat, t_rest, lam)
    threshold = max(tau0 / (mat.kappa0 * mat.eta_inf), mat.rest_rate or 0.0)
    if mat.yield_bridge is not None:
        at_rest = not (slid and gdot > (mat.rest_rate or 0.0))
    else:
        at_rest = gdot <= threshold
    if at_rest:
        return float(t_rest) + dt, float(flowed)
    flowed = float(flowed) + gdot * dt
    if flowed > mat.rest_strain:
        return 0.0, 0.0
    return float(t_rest) + dt, flowed


def next_structure(mat: Material, lam: float, gdot: float, dt: float) -> float:
    """The structural parameter after one step (0 without thixotropy)."""
    if mat.thixotropy is None:
        return 0.0
    th = mat.thixotropy
    p = float(th["m"]) + 1.0
    grown = (float(lam) ** p + p * dt / float(th["T"])) ** (1.0 / p)
    return grown * math.exp(-float(th["beta_f"]) * gdot * dt)


def _regime(eps_N: float, eps_a: float) -> str:
    if eps_N >= 0.0:
        return "tension"
    if eps_N >= eps_a:
        return "soft"
    return "hard"


def normal_stress(mat: Material, eps_N: float, eps_a: float, regime: Optional[str] = None,
                  sigma_t: Optional[float] = "material") -> float:
    """Elastic normal stress s_N (positive = tension) for the three regimes.

    regime (tension/soft/hard) defaults to the strain classification of eps_N against 0, eps_a.
    sigma_t: the tensile strength to use (default: the material's).
    """
    if regime is None:
        regime = _regime(eps_N, eps_a)
    if isinstance(sigma_t, str):
        sigma_t = mat.sigma_t
    if regime == "tension":
        s = mat.E_Nm * eps_N
        if sigma_t is not None:
            s = min(s, sigma_t)
        return s
    if regime == "soft":
        return mat.E_Nm * eps_N
    return mat.E_Nm * eps_a + mat.E_Na * (eps_N - eps_a)


def _turn_into_plane(vec, e_N) -> np.ndarray:
    """Project a stored vector onto the plane normal to e_N and restore its length."""
    old = _vec(vec)
    proj = old - np.dot(old, e_N) * e_N
    proj_len = np.linalg.norm(proj)
    if proj_len > 0.0:
        return proj * (np.linalg.norm(old) / proj_len)
    return np.zeros(3)


def _shear_spring(eps_T_old, e_N, de_T, dt: float, modulus: float, mu: Optional[float], s_N: float):
    """Tangential strain update of a spring `modulus` with Coulomb cap mu |s_N| (None: no cap);
    returns (eps_T_new, s_T)."""
    eps_new = _turn_into_plane(eps_T_old, e_N) + de_T * dt
    s_T = modulus * eps_new
    if mu is not None:
        cap = mu * abs(s_N)
        s_T_len = np.linalg.norm(s_T)
        if s_T_len > cap:
            scale = cap / s_T_len
            eps_new = eps_new * scale
            s_T = modulus * eps_new
    return eps_new, s_T


def _hard_shear(mat: Material, eps_T_old, e_N, de_T, dt: float, s_N: float):
    """Hard-contact tangential strain update; returns (eps_T_new, s_T)."""
    return _shear_spring(eps_T_old, e_N, de_T, dt, mat.alpha_a * mat.E_Na, mat.mu_a, s_N)


def _tangential(mat: Material, regime: str, eps_T, e_N, de_T, dt: float, s_N: float):
    """(eps_T_new, s_T) of a contact in `regime`: hard shear, static friction when soft, else 0."""
    if regime == "hard":
        return _hard_shear(mat, eps_T, e_N, de_T, dt, s_N)
    if regime == "soft" and mat.static_friction is not None:
        sf = mat.static_friction
        return _shear_spring(eps_T, e_N, de_T, dt, float(sf["k_t"]), float(sf["mu"]), s_N)
    return np.zeros(3), np.zeros(3)


def _rolling(mat: Material, spring, w_rel, e_N, normal_force: float, radius: float, j_star: float,
             dt: float):
    """Rolling resistance moment on i and the spring to store (see the module docstring)."""
    if mat.rolling is None:
        return np.zeros(3), np.zeros(3)
    k = float(mat.rolling["k"])
    w_rel = _vec(w_rel)
    w_r = w_rel - np.dot(w_rel, e_N) * e_N
    spring_new = _turn_into_plane(spring, e_N) - k * dt * w_r
    cap = float(mat.rolling["mu"]) * max(radius, 0.0) * max(normal_force, 0.0)
    size = np.linalg.norm(spring_new)
    if size > cap:
        spring_new = spring_new * (cap / size) if size > 0 else spring_new
        return spring_new.copy(), spring_new
    d = 2.0 * float(mat.rolling["damping_ratio"]) * math.sqrt(j_star * k)
    return spring_new - d * w_r, spring_new


def _rates(du, L: float, e_N, beta: float):
    de = du / L
    deps_N = float(np.dot(de, e_N))
    de_T = de - deps_N * e_N
    gdot = math.sqrt(beta * deps_N**2 + float(np.dot(de_T, de_T)))
    return de, deps_N, de_T, gdot


def _viscous_and_bridge(mat: Material, bridge, e_N, deps_N: float, de_T, gdot: float, tau0: float, dt: float):
    """(s_v, eta, s_B, bridge_new, slid, trial) of a contact of current yield stress `tau0`: the
    published viscous stress without a bridge; with one, the viscous stress on eta_p (returned as
    eta) and the bridge's stress (see the module docstring); trial: |G b| before the cap, Pa."""
    eta = viscosity(mat, gdot, tau0)
    if mat.yield_bridge is None:
        return eta * (mat.beta * deps_N * e_N + de_T), eta, np.zeros(3), np.zeros(3), False, 0.0
    gdot0 = tau0 / (mat.kappa0 * mat.eta_inf)
    eta_p = mat.eta_inf * max(gdot, gdot0) ** (mat.n - 1.0)
    s_v = eta_p * (mat.beta * deps_N * e_N + de_T)
    G = float(mat.yield_bridge["G"])
    b = _turn_into_plane(bridge, e_N) + de_T * dt
    size = G * np.linalg.norm(b)
    slid = size > tau0
    if slid:
        b = b * (tau0 / size)
    return s_v, eta_p, G * b, b, slid, size


# ---------------------------------------------------------------------------------------------
# pair contact
# ---------------------------------------------------------------------------------------------
def pair(xi, xj, vi, vj, wi, wj, ri, rj, hi, hj, mat: Material, eps_T, dt: float, *, t_rest: float = 0.0,
         roll_spring=(0.0, 0.0, 0.0), ji: float = 1.0, jj: float = 1.0, lam: float = 0.0,
         flowed: float = 0.0, bridge=(0.0, 0.0, 0.0)) -> dict:
    """DFC force between particles i and j (model page: pair geometry, kinematics, stresses).

    eps_T is the stored tangential strain of the pair as seen from i (a 3-vector; zeros when
    none); t_rest its time at rest (s), flowed the strain it has flowed through since t_rest was
    last 0, roll_spring its rolling spring moment (N m, as seen from i), bridge its yield-bridge
    strain (as seen from i), ji, jj the rotational inertias (kg m^2; only rolling damping uses
    them), lam its structural parameter. Returns a dict with F_i, F_j, M_i, M_j, eps_T_new,
    t_rest_new, flowed_new, roll_new, lam_new, bridge_new, s_B, slid, bridge_trial, M_roll,
    regime and the intermediates (L, L0, eps_N, eps_a, A, a_i, a_j, H2, e_N, du, de, deps_N, de_T, gdot, eta,
    s_N, s_T, s_v, s, c).
    """
    xi, xj, vi, vj, wi, wj = (_vec(a) for a in (xi, xj, vi, vj, wi, wj))
    ri, rj, hi, hj, dt = float(ri), float(rj), float(hi), float(hj), float(dt)
    Ri = ri + hi
    Rj = rj + hj
    d = xj - xi
    L = float(np.linalg.norm(d))
    if L <= 0.0:
        raise ValueError("coincident particle centres")
    e_N = d / L
    h_ij = 0.5 * (hi + hj)
    L0 = Ri + Rj - h_ij
    eps_N = math.log(L / L0)
    eps_a = math.log((ri + rj) / L0)

    zero = np.zeros(3)
    out = dict(L=L, L0=L0, eps_N=eps_N, eps_a=eps_a, e_N=e_N)
    if L >= Ri + Rj:
        out.update(
            regime="none", F_i=zero.copy(), F_j=zero.copy(), M_i=zero.copy(), M_j=zero.copy(),
            eps_T_new=zero.copy(), A=0.0, H2=0.0, a_i=0.0, a_j=0.0, du=zero.copy(),
            de=zero.copy(), deps_N=0.0, de_T=zero.copy(), gdot=0.0, eta=0.0, s_N=0.0,
            s_T=zero.copy(), s_v=zero.copy(), s=zero.copy(), c=xi + 0.5 * d, t_rest_new=0.0, flowed_new=0.0,
            roll_new=zero.copy(), M_roll=zero.copy(), lam_new=None, bridge_new=zero.copy(), s_B=zero.copy(),
        )
        return out

    # contact circle of the two outer spheres
    a_i = (Ri**2 - Rj**2 + L**2) / (2.0 * L)
    a_j = L - a_i
    H2 = max(Ri**2 - a_i**2, 0.0)
    A = math.pi * H2
    c = xi + a_i * e_N

    # kinematics at the contact centre
    u_i = vi + np.cross(wi, a_i * e_N)
    u_j = vj + np.cross(wj, -a_j * e_N)
    du = u_j - u_i
    de, deps_N, de_T, gdot = _rates(du, L, e_N, mat.beta)
    tau0, sigma_t = strengths(mat, t_rest, lam)
    s_v, eta, s_B, bridge_new, slid, trial = _viscous_and_bridge(mat, bridge, e_N, deps_N, de_T, gdot, tau0, dt)

    regime = _regime(eps_N, eps_a)
    s_N = normal_stress(mat, eps_N, eps_a, regime, sigma_t)
    eps_T_new, s_T = _tangential(mat, regime, eps_T, e_N, de_T, dt, s_N)

    s = s_N * e_N + s_T + s_B + s_v
    F_i = A * s
    F_j = -F_i
    M_roll, roll_new = _rolling(mat, roll_spring, wi - wj, e_N, -A * s_N, a_i * a_j / L,
                                ji * jj / (ji + jj), dt)
    M_i = np.cross(a_i * e_N, F_i) + M_roll
    M_j = np.cross(a_j * e_N, F_i) - M_roll
    t_rest_new, flowed_new = next_rest_state(mat, t_rest, flowed, gdot, dt, lam, slid)
    out.update(
        t_rest_new=t_rest_new, flowed_new=flowed_new, roll_new=roll_new, M_roll=M_roll,
        lam_new=next_structure(mat, lam, gdot, dt), bridge_new=bridge_new, s_B=s_B, slid=slid, bridge_trial=trial,
        regime=regime, F_i=F_i, F_j=F_j, M_i=M_i, M_j=M_j, eps_T_new=eps_T_new, A=A, H2=H2,
        a_i=a_i, a_j=a_j, du=du, de=de, deps_N=deps_N, de_T=de_T, gdot=gdot, eta=eta,
        s_N=s_N, s_T=s_T, s_v=s_v, s=s, c=c, u_i=u_i, u_j=u_j,
    )
    return out


# ---------------------------------------------------------------------------------------------
# walls (padded surfaces)
# ---------------------------------------------------------------------------------------------
def plane_distance(x, point, normal):
    """Distance of centre x from a plane through `point` with `normal` pointing to the particle
    side. Returns (L, e_N) with e_N the unit vector from the particle to the wall (= -normal)."""
    x, point, normal = _vec(x), _vec(point), _vec(normal)
    n_hat = normal / np.linalg.norm(normal)
    L = float(np.dot(x - point, n_hat))
    return L, -n_hat


def wall(x, v, w, r, h, mat: Material, L: float, e_N, u_wall, p: float, eps_T, dt: float, *,
         t_rest: float = 0.0, roll_spring=(0.0, 0.0, 0.0), j: float = 1.0, lam: float = 0.0,
         flowed: float = 0.0, bridge=(0.0, 0.0, 0.0)) -> dict:
    """DFC force of a padded wall on one particle (model page: Walls).

    L: distance from the particle centre to the wall's core surface; e_N: unit vector from the
    particle to the wall; u_wall: wall velocity at the contact; p: padding thickness; eps_T: the
    stored tangential strain of this particle-wall contact; t_rest, flowed, roll_spring, bridge, j as
    for `pair` (j the particle's inertia). Returns F, M, eps_T_new, t_rest_new, flowed_new, roll_new,
    bridge_new, s_B, regime and
    intermediates (L0, eps_N, eps_a, a, A, du, deps_N, de_T, gdot, eta,
    s_N, s_T, s_v, s, c).
    """
    x, v, w, e_N, u_wall = (_vec(a) for a in (x, v, w, e_N, u_wall))
    r, h, L, p, dt = float(r), float(h), float(L), float(p), float(dt)
    e_N = e_N / np.linalg.norm(e_N)
    R = r + h
    if L <= 0.0:
        raise ValueError("particle centre on or behind the wall's core surface")
    L0 = r + 0.5 * h + p
    eps_N = math.log(L / L0)
    eps_a = math.log(r / L0)
    zero = np.zeros(3)
    out = dict(L=L, L0=L0, eps_N=eps_N, eps_a=eps_a, e_N=e_N)
    if L >= R + p:
        out.update(
            regime="none", F=zero.copy(), M=zero.copy(), eps_T_new=zero.copy(), a=L - p, A=0.0,
            du=zero.copy(), de=zero.copy(), deps_N=0.0, de_T=zero.copy(), gdot=0.0, eta=0.0,
            s_N=0.0, s_T=zero.copy(), s_v=zero.copy(), s=zero.copy(), c=x + (L - p) * e_N,
            t_rest_new=0.0, flowed_new=0.0, roll_new=zero.copy(), lam_new=None, bridge_new=zero.copy(),
            s_B=zero.copy(),
        )
        return out

    a = L - p
    if a < 0.0:
        A = math.pi * R**2
    else:
        A = math.pi * max(R**2 - a**2, 0.0)
    c = x + a * e_N
    u_particle = v + np.cross(w, a * e_N)
    du = u_wall - u_particle
    de, deps_N, de_T, gdot = _rates(du, L, e_N, mat.beta)
    tau0, sigma_t = strengths(mat, t_rest, lam)
    s_v, eta, s_B, bridge_new, slid, trial = _viscous_and_bridge(mat, bridge, e_N, deps_N, de_T, gdot, tau0, dt)

    regime = "hard" if L < r else ("tension" if eps_N >= 0.0 else "soft")
    s_N = normal_stress(mat, eps_N, eps_a, regime, sigma_t)
    eps_T_new, s_T = _tangential(mat, regime, eps_T, e_N, de_T, dt, s_N)
    s = s_N * e_N + s_T + s_B + s_v
    F = A * s
    M_roll, roll_new = _rolling(mat, roll_spring, w, e_N, -A * s_N, a, float(j), dt)
    M = np.cross(a * e_N, F) + M_roll
    t_rest_new, flowed_new = next_rest_state(mat, t_rest, flowed, gdot, dt, lam, slid)
    out.update(t_rest_new=t_rest_new, flowed_new=flowed_new, roll_new=roll_new, M_roll=M_roll,
               lam_new=next_structure(mat, lam, gdot, dt), bridge_new=bridge_new, s_B=s_B, slid=slid,
               bridge_trial=trial)
    out.update(
        regime=regime, F=F, M=M, eps_T_new=eps_T_new, a=a, A=A, du=du, de=de, deps_N=deps_N,
        de_T=de_T, gdot=gdot, eta=eta, s_N=s_N, s_T=s_T, s_v=s_v, s=s, c=c,
        u_particle=u_particle,
    )
    return out


def _wall_elastic_push(r, h, p, mat: Material, L: float) -> float:
    """Upward (away from the wall) elastic force A(L) * (-s_N(L)) of a resting particle."""
    res = wall(np.zeros(3), np.zeros(3), np.zeros(3), r, h, mat, L, (0.0, 0.0, -1.0),
               np.zeros(3), p, np.zeros(3), 1.0)
    return -res["A"] * res["s_N"]


def static_equilibrium_gap(r, h, p, mat: Material, m, g) -> float:
    """Centre-to-core-surface distance L of a particle at rest on a padded horizontal plane.

    Solves A(L) * (-s_N(L)) = m g (the wall pushes up when eps_N < 0) by bisection on (0, L0];
    g is the magnitude of gravity. The push is continuous and strictly decreasing in L there.
    """
    r, h, p, m, g = float(r), float(h), float(p), float(m), abs(float(g))
    weight = m * g
    L0 = r + 0.5 * h + p
    if weight == 0.0:
        return L0
    hi = L0
    lo = 0.5 * L0
    while _wall_elastic_push(r, h, p, mat, lo) < weight:
        lo *= 0.5
        if lo < 1e-300:
            raise ValueError("no equilibrium gap found")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _wall_elastic_push(r, h, p, mat, mid) > weight:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


# ---------------------------------------------------------------------------------------------
# reference integrator
# ---------------------------------------------------------------------------------------------
@dataclass
class Plane:
    """A padded plane through `point` with `normal` pointing to the particle side, moving
    rigidly with `velocity` (point(t) = point + velocity t). `mat` None = the mortar's."""

    point: Sequence[float]
    normal: Sequence[float]
    padding: float = 0.0
    velocity: Sequence[float] = (0.0, 0.0, 0.0)
    mat: Optional[Material] = None


def integrate(x, v, w, r, h, rho, mat: Material, dt: float, nsteps: int,
              g=(0.0, 0.0, -9.81), planes: Sequence[Plane] = (), record_every: int = 1) -> dict:
    """Float64 reference integration of a few particles (brute-force pairs, optional planes).

    x, v, w: (N, 3) initial positions, velocities, spins; r, h: per-particle (N,) or scalars;
    rho: density (scalar or (N,)). Each step: evaluate all pair and wall contacts at the current
    state (updating the per-contact eps_T histories), then
    v += dt (F/m + g); w += dt M/j; x += dt v  (the model page's explicit scheme).

    Returns dict: t (K,), x, v, w (K, N, 3) sampled at step 0 and every `record_every` steps,
    m, j (N,), pair_hist {(i, j): eps_T as seen from i}, wall_hist {(i, k): eps_T},
    pair_regime {(i, j): last regime}, wall_regime {(i, k): last regime}, F, M (last step).
    """
    x = np.array(x, dtype=np.float64).reshape(-1, 3).copy()
    v = np.array(v, dtype=np.float64).reshape(-1, 3).copy()
    w = np.array(w, dtype=np.float64).reshape(-1, 3).copy()
    N = x.shape[0]
    r = np.broadcast_to(np.asarray(r, dtype=np.float64), (N,)).copy()
    h = np.broadcast_to(np.asarray(h, dtype=np.float64), (N,)).copy()
    rho = np.broadcast_to(np.asarray(rho, dtype=np.float64), (N,)).copy()
    g = _vec(g)
    m = np.array([mass(rho[i], r[i], h[i]) for i in range(N)])
    jr = np.array([inertia(rho[i], r[i], h[i]) for i in range(N)])

    pair_hist: dict = {}
    wall_hist: dict = {}
    pair_regime: dict = {}
    wall_regime: dict = {}
    ts, xs, vs, ws = [0.0], [x.copy()], [v.copy()], [w.copy()]
    F = np.zeros((N, 3))
    M = np.zeros((N, 3))
    for step in range(1, int(nsteps) + 1):
        t = (step - 1) * dt  # time of the state the forces are evaluated at
        F = np.zeros((N, 3))
        M = np.zeros((N, 3))
        for i in range(N):
            for j in range(i + 1, N):
                key = (i, j)
                res = pair(x[i], x[j], v[i], v[j], w[i], w[j], r[i], r[j], h[i], h[j], mat,
                           pair_hist.get(key, np.zeros(3)), dt)
                pair_regime[key] = res["regime"]
                if res["regime"] == "hard":
                    pair_hist[key] = res["eps_T_new"]
                else:
                    pair_hist.pop(key, None)
                F[i] += res["F_i"]
                F[j] += res["F_j"]
                M[i] += res["M_i"]
                M[j] += res["M_j"]
        for k, pl in enumerate(planes):
            wmat = pl.mat if pl.mat is not None else mat
            point = _vec(pl.point) + _vec(pl.velocity) * t
            for i in range(N):
                L, e_N = plane_distance(x[i], point, pl.normal)
                if L >= r[i] + h[i] + pl.padding:
                    wall_regime[(i, k)] = "none"
                    wall_hist.pop((i, k), None)
                    continue
                key = (i, k)
                res = wall(x[i], v[i], w[i], r[i], h[i], wmat, L, e_N, pl.velocity, pl.padding,
                           wall_hist.get(key, np.zeros(3)), dt)
                wall_regime[key] = res["regime"]
                if res["regime"] == "hard":
                    wall_hist[key] = res["eps_T_new"]
                else:
                    wall_hist.pop(key, None)
                F[i] += res["F"]
                M[i] += res["M"]
        v = v + dt * (F / m[:, None] + g[None, :])
        w = w + dt * M / jr[:, None]
        x = x + dt * v
        if step % record_every == 0 or step == nsteps:
            ts.append(step * dt)
            xs.append(x.copy())
            vs.append(v.copy())
            ws.append(w.copy())
    return dict(
        t=np.array(ts), x=np.array(xs), v=np.array(vs), w=np.array(ws), m=m, j=jr,
        pair_hist=pair_hist, wall_hist=wall_hist, pair_regime=pair_regime,
        wall_regime=wall_regime, F=F, M=M,
    )
