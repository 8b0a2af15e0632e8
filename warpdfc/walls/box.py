"""Wall type ``box``: axis-aligned, particles inside (each face a separate contact) or outside;
``open_top`` leaves out the face at ``hi[2]``."""
from __future__ import annotations

import numpy as np

from warpdfc.config.schema import REQUIRED, flag, make_error, vec3
from warpdfc.walls.shape import WallKind, WallType


class Box(WallType):
    name = "box"
    kind = WallKind.BOX
    schema = {
        "lo": vec3(REQUIRED, "m", "lower corner"),
        "hi": vec3(REQUIRED, "m", "upper corner"),
        "inside": flag(True, "particles inside"),
        "open_top": flag(False, "no lid", "true: the face at hi[2] is absent"),
    }

    @staticmethod
    def check(entry: dict, raw: dict, key: str) -> None:
        for i, axis in enumerate("xyz"):
            if entry["hi"][i] <= entry["lo"][i]:
                raise make_error(f"{key}.hi", raw["hi"],
                                 f"must be > {key}.lo in every component ({axis}: "
                                 f"{entry['hi'][i]:g} <= {entry['lo'][i]:g}) (m)")

    @staticmethod
    def fields(entry: dict) -> dict:
        lo, hi = np.asarray(entry["lo"], float), np.asarray(entry["hi"], float)
        return dict(origin=(lo + hi) / 2, half=(hi - lo) / 2, inside=bool(entry.get("inside", True)),
                    open_top=bool(entry.get("open_top", False)))

    @staticmethod
    def distance(wall, d: np.ndarray) -> np.ndarray:
        rel = np.abs(d) - np.asarray(wall.half, float)
        if wall.inside:
            faces = -rel
            if wall.open_top:
                faces[:, 2] = np.where(d[:, 2] > 0, np.inf, faces[:, 2])
            return faces.min(axis=1)
        outside = np.linalg.norm(np.maximum(rel, 0), axis=1)
        return np.where(rel.max(axis=1) > 0, outside, rel.max(axis=1))

    @staticmethod
    def mesh(wall: dict, o, lo, hi):
        c, h = o, wall["half"]
        p = c + np.array([[sx, sy, sz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)]) * h
        # corner index = ix + 2 iy + 4 iz; faces -x, +x, -y, +y, -z, +z, each wound outwards
        faces = [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]]
        if wall.get("open_top"):
            faces = faces[:5]
        return p, [("quad", np.array(faces))]
