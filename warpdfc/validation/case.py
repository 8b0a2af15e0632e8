"""Checking one case (a config without a sweep) before anything runs: the schema
(`warpdfc.config.keys.resolve`), the checks across keys, the scene's own checks, the fixed-step
check against the stability bound and the engine's limits (`warpdfc.validation.limits`)."""
from __future__ import annotations

import math

from warpdfc import scenes
from warpdfc.config.keys import resolve
from warpdfc.config.schema import make_error
from warpdfc.physics.stability import check_dt
from warpdfc.validation import limits


def validate_case(cfg: dict) -> dict:
    """A case config (no ``sweep``) resolved and checked; raises `InputError` at the first
    problem."""
    resolved = resolve(cfg)
    check_case(resolved)
    return resolved


def check_case(cfg: dict) -> None:
    """The checks of a resolved case beyond its schema: across keys, then the scene's."""
    _cross_checks(cfg)
    check_scene(cfg)


def _cross_checks(cfg: dict) -> None:
    sc = cfg["scene"]
    if sc["kind"] == "print":
        tmax = sc["nozzle_diameter"] * math.sqrt(sc["extrusion_speed"] / sc["nozzle_speed"])
        if sc["layer_height"] > tmax:
            raise make_error(
                "scene.layer_height", sc["layer_height"],
                f"must be <= nozzle_diameter * sqrt(extrusion_speed / nozzle_speed) = "
                f"{tmax:.6g} m (the diameter of a round strand of the extruded area)")
    if cfg["output"]["interval"] > cfg["solver"]["duration"]:
        raise make_error("output.interval", cfg["output"]["interval"],
                         f"must be > 0 and <= solver.duration = {cfg['solver']['duration']:g} "
                         f"(s)")


def check_scene(cfg: dict) -> None:
    """Checks run by config validation before anything is run (scene inputs, time step)."""
    module = scenes.scene_module(cfg["scene"]["kind"])
    if hasattr(module, "check"):
        module.check(cfg)
    traits = scenes.step_traits(cfg)
    check_dt(cfg, **traits)
    limits.check_limits(cfg, **traits)
