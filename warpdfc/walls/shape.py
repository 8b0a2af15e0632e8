"""What every wall type is: its `WallKind` number (the device row's ``kind``) and the `WallType`
interface each type's module implements (config keys, the `WallSpec` fields of a config entry,
NumPy signed distance, export mesh), with the mesh helpers the round types share. No Warp."""
from __future__ import annotations

import enum
import math
from typing import ClassVar

import numpy as np

from warpdfc.config.schema import Spec, vec3


class WallKind(enum.IntEnum):
    """The closed set of wall shapes (the device side branches on each by name)."""

    PLANE = 0
    CYLINDER = 1
    CONE = 2
    BOX = 3


#: Faces of an inside box, each a separate contact (and history slot) with its own normal.
BOX_FACES = 6
#: Facets around a cylinder or cone in an exported mesh.
SEGMENTS = 64


class WallType:
    """One wall type: a module per type (`warpdfc.walls.plane`, ...) defines a subclass and
    `warpdfc.walls.registry` lists it.

    Attributes:
        name: the config's ``type`` (``"plane"``).
        kind: its `WallKind`.
        schema: its own config keys (the common ones, ``type``, ``padding``, ``velocity`` and
            ``material``, are `warpdfc.walls.registry.WALL_COMMON`).
    """

    name: ClassVar[str]
    kind: ClassVar[WallKind]
    schema: ClassVar[dict[str, Spec]]

    @staticmethod
    def check(entry: dict, raw: dict, key: str) -> None:
        """Checks across this type's keys of a schema-checked `entry` (`raw`: as given; `key`:
        its dotted name); raises `InputError`."""

    @staticmethod
    def fields(entry: dict) -> dict:
        """The `WallSpec` fields (origin, axis, radii, length, half, inside, open_top) of a
        validated config entry, lengths in m."""
        raise NotImplementedError

    @staticmethod
    def distance(wall, d: np.ndarray) -> np.ndarray:
        """Signed distance (m) to the core surface of `wall` (a `WallSpec`) from points at `d`
        (N, 3) relative to its origin, positive on the particles' side."""
        raise NotImplementedError

    @staticmethod
    def mesh(wall: dict, o: np.ndarray, lo: np.ndarray, hi: np.ndarray):
        """Surface of `wall` (an export dict: ``type``, ``axis``, ``radius0``, ...) with its origin
        at `o`: (points (P, 3), [(cell type, connectivity)]). `lo`, `hi`: the box that unbounded
        surfaces are cut to."""
        raise NotImplementedError


def unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def basis(a: np.ndarray):
    """Two unit vectors that make a right-handed frame with unit vector `a`."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(a, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(a, u)


def corners(lo, hi) -> np.ndarray:
    """The 8 corners of the axis-aligned box `lo`, `hi`."""
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def axial_radial(d: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axial coordinate s and distance rho from the axis `a` of points at `d` from the origin."""
    s = d @ a
    return s, np.linalg.norm(d - np.outer(s, a), axis=1)


def revolved_mesh(o: np.ndarray, a: np.ndarray, s0: float, s1: float, r0: float, r1: float):
    """A frustum's side around axis `a` through `o`, radius r0 at s0 and r1 at s1, as triangles."""
    u, w = basis(a)
    phi = np.linspace(0.0, 2 * math.pi, SEGMENTS, endpoint=False)
    ring = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w
    p = np.concatenate([o + s0 * a + r0 * ring, o + s1 * a + r1 * ring])
    k = np.arange(SEGMENTS)
    k1 = (k + 1) % SEGMENTS
    tris = np.concatenate([np.stack([k, k1, SEGMENTS + k1], 1), np.stack([k, SEGMENTS + k1, SEGMENTS + k], 1)])
    return p, [("triangle", tris)]


#: The ``axis`` key of the round wall types.
AXIS_KEY = vec3([0.0, 0.0, 1.0], "1", "axis direction", nonzero=True, normalise=True, doc="normalised on load")
