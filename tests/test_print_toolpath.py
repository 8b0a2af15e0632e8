"""The print scene along a toolpath (``scene.path``, ``scene.gcode``): the geometry and schedule it
derives (fast), the refusals through the command line (fast), and one small two-layer G-code print
(CPU, slow): the nozzle's tip on the path through a corner and along an arc, no pumping during
travel, the volume of the G1 moves, layers from Z; and a straight ``scene.path`` against the
default straight pass. Material and nozzle are tests/test_print.py's.
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
import yaml

from test_print import MATERIAL, print_config
from warpdfc import cli
from warpdfc.errors import InputError
from warpdfc.scenes.printing import scene as print_scene
from warpdfc.scenes.printing.plan import geometry
from warpdfc.scenes.printing.route import ARC_SAGITTA
from warpdfc.scenes.printing.sections import path_sections
from warpdfc.toolpath.path import Arc
from warpdfc.validation.sweep import load_config, validate_config

#: Two layers from Z, a corner, an arc and travel between them, at 0.15 m/s (F9000 mm/min).
TWO_LAYERS = """\
; two layers from Z, a corner, an arc, travel between them
G21 ; millimetres
G90
M82
G0 X0 Y0 Z8 F9000 ; to the first layer (skipped: time 0 is the first extrusion)
G1 X34 Y0 ; layer 0: a line (it holds the stations) ...
G1 X34 Y6 ; ... a right-angle corner ...
G3 X28 Y12 I-6 J0 ; ... and a quarter arc about (28, 6), tangent to the line before it
G0 Z16 ; travel: up to the second layer ...
G0 X20 Y0 ; ... and back over the first line, extruding nothing
G1 X8 Y0 ; layer 1 on top of layer 0
G0 Z32 ; lift off
"""
SCENE = {"kind": "print", "nozzle_diameter": 0.016, "nozzle_speed": 0.15, "extrusion_speed": 0.1, "stations": 2}


def config(scene: dict, duration: float | None = None, interval: float = 0.005) -> dict:
    """A resolved print along a toolpath; the duration is the time to the last extrusion unless given."""
    raw = {"seed": 1, "scene": {**SCENE, **scene}, "material": dict(MATERIAL), "solver": {"duration": 10.0},
           "output": {"interval": interval, "fields": []}}
    raw["solver"]["duration"] = duration if duration is not None else geometry(validate_config(raw)).T_ext
    return validate_config(raw)


@pytest.fixture(scope="module")
def two_layers(tmp_path_factory):
    path = tmp_path_factory.mktemp("gcode") / "two-layers.gcode"
    path.write_text(TWO_LAYERS)
    return str(path)


def test_the_failure_mode_of_a_closed_wall_is_read_per_station():
    """Along a toolpath each station is read across its own path (`Layers.wall_profiles`): a
    square wall of two layers (made-up centres at the stations, no simulation) leaning +x moves
    the stations on the sides along y outwards on one side and inwards on the other (a mean over
    the stations would cancel), and reads as tilting; the same wall sinking straight down reads
    as a plastic collapse."""
    side, z = 0.08, (0.008, 0.016)
    corners = [[side, 0.0], [side, side], [0.0, side], [0.0, 0.0]]
    path = [{"line": [0.0, 0.0, z[0]], "extrude": False}] + [{"line": [*c, z[0]]} for c in corners]
    path += [{"line": [0.0, 0.0, z[1]], "extrude": False}] + [{"line": [*c, z[1]]} for c in corners]
    scene = print_scene.build(config({"path": path, "stations": 8}), np.random.default_rng(1)).scene
    stations = scene.g.route.stations
    x0 = np.zeros((scene.n, 3))
    offsets = np.array([[a, c] for a in (-0.002, 0.002) for c in (-0.004, 0.0, 0.004)])
    rows = len(offsets)
    for k, height in enumerate(z):
        idx = np.arange(k * rows * len(stations), (k + 1) * rows * len(stations))
        for s, st in enumerate(stations):
            across = np.array([-st.tangent[1], st.tangent[0]])
            xy = st.point + offsets[:, :1] * st.tangent + offsets[:, 1:] * across
            x0[idx[s * rows:(s + 1) * rows]] = np.column_stack([xy, np.full(rows, height - 0.004)])
        scene.followed[k] = idx
    scene.cycle_start = (1, x0.copy())
    leaning = x0.copy()
    leaning[:, 0] += 0.1 * x0[:, 2]  # the top layer 0.8 mm further +x than the bottom one

    class World:
        def __init__(self, x):
            self.positions = lambda: x

    sways = [p[1][1] - p[1][0] for p in scene.wall_profiles(World(leaning))]
    assert len(sways) == len(stations) and {round(v, 6) + 0.0 for v in sways} == {-0.0008, 0.0, 0.0008}
    assert abs(np.mean(sways)) < 1e-12  # what a mean over the stations would have read
    assert scene.classify(World(leaning))[0] == "tilting"
    assert scene.classify(World(x0 - np.array([0.0, 0.0, 0.002])))[0] == "plastic_collapse"


def batch_volume(scene) -> float:
    """The volume one batch stands for, m3: the insertion's granularity."""
    return math.pi * scene.g.D ** 2 / 4.0 * scene.b.s_z


# ------------------------------------------------------------------------------ fast checks


def test_the_path_sets_layers_stations_and_the_schedule(two_layers):
    """Layers from Z (two of 8 mm), time 0 at the first extrusion, stations on the first line,
    and batch k goes in once the path's flow has carried the batches before it: never while
    the nozzle travels."""
    cfg = config({"gcode": two_layers})
    scene = print_scene.NozzlePrint(cfg, np.random.default_rng(1))
    g, b, path = scene.g, scene.b, scene.plan.path
    assert g.layers == 2 and [layer.thickness for layer in path.layers] == pytest.approx([0.008, 0.008])
    np.testing.assert_allclose(path.position(0.0), [0.0, 0.0, 0.008])  # the travel from the origin is skipped
    assert [s.extrudes for s in path.segments] == [True, True, True, False, False, True, False]
    for st in scene.plan.stations:
        assert st.tangent == pytest.approx([1.0, 0.0]) and g.D < st.point[0] < 0.034 - g.D and st.point[1] == 0
    first = scene.first_of
    vol_batch = np.array([b.volume[first[k]:first[k + 1]].sum() for k in range(len(first) - 1)])
    carried = np.cumsum(vol_batch[b.n_prefill - 1:])[:len(b.times)]
    np.testing.assert_allclose([scene.flow.volume(t) for t in b.times], carried, rtol=1e-12)
    travel = (b.times > path.times[3]) & (b.times <= path.times[5])
    assert not travel.any()  # the flow stops while the nozzle travels: no batch is due then
    q = g.Q
    assert scene.flow.total == pytest.approx(q * (path.duration - path.segments[-1].duration
                                                  - path.segments[3].duration - path.segments[4].duration))


def test_e_values_set_the_volume_through_e_volume(tmp_path):
    """With E values each G1 lays dE * e_volume (absolute E, G92 E0 resets it), and the batches
    follow that volume, not the pump's rate."""
    gcode = tmp_path / "e.gcode"
    gcode.write_text("G21\nG90\nM82\nG0 X0 Y0 Z8 F9000\nG1 X40 E2\nG0 Z16\nG92 E0\nG1 X10 E1\nG0 Z30\n")
    cfg = config({"gcode": str(gcode), "e_volume": 4e-6})
    scene = print_scene.NozzlePrint(cfg, np.random.default_rng(1))
    assert scene.flow.total == pytest.approx(3 * 4e-6)
    assert scene.flow.volume(scene.plan.layer_end[0]) == pytest.approx(2 * 4e-6)
    assert scene.flow.rate(0.1) == pytest.approx(2 * 4e-6 / (0.04 / 0.15))  # not the pump's rate
    assert scene.flow.rate(0.1) != pytest.approx(scene.g.Q)


def test_a_relative_gcode_path_is_relative_to_the_config_file(tmp_path, two_layers, monkeypatch):
    folder = tmp_path / "cfg"
    folder.mkdir()
    (folder / "walls.gcode").write_text(TWO_LAYERS)
    raw = {"scene": {**SCENE, "gcode": "walls.gcode"}, "material": MATERIAL, "solver": {"duration": 0.6},
           "output": {"interval": 0.05, "fields": []}}
    (folder / "c.yaml").write_text(yaml.safe_dump(raw))
    monkeypatch.chdir(tmp_path)
    assert load_config(str(folder / "c.yaml"))["scene"]["gcode"] == str(folder / "walls.gcode")


def test_a_straight_config_resolves_as_before():
    """The toolpath keys are absent unless given: a straight print's resolved config (and so
    its case id) is what it was."""
    cfg = print_config()
    assert not {"path", "gcode", "e_volume"} & set(cfg["scene"])


def test_a_toolpath_config_resolves_without_the_straight_keys_and_idempotently(two_layers, tmp_path):
    """The keys a toolpath derives are left out of its resolved config, which validates again to
    itself; a sweep over a toolpath config varies its keys, and refuses a straight-only key."""
    cfg = config({"gcode": two_layers})
    assert not set(print_scene.STRAIGHT_ONLY) & set(cfg["scene"])
    assert validate_config(cfg) == cfg
    other = tmp_path / "other.gcode"
    other.write_text(TWO_LAYERS.replace("X8 Y0", "X10 Y0"))
    swept = validate_config({**cfg, "sweep": {"grid": {"scene.gcode": [two_layers, str(other)],
                                                       "scene.extrusion_speed": [0.1, 0.12]}}})
    assert swept["sweep"]["grid"]["scene.gcode"] == [two_layers, str(other)]
    with pytest.raises(InputError, match=r"scene\.layers: got 2; left out with scene\.gcode"):
        validate_config({**cfg, "sweep": {"cases": [{"scene.layers": 2}]}})


def test_a_sharp_corner_has_root_two_the_straight_section():
    """The corner section (#21 item 2) of a strand laid as two sharp-cornered rectangles of the
    stadium width: cut along the corner's bisector it is 1 / cos(45 deg) = sqrt(2) times the
    straight section, in area and width, within the lattice's resolution (spacing over width);
    a path without a corner has none (NaN)."""
    t = 0.008
    cfg = config({"path": [{"line": [0, 0, t], "extrude": False}, {"line": [0.04, 0, t]}, {"line": [0.04, 0.04, t]}]})
    g = geometry(cfg)
    (corner,) = g.route.corners
    assert corner.point == pytest.approx([0.04, 0.0]) and corner.s == pytest.approx(math.pi / 2)
    W, d = g.W_st, 0.0005
    grid = np.arange(-0.01, 0.06, d) + d / 2
    X, Y, Z = np.meshgrid(grid, grid, np.arange(0, t, d) + d / 2, indexing="ij")
    x = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    first = (x[:, 0] >= 0) & (x[:, 0] <= 0.04) & (np.abs(x[:, 1]) <= W / 2)
    second = (np.abs(x[:, 0] - 0.04) <= W / 2) & (x[:, 1] >= -W / 2) & (x[:, 1] <= 0.04)
    x = x[first | second]
    args = (x, np.full(len(x), d / 2), np.full(len(x), d ** 3), np.zeros(len(x), int), g)
    straight = list(path_sections(*args).values())
    (at_corner,) = path_sections(*args, stations=g.route.corners).values()
    resolution = d / W
    for name in ("area", "width"):
        ratio = getattr(at_corner, name) / np.mean([getattr(r, name) for r in straight])
        assert ratio == pytest.approx(math.sqrt(2), rel=resolution), name
    line = config({"path": [{"line": [0, 0, t], "extrude": False}, {"line": [0.04, 0, t]}]})
    assert geometry(line).route.corners == []


def bad_inputs(two_layers, tmp_path):
    """(scene changes, solver duration or None, what the one error line must contain)."""
    unsupported = tmp_path / "m220.gcode"
    unsupported.write_text(TWO_LAYERS.replace("G1 X34 Y6", "M220 S50\nG1 X34 Y6"))
    plane = tmp_path / "g18.gcode"
    plane.write_text(TWO_LAYERS.replace("G3 X28", "G18\nG3 X28"))
    with_e = tmp_path / "e.gcode"
    with_e.write_text("G21\nG0 Z8 F9000\nG1 X40 E2\n")
    line = [{"line": [0.0, 0.0, 0.008], "extrude": False}, {"line": [0.04, 0.0, 0.008]}]
    return [
        ({"gcode": two_layers, "path": line}, None, f"scene.gcode: got '{two_layers}'; not with scene.path"),
        ({"gcode": str(tmp_path / "none.gcode")}, 1.0, f"{tmp_path / 'none.gcode'}: got"),
        ({"gcode": str(unsupported)}, 1.0, f"{unsupported}:7: got 'M220 S50'"),
        ({"gcode": str(plane)}, 1.0, f"{plane}:8: got 'G18'; arcs in the XY plane only"),
        ({"gcode": str(with_e)}, 1.0, "scene.e_volume: got None"),
        ({"gcode": two_layers, "e_volume": 1e-6}, 1.0, "scene.e_volume: got 1e-06; left out"),
        ({"path": line, "e_volume": 1e-6}, 1.0, "scene.e_volume: got 1e-06; only with scene.gcode"),
        ({"path": line, "layers": 2}, 1.0, "scene.layers: got 2; left out with scene.path"),
        ({"path": line, "layer_height": 0.008}, 1.0, "scene.layer_height: got 0.008; left out with"),
        ({"path": [line[0], {"line": [0.04, 0.0, 0.008], "speed": 0}]}, 1.0, "scene.path[1].speed: got 0"),
        ({"path": [{"line": [0.0, 0.0, 0.002], "extrude": False}, {"line": [0.04, 0.0, 0.002]}]}, 1.0,
         "scene.path[1]: got 'layer 0 at z = 0.002 m'"),
        ({"path": [{"line": [0.0, 0.0, 0.02], "extrude": False}, {"line": [0.04, 0.0, 0.02]}]}, 1.0,
         "scene.path[1]: got 'layer 0 of thickness 0.02 m'; a layer no thicker than"),
        ({"path": [line[0], {"line": [0.02, 0.0, 0.008]}]}, 1.0, "scene.path: got"),
        ({"path": line}, 0.1, "solver.duration: got 0.1; must be >= 0.266667 s"),
    ]


def write_config(tmp_path, scene, duration) -> str:
    raw = {"scene": {**SCENE, **scene}, "material": MATERIAL, "solver": {"duration": duration or 1.0},
           "output": {"interval": 0.05, "fields": []}}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    return str(path)


def test_bad_toolpath_inputs_exit_2_with_one_error_line(two_layers, tmp_path, capsys):
    """Each refusal is exit 2 before any work, one stderr line ``error: <key or file:line>: got
    <value>; <allowed>``, nothing on stdout."""
    for scene, duration, expected in bad_inputs(two_layers, tmp_path):
        path = write_config(tmp_path, scene, duration)
        for command in (["validate", path], ["run", path, "--dry-run", "--out", str(tmp_path / "out")]):
            assert cli.main(command) == 2, (scene, command)
            out, err = capsys.readouterr()
            lines = err.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith("error: ") and expected in lines[0], (expected, err)
            assert not (tmp_path / "out").exists()


def test_validate_refuses_an_unsupported_command_in_a_fresh_interpreter(two_layers, tmp_path):
    """The same through ``python -m warpdfc validate`` (no traceback, exit 2)."""
    scene, duration, expected = bad_inputs(two_layers, tmp_path)[2]
    p = subprocess.run([sys.executable, "-m", "warpdfc", "validate", write_config(tmp_path, scene, duration)],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr.splitlines() == [p.stderr.strip()] and expected in p.stderr, p.stderr


def test_the_refusals_can_be_told_apart_from_a_good_config(two_layers, tmp_path, capsys):
    """The configs above differ from one that validates by their one bad value each."""
    path = write_config(tmp_path, {"gcode": two_layers}, 0.6)
    assert cli.main(["validate", path]) == 0, capsys.readouterr().err
    with pytest.raises(InputError, match=r"solver\.duration"):
        config({"gcode": two_layers}, duration=0.3)


# ------------------------------------------------------------------------------ printing


_RUNS: dict = {}


def run(cfg: dict):
    """Run a case once per module (the checks below share it): its result and scene object."""
    from warpdfc.run.simulation import Simulation

    key = yaml.safe_dump(cfg)
    if key not in _RUNS:
        sim = Simulation(cfg, device="cpu")
        _RUNS[key] = (sim.run(), sim.worlds[0].setup.scene)
    return _RUNS[key]


@pytest.mark.slow
def test_the_nozzle_tip_follows_a_corner_and_an_arc(two_layers):
    """The tip (the bore wall's origin less its padding) at every snapshot is on the path: within
    one step's travel on lines and through the corner (the velocity jumps there), and within the
    chord's sagitta on the arc, ``ARC_SAGITTA`` of the padding, plus one step's travel (events and
    snapshots land on whole steps)."""
    res, scene = run(config({"gcode": two_layers}))
    path, g = scene.plan.path, scene.g
    tip = res.walls["origin"][:, print_scene.NOZZLE] - np.array([0.0, 0.0, g.p_n])
    exact = path.position(res.times)
    error = np.linalg.norm(tip - exact, axis=1)
    step = max(s.speed for s in path.segments) * res.dt
    on_arc = np.array([isinstance(path.segments[k], Arc) for k in path.segment_at(res.times)])
    assert on_arc.sum() >= 8 and (~on_arc).sum() >= 50  # sampled along the arc and elsewhere
    assert error[~on_arc].max() <= step
    assert 0 < error[on_arc].max() <= ARC_SAGITTA * g.p_n + step
    corner = path.times[1]
    before, after = res.walls["velocity"][res.times < corner][-1], res.walls["velocity"][res.times > corner][0]
    np.testing.assert_allclose(before[print_scene.NOZZLE], [0.15, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(after[print_scene.NOZZLE], [0.0, 0.15, 0.0], atol=1e-12)


@pytest.mark.slow
def test_travel_pumps_nothing_and_g1_moves_deposit_their_volume(two_layers):
    """The pump: while the nozzle travels (G0) the piston stands still in the bore and no batch goes
    in (the schedule test above); while G1/G3 extrude it moves down relative to the nozzle at the
    stroke of the flow (``s_z`` per batch volume). That is kinematics, exact.

    Out of the nozzle (a physical outcome, bounded, not exact): with the bore full, the first
    extrusion puts out its G1/G3 volume within one batch (the insertion's granularity; the column
    under the piston is compressed by at most 0.12 batch, measured). Travel puts out more than the
    pump: the strand, anchored to the bed, holds the column where it is while the nozzle rises, so
    the lift draws out the lift over ``s_z`` batches (8 mm, 2.34; measured 2.28 and 2.30 at steps
    of 1.996e-6 and 1.976e-6 s, the piston standing still with a gap growing under it), and the
    strand dragged along the travel draws out more (0.69 and 1.17 batches: it tears at no set
    place, so this part changes with a 1 % change of step). The next extrusion first pushes the
    piston down that gap: its 2.34 batches refilled the bore by 2.25 and 1.63 and put out 0.09 and
    0.71. So by the end more is out than the piston pushed (0.52 and 1.64 batches), by what the
    bore then lacks, which is at most what travel drew out; and no less than it pushed less one
    batch (a bore never ends fuller than full)."""
    res, scene = run(config({"gcode": two_layers}))
    path, b = scene.plan.path, scene.b
    travel_start, lift_end, travel_end, end = path.times[3], path.times[4], path.times[5], path.times[6]
    velocity = res.walls["velocity"]
    travel = (res.times > travel_start + 2 * res.dt) & (res.times < travel_end - 2 * res.dt)
    assert travel.sum() >= 20
    np.testing.assert_allclose(velocity[travel, print_scene.PISTON], velocity[travel, print_scene.NOZZLE], atol=1e-12)
    gap = res.walls["origin"][travel, print_scene.PISTON, 2] - res.walls["origin"][travel, print_scene.NOZZLE, 2]
    assert np.ptp(gap) < 1e-12
    # while extruding, the piston's speed down the bore is the stroke of the cycle's batch (s_z
    # over its volume) times the flow's rate (snapshots off the path's and the batches' times)
    stops = np.concatenate([path.times, b.cycle_start])
    away = np.min(np.abs(res.times[:, None] - stops[None, :]), axis=1) > 2 * res.dt
    extruding = away & np.array([path.segments[k].extrudes for k in path.segment_at(res.times)]) & (res.times < end)
    assert extruding.sum() >= 50
    push = velocity[extruding, print_scene.NOZZLE, 2] - velocity[extruding, print_scene.PISTON, 2]
    cycle = np.searchsorted(b.cycle_start, res.times[extruding], side="right") - 1
    rate = np.array([scene.flow.rate(t) for t in res.times[extruding]])
    np.testing.assert_allclose(push, b.strokes[cycle] * rate, rtol=1e-9)

    deposited = res.series["deposited_volume_t"].value
    at = lambda t: deposited[np.argmin(np.abs(res.times - t))]  # noqa: E731
    batch = batch_volume(scene)
    layer0 = scene.flow.volume(travel_start)
    pushed1 = scene.flow.total - layer0  # the second extrusion's G1 volume
    assert at(travel_start) == pytest.approx(layer0, abs=batch)
    lift = path.segments[3].end[2] - path.segments[3].start[2]
    assert at(lift_end) - at(travel_start) == pytest.approx(lift / b.s_z * batch, abs=batch)  # the column stays put
    drawn = at(travel_end) - at(travel_start)  # out of the nozzle during travel, none of it pumped
    assert at(end) - at(travel_end) <= pushed1 + batch  # the second extrusion: its volume less the refill
    assert scene.flow.total - batch <= at(end) <= scene.flow.total + drawn + batch
    assert res.metrics["extruded_volume"].value == pytest.approx(scene.flow.total, rel=1e-12)


@pytest.mark.slow
def test_layers_follow_from_z_in_a_two_layer_print(two_layers):
    """A particle's layer is the path's layer when it left the bore, and travel belongs to the
    layer it leads to: the particles tagged layer 1 are those out after the first layer's last
    extrusion (drawn out during travel, and put out by the second extrusion), and carry the volume
    out over that time; those tagged layer 0 carry the volume out by then and the start plug. Both
    within one batch: a particle counts whole once more than half of it is out, the volume by the
    part out, and the particles across the tip plane at a time are at most one batch spacing of
    the column (measured: 0.43 batch at the layer's end, 0.52 and 0.46 for layer 1 at steps of
    1.996e-6 and 1.976e-6 s). How that volume compares with the pump's is the test above's; both
    layers count as printed."""
    res, scene = run(config({"gcode": two_layers}))
    assert res.metrics["layers_printed"].value == 2.0
    x = res.fields.get("x")
    assert x is None  # metrics only; the tags are the scene's
    tagged = [scene.vol[scene.layer == k].sum() for k in (0, 1)]
    deposited = res.series["deposited_volume_t"].value
    at = lambda t: deposited[np.argmin(np.abs(res.times - t))]  # noqa: E731
    layer_end, end, batch = scene.plan.layer_end[0], scene.plan.path.times[6], batch_volume(scene)
    assert tagged[0] == pytest.approx(scene.V_dep0 + at(layer_end), abs=batch)
    assert tagged[1] == pytest.approx(at(end) - at(layer_end), abs=batch)
    assert tagged[0] > tagged[1] > 0


@pytest.mark.slow
def test_a_straight_path_prints_as_the_default_pass():
    """``scene.path`` of the default pass (a line along +x at the layer height, then the lift by
    one diameter) prints the straight scene's strand: the same steps and the same particle
    positions within a tenth of float32's spacing at the pass length (the device's positions are
    float32: no particle rounded differently once; the schedule's float64 arithmetic differs in the
    last bits, measured 1.4e-17 m, so they are not bit-identical), and the same metrics to 1e-9.
    The cycle time differs by definition: the straight pass counts the rise to a next layer."""
    straight = print_config(path_length=0.04, nozzle_speed=0.15)
    sc = straight["scene"]
    t, D, L = sc["layer_height"], sc["nozzle_diameter"], sc["path_length"]
    path = [{"line": [0.0, 0.0, t], "extrude": False}, {"line": [L, 0.0, t]},
            {"line": [L, 0.0, t + D], "extrude": False}]
    scene = {k: v for k, v in sc.items() if k not in print_scene.STRAIGHT_ONLY}
    along = validate_config({**straight, "scene": {**scene, "path": path}})
    base, _ = run(straight)
    res, _ = run(along)
    assert res.steps == base.steps and res.dt == base.dt
    float32_spacing = float(np.spacing(np.float32(L)))
    np.testing.assert_allclose(res.fields["x"], base.fields["x"], rtol=0, atol=0.1 * float32_spacing)
    np.testing.assert_allclose(res.walls["origin"], base.walls["origin"], rtol=0, atol=0.1 * float32_spacing)
    for name, value in base.metrics.items():
        if name != "cycle_time":
            assert res.metrics[name].value == pytest.approx(value.value, rel=1e-9, nan_ok=True), name


@pytest.mark.parametrize("name,layers", [("print-corner.yaml", 1), ("print-square-wall.yaml", 3),
                                         ("print-hollow-cylinder.yaml", 3)])
def test_the_toolpath_configs_validate(name, layers):
    """The shipped configs: the L round a corner (scene.path), the square wall and the hollow
    cylinder (their G-code files, relative to the config's folder); layers from Z."""
    from pathlib import Path

    cfg = load_config(str(Path(__file__).resolve().parents[1] / "configs" / name))
    assert geometry(cfg).layers == layers


@pytest.mark.slow
def test_the_corner_section_is_reported_against_the_straight_part(two_layers):
    """The two-layer print's right-angle corner is measured in the first layer only (the second
    does not pass over it) against its straight part. This print's stations are slabs of 1 mm
    holding one to four particles, so its ratio scatters with round-off (area ratio 1.33 and 1.24,
    width ratio 1.21 and 1.23, in two runs that differ only in their snapshot stops, against
    sqrt(2) for a sharp corner): it is checked to be measured, not for its value; the value's check
    is the lattice strand's above."""
    res, scene = run(config({"gcode": two_layers}))
    assert res.metrics["corner_sharp_ratio"].value == pytest.approx(math.sqrt(2))
    on_corner = scene.g.route.passes([c.point for c in scene.g.route.corners], 0.5 * scene.g.W_st)
    assert on_corner[:, 0].tolist() == [True, False]
    for name in ("corner_area_ratio", "corner_width_ratio"):
        assert math.isfinite(res.metrics[name].value) and res.metrics[name].value > 0, name
