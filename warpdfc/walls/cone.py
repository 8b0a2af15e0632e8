"""Wall type ``cone``: a frustum, radius ``radius_bottom`` at its base point and ``radius_top``
one ``height`` along its axis."""
from __future__ import annotations

import numpy as np

from warpdfc.config.schema import REQUIRED, flag, make_error, num, vec3
from warpdfc.walls.shape import AXIS_KEY, WallKind, WallType, axial_radial, revolved_mesh


class Cone(WallType):
    name = "cone"
    kind = WallKind.CONE
    schema = {
        "point": vec3(REQUIRED, "m", "centre of the base", doc="radius_bottom is at point, "
                      "radius_top at point + height * axis"),
        "axis": AXIS_KEY,
        "radius_bottom": num(REQUIRED, "m", "radius at the base", ge=0),
        "radius_top": num(REQUIRED, "m", "radius at the top", ge=0),
        "height": num(REQUIRED, "m", "cone height", gt=0),
        "inside": flag(True, "particles inside"),
    }

    @staticmethod
    def check(entry: dict, raw: dict, key: str) -> None:
        if entry["radius_bottom"] == 0.0 and entry["radius_top"] == 0.0:
            raise make_error(f"{key}.radius_top", raw["radius_top"],
                             "radius_bottom and radius_top must not both be 0 (m)")

    @staticmethod
    def fields(entry: dict) -> dict:
        a = np.asarray(entry.get("axis", [0, 0, 1]), float)
        return dict(origin=np.asarray(entry["point"], float), axis=a / np.linalg.norm(a),
                    radius0=float(entry["radius_bottom"]), radius1=float(entry["radius_top"]),
                    length=float(entry["height"]), inside=bool(entry.get("inside", True)))

    @staticmethod
    def distance(wall, d: np.ndarray) -> np.ndarray:
        s, rho = axial_radial(d, np.asarray(wall.axis, float))
        # distance to the generator segment in the (s, rho) half-plane
        A = np.array([0.0, wall.radius0])
        B = np.array([wall.length, wall.radius1])
        P = np.stack([s, rho], 1)
        tt = np.clip(((P - A) @ (B - A)) / np.dot(B - A, B - A), 0, 1)
        C = A + tt[:, None] * (B - A)
        dist = np.linalg.norm(P - C, axis=1)
        r_at = wall.radius0 + (wall.radius1 - wall.radius0) * np.clip(s / wall.length, 0, 1)
        gap = np.where(rho <= r_at, dist, -dist)
        return gap if wall.inside else -gap

    @staticmethod
    def mesh(wall: dict, o, lo, hi):
        # radius0 at the base (s = 0), radius1 at s = length
        return revolved_mesh(o, wall["axis"], 0.0, wall["length"], wall["radius0"], wall["radius1"])
