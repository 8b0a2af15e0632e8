"""Scenes, one module per ``scene.kind``. Each module has ``check(cfg)`` (input checks that need
more than the config schema, raising `InputError`) and ``build(cfg, rng) -> SceneSetup``."""
from __future__ import annotations

import importlib

import numpy as np

from warpdfc.errors import InputError
from warpdfc.physics.material import MaterialParams
from warpdfc.scenes.base import SceneSetup

#: scene.kind -> module name in this package.
KINDS = {"particles": "particles", "bed": "bed", "print": "printing", "slump": "slump", "shear": "shear"}


def scene_module(kind: str):
    if kind not in KINDS:
        raise InputError("scene.kind", kind, "allowed: " + ", ".join(KINDS))
    try:
        return importlib.import_module(f".{KINDS[kind]}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.endswith(KINDS[kind]):
            raise InputError("scene.kind", kind, "this scene is not implemented yet in this build") from None
        raise


def step_traits(cfg: dict) -> dict:
    """What the time-step bound needs to know of a case's scene before it is built: whether
    it has walls, whether particle spin is integrated and its smallest aggregate radius
    (``walls=``, ``spin=``, ``aggregate_radius=`` of `warpdfc.physics.stability.choose_dt`), the same
    values `Simulation` takes from the built scene. A scene module may define ``spins(cfg)``
    (default: spin) and ``smallest_radius(cfg)`` (default: the smallest radius that
    ``material.aggregate_radius`` allows)."""
    module = scene_module(cfg["scene"]["kind"])
    sc = cfg["scene"]
    walls = bool(sc.get("walls")) if sc["kind"] == "particles" else bool(getattr(module, "HAS_WALLS", True))
    spin = module.spins(cfg) if hasattr(module, "spins") else True  # a scene without `spins` always spins
    if hasattr(module, "smallest_radius"):
        r_min = float(module.smallest_radius(cfg))
    else:
        r_min = MaterialParams.from_config(cfg["material"]).aggregate_radius.smallest
    return {"walls": walls, "spin": bool(spin), "aggregate_radius": r_min}


def build(cfg: dict, rng: np.random.Generator | None = None) -> SceneSetup:
    """The `SceneSetup` of a validated case config."""
    rng = rng if rng is not None else np.random.default_rng(int(cfg.get("seed", 1)))
    return scene_module(cfg["scene"]["kind"]).build(cfg, rng)
