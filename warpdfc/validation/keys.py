"""The config keys with the scenes' own: `warpdfc.config.keys` and `warpdfc.config.loading` take the
scene schemas as an argument (the config layer is below the scenes); these pass the registry's
(`warpdfc.scenes.base.schemas`)."""
from __future__ import annotations

from warpdfc.config import keys, loading
from warpdfc.config.schema import Spec
from warpdfc.scenes.registry import scene_class, schemas


def resolve(cfg) -> dict:
    """`warpdfc.config.keys.resolve` with the registered scenes, then the scene's own say on the
    keys given together (`Scene.resolve_keys`: refusals, and keys the given ones make derived)."""
    out = keys.resolve(cfg, schemas())
    given = cfg.get("scene") if isinstance(cfg.get("scene"), dict) else {}
    out["scene"] = scene_class(out["scene"]["kind"]).resolve_keys(given, out["scene"])
    return out


def key_spec(cfg: dict | None, dotted: str, errkey: str | None = None) -> Spec:
    """`warpdfc.config.keys.key_spec` with the registered scenes."""
    return keys.key_spec(cfg, dotted, schemas(), errkey=errkey)


def units_of(dotted: str) -> str:
    """UDUNITS units of a dotted key: ``units_of("material.tau0") == "Pa"``; KeyError for an unknown key."""
    return keys.units_of(dotted, schemas())


def long_name_of(dotted: str) -> str:
    """Human name of a dotted key (``"shear yield stress"``); KeyError for an unknown key."""
    return keys.long_name_of(dotted, schemas())


def read_config(path: str, overrides=()) -> dict:
    """`warpdfc.config.loading.read_config` with the registered scenes' keys for the overrides."""
    return loading.read_config(path, overrides, scenes=schemas())
