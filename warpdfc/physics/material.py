"""The material of a case as the physics sees it: `MaterialParams`, a typed, immutable copy of
the config's ``material:`` section (SI units) with the quantities derived from it computed here
and nowhere else (the regularisation viscosity and rate, particle mass and inertia), the merged
material of a wall's contacts, and the aggregate size distribution (`warpdfc.physics.sizes`).

Past the config layer nothing reads material keys from a dict: `MaterialParams.from_config`
turns the resolved section into this object once (validation, the scenes and the run all start
from it), and the device struct `warpdfc.physics.law.Material` is filled from it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar, Optional

from warpdfc.physics.sizes import AggregateSizes

#: Material keys a wall may set for its own contacts (``scene.walls[i].material``), on top of
#: the mortar's.
WALL_MATERIAL_KEYS = ("E_Nm", "E_Na", "alpha_a", "sigma_t", "tau0", "eta_inf", "n", "A_thix", "rest_rate",
                      "rest_strain", "static_friction", "rolling", "thixotropy", "yield_bridge")


class _Group:
    """An optional group of the law's extensions (``material.static_friction`` ...): a frozen
    dataclass of floats, made from the config's mapping; `OPTIONAL` holds the defaults of the
    fields the config may leave out."""

    OPTIONAL: ClassVar[dict] = {}

    @classmethod
    def from_config(cls, group):
        if isinstance(group, cls):
            return group
        values = {**cls.OPTIONAL, **group}
        return cls(**{f.name: float(values[f.name]) for f in dataclasses.fields(cls)})


@dataclass(frozen=True)
class StaticFriction(_Group):
    """Static friction of soft contacts: a tangential spring `k_t` (Pa per unit tangential
    strain) capped at `mu` |s_N| (1)."""

    mu: float
    k_t: float


@dataclass(frozen=True)
class YieldBridge(_Group):
    """Elastic-plastic mortar bridge of every contact: a stored tangential strain of shear
    modulus `G` (Pa per unit strain), its stress capped at the contact's current yield stress;
    it takes the yield part of the tangential viscous stress (docs/contact-extensions.md)."""

    G: float


@dataclass(frozen=True)
class Rolling(_Group):
    """Rolling resistance (seed paper Eq. 6): stiffness `k` (N m rad-1), `damping_ratio` (1),
    coefficient `mu` (1)."""

    k: float
    damping_ratio: float
    mu: float
    OPTIONAL: ClassVar[dict] = {"damping_ratio": 0.0}


@dataclass(frozen=True)
class Thixotropy(_Group):
    """Per-contact structural parameter: flocculation time `T` (s) and exponent `m` (1),
    destructuration coefficient `beta_f` (1), structure of fresh material `lambda0` (1)."""

    T: float
    m: float
    beta_f: float
    lambda0: float
    OPTIONAL: ClassVar[dict] = {"m": 0.0, "lambda0": 0.0}


@dataclass(frozen=True)
class MaterialParams:
    """One material, SI units (the keys of ``material:`` in ../shared/CONTRACT.md).

    Attributes:
        density: particle density, kg m-3.
        aggregate_radius: the aggregate size distribution, m (`AggregateSizes`).
        mortar_thickness: mortar layer thickness h, m.
        E_Nm, E_Na: mortar and aggregate normal moduli, Pa.
        alpha_a: aggregate normal-shear coupling, 1. beta: normal-shear coupling of the viscous
            stress, 1.
        kappa0: regularisation viscosity over eta_inf, 1.
        sigma_t: mortar tensile strength, Pa (None: no cap).
        tau0: shear yield stress, Pa. eta_inf: plastic viscosity, Pa s. n: flow index, 1.
        mu_a: Coulomb cap on hard-contact shear, 1 (None: no cap).
        A_thix: structural build-up rate, Pa s-1. rest_rate: strain rate that resets a contact's
            time at rest, s-1 (None: its regularisation rate). rest_strain: flow strain that
            resets it, 1.
        static_friction, rolling, thixotropy, yield_bridge: the law's extensions, None when off.
    """

    density: float = 2300.0
    aggregate_radius: AggregateSizes = AggregateSizes.constant(0.002)
    mortar_thickness: float = 0.0015
    E_Nm: float = 5.0e4
    E_Na: float = 1.0e8
    alpha_a: float = 0.25
    beta: float = 0.5
    kappa0: float = 100.0
    sigma_t: Optional[float] = 2500.0
    tau0: float = 100.0
    eta_inf: float = 20.0
    n: float = 1.0
    mu_a: Optional[float] = None
    A_thix: float = 0.0
    rest_rate: Optional[float] = None
    rest_strain: float = 0.0
    static_friction: Optional[StaticFriction] = None
    rolling: Optional[Rolling] = None
    thixotropy: Optional[Thixotropy] = None
    yield_bridge: Optional[YieldBridge] = None

    @staticmethod
    def from_config(section: dict) -> "MaterialParams":
        """From a resolved ``material:`` section (`warpdfc.config.keys.MATERIAL`), or part of one
        (a wall's overrides); keys it lacks keep their defaults."""
        values = {}
        for f in dataclasses.fields(MaterialParams):
            if f.name not in section:
                continue
            value = section[f.name]
            if f.name == "aggregate_radius":
                value = AggregateSizes.from_config(value)
            elif f.name in _GROUPS:
                value = None if value is None else _GROUPS[f.name].from_config(value)
            elif f.name in ("A_thix", "rest_strain"):
                value = float(value or 0.0)
            elif value is not None:
                value = float(value)
            values[f.name] = value
        return MaterialParams(**values)

    def with_overrides(self, overrides: dict) -> "MaterialParams":
        """The material of a wall's contacts: this one with the wall's `overrides` (keys of
        `WALL_MATERIAL_KEYS`, config values)."""
        changed = {k: v for k, v in overrides.items() if k in WALL_MATERIAL_KEYS}
        if not changed:
            return self
        typed = MaterialParams.from_config(changed)
        return dataclasses.replace(self, **{k: getattr(typed, k) for k in changed})

    def replace(self, **changes) -> "MaterialParams":
        """A copy with `changes` (typed values)."""
        return dataclasses.replace(self, **changes)

    # -- derived quantities (computed here only) ---------------------------------------------
    @property
    def eta0(self) -> float:
        """Regularisation viscosity ``kappa0 eta_inf``, Pa s: below the regularisation rate every
        contact is a fluid of this viscosity."""
        return self.kappa0 * self.eta_inf

    @property
    def regularisation_rate(self) -> float:
        """``gdot0 = tau0 / eta0``, s-1: the strain rate below which the viscosity is eta0."""
        return self.tau0 / self.eta0

    @property
    def build_up(self) -> bool:
        """Structural build-up is on (``A_thix > 0``)."""
        return self.A_thix > 0.0

    def mass(self, outer_radius):
        """Mass ``rho 4/3 pi R^3`` of particles of outer radius `outer_radius` (m), kg."""
        return particle_mass(self.density, outer_radius)[0]


def outer_radius(aggregate_radius, mortar_thickness):
    """Outer radius ``R = r + h`` of a coated particle, m."""
    return aggregate_radius + mortar_thickness


def particle_mass(density, R):
    """Mass ``rho 4/3 pi R^3`` (kg) and rotational inertia ``2/5 m R^2`` (kg m^2)."""
    m = density * 4.0 / 3.0 * math.pi * R**3
    return m, 0.4 * m * R**2


#: The optional groups of the law's extensions, by key.
_GROUPS = {"static_friction": StaticFriction, "rolling": Rolling, "thixotropy": Thixotropy,
           "yield_bridge": YieldBridge}


def thixotropy_parameters(material: MaterialParams) -> tuple[float, float, float, float]:
    """``(T, m, beta_f, lambda0)`` of a material's thixotropy (s, 1, 1, 1; all 0 without)."""
    th = material.thixotropy
    if th is None:
        return 0.0, 0.0, 0.0, 0.0
    return th.T, th.m, th.beta_f, th.lambda0
