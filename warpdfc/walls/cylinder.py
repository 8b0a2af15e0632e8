"""Wall type ``cylinder``. Infinite (``length`` null) with particles inside: the surface of a solid
with a cylindrical hole; finite and inside: a thin-walled tube (a nozzle), the distance is to the
shell segment itself, so material on either side of it, or under its rims, is pushed off."""
from __future__ import annotations

import numpy as np

from warpdfc.config.schema import REQUIRED, flag, num, vec3
from warpdfc.walls.shape import AXIS_KEY, WallKind, WallType, axial_radial, corners, revolved_mesh


class Cylinder(WallType):
    name = "cylinder"
    kind = WallKind.CYLINDER
    schema = {
        "point": vec3(REQUIRED, "m", "a point on the axis",
                      doc="with a finite length, the centre of the end it extends from along "
                          "+axis"),
        "axis": AXIS_KEY,
        "radius": num(REQUIRED, "m", "cylinder radius", gt=0),
        "inside": flag(True, "particles inside", "true: particles are inside the surface"),
        "length": num(None, "m", "cylinder length", gt=0, null="infinite"),
    }

    @staticmethod
    def fields(entry: dict) -> dict:
        a = np.asarray(entry.get("axis", [0, 0, 1]), float)
        return dict(origin=np.asarray(entry["point"], float), axis=a / np.linalg.norm(a),
                    radius0=float(entry["radius"]), length=float(entry.get("length") or 0.0),
                    inside=bool(entry.get("inside", True)))

    @staticmethod
    def distance(wall, d: np.ndarray) -> np.ndarray:
        s, rho = axial_radial(d, np.asarray(wall.axis, float))
        if wall.inside and wall.length > 0:
            # a finite inside cylinder is a thin tube: unsigned distance to its shell
            return np.hypot(np.clip(s, 0.0, wall.length) - s, wall.radius0 - rho)
        gap = wall.radius0 - rho
        return gap if wall.inside else -gap

    @staticmethod
    def mesh(wall: dict, o, lo, hi):
        a = wall["axis"]
        s = (corners(lo, hi) - o) @ a
        s0, s1 = (0.0, wall["length"]) if wall["length"] > 0 else (float(s.min()), float(s.max()))
        return revolved_mesh(o, a, s0, s1, wall["radius0"], wall["radius0"])
