"""The Discrete Fresh Concrete (DFC) contact law, as one Warp function shared by pairs and walls.

See ``DFC-MODEL.md`` (the model page). Everything here is float32: the caller forms the pair
geometry from float64 positions and hands in the strain, the unit normal and the strain-rate
vector, all of which are O(1e-3 .. 1) quantities that float32 represents well.
"""
from __future__ import annotations


import warp as wp

from warpdfc.physics.material import MaterialParams, thixotropy_parameters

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
        A_thix: structural build-up rate, Pa/s: a contact at rest for ``t_rest`` has yield stress
            ``tau0 + A_thix t_rest`` and tensile strength ``sigma_t + A_thix t_rest`` (0: none).
        rest_rate: strain rate above which a contact counts as flowing and its time at rest
            restarts, 1/s; 0: its regularisation rate ``(tau0 + A_thix t_rest) / eta0``.
        rest_strain: critical flow strain, 1: a flowing contact's time at rest restarts only once
            the strain it accumulated while flowing since its last restart exceeds this (0: at
            its first flowing step).
        k_t: static-friction modulus of soft (mortar) compression, Pa: tangential stress per
            unit tangential strain (0: no static friction). mu_s: its Coulomb cap, 1.
        k_roll: rolling-resistance spring, N m/rad (0: none). xi_roll: its damping ratio, 1.
        mu_roll: its slider cap, 1: ``|M| <= mu_roll * R_roll * N`` with ``R_roll`` the rolling
            radius and ``N`` the compressive normal force.
        T_floc: flocculation time of the thixotropic structural parameter lambda, s (0: no
            thixotropy). m_floc: its exponent, 1. beta_f: its destructuration coefficient, 1.
            lambda0: lambda of a fresh contact with no neighbourhood to inherit from, 1. A contact
            of structure lambda has yield stress and tensile strength scaled by ``1 + lambda``.
        G_bridge: shear modulus of the yield bridge, Pa (0: none, the published law):
            `dfc_stress_bridged`.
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
    A_thix: wp.float32
    rest_rate: wp.float32
    rest_strain: wp.float32
    k_t: wp.float32
    mu_s: wp.float32
    k_roll: wp.float32
    xi_roll: wp.float32
    mu_roll: wp.float32
    T_floc: wp.float32
    m_floc: wp.float32
    beta_f: wp.float32
    lambda0: wp.float32
    G_bridge: wp.float32


def make_material(params: MaterialParams) -> Material:
    """The device `Material` of a `MaterialParams` (the regularisation viscosity and rate as
    the material derives them)."""
    m = Material()
    m.E_Nm = params.E_Nm
    m.E_Na = params.E_Na
    m.alpha_a = params.alpha_a
    m.beta = params.beta
    m.eta0 = params.eta0
    m.gdot0 = params.regularisation_rate
    m.tau0 = params.tau0
    m.eta_inf = params.eta_inf
    m.n = params.n
    m.sigma_t = NO_CAP if params.sigma_t is None else params.sigma_t
    m.mu_a = NO_CAP if params.mu_a is None else params.mu_a
    m.A_thix = params.A_thix
    m.rest_rate = params.rest_rate or 0.0
    m.rest_strain = params.rest_strain
    friction = params.static_friction
    m.k_t = 0.0 if friction is None else friction.k_t
    m.mu_s = 0.0 if friction is None else friction.mu
    rolling = params.rolling
    m.k_roll = 0.0 if rolling is None else rolling.k
    m.xi_roll = 0.0 if rolling is None else rolling.damping_ratio
    m.mu_roll = 0.0 if rolling is None else rolling.mu
    m.T_floc, m.m_floc, m.beta_f, m.lambda0 = thixotropy_parameters(params)
    m.G_bridge = 0.0 if params.yield_bridge is None else params.yield_bridge.G
    if not m.sigma_t > 0.0:  # dfc_stress relies on it (the config refuses it too)
        raise ValueError(f"sigma_t must be > 0 Pa or None, got {params.sigma_t!r}")
    return m




@wp.func
def _atanh_series(s: wp.float32) -> wp.float32:
    """``atanh(s)`` for ``|s| <= 1/3`` to float32 round-off: its Taylor series to ``s^13`` (the
    first term left out is below 1.5e-8 relative)."""
    s2 = s * s
    p = 1.0 / 13.0
    p = p * s2 + 1.0 / 11.0
    p = p * s2 + 1.0 / 9.0
    p = p * s2 + 1.0 / 7.0
    p = p * s2 + 1.0 / 5.0
    p = p * s2 + 1.0 / 3.0
    p = p * s2 + 1.0
    return s * p


@wp.func
def log_ratio(a: wp.float32, b: wp.float32) -> wp.float32:
    """``ln(a / b)`` for a, b > 0, to float32 round-off, without a library call where
    ``a / b`` lies in [1/2, 2]: ``2 atanh(s)``, ``s = (a - b) / (a + b)``. Near ``a = b`` it
    keeps the relative accuracy of ``a - b``, which ``log(a / b)`` loses to the rounding of the
    quotient. On the CPU the pair kernel is faster with it than with ``wp.log`` (a library call
    in the contact loop makes the compiler save registers around it)."""
    s = (a - b) / (a + b)
    if wp.abs(s) > 0.33333334:
        return wp.log(a / b)
    return 2.0 * _atanh_series(s)


@wp.func
def half_log_ratio(a2: wp.float32, b2: wp.float32) -> wp.float32:
    """``ln(sqrt(a2 / b2))`` like `log_ratio`, series where ``a2 / b2`` lies in [1/2, 2]: the
    normal strain ``ln(L / L0)`` from ``L^2``, so that it need not wait for the square root."""
    s = (a2 - b2) / (a2 + b2)
    if wp.abs(s) > 0.33333334:
        return 0.5 * wp.log(a2 / b2)
    return _atanh_series(s)


@wp.func
def viscosity(mat: Material, tau0: wp.float32, gdot0: wp.float32, gdot: wp.float32) -> wp.float32:
    """Regularised Herschel-Bulkley viscosity at equivalent strain rate `gdot` (1/s), Pa s, for
    a contact of yield stress `tau0` (Pa) and regularisation rate ``gdot0 = tau0 / eta0``."""
    if gdot <= gdot0:
        return mat.eta0
    if mat.n == 1.0:
        return tau0 / gdot + mat.eta_inf
    return tau0 / gdot + mat.eta_inf * wp.pow(gdot, mat.n - 1.0)


@wp.func
def rotate_into_plane(stored: wp.vec3d, e_N: wp.vec3f) -> wp.vec3d:
    """Turn a stored tangential vector into the plane normal to `e_N`, keeping its length."""
    e = wp.vec3d(e_N)
    length = wp.length(stored)
    t = stored - wp.dot(stored, e) * e
    lt = wp.length(t)
    if lt > wp.float64(0.0):
        return t * (length / lt)
    return wp.vec3d(0.0)


@wp.func
def tangential_spring(eps_T: wp.vec3d, e_N: wp.vec3f, de_T: wp.vec3f, dt: wp.float32, modulus: wp.float32,
                      cap: wp.float32):
    """Elastic tangential stress ``modulus * eps_T`` (Pa) after one step of tangential strain
    rate `de_T`, slid back to the `cap` (Pa) where it exceeds it; the strain to store; and whether
    it slid.

    The stored strain accumulates in float64: a step adds ``de_T dt``, which in slow creep is
    below float32 resolution of the strain itself, and a float32 sum would stop growing (a
    contact that should stick would creep at the rate that rounding allows)."""
    eps_new = rotate_into_plane(eps_T, e_N) + wp.vec3d(de_T * dt)
    s_T = modulus * wp.vec3f(eps_new)
    ls = wp.length(s_T)
    slid = ls > cap
    if slid:
        scale = cap / ls
        s_T = s_T * scale
        eps_new = eps_new * wp.float64(scale)
    return s_T, eps_new, slid


@wp.func
def strain_rates(mat: Material, e_N: wp.vec3f, de: wp.vec3f):
    """(normal strain rate, tangential strain-rate vector, equivalent rate ``gdot``), 1/s, of
    the strain-rate vector `de` at a contact of normal `e_N`."""
    deps_N = wp.dot(de, e_N)
    de_T = de - deps_N * e_N
    gdot = wp.sqrt(mat.beta * deps_N * deps_N + wp.dot(de_T, de_T))
    return deps_N, de_T, gdot


@wp.func
def current_strengths(mat: Material, build_up: wp.float32, structure: wp.float32):
    """(yield stress Pa, regularisation rate 1/s, tensile strength Pa) of a contact with
    `build_up` (``A_thix t_rest``, Pa) and structural parameter `structure` (see `dfc_stress`)."""
    tau0 = mat.tau0
    gdot0 = mat.gdot0
    sigma_t = mat.sigma_t
    if build_up > 0.0 or structure > 0.0:
        tau0 = mat.tau0 * (1.0 + structure) + build_up
        gdot0 = tau0 / mat.eta0
        sigma_t = mat.sigma_t * (1.0 + structure) + build_up
    return tau0, gdot0, sigma_t


@wp.func
def elastic_stress(mat: Material, eps_N: wp.float32, eps_a: wp.float32, e_N: wp.vec3f, de_T: wp.vec3f,
                   eps_T: wp.vec3d, dt: wp.float32, sigma_t: wp.float32):
    """(s_N Pa, s_T Pa, tangential strain to store) of the published law's elastic stresses:
    the normal stress in its three regimes, the hard-contact shear spring, and static friction
    in soft compression where the material has it."""
    # tension (capped at sigma_t) and soft compression in one expression, as sigma_t > 0 (see
    # `make_material`), not a branch: which of the two a contact is in is unpredictable, and the
    # mispredicted branch was dearer (docs/performance.md, "Engine choices"); hard contact (rare)
    # overrides it
    s_N = wp.min(mat.E_Nm * eps_N, sigma_t)
    s_T = wp.vec3f(0.0)
    eps_T_new = wp.vec3d(0.0)
    if eps_N < eps_a:
        s_N = mat.E_Nm * eps_a + mat.E_Na * (eps_N - eps_a)
        s_T, eps_T_new, slid_hard = tangential_spring(eps_T, e_N, de_T, dt, mat.alpha_a * mat.E_Na,
                                                      mat.mu_a * wp.abs(s_N))
    elif mat.k_t > 0.0 and eps_N < 0.0:  # static friction: a tangential spring in soft compression
        s_T, eps_T_new, slid_soft = tangential_spring(eps_T, e_N, de_T, dt, mat.k_t, mat.mu_s * wp.abs(s_N))
    return s_N, s_T, eps_T_new


@wp.func
def dfc_stress(
    mat: Material,
    eps_N: wp.float32,
    eps_a: wp.float32,
    e_N: wp.vec3f,
    de: wp.vec3f,
    eps_T: wp.vec3d,
    dt: wp.float32,
    build_up: wp.float32,
    structure: wp.float32,
):
    """Total DFC stress on body i (force per contact area, Pa) and the updated shear strain.

    Args:
        eps_N: normal strain ``ln(L / L0)``; eps_a: hard-contact threshold strain.
        e_N: unit normal from i to j (or from the particle to the wall).
        de: strain-rate vector ``(u_j - u_i) / L``, 1/s.
        eps_T: stored tangential strain from the last step (zero when new).
        dt: time step, s.
        build_up: strength gained at rest, ``A_thix * t_rest``, Pa (0 without build-up): added to
            the yield stress and to the tensile strength.
        structure: thixotropic structural parameter lambda (0 without thixotropy): the material's
            yield stress and tensile strength are scaled by ``1 + lambda`` (before `build_up`).

    Returns:
        (stress, eps_T_new, dissipation_density, eta, flowing, s_N, gdot): ``s = s_N e_N + s_T + s_v`` in Pa,
        the tangential strain to store (zero unless in hard contact, or in soft compression with
        static friction), ``s_v . de`` in Pa/s (viscous power per contact area per unit length,
        never negative), the viscosity used, Pa s (for the implicit treatment of the viscous
        stress), and whether the contact flows: its equivalent rate is above the regularisation
        rate ``(tau0 + build_up) / eta0``, so its viscous stress exceeds its current yield stress,
        and above ``rest_rate`` (this resets the time at rest), the elastic normal stress s_N, Pa (negative in
        compression), and the equivalent strain rate, 1/s.
    """
    deps_N, de_T, gdot = strain_rates(mat, e_N, de)
    tau0, gdot0, sigma_t = current_strengths(mat, build_up, structure)
    eta = viscosity(mat, tau0, gdot0, gdot)
    s_v = eta * (mat.beta * deps_N * e_N + de_T)
    s_N, s_T, eps_T_new = elastic_stress(mat, eps_N, eps_a, e_N, de_T, eps_T, dt, sigma_t)
    dissipation = wp.dot(s_v, de)
    return s_N * e_N + s_T + s_v, eps_T_new, dissipation, eta, gdot > wp.max(gdot0, mat.rest_rate), s_N, gdot


@wp.func
def plastic_viscosity(mat: Material, gdot0: wp.float32, gdot: wp.float32) -> wp.float32:
    """The Herschel-Bulkley viscosity without its yield part, ``eta_inf gdot^(n-1)`` (Pa s),
    the rate held at the regularisation rate `gdot0` below it (finite for ``n < 1``)."""
    if mat.n == 1.0:
        return mat.eta_inf
    return mat.eta_inf * wp.pow(wp.max(gdot, gdot0), mat.n - 1.0)


@wp.func
def dfc_stress_bridged(
    mat: Material,
    eps_N: wp.float32,
    eps_a: wp.float32,
    e_N: wp.vec3f,
    de: wp.vec3f,
    eps_T: wp.vec3d,
    bridge: wp.vec3d,
    dt: wp.float32,
    build_up: wp.float32,
    structure: wp.float32,
):
    """`dfc_stress` with the yield bridge (``material.yield_bridge``, docs/contact-extensions.md).

    Below its regularisation rate a published contact is a fluid of viscosity eta0: its
    tangential stress ``eta0 de_T`` carries a shear load only while it shears, so a static shear
    creeps, and its normal stress relaxes to the elastic ``s_N`` only over ``beta eta0 / E_Nm``
    (50 s at kappa0 1e7 in the buildability walls), so a packing cannot rearrange within a
    cycle. Here the mortar bridge carries the yield stress elastically: a stored tangential
    strain `bridge` (turned into the tangent plane, plus ``de_T dt``) of stress
    ``G_bridge * bridge``, slid back to the contact's current yield stress ``tau0 (1 + lambda) +
    build_up``; the viscous stress keeps only the plastic viscosity,
    ``eta_p (beta deps_N e_N + de_T)``, ``eta_p = eta_inf max(gdot, gdot0)^(n-1)``
    (`plastic_viscosity`), so kappa0 enters only through gdot0 for ``n != 1``. In steady simple
    shear (no normal rate) the bridge slides at the yield stress and the stress is the published
    ``tau0 + eta_inf gdot^n``. A contact flows when its bridge slides (and its rate exceeds
    ``rest_rate``), not when its rate passes ``gdot0``.

    Returns `dfc_stress`'s (stress, eps_T_new, dissipation, eta_p, flowing, s_N, gdot) with the
    bridge strain to store after eps_T_new.
    """
    deps_N, de_T, gdot = strain_rates(mat, e_N, de)
    tau0, gdot0, sigma_t = current_strengths(mat, build_up, structure)
    eta_p = plastic_viscosity(mat, gdot0, gdot)
    s_v = eta_p * (mat.beta * deps_N * e_N + de_T)
    s_N, s_T, eps_T_new = elastic_stress(mat, eps_N, eps_a, e_N, de_T, eps_T, dt, sigma_t)
    s_B, bridge_new, slid = tangential_spring(bridge, e_N, de_T, dt, mat.G_bridge, tau0)
    dissipation = wp.dot(s_v, de)
    flowing = slid and gdot > mat.rest_rate
    return s_N * e_N + s_T + s_B + s_v, eps_T_new, bridge_new, dissipation, eta_p, flowing, s_N, gdot


@wp.func
def rest_since(since: wp.int32, now: wp.int32, flowing: bool) -> wp.int32:
    """The step from which a contact has been at rest, after step `now`: flow resets it to the
    next step. The time at rest is ``(step - since) * dt``; a step count, not a float32 sum of
    steps, because ``t + 1e-6`` no longer changes a float32 ``t`` beyond about 16 s."""
    if flowing:
        return now + 1
    return since


@wp.func
def rest_since_strained(mat: Material, since: wp.int32, strain: wp.float64, now: wp.int32, flowing: bool,
                        gdot: wp.float32, dt: wp.float32):
    """`rest_since` with a critical flow strain (``rest_strain``): a flowing step adds
    ``gdot dt`` to the strain the contact has accumulated while flowing since its time at rest
    last restarted, and the time at rest restarts (and the strain returns to 0) only once that
    strain exceeds ``rest_strain``; at rest the strain is kept. Returns (since, strain).
    float64: a slow flow adds ``gdot dt`` of about 4e-9 a step (the regularisation rate 1e-3 1/s
    at a step of 3e-6 s), two float32 units of a strain of 0.02."""
    if flowing:
        strain = strain + wp.float64(gdot * dt)
        if strain > wp.float64(mat.rest_strain):
            return now + 1, wp.float64(0.0)
    return since, strain


@wp.func
def structure_step(mat: Material, structure: wp.float64, gdot: wp.float32, dt: wp.float32) -> wp.float64:
    """One step of ``dlambda/dt = 1/(T lambda^m) - beta_f gdot lambda`` by exact splitting:
    flocculation alone gives ``lambda^(m+1) += (m+1) dt / T``, then destructuration alone
    ``lambda *= exp(-beta_f gdot dt)``. Each part is exact, so the step is stable at any `dt`
    and the build-up is finite from lambda = 0. float64: a step adds about dt/T (1e-8 for
    T = 100 s), below float32 resolution of lambda."""
    p = wp.float64(mat.m_floc) + wp.float64(1.0)
    grown = wp.pow(wp.pow(structure, p) + p * wp.float64(dt) / wp.float64(mat.T_floc), wp.float64(1.0) / p)
    return grown * wp.float64(wp.exp(-mat.beta_f * gdot * dt))


@wp.func
def rolling_moment(mat: Material, spring: wp.vec3d, w_rel: wp.vec3f, e_N: wp.vec3f, normal_force: wp.float32,
                   radius: wp.float32, j_star: wp.float32, dt: wp.float32):
    """Rolling resistance on body i, the rotational spring-damper-slider of the seed paper's
    Eq. 6: trial ``M = M_spring - k w_r dt - d w_r`` with ``w_r`` the rolling part (normal twist
    removed) of the relative spin ``w_i - w_j`` (1/s), ``d = 2 xi sqrt(j* k)``; the spring slides
    at ``|M_spring| = mu_roll * radius * N`` (N: compressive normal force, N), where the damper
    is off. Returns (moment N m, spring moment to store N m, damper power W). The spring
    accumulates in float64, like the tangential strain (see `tangential_spring`)."""
    w_r = w_rel - wp.dot(w_rel, e_N) * e_N
    m_spring = rotate_into_plane(spring, e_N) - wp.vec3d(mat.k_roll * dt * w_r)
    cap = wp.float64(mat.mu_roll * radius * wp.max(normal_force, 0.0))
    ls = wp.length(m_spring)
    if ls > cap:
        scale = wp.float64(0.0)
        if ls > wp.float64(0.0):
            scale = cap / ls
        m_spring = m_spring * scale
        return wp.vec3f(m_spring), m_spring, 0.0
    d = 2.0 * mat.xi_roll * wp.sqrt(j_star * mat.k_roll)
    return wp.vec3f(m_spring) - d * w_r, m_spring, d * wp.dot(w_r, w_r)






@wp.func
def viscous_tensors(mat: Material, eta: wp.float32, area: wp.float32, L: wp.float32, e_N: wp.vec3f):
    """Linearised viscous resistance of one contact: the force on a body is ``-D u`` for its
    contact-point velocity ``u``, ``D = (A eta / L) (I - (1 - beta) e e^T)`` (N s/m), and the
    moment on it is ``-arm^2 T w`` for its spin, ``T = (A eta / L) (I - e e^T)``."""
    k = area * eta / L
    ee = wp.outer(e_N, e_N)
    eye = wp.identity(n=3, dtype=wp.float32)
    return k * (eye - (1.0 - mat.beta) * ee), k * (eye - ee)

