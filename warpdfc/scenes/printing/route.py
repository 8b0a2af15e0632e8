"""A print along a toolpath (``scene.path`` or ``scene.gcode``): the `Toolpath` the nozzle follows
(`followed_path`), the flow it carries (`Flow`: the volume extruded by time t and its inverse) and
the nozzle's plan sampled from it (`PathPlan`: the tip, the velocity it is given at each stop, the
layers from Z and the measuring stations). docs/toolpaths.md has the rules. SI.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from warpdfc.errors import InputError
from warpdfc.toolpath.gcode import read_gcode
from warpdfc.toolpath.path import Arc, Toolpath

#: Between two stops on an arc the nozzle moves along the chord; the stops are close enough that
#: the chord's sagitta ``(V dt)^2 / (8 R)`` stays within this fraction of the nozzle's padding (the
#: range of the wall's contact forces), so the material sees the arc, not a polygon.
ARC_SAGITTA = 0.01


def path_key(sc: dict) -> str | None:
    """The key the toolpath comes from (``scene.path`` or ``scene.gcode``), None without one."""
    return "scene.path" if sc.get("path") is not None else "scene.gcode" if sc.get("gcode") is not None else None


def read_path(sc: dict) -> Toolpath:
    """The toolpath as written: ``scene.path`` (entries without a speed at ``nozzle_speed``, from
    the origin) or the G-code file ``scene.gcode`` (moves before the first F at ``nozzle_speed``;
    E values through ``scene.e_volume``). Raises `InputError`."""
    speed = float(sc["nozzle_speed"])
    if sc.get("path") is not None:
        return Toolpath.from_config(sc["path"], {"speed": speed})
    return read_gcode(sc["gcode"], e_volume=sc.get("e_volume"), default_speed=speed)


def followed_path(sc: dict) -> Toolpath:
    """The part of the toolpath the print simulates: from the start of its first extruding
    segment (homing and the travel to the first layer are skipped: time 0 is the first
    extrusion) to its end. Raises `InputError` for a path that extrudes nothing."""
    key = path_key(sc)
    path = read_path(sc)
    first = next((k for k, s in enumerate(path.segments) if s.extrudes), None)
    if first is None:
        raise InputError(key, sc["path"] if key == "scene.path" else sc["gcode"],
                         "a path with at least one extruding move (G1/G2/G3, or an entry with extrude: true)")
    return Toolpath(path.segments[first:], path.layer_tolerance) if first else path


class Flow:
    """The volume out of the nozzle along a path: ``rate(t)`` (m3/s), ``volume(t)`` (m3 since
    t = 0), `time_of_volume` (its inverse, the first time it is reached) and `total` (m3)."""

    def __init__(self, path: Toolpath, pump_rate: float):
        self.path = path
        self.rates = path.segment_rates(pump_rate)
        self.carried = np.concatenate([[0.0], np.cumsum(self.rates * np.diff(path.times))])
        self.total = float(self.carried[-1])

    def rate(self, t: float) -> float:
        return float(self.rates[self.path.segment_at(t)]) if 0.0 <= t < self.path.duration else 0.0

    def volume(self, t: float) -> float:
        k = int(self.path.segment_at(t))
        start = self.path.times[k]
        span = self.path.times[k + 1] - start
        return float(self.carried[k] + self.rates[k] * min(max(t - start, 0.0), span))

    def time_of_volume(self, v: float) -> float:
        """The first time (s) the volume out reaches `v` (m3, 0 <= v <= total)."""
        k = int(np.searchsorted(self.carried, v, side="left")) - 1  # carried[k] < v <= carried[k + 1]
        if k < 0:
            return 0.0
        k = min(k, len(self.rates) - 1)
        return float(self.path.times[k] + (v - self.carried[k]) / self.rates[k])


@dataclass
class PathSegment:
    """What the scene reads of the path at a time: whether it extrudes, its layer, the segment's index."""

    extruding: bool
    layer: int
    index: int


@dataclass
class Station:
    """A measuring station: on the first layer's extruded path at `point` (x, y; m), the path's
    unit `tangent` there, and its arc length `s` (m) along that layer's extrusion."""

    point: np.ndarray
    tangent: np.ndarray
    s: float


class PathPlan:
    """The nozzle's plan along a `Toolpath`: the same questions as `plan.Plan` (`at`, `boundaries`)
    answered from the path, and the layers' and stations' times.

    Args:
        path: the followed path (`followed_path`).
        padding: the nozzle's padding, m (the arc stops keep the sagitta within `ARC_SAGITTA` of it).
        stations, margin: the number of stations and how far (m) they keep from the ends of the
            first layer's extruding segments (one nozzle diameter, as the straight print's).
    """

    def __init__(self, path: Toolpath, padding: float, stations: int, margin: float):
        self.path = path
        times = [path.times[:-1]]
        for k, seg in enumerate(path.segments):
            if isinstance(seg, Arc):
                interval = math.sqrt(8.0 * seg.radius * ARC_SAGITTA * padding) / seg.speed
                n = max(1, math.ceil(seg.duration / interval))
                times.append(path.times[k] + seg.duration * np.arange(1, n) / n)
        times.append(path.times[-1:])
        #: the stops the nozzle is retargeted at, s: segment starts, the arcs' sample times, the end
        self.stops = np.unique(np.concatenate(times))
        extruding = np.array([s.extrudes for s in path.segments])
        layer = path.segment_layer
        n_layers = len(path.layers)
        #: per layer: when its first extruding segment starts and its last one ends, s
        self.layer_start = np.array([path.times[np.flatnonzero(extruding & (layer == k))[0]] for k in range(n_layers)])
        self.layer_end = np.array([path.times[np.flatnonzero(extruding & (layer == k))[-1] + 1]
                                   for k in range(n_layers)])
        self.stations, self.slab, self.middle = _stations(path, stations, margin)
        #: the first layer's corners: where two of its extruding moves meet at an angle; tangent the
        #: bisector of the two directions, `s` the angle turned (rad)
        self.corners = _corners(path)

    # -- the questions `plan.Plan` answers ---------------------------------------------------
    def at(self, t: float, reach: float = 0.0):
        """Tip position (m), the velocity the nozzle is given at this stop (m/s) and the path's
        `PathSegment` at time t; a segment that starts within `reach` after t counts as begun.
        On an arc the velocity is the chord's to the next stop (so the tip reaches the arc's point
        there), elsewhere the segment's own."""
        path = self.path
        k = int(path.segment_at(t + reach))
        tip = path.position(t)
        if isinstance(path.segments[k], Arc) and t + reach < path.duration:
            nxt = self.stops[np.searchsorted(self.stops, t + reach, side="right")]
            vel = (path.position(nxt) - tip) / (nxt - t)
        else:
            vel = path.velocity(max(t, float(path.times[k])))
        moving = t + reach < path.duration
        return tip, vel, PathSegment(bool(moving and path.segments[k].extrudes), int(path.segment_layer[k]), k)

    @property
    def boundaries(self) -> list[float]:
        return self.stops.tolist()

    @property
    def extrusion_end(self) -> float:
        """End of the last extruding segment, s."""
        return float(self.layer_end[-1])

    def station_times(self, speed_floor: float) -> np.ndarray:
        """(layers, stations): the time the nozzle passes nearest each station in each layer
        (NaN where the layer does not come within a nozzle's reach of it) plus the time to move
        half a slab and one margin on (the straight print's "passed by one diameter"); moves
        slower than `speed_floor` (m/s) count at it."""
        times, _ = self._nearest([st.point for st in self.stations])
        speed = np.maximum(np.linalg.norm(self.path.velocity(np.nan_to_num(times)), axis=-1), speed_floor)
        return times + (0.5 * self.slab + self.middle) / speed

    def passes(self, points, reach: float) -> np.ndarray:
        """(layers, points) bool: whether each layer's extrusion comes within `reach` (m) of each
        point (x, y; m)."""
        return self._nearest(points)[1] <= reach

    def _nearest(self, points) -> tuple[np.ndarray, np.ndarray]:
        """(layers, points): the time of each layer's extrusion nearest each point, NaN farther than
        a slab and one margin, and that distance (m); the path sampled every tenth of a slab."""
        path = self.path
        times = np.full((len(path.layers), len(points)), np.nan)
        distance = np.full_like(times, np.inf)
        for k in range(len(path.layers)):
            n = max(2, int(math.ceil(path.length / (0.1 * self.slab))) + 1)
            ts = np.linspace(self.layer_start[k], self.layer_end[k], n)
            xy = path.position(ts)[:, :2]
            for j, point in enumerate(points):
                d = np.hypot(*(xy - point).T)
                i = int(np.argmin(d))
                distance[k, j] = d[i]
                if d[i] <= self.slab + self.middle:
                    times[k, j] = ts[i]
        return times, distance


def _stations(path: Toolpath, count: int, margin: float):
    """`count` stations at the centres of equal slabs tiling the middles of the first layer's
    extruding segments (each without `margin` at both ends), and the slab thickness (m)."""
    def flat_length(seg):  # along the bed: a rise or a steep ramp holds no station
        return seg.length if isinstance(seg, Arc) else math.dist(seg.start[:2], seg.end[:2])

    layer0 = [k for k in path.layers[0].segments if path.segments[k].extrudes]
    spans = [(k, margin, path.segments[k].length - margin) for k in layer0
             if flat_length(path.segments[k]) > 2 * margin]
    total = sum(hi - lo for _, lo, hi in spans)
    if total <= 0:
        return [], 0.0, margin
    slab = total / count
    stations = []
    for j in range(count):
        target, offset = (j + 0.5) * slab, 0.0
        for k, lo, hi in spans:
            if target <= offset + (hi - lo) or k == spans[-1][0]:
                along = lo + target - offset
                seg = path.segments[k]
                t = path.times[k] + along / seg.speed
                p, v = path.position(t), path.velocity(t)
                stations.append(Station(p[:2], v[:2] / np.linalg.norm(v[:2]), along))
                break
            offset += hi - lo
    return stations, min(slab, margin), margin


#: Two extruding moves whose directions differ by more than this (rad) at their junction make a corner.
CORNER_ANGLE = math.radians(10.0)


def _corners(path: Toolpath) -> list[Station]:
    """The corners of the first layer's extrusion: junctions of two extruding segments whose
    directions along the bed turn by more than `CORNER_ANGLE`, as `Station` frames at the corner
    point, tangent along the bisector of the two directions, ``s`` the angle turned (rad)."""
    layer0 = [k for k in path.layers[0].segments if path.segments[k].extrudes]
    out = []
    for k in layer0:
        if k + 1 not in layer0:
            continue
        t = path.times[k + 1]
        before = path.velocity(np.nextafter(t, -np.inf))[:2]  # at the end of segment k
        after = path.velocity(t)[:2]
        if np.linalg.norm(before) == 0 or np.linalg.norm(after) == 0:
            continue
        u_in, u_out = before / np.linalg.norm(before), after / np.linalg.norm(after)
        turn = math.acos(float(np.clip(u_in @ u_out, -1.0, 1.0)))
        if CORNER_ANGLE < turn < math.pi - CORNER_ANGLE:  # a reversal has no bisector across the strand
            bisector = (u_in + u_out) / np.linalg.norm(u_in + u_out)
            out.append(Station(path.position(t)[:2], bisector, turn))
    return out
