"""Checking one case (a config without a sweep) before anything runs: the schema
(`warpdfc.config.keys.resolve`), the checks across keys, the scene's own checks, the fixed-step
check against the stability bound and the engine's limits (`warpdfc.validation.limits`)."""
from __future__ import annotations

from warpdfc.scenes import registry as scenes
from warpdfc.config.schema import make_error
from warpdfc.physics.stability import check_dt
from warpdfc.validation import limits
from warpdfc.validation.keys import resolve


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
    scenes.scene_class(cfg["scene"]["kind"]).check_keys(cfg)
    _check_error_estimates(cfg)
    if cfg["output"]["interval"] > cfg["solver"]["duration"]:
        raise make_error("output.interval", cfg["output"]["interval"],
                         f"must be > 0 and <= solver.duration = {cfg['solver']['duration']:g} "
                         f"(s)")


def check_scene(cfg: dict) -> None:
    """Checks run by config validation before anything is run (scene inputs, time step)."""
    scenes.scene_class(cfg["scene"]["kind"]).check(cfg)
    traits = scenes.step_traits(cfg)
    check_dt(cfg, **traits)
    limits.check_limits(cfg, **traits)


def _check_error_estimates(cfg: dict) -> None:
    """The ``size`` error estimate needs a scene whose resolution the aggregate radius sets
    (one with a convergence metric: print, slump, shear); a particle file or a bed of N
    particles keeps its own sizes or count."""
    kind = cfg["scene"]["kind"]
    estimates = (cfg.get("error") or {}).get("estimates") or []
    for i, name in enumerate(estimates):
        if name == "size" and scenes.scene_class(kind).convergence_metric is None:
            raise make_error(f"error.estimates[{i}]", name,
                             f"the {kind} scene's resolution is not set by material.aggregate_radius; allowed: dt")
