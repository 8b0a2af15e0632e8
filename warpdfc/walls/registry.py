"""The wall types, one module each, and the config keys every wall has. Registering a type is its
module, its entry in `WALL_TYPES` and its branch in `warpdfc.walls.device.wall_contact`."""
from __future__ import annotations

from warpdfc.config.keys import MATERIAL
from warpdfc.config.schema import REQUIRED, Spec, _missing, _section, _unknown, choice, custom, make_error, num, vec3
from warpdfc.physics.material import WALL_MATERIAL_KEYS
from warpdfc.walls.box import Box
from warpdfc.walls.cone import Cone
from warpdfc.walls.cylinder import Cylinder
from warpdfc.walls.plane import Plane
from warpdfc.walls.shape import WallKind, WallType

#: config ``type`` -> its wall type, in the order error messages list them.
WALL_TYPES: dict[str, type[WallType]] = {t.name: t for t in (Plane, Cylinder, Cone, Box)}
_BY_KIND = {t.kind: t for t in WALL_TYPES.values()}


def wall_type(kind: str | WallKind) -> type[WallType]:
    """The wall type of a config ``type`` name or a `WallKind`."""
    return WALL_TYPES[kind] if isinstance(kind, str) else _BY_KIND[WallKind(kind)]


def _check_wall_material(v, key):
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise make_error(key, v, "must be a mapping of " + ", ".join(WALL_MATERIAL_KEYS))
    for k in v:
        if k not in WALL_MATERIAL_KEYS:
            raise _unknown(f"{key}.{k}", key, WALL_MATERIAL_KEYS)
    return {k: MATERIAL[k].check(v[k], f"{key}.{k}") for k in WALL_MATERIAL_KEYS if k in v}


#: The keys of every wall, whatever its type (``type`` first, the others after the type's own).
WALL_COMMON: dict[str, Spec] = {
    "type": choice(REQUIRED, tuple(WALL_TYPES), "wall type"),
    "padding": num(None, "m", "wall padding thickness", ge=0, null="the mortar thickness"),
    "velocity": vec3([0.0, 0.0, 0.0], "m s-1", "wall velocity"),
    "material": custom({}, _check_wall_material,
                       "must be a mapping of " + ", ".join(WALL_MATERIAL_KEYS), "",
                       "wall material", "overrides of the mortar's parameters for this wall; "
                       "keys not given take the values of `material`"),
}


def check_wall(v, key: str) -> dict:
    """One ``scene.walls`` entry (`key`: its dotted name) checked and resolved."""
    names = list(WALL_TYPES)
    if not isinstance(v, dict):
        raise make_error(key, v, f"must be a mapping with a type: {', '.join(names[:-1])} or {names[-1]}")
    wtype = v.get("type", REQUIRED)
    if wtype is REQUIRED:
        raise _missing(f"{key}.type", WALL_COMMON["type"].allowed)
    wtype = WALL_COMMON["type"].check(wtype, f"{key}.type")
    kind = WALL_TYPES[wtype]
    specs = {"type": WALL_COMMON["type"], **kind.schema, **{k: s for k, s in WALL_COMMON.items() if k != "type"}}
    out = _section(v, key, specs, f"{key} (type {wtype})")
    kind.check(out, v, key)
    return out


def check_walls(v, key: str) -> list:
    """A list of walls (``scene.walls``) checked and resolved."""
    if v is None:
        return []
    if not isinstance(v, (list, tuple)):
        raise make_error(key, v, "must be a list of walls")
    return [check_wall(w, f"{key}[{i}]") for i, w in enumerate(v)]
