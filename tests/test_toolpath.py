"""The path model: lengths and durations against hand computation, sampling at corners and on
arcs, events, layers from Z, and the config schema's refusals (no Warp)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from warpdfc.errors import InputError
from warpdfc.toolpath.path import Arc, Dwell, Line, Toolpath, arc_through, center_from_radius


def square(side=0.3, z=0.01, speed=0.05):
    corners = [(0, 0, z), (side, 0, z), (side, side, z), (0, side, z), (0, 0, z)]
    return [Line(a, b, speed, extrudes=True) for a, b in zip(corners, corners[1:])]


def test_line_length_and_duration_by_hand():
    line = Line((0, 0, 0), (0.3, 0.4, 0), speed=0.05)
    assert line.length == pytest.approx(0.5)
    assert line.duration == pytest.approx(10.0)


def test_arc_length_duration_and_ends_by_hand():
    quarter = Arc((1.0, 2.0), 0.5, 0.0, math.pi / 2, "ccw", 0.0, 0.0, speed=0.1)
    assert quarter.length == pytest.approx(0.5 * math.pi / 2)
    assert quarter.duration == pytest.approx(0.5 * math.pi / 2 / 0.1)
    assert quarter.start == pytest.approx((1.5, 2.0, 0.0))
    assert quarter.end == pytest.approx((1.0, 2.5, 0.0))
    # the same two angles clockwise go the long way round: three quarters of a turn
    three_quarters = Arc((1.0, 2.0), 0.5, 0.0, math.pi / 2, "cw", 0.0, 0.0, speed=0.1)
    assert three_quarters.sweep == pytest.approx(-1.5 * math.pi)
    assert three_quarters.length == pytest.approx(0.5 * 1.5 * math.pi)
    full = Arc((0, 0), 0.25, 1.0, 1.0, "cw", 0.0, 0.0, speed=0.05)
    assert full.length == pytest.approx(2 * math.pi * 0.25)


def test_helix_length_and_constant_speed():
    helix = Arc((0, 0), 0.25, 0.0, 0.0, "ccw", 0.0, 0.01, speed=0.05)  # one turn rising 10 mm
    assert helix.length == pytest.approx(math.hypot(2 * math.pi * 0.25, 0.01))
    path = Toolpath([helix])
    t = np.linspace(0, path.duration, 9, endpoint=False)
    assert np.linalg.norm(path.velocity(t), axis=1) == pytest.approx(0.05)
    assert path.position(t)[:, 2] == pytest.approx(0.01 * t / path.duration)
    assert path.position(path.duration / 4) == pytest.approx([0.0, 0.25, 0.0025])


def test_total_length_duration_and_volume():
    path = Toolpath(square() + [Dwell((0, 0, 0.01), 2.0)])
    assert path.length == pytest.approx(1.2)
    assert path.duration == pytest.approx(1.2 / 0.05 + 2.0)
    assert path.extruded_volume is None  # no segment gives a volume: the pump's rate sets the flow


def test_position_and_velocity_at_corners():
    path = Toolpath(square())
    side_time = 0.3 / 0.05
    assert path.position([0.0, side_time, 2 * side_time, 2.5 * side_time]) == pytest.approx(
        np.array([[0, 0, 0.01], [0.3, 0, 0.01], [0.3, 0.3, 0.01], [0.15, 0.3, 0.01]]))
    # the velocity jumps at a corner: just before, along +x; at and after it, along +y
    before, at = path.velocity([side_time - 1e-9, side_time])
    assert before == pytest.approx([0.05, 0, 0])
    assert at == pytest.approx([0, 0.05, 0])
    # outside the path the nozzle rests at its ends
    assert path.position([-1.0, 1e3]) == pytest.approx(np.array([[0, 0, 0.01], [0, 0, 0.01]]))
    assert path.velocity([-1.0, path.duration, 1e3]) == pytest.approx(np.zeros((3, 3)))


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_velocity_on_an_arc_is_tangent_at_the_speed(direction):
    radius, center = 0.25, np.array([0.1, -0.2])
    arc = Arc(tuple(center), radius, 0.3, 0.3 + 2.0, direction, 0.0, 0.0, speed=0.05)
    path = Toolpath([arc])
    t = np.linspace(0, path.duration, 50, endpoint=False)
    position, velocity = path.position(t), path.velocity(t)
    offset = position[:, :2] - center
    assert np.linalg.norm(offset, axis=1) == pytest.approx(radius)
    assert np.linalg.norm(velocity, axis=1) == pytest.approx(0.05)
    assert np.einsum("ij,ij->i", offset, velocity[:, :2]) == pytest.approx(0.0, abs=1e-12)  # tangent
    turning = np.sign(offset[:, 0] * velocity[:, 1] - offset[:, 1] * velocity[:, 0])  # z of r x v
    assert np.all(turning == (1 if direction == "ccw" else -1))
    # velocity is the derivative of the position (central difference)
    h = 1e-6
    numeric = (path.position(t[1:] + h) - path.position(t[1:] - h)) / (2 * h)
    assert numeric == pytest.approx(velocity[1:], abs=1e-7)


def test_extrusion_rate_from_volumes_and_from_the_pump():
    travel = Line((0, 0, 0.01), (0.1, 0, 0.01), speed=0.1)
    laid = Line((0.1, 0, 0.01), (0.2, 0, 0.01), speed=0.05, extrudes=True, volume=2e-6)
    pumped = Line((0.2, 0, 0.01), (0.3, 0, 0.01), speed=0.05, extrudes=True)
    path = Toolpath([travel, laid, pumped])
    t = [0.5, 1.0 + 1.0, 3.0 + 1.0]
    assert path.extrusion_rate(t, pump_rate=3e-6) == pytest.approx([0.0, 2e-6 / 2.0, 3e-6])
    with pytest.raises(ValueError, match="pump_rate"):
        path.extrusion_rate(t)


def test_events_at_each_speed_or_flow_change_only():
    z = 0.01
    straight = [Line((0, 0, z), (0.1, 0, z), 0.05, True), Line((0.1, 0, z), (0.2, 0, z), 0.05, True)]  # no event
    faster = Line((0.2, 0, z), (0.3, 0, z), 0.1, True)  # speed jumps
    dry = Line((0.3, 0, z), (0.4, 0, z), 0.1, False)  # flow stops
    corner = Line((0.4, 0, z), (0.4, 0.1, z), 0.1, False)  # direction jumps
    # a tangent arc after the corner: velocity continuous, no event
    arc = arc_through((0.4, 0.1, z), (0.5, 0.2, z), z, (0.5, 0.1), "cw", 0.1, False, None)
    pause = Dwell((0.5, 0.2, z), 1.0)
    path = Toolpath(straight + [faster, dry, corner, arc, pause])
    t = path.times
    expected = [0.0, t[2], t[3], t[4], t[6], path.duration]
    assert path.events(pump_rate=1e-6) == pytest.approx(expected)


def test_layers_from_z_and_travel_belongs_to_the_next_layer():
    lower = square(z=0.01)
    rise = Line((0, 0, 0.01), (0, 0, 0.02), 0.05)  # the move up to layer 1 belongs to it
    upper = square(z=0.02)
    hop = [Line((0, 0, 0.02), (0, 0, 0.025), 0.05), Line((0, 0, 0.025), (0.1, 0, 0.025), 0.05),
           Line((0.1, 0, 0.025), (0.1, 0, 0.02), 0.05)]  # a Z hop while travelling: no layer of its own
    last = [Line((0.1, 0, 0.02), (0.2, 0, 0.02), 0.05, True)]
    path = Toolpath(lower + [rise] + upper + hop + last)
    assert [layer.z for layer in path.layers] == pytest.approx([0.01, 0.02])
    assert [layer.thickness for layer in path.layers] == pytest.approx([0.01, 0.01])
    assert list(path.segment_layer) == [0] * 4 + [1] * (1 + 4 + 3 + 1)
    assert path.layers[1].start_time == pytest.approx(path.times[4])
    assert path.layers[1].end_time == pytest.approx(path.duration)
    assert list(path.layer_at([0.1, path.times[5] + 0.1])) == [0, 1]


def test_a_spiral_is_one_layer_per_turn_with_a_coarse_tolerance():
    turns = [Arc((0, 0), 0.25, 0.0, math.pi, "ccw", 0.01 + 0.005 * k, 0.01 + 0.005 * (k + 1), 0.05, True)
             if k % 2 == 0 else Arc((0, 0), 0.25, math.pi, 0.0, "ccw", 0.01 + 0.005 * k, 0.01 + 0.005 * (k + 1),
                                    0.05, True) for k in range(6)]
    assert len(Toolpath(turns).layers) == 6
    assert len(Toolpath(turns, layer_tolerance=0.008).layers) == 3


def test_center_from_radius_short_and_long_arcs():
    start, end = (0.0, 0.0, 0.0), (1.0, 0.0)
    radius = 1.0
    short_ccw = center_from_radius(start, end, radius, "ccw", long_way=False)
    long_ccw = center_from_radius(start, end, radius, "ccw", long_way=True)
    assert short_ccw == pytest.approx((0.5, math.sqrt(0.75)))
    assert long_ccw == pytest.approx((0.5, -math.sqrt(0.75)))
    short = arc_through(start, end, 0.0, short_ccw, "ccw", 1.0, False, None)
    long = arc_through(start, end, 0.0, long_ccw, "ccw", 1.0, False, None)
    assert short.length == pytest.approx(math.pi / 3)
    assert long.length == pytest.approx(2 * math.pi - math.pi / 3)
    with pytest.raises(ValueError, match="half the chord"):
        center_from_radius(start, end, 0.4, "ccw", long_way=False)


def test_arc_through_moves_a_rounded_centre_onto_the_bisector_and_refuses_a_far_end():
    arc = arc_through((0.0, 0.0, 0.0), (0.5, 0.5), 0.0, (0.5, 0.000001), "ccw", 1.0, False, None)
    assert arc.end == pytest.approx((0.5, 0.5, 0.0), abs=1e-12)
    assert math.dist(arc.center, (0.5, 0.0)) < 1e-6
    with pytest.raises(ValueError, match="on the circle"):
        arc_through((0.0, 0.0, 0.0), (0.5, 0.6), 0.0, (0.5, 0.0), "ccw", 1.0, False, None)


def test_segments_must_join():
    with pytest.raises(ValueError, match="starts"):
        Toolpath([Line((0, 0, 0), (1, 0, 0), 1.0), Line((1, 0.1, 0), (2, 0, 0), 1.0)])


# --- the config schema ----------------------------------------------------------------------------
def test_from_config_lines_arcs_and_dwells():
    entries = [
        {"line": [0.0, 0.0, 0.01], "extrude": False},
        {"line": [0.3, 0.0, 0.01]},
        {"arc": {"end": [0.3, 0.3], "center": [0.3, 0.15]}},  # ccw half turn, default direction
        {"arc": {"end": [0.0, 0.3], "radius": 0.15, "direction": "cw"}, "speed": 0.1, "volume": 1e-4},
        {"dwell": 1.5},
    ]
    path = Toolpath.from_config(entries, {"start": [0.0, 0.0, 0.0], "speed": 0.05})
    kinds = [type(s).__name__ for s in path.segments]
    assert kinds == ["Line", "Line", "Arc", "Arc", "Dwell"]
    first_arc, second_arc = path.segments[2], path.segments[3]
    assert first_arc.direction == "ccw" and first_arc.length == pytest.approx(math.pi * 0.15)
    assert second_arc.direction == "cw" and second_arc.length == pytest.approx(math.pi * 0.15)
    assert second_arc.volume == 1e-4 and second_arc.speed == 0.1
    assert path.segments[0].extrudes is False and path.segments[1].extrudes is True
    expected = 0.01 / 0.05 + 0.3 / 0.05 + math.pi * 0.15 / 0.05 + math.pi * 0.15 / 0.1 + 1.5
    assert path.duration == pytest.approx(expected)
    assert path.end == pytest.approx([0.0, 0.3, 0.01])


@pytest.mark.parametrize("entries, defaults, key", [
    ([{"line": [0, 0]}], {"speed": 0.05}, "scene.path[0].line"),
    ([{"line": [0.1, 0, 0]}], {}, "scene.path[0].speed"),
    ([{"line": [0.1, 0, 0], "speed": -1}], {}, "scene.path[0].speed"),
    ([{"line": [0.1, 0, 0], "sped": 0.1}], {"speed": 0.05}, "scene.path[0].sped"),
    ([{"line": [0.1, 0, 0], "extrude": "yes"}], {"speed": 0.05}, "scene.path[0].extrude"),
    ([{"line": [0.1, 0, 0]}, {"line": [0.1, 0, 0]}], {"speed": 0.05}, "scene.path[1].line"),
    ([{"line": [0.1, 0, 0], "volume": 1e-6, "extrude": False}], {"speed": 0.05}, "scene.path[0].volume"),
    ([{"arc": {"end": [1, 0], "radius": 0.2}}], {"speed": 0.05}, "scene.path[0].arc.radius"),
    ([{"arc": {"end": [1, 0], "center": [0.5, 0], "radius": 0.5}}], {"speed": 0.05}, "scene.path[0].arc"),
    ([{"arc": {"end": [1, 0], "center": [0.4, 0.3]}}], {"speed": 0.05}, "scene.path[0].arc.end"),
    ([{"arc": {"end": [1, 0], "center": [0.5, 0], "direction": "left"}}], {"speed": 0.05},
     "scene.path[0].arc.direction"),
    ([{"arc": {"center": [0.5, 0]}}], {"speed": 0.05}, "scene.path[0].arc.end"),
    ([{"dwell": 0}], {}, "scene.path[0].dwell"),
    ([{"line": [0.1, 0, 0], "arc": {}}], {"speed": 0.05}, "scene.path[0]"),
    ([], {}, "scene.path"),
])
def test_from_config_refusals_name_the_entry_and_field(entries, defaults, key):
    with pytest.raises(InputError) as caught:
        Toolpath.from_config(entries, defaults)
    assert caught.value.key == key
