"""The path model: a `Toolpath` of `Line`, `Arc` and `Dwell` segments in metres and seconds.

The nozzle moves along each segment at the segment's constant `speed`: corners are taken at the
path's speed, so the velocity jumps at a corner (no acceleration, no smoothing). Sampling is exact
on lines, arcs and helical arcs, and vectorised over an array of times.

Layers follow from Z: an extruding segment that starts at a Z other than the current layer's (by
more than `layer_tolerance`) opens a new layer; a segment that does not extrude belongs to the layer
of the next extruding segment (the move up to a layer belongs to that layer), or to the last layer
when no extrusion follows. docs/toolpaths.md has the rules and the config schema.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from warpdfc.errors import InputError

#: Two points closer than this (m) are one point: where a segment starts against where the last one ended.
POINT_TOLERANCE = 1e-9
#: Z levels closer than this (m) are one layer, unless the `Toolpath` is given another tolerance.
LAYER_TOLERANCE = 1e-6
TWO_PI = 2.0 * math.pi


def _point(values) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return (x, y, z)


@dataclass(frozen=True)
class Line:
    """A straight move from `start` to `end` (m) at `speed` (m/s).

    `extrudes`: whether material flows; `volume` (m3): the volume laid over the segment when the
    input gives it (G-code E values), else None (the scene's pump rate sets the flow).
    `source`: where it came from (``file.gcode:12``, ``scene.path[3]``), for messages.
    """

    start: tuple[float, float, float]
    end: tuple[float, float, float]
    speed: float
    extrudes: bool = False
    volume: float | None = None
    source: str = ""

    def __post_init__(self):
        object.__setattr__(self, "start", _point(self.start))
        object.__setattr__(self, "end", _point(self.end))
        if not self.speed > 0:
            raise ValueError(f"{self.source or 'line'}: speed must be > 0 m/s, got {self.speed}")
        if self.length <= POINT_TOLERANCE:
            raise ValueError(f"{self.source or 'line'}: a line of zero length")

    @property
    def length(self) -> float:
        """Length, m."""
        return math.dist(self.start, self.end)

    @property
    def duration(self) -> float:
        """Time to travel it, s."""
        return self.length / self.speed


@dataclass(frozen=True)
class Arc:
    """A circular arc in the XY plane, or a helix when `z_end` differs from `z_start`.

    `center` (x, y) and `radius` in m; `start_angle` and `end_angle` in rad measured from +x;
    `direction` ``"ccw"`` (angle increasing) or ``"cw"``. The sweep goes from the start angle to
    the end angle the way `direction` says, at most one turn: equal angles (mod 2 pi) are a full
    circle. Z changes linearly with the angle (a helix), so the nozzle's speed along the helix is
    `speed`, m/s. `extrudes`, `volume`, `source` as for `Line`.
    """

    center: tuple[float, float]
    radius: float
    start_angle: float
    end_angle: float
    direction: str
    z_start: float
    z_end: float
    speed: float
    extrudes: bool = False
    volume: float | None = None
    source: str = ""

    def __post_init__(self):
        object.__setattr__(self, "center", (float(self.center[0]), float(self.center[1])))
        name = self.source or "arc"
        if self.direction not in ("cw", "ccw"):
            raise ValueError(f"{name}: direction must be cw or ccw, got {self.direction!r}")
        if not self.radius > POINT_TOLERANCE:
            raise ValueError(f"{name}: radius must be > 0 m, got {self.radius}")
        if not self.speed > 0:
            raise ValueError(f"{name}: speed must be > 0 m/s, got {self.speed}")

    @property
    def sweep(self) -> float:
        """Signed angle swept, rad: > 0 ccw, < 0 cw, 0 < |sweep| <= 2 pi."""
        turn = (self.end_angle - self.start_angle) % TWO_PI
        if self.direction == "cw":
            turn = (self.start_angle - self.end_angle) % TWO_PI
        if turn < 1e-12:
            turn = TWO_PI  # equal angles: a full circle, as G2/G3 with the end at the start
        return turn if self.direction == "ccw" else -turn

    @property
    def start(self) -> tuple[float, float, float]:
        return self._at(self.start_angle, self.z_start)

    @property
    def end(self) -> tuple[float, float, float]:
        return self._at(self.start_angle + self.sweep, self.z_end)

    def _at(self, angle: float, z: float) -> tuple[float, float, float]:
        cx, cy = self.center
        return (cx + self.radius * math.cos(angle), cy + self.radius * math.sin(angle), float(z))

    @property
    def length(self) -> float:
        """Length along the arc (the helix when Z changes), m."""
        return math.hypot(self.radius * abs(self.sweep), self.z_end - self.z_start)

    @property
    def duration(self) -> float:
        return self.length / self.speed


@dataclass(frozen=True)
class Dwell:
    """A pause of `duration` s at `position` (m): nothing moves, nothing flows (G-code G4)."""

    position: tuple[float, float, float]
    duration: float
    source: str = ""
    speed: float = field(default=0.0, init=False)
    extrudes: bool = field(default=False, init=False)
    volume: float | None = field(default=None, init=False)

    def __post_init__(self):
        object.__setattr__(self, "position", _point(self.position))
        if not self.duration > 0:
            raise ValueError(f"{self.source or 'dwell'}: duration must be > 0 s, got {self.duration}")

    @property
    def start(self):
        return self.position

    @property
    def end(self):
        return self.position

    @property
    def length(self) -> float:
        return 0.0


Segment = Line | Arc | Dwell

_LINE, _ARC, _DWELL = 0, 1, 2


@dataclass(frozen=True)
class Layer:
    """One layer: its `index` (0 first), `z` (m, the Z of its extruding segments' starts),
    `thickness` (m: `z` above the layer before, the first one above the bed plane z = 0),
    `segments` (indices into `Toolpath.segments`) and its time span [`start_time`, `end_time`], s."""

    index: int
    z: float
    thickness: float
    segments: tuple[int, ...]
    start_time: float
    end_time: float


class Toolpath:
    """Segments laid end to end in time; see the module docstring for the layer rule.

    Args:
        segments: `Line`, `Arc` and `Dwell` objects, each starting where the one before ends.
        layer_tolerance: Z levels closer than this (m) are one layer. A continuous spiral opens a
            layer at every segment unless this is of the order of its rise per turn.
    """

    def __init__(self, segments, layer_tolerance: float = LAYER_TOLERANCE):
        self.segments: tuple[Segment, ...] = tuple(segments)
        if not self.segments:
            raise ValueError("a toolpath needs at least one segment")
        for k in range(1, len(self.segments)):
            gap = math.dist(self.segments[k - 1].end, self.segments[k].start)
            if gap > POINT_TOLERANCE:
                raise ValueError(f"segment {k} ({self.segments[k].source}) starts {gap:g} m from where "
                                 "the one before ends")
        durations = np.array([s.duration for s in self.segments])
        #: start time of each segment, s, and one more entry: the end of the path
        self.times = np.concatenate([[0.0], np.cumsum(durations)])
        self.layer_tolerance = float(layer_tolerance)
        self._tabulate()
        self.segment_layer, self.layers = self._find_layers()

    # --- sizes ---------------------------------------------------------------------------
    @property
    def length(self) -> float:
        """Total length travelled, m (travel moves included)."""
        return float(sum(s.length for s in self.segments))

    @property
    def extruded_length(self) -> float:
        """Length of the extruding segments, m."""
        return float(sum(s.length for s in self.segments if s.extrudes))

    @property
    def duration(self) -> float:
        """Total time, s (dwells included)."""
        return float(self.times[-1])

    @property
    def start(self) -> np.ndarray:
        return np.array(self.segments[0].start)

    @property
    def end(self) -> np.ndarray:
        return np.array(self.segments[-1].end)

    @property
    def extruded_volume(self) -> float | None:
        """Volume laid (m3) from the segments' volumes; None when an extruding segment has none."""
        volumes = [s.volume for s in self.segments if s.extrudes]
        return None if any(v is None for v in volumes) else float(sum(volumes))

    # --- layers --------------------------------------------------------------------------
    def _find_layers(self):
        layer_of = np.full(len(self.segments), -1, dtype=int)
        levels: list[float] = []
        for k, seg in enumerate(self.segments):
            if not seg.extrudes:
                continue
            z = seg.start[2]
            if not levels or abs(z - levels[-1]) > self.layer_tolerance:
                levels.append(z)
            layer_of[k] = len(levels) - 1
        if not levels:  # nothing extrudes: one layer at the start's Z, so every segment has one
            levels.append(self.segments[0].start[2])
            layer_of[:] = 0
        # a move that does not extrude belongs to the next extruding segment's layer, else the last
        following = len(levels) - 1
        for k in range(len(self.segments) - 1, -1, -1):
            if layer_of[k] < 0:
                layer_of[k] = following
            else:
                following = layer_of[k]
        layers = []
        for index, z in enumerate(levels):
            members = np.flatnonzero(layer_of == index)
            below = levels[index - 1] if index else 0.0
            layers.append(Layer(index, z, z - below, tuple(int(m) for m in members),
                                float(self.times[members[0]]), float(self.times[members[-1] + 1])))
        return layer_of, tuple(layers)

    def layer_at(self, t) -> np.ndarray:
        """Layer index (int) at time(s) `t`, s."""
        return self.segment_layer[self.segment_at(t)]

    # --- sampling ------------------------------------------------------------------------
    def _tabulate(self):
        """Each segment's numbers in arrays, so that sampling is vectorised over t."""
        n = len(self.segments)
        self._kind = np.empty(n, dtype=int)
        self._p0 = np.array([s.start for s in self.segments])
        self._p1 = np.array([s.end for s in self.segments])
        self._center = np.zeros((n, 2))
        self._radius = np.zeros(n)
        self._angle0 = np.zeros(n)
        self._sweep = np.zeros(n)
        for k, seg in enumerate(self.segments):
            if isinstance(seg, Line):
                self._kind[k] = _LINE
            elif isinstance(seg, Arc):
                self._kind[k] = _ARC
                self._center[k], self._radius[k] = seg.center, seg.radius
                self._angle0[k], self._sweep[k] = seg.start_angle, seg.sweep
            else:
                self._kind[k] = _DWELL

    def segment_at(self, t) -> np.ndarray:
        """Index of the segment running at time(s) `t`: at a boundary, the one that starts there;
        clipped to the first and last segment outside [0, duration]."""
        t = np.asarray(t, dtype=float)
        index = np.searchsorted(self.times, t, side="right") - 1
        return np.clip(index, 0, len(self.segments) - 1)

    def _fraction(self, t):
        t = np.asarray(t, dtype=float)
        k = self.segment_at(t)
        span = self.times[k + 1] - self.times[k]
        fraction = np.clip((t - self.times[k]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
        moving = (t >= 0.0) & (t < self.duration)
        return t, k, span, fraction, moving

    def position(self, t) -> np.ndarray:
        """Nozzle position (m), shape t.shape + (3,); the start before t = 0, the end after the end."""
        t, k, _, fraction, _ = self._fraction(t)
        out = self._p0[k] + fraction[..., None] * (self._p1[k] - self._p0[k])  # lines (and Z of arcs)
        arc = self._kind[k] == _ARC
        if np.any(arc):
            ka = k[arc]
            angle = self._angle0[ka] + fraction[arc] * self._sweep[ka]
            out[arc, 0] = self._center[ka, 0] + self._radius[ka] * np.cos(angle)
            out[arc, 1] = self._center[ka, 1] + self._radius[ka] * np.sin(angle)
        return out

    def velocity(self, t) -> np.ndarray:
        """Nozzle velocity (m/s), shape t.shape + (3,): constant on a line, tangent to an arc,
        zero in a dwell and outside [0, duration). At a corner, the velocity after it."""
        t, k, span, fraction, moving = self._fraction(t)
        inverse_span = np.where(span > 0, 1.0 / np.where(span > 0, span, 1.0), 0.0)
        out = (self._p1[k] - self._p0[k]) * inverse_span[..., None]
        arc = self._kind[k] == _ARC
        if np.any(arc):
            ka = k[arc]
            angle = self._angle0[ka] + fraction[arc] * self._sweep[ka]
            angular_rate = self._sweep[ka] * inverse_span[arc]
            out[arc, 0] = -self._radius[ka] * np.sin(angle) * angular_rate
            out[arc, 1] = self._radius[ka] * np.cos(angle) * angular_rate
        out[~moving] = 0.0
        return out

    def segment_rates(self, pump_rate: float | None = None) -> np.ndarray:
        """Extrusion rate of each segment, m3/s: its volume over its duration, `pump_rate` (m3/s)
        for an extruding segment without a volume, 0 for one that does not extrude."""
        rates = np.zeros(len(self.segments))
        for k, seg in enumerate(self.segments):
            if not seg.extrudes:
                continue
            if seg.volume is not None:
                rates[k] = seg.volume / seg.duration
            elif pump_rate is None:
                raise ValueError(f"segment {k} ({seg.source}) extrudes at the pump's rate: give pump_rate (m3/s)")
            else:
                rates[k] = pump_rate
        return rates

    def extrusion_rate(self, t, pump_rate: float | None = None) -> np.ndarray:
        """Volume flow out of the nozzle (m3/s) at time(s) `t`; `pump_rate` as in `segment_rates`."""
        t, k, _, _, moving = self._fraction(t)
        return np.where(moving, self.segment_rates(pump_rate)[k], 0.0)

    def events(self, pump_rate: float | None = None) -> np.ndarray:
        """Times (s) at which the velocity or the flow jumps: the start, the end, and each segment
        boundary where the velocity vector or the rate changes. Along an arc the velocity turns
        continuously (no event); the scene follows it there with `velocity(t)`."""
        rates = self.segment_rates(pump_rate if pump_rate is not None else 1.0)
        boundaries = self.times[1:-1]
        k = np.arange(1, len(self.segments))
        after = self.velocity(boundaries)
        before = self._end_velocity(k - 1)  # at the end of the segment before, exactly
        scale = np.maximum(np.linalg.norm(before, axis=-1), np.linalg.norm(after, axis=-1))
        jump = np.linalg.norm(after - before, axis=-1) > 1e-9 * np.maximum(scale, 1e-12)
        jump |= ~np.isclose(rates[k], rates[k - 1], rtol=1e-9, atol=0.0)
        return np.concatenate([[0.0], boundaries[jump], [self.duration]])

    def _end_velocity(self, k: np.ndarray) -> np.ndarray:
        span = self.times[k + 1] - self.times[k]
        out = (self._p1[k] - self._p0[k]) / span[..., None]
        arc = self._kind[k] == _ARC
        if np.any(arc):
            ka = k[arc]
            angle = self._angle0[ka] + self._sweep[ka]
            rate = self._sweep[ka] / span[arc]
            out[arc, 0] = -self._radius[ka] * np.sin(angle) * rate
            out[arc, 1] = self._radius[ka] * np.cos(angle) * rate
        out[self._kind[k] == _DWELL] = 0.0
        return out

    # --- from a config list --------------------------------------------------------------
    @staticmethod
    def from_config(entries, defaults: dict | None = None, key: str = "scene.path",
                    layer_tolerance: float = LAYER_TOLERANCE) -> "Toolpath":
        """A toolpath from a config list (schema in docs/toolpaths.md), positions absolute in m.

        Entries: ``{line: [x, y, z]}``, ``{arc: {end: [x, y] or [x, y, z], center: [cx, cy]}}`` or
        ``{arc: {end: [...], radius: r, long: false}}`` (``direction: cw|ccw``, default ccw), or
        ``{dwell: seconds}``; a line or an arc may carry ``speed`` (m/s), ``extrude`` (bool) and
        ``volume`` (m3). `defaults`: ``start`` ([x, y, z], where the nozzle starts; default the
        origin), ``speed`` (m/s; needed unless every entry gives one) and ``extrude`` (default
        True). Bad entries raise `InputError` naming ``<key>[k].<field>``.
        """
        return _from_config(entries, dict(defaults or {}), key, layer_tolerance)


# --- config list -----------------------------------------------------------------------------
_MOVE_FIELDS = {"speed", "extrude", "volume"}
_ARC_FIELDS = {"end", "center", "radius", "long", "direction"}


def _number(value, where: str, allowed: str, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(where, value, allowed)
    if positive and not value > 0:
        raise InputError(where, value, allowed)
    return float(value)


def _coordinates(value, where: str, sizes: tuple[int, ...]) -> list[float]:
    allowed = "a list of " + " or ".join(str(n) for n in sizes) + " numbers (m)"
    if not isinstance(value, (list, tuple)) or len(value) not in sizes:
        raise InputError(where, value, allowed)
    return [_number(v, where, allowed) for v in value]


def _from_config(entries, defaults: dict, key: str, layer_tolerance: float) -> Toolpath:
    unknown = set(defaults) - {"start", "speed", "extrude"}
    if unknown:
        raise InputError(f"{key} defaults", sorted(unknown), "allowed: start, speed, extrude")
    if not isinstance(entries, (list, tuple)) or not entries:
        raise InputError(key, entries, "a non-empty list of {line: ...}, {arc: ...} or {dwell: ...} entries")
    here = _coordinates(defaults.get("start", [0.0, 0.0, 0.0]), f"{key} start", (3,))
    segments = []
    for k, entry in enumerate(entries):
        at = f"{key}[{k}]"
        kinds = [name for name in ("line", "arc", "dwell") if isinstance(entry, dict) and name in entry]
        if len(kinds) != 1:
            raise InputError(at, entry, "a mapping with exactly one of line, arc, dwell")
        kind = kinds[0]
        if kind == "dwell":
            if set(entry) != {"dwell"}:
                raise InputError(f"{at}.{sorted(set(entry) - {'dwell'})[0]}", entry, "a dwell has no other field")
            seconds = _number(entry["dwell"], f"{at}.dwell", "a duration in s, > 0", positive=True)
            segments.append(Dwell(here, seconds, source=at))
            continue
        extra = set(entry) - {kind} - _MOVE_FIELDS
        if extra:
            name = sorted(extra)[0]
            raise InputError(f"{at}.{name}", entry[name], f"allowed fields: {kind}, " + ", ".join(sorted(_MOVE_FIELDS)))
        speed = entry.get("speed", defaults.get("speed"))
        if speed is None:
            raise InputError(f"{at}.speed", None, "a nozzle speed in m/s, > 0 (here or in the defaults)")
        speed = _number(speed, f"{at}.speed", "a nozzle speed in m/s, > 0", positive=True)
        extrudes = entry.get("extrude", defaults.get("extrude", True))
        if not isinstance(extrudes, bool):
            raise InputError(f"{at}.extrude", extrudes, "true or false")
        volume = entry.get("volume")
        if volume is not None:
            volume = _number(volume, f"{at}.volume", "a volume in m3, >= 0")
            if volume < 0 or not extrudes:
                raise InputError(f"{at}.volume", volume, "a volume in m3, >= 0, on an extruding entry only")
        if kind == "line":
            end = _coordinates(entry["line"], f"{at}.line", (3,))
            if math.dist(end, here) <= POINT_TOLERANCE:
                raise InputError(f"{at}.line", entry["line"], "a point other than where the nozzle is")
            segment = Line(here, end, speed, extrudes, volume, source=at)
        else:
            segment = _config_arc(entry["arc"], here, speed, extrudes, volume, at)
        segments.append(segment)
        here = list(segment.end)
    return Toolpath(segments, layer_tolerance)


def _config_arc(spec, here, speed, extrudes, volume, at) -> Arc:
    if not isinstance(spec, dict):
        raise InputError(f"{at}.arc", spec, "a mapping {end, center | radius, direction, long}")
    extra = set(spec) - _ARC_FIELDS
    if extra:
        name = sorted(extra)[0]
        raise InputError(f"{at}.arc.{name}", spec[name], "allowed fields: " + ", ".join(sorted(_ARC_FIELDS)))
    direction = spec.get("direction", "ccw")
    if direction not in ("cw", "ccw"):
        raise InputError(f"{at}.arc.direction", direction, "cw or ccw")
    if "end" not in spec:
        raise InputError(f"{at}.arc.end", None, "the end point [x, y] or [x, y, z] (m)")
    end = _coordinates(spec["end"], f"{at}.arc.end", (2, 3))
    z_end = end[2] if len(end) == 3 else here[2]
    if ("center" in spec) == ("radius" in spec):
        raise InputError(f"{at}.arc", spec, "exactly one of center [cx, cy] (m) or radius (m, > 0)")
    if "center" in spec:
        if "long" in spec:
            raise InputError(f"{at}.arc.long", spec["long"], "long goes with radius, not with center")
        center = _coordinates(spec["center"], f"{at}.arc.center", (2,))
        try:
            return arc_through(here, end[:2], z_end, center, direction, speed, extrudes, volume, source=at)
        except ValueError as exc:
            raise InputError(f"{at}.arc.end", spec["end"], str(exc)) from None
    radius = _number(spec["radius"], f"{at}.arc.radius", "a radius in m, > 0", positive=True)
    long_way = spec.get("long", False)
    if not isinstance(long_way, bool):
        raise InputError(f"{at}.arc.long", long_way, "true (the arc longer than half a turn) or false")
    try:
        center = center_from_radius(here, end[:2], radius, direction, long_way)
    except ValueError as exc:
        raise InputError(f"{at}.arc.radius", radius, str(exc)) from None
    return arc_through(here, end[:2], z_end, center, direction, speed, extrudes, volume, source=at)


# --- arc geometry, shared with the G-code reader -----------------------------------------------
#: An end point may lie off the start's circle by this much (m) or this fraction of the radius,
#: whichever is larger (written coordinates are rounded); the centre is then moved onto the
#: chord's bisector so that the arc passes through both points exactly.
ARC_RADIUS_TOLERANCE = 5e-6
ARC_RADIUS_RELATIVE_TOLERANCE = 1e-3


def center_from_radius(start, end_xy, radius: float, direction: str, long_way: bool) -> tuple[float, float]:
    """The centre (m) of the arc of `radius` (m, > 0) from `start` to `end_xy` in `direction`:
    the short arc (at most half a turn) unless `long_way`. Raises ValueError when the radius is
    shorter than half the chord (by more than `ARC_RADIUS_TOLERANCE`) or the points coincide."""
    sx, sy = start[0], start[1]
    half_x, half_y = (end_xy[0] - sx) / 2.0, (end_xy[1] - sy) / 2.0
    half_chord = math.hypot(half_x, half_y)
    if half_chord <= POINT_TOLERANCE:
        raise ValueError("an arc by radius needs an end point other than its start")
    squared = (radius - half_chord) * (radius + half_chord)
    if squared < 0:
        if half_chord - radius > ARC_RADIUS_TOLERANCE:
            raise ValueError(f"a radius of at least half the chord ({half_chord:.6g} m)")
        squared = 0.0  # a half turn written with a rounded radius
    offset = math.sqrt(squared)
    # the centre lies left of the chord for a short ccw arc, right of it for a short cw arc
    side = 1.0 if (direction == "ccw") != long_way else -1.0
    normal_x, normal_y = -half_y / half_chord, half_x / half_chord
    return (sx + half_x + side * offset * normal_x, sy + half_y + side * offset * normal_y)


def arc_through(start, end_xy, z_end: float, center, direction: str, speed: float, extrudes: bool,
                volume: float | None, source: str = "") -> Arc:
    """The arc from `start` (x, y, z) to `end_xy` about `center` (m) in `direction`; an end equal
    to the start is a full circle. Raises ValueError when the end is off the start's circle by
    more than the tolerance above; within it, the centre moves onto the chord's bisector."""
    sx, sy, z_start = start
    cx, cy = center
    radius = math.hypot(sx - cx, sy - cy)
    if radius <= POINT_TOLERANCE:
        raise ValueError("a centre other than the start point")
    end_radius = math.hypot(end_xy[0] - cx, end_xy[1] - cy)
    allowed_gap = max(ARC_RADIUS_TOLERANCE, ARC_RADIUS_RELATIVE_TOLERANCE * radius)
    if abs(end_radius - radius) > allowed_gap:
        raise ValueError(f"an end point on the circle through the start (radius {radius:.6g} m, "
                         f"end at {end_radius:.6g} m from the centre)")
    half_x, half_y = (end_xy[0] - sx) / 2.0, (end_xy[1] - sy) / 2.0
    half_chord = math.hypot(half_x, half_y)
    if half_chord > POINT_TOLERANCE:
        # project the centre onto the chord's perpendicular bisector: both points then lie on the circle
        mid_x, mid_y = sx + half_x, sy + half_y
        ux, uy = -half_y / half_chord, half_x / half_chord
        along = (cx - mid_x) * ux + (cy - mid_y) * uy
        cx, cy = mid_x + along * ux, mid_y + along * uy
        radius = math.hypot(sx - cx, sy - cy)
        end_angle = math.atan2(end_xy[1] - cy, end_xy[0] - cx)
    else:
        end_angle = math.atan2(sy - cy, sx - cx)
    start_angle = math.atan2(sy - cy, sx - cx)
    return Arc((cx, cy), radius, start_angle, end_angle, direction, z_start, z_end, speed, extrudes, volume, source)
