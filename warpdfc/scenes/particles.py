"""Scene ``particles``: particles given in a ``.npz`` file (``x`` [N,3] m, ``r`` [N] aggregate
radii m, optional ``v`` [N,3] m/s and ``w`` [N,3] 1/s) and the walls listed in ``scene.walls``.

Optionally periodic (``scene.periodic``: ``{axes: [px, py, pz], lower: [3], length: [3],
shear_rate: null}``, docs/periodic.md): the box ``[lower, lower + length)`` along the periodic
axes, which must hold every centre; ``shear_rate`` (1/s) adds Lees-Edwards simple shear (flow x,
gradient z; needs x and z periodic). Gravity along a periodic axis is refused.

Uses: pair kernel, wall kernel (when walls are given), spin, hard-contact history.
Metrics (`warpdfc.scenes.base.final_state_metrics`): ``centroid_height``,
``final_kinetic_energy`` and ``energy_residual`` (the energy balance's bookkeeping residual) at
the end. ``error``: the larger relative error bar of the first two (docs/error-bars.md).
"""
from __future__ import annotations

import os
import zipfile

import numpy as np

from warpdfc.config.schema import REQUIRED, custom, group, make_error, num, vec3
from warpdfc.errors import InputError
from warpdfc.physics.material import MaterialParams
from warpdfc.physics.tolerances import SKIN_FRACTION
from warpdfc.scenes.base import Needs, Scene, SceneSetup, final_state_metrics
from warpdfc.walls.base import WallSpec
from warpdfc.walls.registry import check_walls


def _check_file(v, key):
    allowed = "must be the path of an existing .npz file"
    if not isinstance(v, str) or not v.lower().endswith(".npz"):
        raise make_error(key, v, allowed)
    if not os.path.isfile(v):
        raise make_error(key, v, allowed, f"{key}: got {v!r}; no such file; {allowed}")
    return os.path.abspath(v)


def load_npz(path: str) -> dict:
    """The particle arrays of `path`, checked; raises `InputError` naming the file."""
    key = "scene.file"
    if not os.path.isfile(path):
        raise InputError(key, path, "must be an existing .npz file")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: np.asarray(data[k]) for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(key, path, f"must be a readable .npz file ({exc})") from None
    for name in ("x", "r"):
        if name not in arrays:
            raise InputError(key, path, f"must contain array '{name}' (has: {', '.join(sorted(arrays)) or 'none'})")
    unknown = set(arrays) - {"x", "r", "v", "w"}
    if unknown:
        raise InputError(key, path, f"unknown arrays {sorted(unknown)}; allowed: x, r, v, w")
    x, r = arrays["x"], arrays["r"]
    if x.ndim != 2 or x.shape[1] != 3 or len(x) == 0:
        raise InputError(f"{key}:x", list(x.shape), "must have shape [N, 3] with N >= 1")
    if r.shape != (len(x),):
        raise InputError(f"{key}:r", list(r.shape), f"must have shape [{len(x)}] (one aggregate radius per particle)")
    for name in ("v", "w"):
        if name in arrays and arrays[name].shape != x.shape:
            raise InputError(f"{key}:{name}", list(arrays[name].shape), f"must have shape [{len(x)}, 3]")
    for name, a in arrays.items():
        if not np.issubdtype(a.dtype, np.number):
            raise InputError(f"{key}:{name}", str(a.dtype), "must be numeric")
        bad = ~np.isfinite(a.astype(float))
        if bad.any():
            first = np.argwhere(bad)[0].tolist()
            raise InputError(f"{key}:{name}", f"non-finite at index {first}", "all values must be finite numbers")
    if (r <= 0).any():
        k = int(np.argmax(r <= 0))
        raise InputError(f"{key}:r", float(r[k]), f"aggregate radii must be > 0 (particle {k})")
    return {k: a.astype(np.float64) for k, a in arrays.items()}


def _check_axes(v, key):
    if not isinstance(v, (list, tuple)) or len(v) != 3 or not all(isinstance(a, bool) for a in v) or not any(v):
        raise make_error(key, v, _AXES_ALLOWED)
    return list(v)


def _check_lengths(v, key):
    if (not isinstance(v, (list, tuple)) or len(v) != 3
            or not all(isinstance(c, (int, float)) and not isinstance(c, bool) and np.isfinite(c) and c > 0
                       for c in v)):
        raise make_error(key, v, _LENGTHS_ALLOWED)
    return [float(c) for c in v]


_AXES_ALLOWED = "must be a list of 3 booleans [x, y, z], at least one true"
_LENGTHS_ALLOWED = "must be a list of 3 positive finite lengths"
PERIODIC = group({
    "axes": custom(REQUIRED, _check_axes, _AXES_ALLOWED, "", "periodic axes"),
    "lower": vec3(REQUIRED, "m", "lower corner of the periodic box"),
    "length": custom(REQUIRED, _check_lengths, _LENGTHS_ALLOWED, "m", "edge lengths of the periodic box"),
    "shear_rate": num(None, "s-1", "Lees-Edwards shear rate d v_x / d z", null="no sliding images"),
}, "periodic box", "docs/periodic.md", off="no periodic axis")


def _check_periodic(cfg: dict, data: dict) -> None:
    box = cfg["scene"]["periodic"]
    axes, lower, length = box["axes"], np.asarray(box["lower"]), np.asarray(box["length"])
    if box["shear_rate"] is not None and not (axes[0] and axes[2]):
        raise InputError("scene.periodic.axes", axes, "must have x and z periodic with a shear_rate (Lees-Edwards: "
                         "flow along x, gradient along z)")
    gravity = cfg["solver"]["gravity"]
    for a in range(3):
        if axes[a] and gravity[a] != 0.0:
            raise InputError("solver.gravity", gravity, f"must have no component along the periodic axis "
                             f"{'xyz'[a]} (nothing holds the cell)")
    R = float(data["r"].max()) + MaterialParams.from_config(cfg["material"]).mortar_thickness
    shortest = 4.0 * R * (1.0 + SKIN_FRACTION)
    x = data["x"]
    for a in range(3):
        if not axes[a]:
            continue
        if length[a] <= shortest:
            raise InputError("scene.periodic.length", box["length"], f"must exceed {shortest:.4g} m along "
                             f"{'xyz'[a]}: two neighbour cells (4 (r + h) plus twice the skin)")
        outside = (x[:, a] < lower[a]) | (x[:, a] >= lower[a] + length[a])
        if outside.any():
            p = int(np.argmax(outside))
            raise InputError("scene.periodic", f"particle {p} at {x[p].round(6).tolist()}",
                             f"every centre must lie in the box [lower, lower + length) along {'xyz'[a]}")


def _walls(cfg: dict) -> list[WallSpec]:
    h = MaterialParams.from_config(cfg["material"]).mortar_thickness
    return [WallSpec.from_config(entry, h) for entry in cfg["scene"].get("walls", [])]


class ParticlesScene(Scene):
    kind = "particles"
    summary_metrics = ("centroid_height", "final_kinetic_energy")
    schema = {
        "file": custom(REQUIRED, _check_file, "must be the path of an existing .npz file", "",
                       "particle file", ".npz with x [N,3], r [N], optional v, w; a relative "
                       "path is relative to the config file's directory; resolved to absolute"),
        "walls": custom([], check_walls, "must be a list of walls", "", "walls"),
        "periodic": PERIODIC,
    }

    @classmethod
    def traits(cls, cfg: dict) -> dict:
        # the smallest aggregate radius of the file sets the stable step
        return {"walls": cls.step_walls(cfg), "spin": True,
                "aggregate_radius": float(load_npz(cfg["scene"]["file"])["r"].min())}

    @classmethod
    def step_walls(cls, cfg: dict) -> list[tuple[float, dict]]:
        h = MaterialParams.from_config(cfg["material"]).mortar_thickness
        return [(h if w.get("padding") is None else float(w["padding"]), dict(w.get("material") or {}))
                for w in cfg["scene"].get("walls") or []]

    @classmethod
    def particle_data(cls, cfg: dict) -> dict:
        return load_npz(cfg["scene"]["file"])

    @classmethod
    def imposed_speeds(cls, cfg: dict, data, mortar_thickness: float) -> list[tuple[str, float, str]]:
        v = np.linalg.norm(data["v"], axis=1) if "v" in data else np.zeros(len(data["r"]))
        if "w" in data:
            v = v + np.linalg.norm(data["w"], axis=1) * (data["r"] + mortar_thickness)
        return [("scene.file", float(v.max()), "particles")] if len(v) and v.max() > 0 else []

    @classmethod
    def config_walls(cls, cfg: dict, mortar_thickness):
        return [WallSpec.from_config(entry, mortar_thickness) for entry in cfg["scene"].get("walls") or []]

    @classmethod
    def check(cls, cfg: dict) -> None:
        data = load_npz(cfg["scene"]["file"])
        if cfg["scene"].get("periodic") is not None:
            _check_periodic(cfg, data)
        for k, wall in enumerate(_walls(cfg)):
            gap = wall.distance(data["x"]) - data["r"]
            if (gap < 0).any():
                p = int(np.argmin(gap))
                raise InputError(
                    f"scene.walls[{k}]",
                    f"particle {p} at {data['x'][p].round(6).tolist()}",
                    "no aggregate may overlap a wall core: the centre must be at least its aggregate radius "
                    f"r={data['r'][p]:.4g} m from the core surface (it is {gap[p] + data['r'][p]:.4g} m)",
                )

    @classmethod
    def build(cls, cfg: dict, rng: np.random.Generator) -> SceneSetup:
        data = load_npz(cfg["scene"]["file"])
        n = len(data["x"])
        mat = MaterialParams.from_config(cfg["material"])
        h = np.full(n, mat.mortar_thickness)
        walls = _walls(cfg)
        x = data["x"]
        R = data["r"] + h
        margin = 10 * R.max() + 1.0
        lo, hi = x.min(0) - margin, x.max(0) + margin
        box = cfg["scene"].get("periodic")
        periodic = {}
        if box is not None:
            lower, length = np.asarray(box["lower"], float), np.asarray(box["length"], float)
            axes = np.asarray(box["axes"], bool)
            lo, hi = np.where(axes, lower - length, lo), np.where(axes, lower + 2.0 * length, hi)  # wrapped
            periodic = dict(periodic=tuple(bool(a) for a in axes), box_lower=lower, box_length=length,
                            shear_rate=box["shear_rate"])
        return SceneSetup(
            x=x,
            aggregate_radius=data["r"],
            mortar_thickness=h,
            density=mat.density,
            v=data.get("v"),
            w=data.get("w"),
            walls=walls,
            needs=Needs(spin=True, orientation="q" in cfg["output"]["fields"], hard_contacts=True),
            bounds=(lo, hi),
            finish=final_state_metrics,
            **periodic,
        )
