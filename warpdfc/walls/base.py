"""Padded walls, host side (NumPy): the wall kinds, `WallSpec`, its signed distance and the rows
the kernels read (`write_wall_rows`; the device side is `warpdfc.walls.device`).

Padded walls: plane, cylinder, cone frustum and axis-aligned box, fixed or moving.

A wall is a core surface covered by padding of thickness ``p``. For each particle the wall gives
the distance ``L`` from the particle centre to the core surface and the unit normal ``e_N`` from
the particle towards the wall; `warpdfc.engine.kernels_contact` then applies the DFC law with the
wall's own zero-stress distance ``L0 = r + h/2 + p``.

A wall moves rigidly with a constant `velocity` (m/s); its position at time t is
``origin + velocity * t``. A scene that changes a wall's motion (a nozzle turning at the end of
a pass) calls `WallSpec.retarget` between chunks of steps.

A cylinder of finite length with ``inside=True`` is a thin-walled tube (a nozzle): the distance is
to the shell segment itself, so material on either side of it, or under its rims, is pushed off;
an infinite inside cylinder is the surface of a solid with a cylindrical hole.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np


class WallKind(enum.IntEnum):
    """The closed set of wall shapes."""

    PLANE = 0
    CYLINDER = 1
    CONE = 2
    BOX = 3


#: Faces of an inside box, each a separate contact (and history slot) with its own normal.
BOX_FACES = 6


@dataclass
class WallSpec:
    """Host-side description of a wall, made from a config entry or by a scene.

    `material` holds parameter overrides (``E_Nm``, ``tau0``, ...) on top of the mortar's.
    """

    kind: WallKind
    origin: np.ndarray
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius0: float = 0.0
    radius1: float = 0.0
    length: float = 0.0
    half: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inside: bool = True
    open_top: bool = False
    padding: float = 0.0
    material: dict = field(default_factory=dict)
    name: str = ""

    @property
    def n_contacts(self) -> int:
        """How many separate contacts one particle can have with this wall."""
        return BOX_FACES if (self.kind == WallKind.BOX and self.inside) else 1

    def position_at(self, t: float) -> np.ndarray:
        return np.asarray(self.origin, float) + np.asarray(self.velocity, float) * t

    def retarget(self, t: float, velocity) -> None:
        """From time `t` on, move with `velocity`, continuing from where the wall is at `t`."""
        here = self.position_at(t)
        self.velocity = np.asarray(velocity, float)
        self.origin = here - self.velocity * t

    @staticmethod
    def from_config(entry: dict, mortar_thickness: float) -> "WallSpec":
        """A wall from a validated ``scene.walls`` entry."""
        kind = WallKind[entry["type"].upper()]
        pad = entry.get("padding")
        pad = mortar_thickness if pad is None else float(pad)
        common = dict(kind=kind, padding=pad, velocity=np.asarray(entry.get("velocity", [0, 0, 0]), float),
                      material=dict(entry.get("material") or {}))
        if kind == WallKind.PLANE:
            n = np.asarray(entry["normal"], float)
            return WallSpec(origin=np.asarray(entry["point"], float), axis=n / np.linalg.norm(n), **common)
        if kind == WallKind.CYLINDER:
            a = np.asarray(entry.get("axis", [0, 0, 1]), float)
            return WallSpec(origin=np.asarray(entry["point"], float), axis=a / np.linalg.norm(a),
                            radius0=float(entry["radius"]), length=float(entry.get("length") or 0.0),
                            inside=bool(entry.get("inside", True)), **common)
        if kind == WallKind.CONE:
            a = np.asarray(entry.get("axis", [0, 0, 1]), float)
            return WallSpec(origin=np.asarray(entry["point"], float), axis=a / np.linalg.norm(a),
                            radius0=float(entry["radius_bottom"]), radius1=float(entry["radius_top"]),
                            length=float(entry["height"]), inside=bool(entry.get("inside", True)), **common)
        lo, hi = np.asarray(entry["lo"], float), np.asarray(entry["hi"], float)
        return WallSpec(origin=(lo + hi) / 2, half=(hi - lo) / 2, inside=bool(entry.get("inside", True)),
                        open_top=bool(entry.get("open_top", False)), **common)

    def distance(self, x: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Signed distance (m) from points `x` (N, 3) to the core surface, positive on the
        particles' side; used for input checks and by scenes (NumPy, not a kernel)."""
        x = np.atleast_2d(np.asarray(x, float))
        o = self.position_at(t)
        d = x - o
        a = np.asarray(self.axis, float)
        if self.kind == WallKind.PLANE:
            return d @ a
        if self.kind in (WallKind.CYLINDER, WallKind.CONE):
            s = d @ a
            rho = np.linalg.norm(d - np.outer(s, a), axis=1)
            if self.kind == WallKind.CYLINDER and self.inside and self.length > 0:
                # a finite inside cylinder is a thin tube: unsigned distance to its shell
                return np.hypot(np.clip(s, 0.0, self.length) - s, self.radius0 - rho)
            if self.kind == WallKind.CYLINDER:
                gap = self.radius0 - rho
            else:
                # distance to the generator segment in the (s, rho) half-plane
                A = np.array([0.0, self.radius0])
                B = np.array([self.length, self.radius1])
                P = np.stack([s, rho], 1)
                tt = np.clip(((P - A) @ (B - A)) / np.dot(B - A, B - A), 0, 1)
                C = A + tt[:, None] * (B - A)
                dist = np.linalg.norm(P - C, axis=1)
                r_at = self.radius0 + (self.radius1 - self.radius0) * np.clip(s / self.length, 0, 1)
                gap = np.where(rho <= r_at, dist, -dist)
            return gap if self.inside else -gap
        rel = np.abs(d) - np.asarray(self.half, float)
        if self.inside:
            faces = -rel
            if self.open_top:
                faces[:, 2] = np.where(d[:, 2] > 0, np.inf, faces[:, 2])
            return faces.min(axis=1)
        outside = np.linalg.norm(np.maximum(rel, 0), axis=1)
        return np.where(rel.max(axis=1) > 0, outside, rel.max(axis=1))


#: The fields of a `Wall` row taken from its `WallSpec`, each with the getter that reads it.
_ROW_FIELDS = (("kind", lambda w: int(w.kind)), ("origin", lambda w: w.origin), ("axis", lambda w: w.axis),
               ("velocity", lambda w: w.velocity), ("radius0", lambda w: w.radius0), ("radius1", lambda w: w.radius1),
               ("length", lambda w: w.length), ("half", lambda w: w.half), ("inside", lambda w: int(w.inside)),
               ("open_top", lambda w: int(w.open_top)), ("padding", lambda w: w.padding))


def write_wall_rows(rows: np.ndarray, specs_by_world: list, worlds, walls_per_world: int) -> None:
    """Fill the `Wall` rows (a NumPy view of a `Wall` array, (W * walls_per_world,)) of
    `worlds` from their `WallSpec` lists, field by field for all those rows at once (a scene
    that moves its walls at every event rewrites them for many worlds); each wall's material
    is its index + 1 in the world's materials, its slot the first of its contacts."""
    idx, material, slot, specs = [], [], [], []
    for k in worlds:
        first = 0
        for j, spec in enumerate(specs_by_world[k]):
            idx.append(k * walls_per_world + j)
            material.append(j + 1)
            slot.append(first)
            specs.append(spec)
            first += spec.n_contacts
    if not specs:
        return
    for name, get in _ROW_FIELDS:
        rows[name][idx] = np.array([get(spec) for spec in specs], dtype=rows.dtype[name].base)
    rows["material"][idx] = material
    rows["slot"][idx] = slot
