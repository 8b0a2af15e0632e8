"""Scenes, one `Scene` subclass per ``scene.kind`` (`warpdfc.scenes.base`: the class, the registry
and `SceneSetup`): ``print`` (package `printing`), ``slump``, ``shear``, ``particles``, ``bed``.
`build` and `step_traits` are what the run asks of a case's scene."""
from __future__ import annotations

import numpy as np

from warpdfc.scenes.base import SceneSetup, kinds, scene_class, schemas

__all__ = ["SceneSetup", "build", "kinds", "scene_class", "schemas", "step_traits"]


def step_traits(cfg: dict) -> dict:
    """What the time-step bound needs to know of a case's scene before it is built: whether
    it has walls, whether particle spin is integrated and its smallest aggregate radius
    (``walls=``, ``spin=``, ``aggregate_radius=`` of `warpdfc.physics.stability.choose_dt`; `Scene.traits`)."""
    traits = scene_class(cfg["scene"]["kind"]).traits(cfg)
    return {"walls": bool(traits["walls"]), "spin": bool(traits["spin"]),
            "aggregate_radius": float(traits["aggregate_radius"])}


def build(cfg: dict, rng: np.random.Generator | None = None) -> SceneSetup:
    """The `SceneSetup` of a validated case config."""
    rng = rng if rng is not None else np.random.default_rng(int(cfg.get("seed", 1)))
    return scene_class(cfg["scene"]["kind"]).build(cfg, rng)
