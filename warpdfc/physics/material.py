"""The material of a case as the physics sees it: which keys a wall may override, the merged
material of a wall contact, and the quantities derived from the material (particle mass and
inertia)."""
from __future__ import annotations

import math

#: Material keys a wall may set for its own contacts (``scene.walls[i].material``), on top of
#: the mortar's.
WALL_MATERIAL_KEYS = ("E_Nm", "E_Na", "alpha_a", "sigma_t", "tau0", "eta_inf", "n", "A_thix", "rest_rate",
                      "rest_strain", "static_friction", "rolling", "thixotropy")


def wall_material(mortar: dict, overrides: dict) -> dict:
    """The material of a wall's contacts: the mortar's, with the wall's `overrides`."""
    merged = dict(mortar)
    merged.update({k: v for k, v in overrides.items() if k in WALL_MATERIAL_KEYS})
    return merged


def outer_radius(aggregate_radius, mortar_thickness):
    """Outer radius ``R = r + h`` of a coated particle, m."""
    return aggregate_radius + mortar_thickness


def particle_mass(density, R):
    """Mass ``rho 4/3 pi R^3`` (kg) and rotational inertia ``2/5 m R^2`` (kg m^2)."""
    m = density * 4.0 / 3.0 * math.pi * R**3
    return m, 0.4 * m * R**2


def thixotropy_parameters(params: dict) -> tuple[float, float, float, float]:
    """``(T, m, beta_f, lambda0)`` of a material's ``thixotropy`` (s, 1, 1, 1; all 0 without)."""
    thix = params.get("thixotropy")
    if thix is None:
        return 0.0, 0.0, 0.0, 0.0
    return float(thix["T"]), float(thix["m"]), float(thix["beta_f"]), float(thix["lambda0"])
