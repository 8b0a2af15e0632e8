"""The Discrete Fresh Concrete (DFC) contact law, as one Warp function shared by pairs and walls.

See ``DFC-MODEL.md`` (the model page). Everything here is float32: the caller forms the pair
geometry from float64 positions and hands in the strain, the unit normal and the strain-rate
vector, all of which are O(1e-3 .. 1) quantities that float32 represents well.
"""
from __future__ import annotations

import math

import warp as wp

#: Stand-in for "no tensile cap" (``sigma_t: null``) and "no Coulomb cap" (``mu_a: null``).
NO_CAP = 3.0e38


@wp.struct
class Material:
    """DFC parameters of one material (the mortar, or a wall's own), SI units.

    Attributes:
        E_Nm: mortar normal modulus, Pa.
        E_Na: aggregate (hard contact) normal modulus, Pa.
        alpha_a: hard-contact shear/normal stiffness ratio, 1.
        beta: weight of the normal strain rate in the equivalent rate, 1.
        eta0: low-rate (regularisation) viscosity ``kappa0 * eta_inf``, Pa s.
        gdot0: rate below which ``eta = eta0``, ``tau0 / eta0``, 1/s.
        tau0: yield stress, Pa.
        eta_inf: plastic viscosity, Pa s.
        n: Herschel-Bulkley flow index, 1.
        sigma_t: tensile strength of the mortar bridge, Pa (`NO_CAP` when none).
        mu_a: Coulomb cap on hard-contact shear, 1 (`NO_CAP` when none).
    """

    E_Nm: wp.float32
    E_Na: wp.float32
    alpha_a: wp.float32
    beta: wp.float32
    eta0: wp.float32
    gdot0: wp.float32
    tau0: wp.float32
    eta_inf: wp.float32
    n: wp.float32
    sigma_t: wp.float32
    mu_a: wp.float32


def make_material(params: dict) -> Material:
    """A `Material` from a config mapping (keys as in ``material:`` of the config)."""
    m = Material()
    m.E_Nm = float(params["E_Nm"])
    m.E_Na = float(params["E_Na"])
    m.alpha_a = float(params["alpha_a"])
    m.beta = float(params["beta"])
    m.eta0 = float(params["kappa0"]) * float(params["eta_inf"])
    m.gdot0 = float(params["tau0"]) / m.eta0
    m.tau0 = float(params["tau0"])
    m.eta_inf = float(params["eta_inf"])
    m.n = float(params["n"])
    m.sigma_t = NO_CAP if params.get("sigma_t") is None else float(params["sigma_t"])
    m.mu_a = NO_CAP if params.get("mu_a") is None else float(params["mu_a"])
    return m


@wp.func
def viscosity(mat: Material, gdot: wp.float32) -> wp.float32:
    """Regularised Herschel-Bulkley viscosity at equivalent strain rate `gdot` (1/s), Pa s."""
    if gdot <= mat.gdot0:
        return mat.eta0
    if mat.n == 1.0:
        return mat.tau0 / gdot + mat.eta_inf
    return mat.tau0 / gdot + mat.eta_inf * wp.pow(gdot, mat.n - 1.0)


@wp.func
def rotate_into_plane(eps_T: wp.vec3f, e_N: wp.vec3f) -> wp.vec3f:
    """Turn a stored tangential strain into the plane normal to `e_N`, keeping its length."""
    length = wp.length(eps_T)
    t = eps_T - wp.dot(eps_T, e_N) * e_N
    lt = wp.length(t)
    if lt > 0.0:
        return t * (length / lt)
    return wp.vec3f(0.0)


@wp.func
def dfc_stress(
    mat: Material,
    eps_N: wp.float32,
    eps_a: wp.float32,
    e_N: wp.vec3f,
    de: wp.vec3f,
    eps_T: wp.vec3f,
    dt: wp.float32,
):
    """Total DFC stress on body i (force per contact area, Pa) and the updated shear strain.

    Args:
        eps_N: normal strain ``ln(L / L0)``; eps_a: hard-contact threshold strain.
        e_N: unit normal from i to j (or from the particle to the wall).
        de: strain-rate vector ``(u_j - u_i) / L``, 1/s.
        eps_T: stored hard-contact tangential strain from the last step (zero when new).
        dt: time step, s.

    Returns:
        (stress, eps_T_new, dissipation_density, eta): ``s = s_N e_N + s_T + s_v`` in Pa,
        the tangential strain to store (zero unless in hard contact), ``s_v . de`` in Pa/s
        (viscous power per contact area per unit length, never negative), and the viscosity
        used, Pa s (for the implicit treatment of the viscous stress).
    """
    deps_N = wp.dot(de, e_N)
    de_T = de - deps_N * e_N
    gdot = wp.sqrt(mat.beta * deps_N * deps_N + wp.dot(de_T, de_T))
    eta = viscosity(mat, gdot)
    s_v = eta * (mat.beta * deps_N * e_N + de_T)

    s_N = float(0.0)
    s_T = wp.vec3f(0.0)
    eps_T_new = wp.vec3f(0.0)
    if eps_N >= 0.0:
        s_N = wp.min(mat.E_Nm * eps_N, mat.sigma_t)
    elif eps_N >= eps_a:
        s_N = mat.E_Nm * eps_N
    else:
        s_N = mat.E_Nm * eps_a + mat.E_Na * (eps_N - eps_a)
        eps_T_new = rotate_into_plane(eps_T, e_N) + de_T * dt
        s_T = mat.alpha_a * mat.E_Na * eps_T_new
        cap = mat.mu_a * wp.abs(s_N)
        ls = wp.length(s_T)
        if ls > cap:
            scale = cap / ls
            s_T = s_T * scale
            eps_T_new = eps_T_new * scale
    dissipation = wp.dot(s_v, de)
    return s_N * e_N + s_T + s_v, eps_T_new, dissipation, eta


def outer_radius(aggregate_radius, mortar_thickness):
    """Outer radius ``R = r + h`` of a coated particle, m."""
    return aggregate_radius + mortar_thickness


def particle_mass(density, R):
    """Mass ``rho 4/3 pi R^3`` (kg) and rotational inertia ``2/5 m R^2`` (kg m^2)."""
    m = density * 4.0 / 3.0 * math.pi * R**3
    return m, 0.4 * m * R**2


@wp.func
def viscous_tensors(mat: Material, eta: wp.float32, area: wp.float32, L: wp.float32, e_N: wp.vec3f):
    """Linearised viscous resistance of one contact: the force on a body is ``-D u`` for its
    contact-point velocity ``u``, ``D = (A eta / L) (I - (1 - beta) e e^T)`` (N s/m), and the
    moment on it is ``-arm^2 T w`` for its spin, ``T = (A eta / L) (I - e e^T)``."""
    k = area * eta / L
    ee = wp.outer(e_N, e_N)
    eye = wp.identity(n=3, dtype=wp.float32)
    return k * (eye - (1.0 - mat.beta) * ee), k * (eye - ee)
