"""Padded walls, host side (NumPy): `WallSpec`, the one description of a wall whatever its type
(its fields are what the device row needs), its signed distance (dispatched to its type,
`warpdfc.walls.registry`) and the rows the kernels read (`write_wall_rows`; the device side is
`warpdfc.walls.device`).

Padded walls: plane, cylinder, cone frustum and axis-aligned box, fixed or moving.

A wall is a core surface covered by padding of thickness ``p``. For each particle the wall gives
the distance ``L`` from the particle centre to the core surface and the unit normal ``e_N`` from
the particle towards the wall; `warpdfc.engine.kernels_contact` then applies the DFC law with the
wall's own zero-stress distance ``L0 = r + h/2 + p``.

A wall moves rigidly with a constant `velocity` (m/s); its position at time t is
``origin + velocity * t``. A scene that changes a wall's motion (a nozzle turning at the end of
a pass) calls `WallSpec.retarget` between chunks of steps.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from warpdfc.walls.registry import wall_type
from warpdfc.walls.shape import BOX_FACES, WallKind

__all__ = ["BOX_FACES", "WallKind", "WallSpec", "write_wall_rows"]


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
        kind = wall_type(entry["type"])
        pad = entry.get("padding")
        pad = mortar_thickness if pad is None else float(pad)
        return WallSpec(kind=kind.kind, padding=pad, velocity=np.asarray(entry.get("velocity", [0, 0, 0]), float),
                        material=dict(entry.get("material") or {}), **kind.fields(entry))

    def distance(self, x: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Signed distance (m) from points `x` (N, 3) to the core surface, positive on the
        particles' side; used for input checks and by scenes (NumPy, not a kernel)."""
        x = np.atleast_2d(np.asarray(x, float))
        o = self.position_at(t)
        d = x - o
        return wall_type(self.kind).distance(self, d)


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
