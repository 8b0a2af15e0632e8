"""The scenes this build knows: ``scene.kind`` -> its `Scene` subclass, in the order the kinds
are listed to users. Adding a scene is its module (a `warpdfc.scenes.base.Scene` subclass) and
its line in `SCENES`; nothing else names a kind.

This is the one module that imports every scene, so the scenes themselves import only
`warpdfc.scenes.base`, and the layers above (validation, run, study, export) ask here.
"""
from __future__ import annotations

import numpy as np

from warpdfc.config.schema import Spec
from warpdfc.errors import InputError
from warpdfc.scenes.base import Scene, SceneSetup
from warpdfc.scenes.bed import BedScene
from warpdfc.scenes.particles import ParticlesScene
from warpdfc.scenes.printing.scene import PrintScene
from warpdfc.scenes.rheometer import RheometerScene
from warpdfc.scenes.shear import ShearScene
from warpdfc.scenes.slump import SlumpScene

#: scene.kind -> its class.
SCENES: dict[str, type[Scene]] = {cls.kind: cls for cls in (PrintScene, SlumpScene, ShearScene, ParticlesScene,
                                                             BedScene, RheometerScene)}


def kinds() -> tuple[str, ...]:
    """The scene kinds, in order."""
    return tuple(SCENES)


def scene_class(kind: str) -> type[Scene]:
    """The `Scene` subclass of `kind`; `InputError` for a kind this build does not have."""
    if kind not in SCENES:
        raise InputError("scene.kind", kind, "allowed: " + ", ".join(SCENES))
    return SCENES[kind]


def schemas() -> dict[str, dict[str, Spec]]:
    """scene.kind -> its config keys, for the config layer (`warpdfc.config.keys.resolve`)."""
    return {kind: cls.schema for kind, cls in SCENES.items()}


def step_traits(cfg: dict) -> dict:
    """What the time-step bound needs to know of a case's scene before it is built: whether
    it has walls, whether particle spin is integrated and its smallest aggregate radius
    (``walls=``, ``spin=``, ``aggregate_radius=`` of `warpdfc.physics.stability.choose_dt`;
    `Scene.traits`)."""
    traits = scene_class(cfg["scene"]["kind"]).traits(cfg)
    return {"walls": bool(traits["walls"]), "spin": bool(traits["spin"]),
            "aggregate_radius": float(traits["aggregate_radius"])}


def build(cfg: dict, rng: np.random.Generator | None = None) -> SceneSetup:
    """The `SceneSetup` of a validated case config."""
    rng = rng if rng is not None else np.random.default_rng(int(cfg.get("seed", 1)))
    return scene_class(cfg["scene"]["kind"]).build(cfg, rng)
