"""Padded walls: plane, cylinder, cone frustum and axis-aligned box, fixed or moving.

A wall is a core surface covered by padding of thickness ``p``. For each particle the wall gives
the distance ``L`` from the particle centre to the core surface and the unit normal ``e_N`` from
the particle towards the wall; `warpdfc.kernels_contact` then applies the DFC law with the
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
import warp as wp


class WallKind(enum.IntEnum):
    """The closed set of wall shapes."""

    PLANE = 0
    CYLINDER = 1
    CONE = 2
    BOX = 3


#: Faces of an inside box, each a separate contact (and history slot) with its own normal.
BOX_FACES = 6


@wp.struct
class Wall:
    """One wall as the kernels see it (all lengths m, velocities m/s).

    Attributes:
        kind: a `WallKind` value.
        origin: plane point / axis point (cylinder) / base centre (cone) / box centre, at t = 0.
        axis: plane normal (towards the particles) / cylinder and cone axis, unit.
        velocity: rigid translation velocity.
        radius0: cylinder radius, or cone radius at the base.
        radius1: cone radius at the top.
        length: cylinder length along the axis from `origin` (<= 0: infinite) / cone height.
        half: box half extents.
        inside: 1 when particles are inside (cylinder, cone, box), 0 outside.
        open_top: 1 when an inside box has no +z face.
        padding: padding thickness p.
        material: index of the wall's material in its world's row of materials.
        slot: first index of this wall's contacts in a particle's wall-history row.
    """

    kind: wp.int32
    origin: wp.vec3d
    axis: wp.vec3f
    velocity: wp.vec3f
    radius0: wp.float32
    radius1: wp.float32
    length: wp.float32
    half: wp.vec3f
    inside: wp.int32
    open_top: wp.int32
    padding: wp.float32
    material: wp.int32
    slot: wp.int32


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


# --------------------------------------------------------------------------- kernel geometry


@wp.func
def _any_perpendicular(a: wp.vec3f) -> wp.vec3f:
    if wp.abs(a[0]) < 0.9:
        return wp.normalize(wp.cross(a, wp.vec3f(1.0, 0.0, 0.0)))
    return wp.normalize(wp.cross(a, wp.vec3f(0.0, 1.0, 0.0)))


@wp.func
def _axial_radial(d: wp.vec3f, a: wp.vec3f):
    """Axial coordinate, distance from the axis and unit radial direction of offset `d` from a
    point on an axis `a` (any perpendicular on the axis itself)."""
    s = wp.dot(d, a)
    radial = d - s * a
    rho = wp.length(radial)
    u = _any_perpendicular(a)
    if rho > 0.0:
        u = radial / rho
    return s, rho, u


@wp.func
def wall_contact(wall: Wall, face: wp.int32, x: wp.vec3d, t: wp.float64):
    """Distance ``L`` (m) from point `x` to the wall's core surface (contact `face` of the
    wall, 0 except for the faces of an inside box) and the unit normal from the point to the
    wall. Returns (L, e_N, valid); `valid` is False where this contact does not exist (an open
    box top, beyond the ends of a finite cylinder)."""
    o = wall.origin + wp.vec3d(wall.velocity) * t
    d = wp.vec3f(x - o)  # relative position: small, float32 is enough
    a = wall.axis
    L = float(0.0)
    e_N = wp.vec3f(0.0)
    valid = True
    if wall.kind == 0:  # plane: particles on the side `axis` points to
        L = wp.dot(d, a)
        e_N = -a
    elif wall.kind == 1:  # cylinder
        s, rho, u = _axial_radial(d, a)
        if wall.inside == 1 and wall.length > 0.0:
            # finite inside cylinder = thin-walled tube (a nozzle), padded on both faces and
            # round its rims: distance to the shell segment s in [0, length] at radius0, so that
            # material outside the tube or under its rim is pushed off, never pulled through
            c2 = wp.vec2f(wp.clamp(s, 0.0, wall.length) - s, wall.radius0 - rho)  # to the shell
            L = wp.length(c2)
            e_N = u
            if L > 0.0:
                e_N = (c2[0] * a + c2[1] * u) / L
        elif wall.inside == 1:
            L = wall.radius0 - rho
            e_N = u
        else:
            L = rho - wall.radius0
            e_N = -u
            if wall.length > 0.0:
                if s < 0.0 or s > wall.length:
                    valid = False
    elif wall.kind == 2:  # cone frustum, closest point on the generator in the (s, rho) plane
        s, rho, u = _axial_radial(d, a)
        gen = wp.vec2f(wall.length, wall.radius1 - wall.radius0)
        p = wp.vec2f(s, rho - wall.radius0)
        tt = wp.clamp(wp.dot(p, gen) / wp.dot(gen, gen), 0.0, 1.0)
        c = tt * gen - p  # from the point to the closest point of the generator
        dist = wp.length(c)
        r_at = wall.radius0 + (wall.radius1 - wall.radius0) * wp.clamp(s / wall.length, 0.0, 1.0)
        inside_cone = rho <= r_at
        dir2 = wp.vec2f(0.0, 1.0)
        if dist > 0.0:
            dir2 = c / dist
        if inside_cone:
            L = dist
        else:
            L = -dist
            dir2 = -dir2
        e_N = dir2[0] * a + dir2[1] * u
        if wall.inside == 0:
            L = -L
            e_N = -e_N
        # the frustum is an open shell: where the closest point is a rim (beyond either end) the
        # side is undefined, and a point outside below a lifted cone would read as deep behind
        # the wall; no contact there, as beyond the ends of a finite cylinder
        if tt <= 0.0 or tt >= 1.0:
            valid = False
    else:  # axis-aligned box
        h = wall.half
        if wall.inside == 1:
            # face 2k: the -k face, face 2k+1: the +k face; selects rather than a vector indexed
            # by a run-time axis, which the CPU compiler keeps in memory (a store-forwarding stall)
            sign = wp.where((face & 1) == 0, -1.0, 1.0)
            ax = face >> 1
            L = wp.where(ax == 0, h[0] - sign * d[0], wp.where(ax == 1, h[1] - sign * d[1], h[2] - sign * d[2]))
            e_N = wp.vec3f(wp.where(ax == 0, sign, 0.0), wp.where(ax == 1, sign, 0.0), wp.where(ax == 2, sign, 0.0))
            if wall.open_top == 1 and face == 5:
                valid = False
        else:
            q = wp.vec3f(wp.clamp(d[0], -h[0], h[0]), wp.clamp(d[1], -h[1], h[1]), wp.clamp(d[2], -h[2], h[2]))
            to_box = q - d
            dist_box = wp.length(to_box)
            if dist_box > 0.0:
                L = dist_box
                e_N = to_box / dist_box
            else:  # centre inside the solid box: push out through the nearest face
                best = float(1.0e30)
                for k in range(3):
                    gap_lo = d[k] + h[k]
                    gap_hi = h[k] - d[k]
                    if gap_lo < best:
                        best = gap_lo
                        e_N = wp.vec3f(0.0)
                        e_N[k] = 1.0
                    if gap_hi < best:
                        best = gap_hi
                        e_N = wp.vec3f(0.0)
                        e_N[k] = -1.0
                L = -best
    return L, e_N, valid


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
