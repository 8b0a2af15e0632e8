"""Wall type ``plane``: particles on the side its normal points to."""
from __future__ import annotations

import numpy as np

from warpdfc.config.schema import REQUIRED, vec3
from warpdfc.walls.shape import WallKind, WallType, basis, corners


class Plane(WallType):
    name = "plane"
    kind = WallKind.PLANE
    schema = {
        "point": vec3(REQUIRED, "m", "a point on the plane"),
        "normal": vec3(REQUIRED, "1", "plane normal", nonzero=True, normalise=True,
                       doc="points to the particle side; normalised on load"),
    }

    @staticmethod
    def fields(entry: dict) -> dict:
        n = np.asarray(entry["normal"], float)
        return dict(origin=np.asarray(entry["point"], float), axis=n / np.linalg.norm(n))

    @staticmethod
    def distance(wall, d: np.ndarray) -> np.ndarray:
        return d @ np.asarray(wall.axis, float)

    @staticmethod
    def mesh(wall: dict, o, lo, hi):
        a = wall["axis"]
        u, w = basis(a)
        rel = corners(lo, hi) - o
        cu, cw = rel @ u, rel @ w
        p = np.array([o + su * u + sw * w for su, sw in
                      ((cu.min(), cw.min()), (cu.max(), cw.min()), (cu.max(), cw.max()), (cu.min(), cw.max()))])
        return p, [("quad", np.array([[0, 1, 2, 3]]))]
