"""Walls on the device: the `Wall` row the kernels read and `wall_contact`, the distance and
normal from a particle centre to a wall's core surface, dispatched on the named wall kinds.
The host side (kinds, `WallSpec`, NumPy distances) is `warpdfc.walls.base`."""
from __future__ import annotations

import warp as wp

from warpdfc.walls.base import WallKind

#: The wall kinds as kernel constants (the kernels dispatch on these names, not on numbers).
PLANE = wp.constant(int(WallKind.PLANE))
CYLINDER = wp.constant(int(WallKind.CYLINDER))
CONE = wp.constant(int(WallKind.CONE))
BOX = wp.constant(int(WallKind.BOX))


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
    if wall.kind == PLANE:  # plane: particles on the side `axis` points to
        L = wp.dot(d, a)
        e_N = -a
    elif wall.kind == CYLINDER:  # cylinder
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
    elif wall.kind == CONE:  # cone frustum, closest point on the generator in the (s, rho) plane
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
