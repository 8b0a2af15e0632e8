"""Config loading and validation (pure Python, no Warp)."""
from __future__ import annotations

import copy
import math
import re
from pathlib import Path

import numpy as np
import pytest

from warpdfc.config.keys import MATERIAL, aggregate_radius_range, radius_distribution
from warpdfc.validation.keys import long_name_of, units_of
from warpdfc.config.loading import dump_config, parse_override
from warpdfc.validation.sweep import load_config, validate_config
from warpdfc.config.schema import set_dotted
from warpdfc.errors import InputError
from warpdfc.validation import case as validation_case

CONTRACT = Path(__file__).resolve().parents[1] / ".." / "shared" / "CONTRACT.md"
CONTRACT_CANDIDATES = [Path("/work/shared/CONTRACT.md"), CONTRACT]

PRINT = {"scene": {"kind": "print"}}


@pytest.fixture(autouse=True)
def _no_scene_checks(monkeypatch):
    """Test the schema alone: no scene checks (`warpdfc.validation.case.check_scene`)."""
    monkeypatch.setattr(validation_case, "check_scene", lambda cfg: None)


def _print(**sections):
    cfg = copy.deepcopy(PRINT)
    cfg.update(sections)
    return cfg


@pytest.fixture
def npz(tmp_path):
    p = tmp_path / "beads.npz"
    np.savez(p, x=np.zeros((2, 3)), r=np.full(2, 0.002))
    return str(p)


def _write(tmp_path, text: str, name="c.yaml") -> str:
    p = tmp_path / name
    p.write_text(text)
    return str(p)


# --- defaults and round trip ------------------------------------------------------------------

def test_defaults_filled():
    cfg = validate_config(PRINT)
    assert cfg["name"] == "warpdfc" and cfg["device"] == "auto" and cfg["seed"] == 1
    assert list(cfg["material"]) == list(MATERIAL)
    assert cfg["material"]["E_Nm"] == 5e4 and isinstance(cfg["material"]["E_Nm"], float)
    assert cfg["material"]["sigma_t"] == 2500.0 and cfg["material"]["mu_a"] is None
    assert cfg["scene"] == {"kind": "print", "nozzle_diameter": 0.02, "nozzle_speed": 0.05,
                            "extrusion_speed": 0.05, "layer_height": 0.012, "layers": 1,
                            "path_length": 0.15, "stations": 5, "substrate_padding": None,
                            "nozzle_padding": None, "deposition": "nozzle", "cycle_time": None}
    assert cfg["solver"]["dt"] == "auto" and cfg["solver"]["gravity"] == [0.0, 0.0, -9.81]
    assert cfg["solver"]["integrator"] == "symplectic_euler"
    assert cfg["solver"]["history_slots"] == "auto" and cfg["solver"]["check_dt"] is True
    assert cfg["material"]["A_thix"] == 0.0
    assert cfg["material"]["static_friction"] is None and cfg["material"]["rolling"] is None
    assert cfg["output"] == {"interval": 0.05, "fields": ["x"]}
    assert "sweep" not in cfg


def test_idempotent_and_input_untouched():
    raw = _print(material={"tau0": 200})
    before = copy.deepcopy(raw)
    once = validate_config(raw)
    assert raw == before
    assert validate_config(once) == once
    assert once["material"]["tau0"] == 200.0 and isinstance(once["material"]["tau0"], float)


@pytest.mark.parametrize("kind,key,default", [
    ("slump", "cone", "mini"), ("slump", "spread_time", 1.0), ("shear", "periodic", False),
    ("shear", "normal_stress", 0.0), ("bed", "particles", 1000), ("bed", "lattice_spacing", None),
    ("bed", "jitter", 0.05), ("bed", "box_aspect", 1.0),
])
def test_scene_defaults(kind, key, default):
    assert validate_config({"scene": {"kind": kind}})["scene"][key] == default


def test_particles_scene_and_walls(npz):
    walls = [
        {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 2]},
        {"type": "cylinder", "point": [0, 0, 0], "radius": 0.05, "padding": 0.001,
         "material": {"tau0": 10, "E_Nm": 1e5}},
        {"type": "cone", "point": [0, 0, 0], "radius_bottom": 0.05, "radius_top": 0.0,
         "height": 0.1, "velocity": [0, 0, 0.01]},
        {"type": "box", "lo": [0, 0, 0], "hi": [1, 1, 1], "open_top": True},
    ]
    cfg = validate_config({"scene": {"kind": "particles", "file": npz, "walls": walls}})
    w = cfg["scene"]["walls"]
    assert w[0]["normal"] == [0.0, 0.0, 1.0] and w[0]["padding"] is None
    assert w[0]["velocity"] == [0.0, 0.0, 0.0] and w[0]["material"] == {}
    assert w[1]["axis"] == [0.0, 0.0, 1.0] and w[1]["inside"] is True and w[1]["length"] is None
    assert w[1]["material"] == {"E_Nm": 1e5, "tau0": 10.0}
    assert w[2]["velocity"] == [0.0, 0.0, 0.01]
    assert w[3]["inside"] is True and w[3]["open_top"] is True
    assert validate_config(cfg) == cfg
    # normalised vectors are stable under re-validation
    tilted = validate_config({"scene": {"kind": "particles", "file": npz, "walls": [
        {"type": "plane", "point": [0, 0, 0], "normal": [1, 1, 1]}]}})
    assert validate_config(tilted) == tilted
    assert math.isclose(sum(c * c for c in tilted["scene"]["walls"][0]["normal"]), 1.0)


def test_relative_file_is_relative_to_config(tmp_path, npz):
    path = _write(tmp_path, "scene: {kind: particles, file: beads.npz}\n")
    cfg = load_config(path)
    assert cfg["scene"]["file"] == npz and Path(cfg["scene"]["file"]).is_absolute()


def test_aggregate_radius_forms():
    m = validate_config(_print(material={"aggregate_radius": {
        "distribution": "fuller", "min": 0.001, "max": 0.004}}))["material"]
    assert radius_distribution(m) == {"distribution": "fuller", "min": 0.001, "max": 0.004}
    assert aggregate_radius_range(m) == (0.001, 0.004)
    m = validate_config(PRINT)["material"]
    assert radius_distribution(m) == {"distribution": "constant", "value": 0.002}
    m = validate_config(_print(material={"aggregate_radius": {
        "distribution": "constant", "value": 0.003}}))["material"]
    assert aggregate_radius_range(m) == (0.003, 0.003)


def test_yaml_exponent_floats_and_round_trip(tmp_path):
    path = _write(tmp_path, "scene: {kind: print}\nmaterial: {E_Nm: 5e4, E_Na: 1E8}\n"
                            "solver: {dt: 1e-6}\n")
    cfg = load_config(path)
    assert cfg["material"]["E_Nm"] == 5e4 and cfg["solver"]["dt"] == 1e-6
    again = load_config(_write(tmp_path, dump_config(cfg), "again.yaml"))
    assert again == cfg


def _contract_yaml() -> str:
    for p in CONTRACT_CANDIDATES:
        if p.exists():
            m = re.search(r"## Config \(YAML\)\n```yaml\n(.*?)```", p.read_text(), re.S)
            if m:
                return m.group(1)
    pytest.skip("CONTRACT.md not found")


def test_contract_example_loads(tmp_path):
    cfg = load_config(_write(tmp_path, _contract_yaml()))
    assert cfg["name"] == "print-window" and cfg["scene"]["kind"] == "print"
    assert cfg["solver"]["duration"] == 2.0 and cfg["output"]["fields"] == ["x", "v"]
    assert cfg["sweep"]["grid"]["scene.nozzle_speed"] == [0.03, 0.05]
    assert cfg["sweep"]["cases"] == [{"material.n": 0.8}, {"material.n": 1.2}]


# --- --set ------------------------------------------------------------------------------------

@pytest.mark.parametrize("item,key,value", [
    ("material.tau0=200", "material.tau0", 200),
    ("solver.dt=auto", "solver.dt", "auto"),
    ("material.sigma_t=null", "material.sigma_t", None),
    ("solver.gravity=[0,0,-9.81]", "solver.gravity", [0, 0, -9.81]),
    ("solver.dt=1e-6", "solver.dt", 1e-6),
    ("name=a=b", "name", "a=b"),
])
def test_parse_override(item, key, value):
    assert parse_override(item) == (key, value)


def test_rest_strain_defaults_to_zero_and_sweeps(tmp_path):
    """``material.rest_strain`` (1): 0 by default (t_rest restarts at the first flowing step),
    settable with --set and sweepable like any material number, also as a wall override."""
    from warpdfc.validation.sweep import expand_sweep

    assert validate_config(PRINT)["material"]["rest_strain"] == 0.0
    path = _write(tmp_path, "scene: {kind: print}\nmaterial: {A_thix: 100}\n")
    assert load_config(path, ["material.rest_strain=0.02"])["material"]["rest_strain"] == 0.02
    cases = expand_sweep(_with(material__A_thix=100.0, sweep={"grid": {"material.rest_strain": [0, 0.02]}}))
    assert [c.config["material"]["rest_strain"] for c in cases] == [0.0, 0.02]
    assert units_of("material.rest_strain") == "1"


def test_set_overrides(tmp_path):
    path = _write(tmp_path, "scene: {kind: print}\nmaterial: {tau0: 50}\n")
    cfg = load_config(path, ["material.tau0=200", "solver.dt=2e-6", "material.sigma_t=null",
                             "solver.gravity=[0,0,-1]", "scene.layers=3", "seed=7"])
    assert cfg["material"]["tau0"] == 200.0 and cfg["solver"]["dt"] == 2e-6
    assert cfg["material"]["sigma_t"] is None and cfg["solver"]["gravity"] == [0.0, 0.0, -1.0]
    assert cfg["scene"]["layers"] == 3 and cfg["seed"] == 7
    # later --set wins
    assert load_config(path, ["material.tau0=1", "material.tau0=2"])["material"]["tau0"] == 2.0


@pytest.mark.parametrize("sets,substrings", [
    (["material.tau0"], ["--set", "material.tau0", "KEY=VALUE"]),
    (["=3"], ["--set", "KEY=VALUE"]),
    (["material.tua0=200"], ["material.tua0", "unknown key", "tau0"]),
    (["scene.shear_rate=3"], ["scene.shear_rate", "unknown key", "kind print"]),
    (["material.tau0=-5"], ["material.tau0", "-5", ">= 0", "Pa"]),
    (["solver.dt=-1e-6"], ["solver.dt", "-1e-06", "'auto' or a number > 0"]),
    (["solver.gravity=[0,0"], ["--set solver.gravity", "YAML"]),
    (["sweep.grid={}"], ["--set sweep.grid", "sweep"]),
])
def test_set_errors(tmp_path, sets, substrings):
    path = _write(tmp_path, "scene: {kind: print}\n")
    with pytest.raises(InputError) as ei:
        load_config(path, sets)
    msg = str(ei.value)
    for s in substrings:
        assert s in msg, (s, msg)
    assert "\n" not in msg


# --- file errors ------------------------------------------------------------------------------

def test_missing_file(tmp_path):
    p = str(tmp_path / "nope.yaml")
    with pytest.raises(InputError) as ei:
        load_config(p)
    assert ei.value.key == p and p in str(ei.value)


@pytest.mark.parametrize("text,substring", [
    ("scene: {kind: print\n", "invalid YAML"),
    ("- 1\n- 2\n", "mapping"),
    ("", "empty"),
    ("seed: 1\nseed: 2\nscene: {kind: print}\n", "duplicate key"),
])
def test_bad_yaml(tmp_path, text, substring):
    p = _write(tmp_path, text)
    with pytest.raises(InputError) as ei:
        load_config(p)
    msg = str(ei.value)
    assert p in msg and substring in msg and "\n" not in msg


# --- the table of bad configs -----------------------------------------------------------------

def _with(**dotted):
    cfg = copy.deepcopy(PRINT)
    for k, v in dotted.items():
        set_dotted(cfg, k.replace("__", "."), v)
    return cfg


def _particles(file, walls):
    return {"scene": {"kind": "particles", "file": file, "walls": walls}}


PLANE = {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}

BAD = [
    # (id, config or callable(npz)->config, substrings)
    ("neg E_Nm", _with(material__E_Nm=-5e4), ["material.E_Nm", "-50000.0", "> 0", "Pa"]),
    ("zero E_Na", _with(material__E_Na=0), ["material.E_Na", "got 0", "> 0"]),
    ("neg density", _with(material__density=-1), ["material.density", "-1", "> 0", "kg m-3"]),
    ("n zero", _with(material__n=0), ["material.n", "got 0", "> 0 and <= 3"]),
    ("n negative", _with(material__n=-0.5), ["material.n", "-0.5", "> 0"]),
    ("n too big", _with(material__n=4), ["material.n", "got 4", "<= 3"]),
    ("neg tau0", _with(material__tau0=-1.0), ["material.tau0: got -1.0; must be a number >= 0 (Pa)"]),
    ("kappa0 < 1", _with(material__kappa0=0.5), ["material.kappa0", "0.5", ">= 1"]),
    ("sigma_t zero", _with(material__sigma_t=0), ["material.sigma_t", "null (no cap)", "> 0"]),
    ("mu_a neg", _with(material__mu_a=-1), ["material.mu_a", "-1", "null"]),
    ("NaN", _with(material__eta_inf=float("nan")), ["material.eta_inf", "nan", "a number > 0"]),
    ("inf", _with(material__eta_inf=float("inf")), ["material.eta_inf", "inf"]),
    ("string for number", _with(material__tau0="abc"), ["material.tau0", "'abc'", "a number"]),
    ("bool for number", _with(material__tau0=True), ["material.tau0", "True", "a number"]),
    ("bool for int", _with(seed=True), ["seed", "True", "integer"]),
    ("neg seed", _with(seed=-1), ["seed", "-1", "integer >= 0"]),
    ("float seed", _with(seed=1.5), ["seed", "1.5", "integer"]),
    ("unknown top", dict(PRINT, materail={}), ["materail", "unknown key", "top-level",
                                               "did you mean material"]),
    ("unknown material", _with(material__tua0=1),
     ["material.tua0: unknown key; allowed keys in material: density, aggregate_radius"]),
    ("unknown solver", _with(solver__dtt=1), ["solver.dtt", "unknown key", "dt"]),
    ("unknown output", _with(output__field=["x"]), ["output.field", "unknown key", "fields"]),
    ("unknown scene key", _with(scene__cone="mini"), ["scene.cone", "unknown key",
                                                      "kind print", "nozzle_diameter"]),
    ("section not mapping", _with(material=[1, 2]), ["material", "[1, 2]", "mapping"]),
    ("bad device", _with(device="gpu"), ["device", "'gpu'", "cuda:N"]),
    ("bad name", _with(name="a/b"), ["name", "'a/b'", "letters"]),
    ("bad integrator", _with(solver__integrator="rk4"), ["solver.integrator", "'rk4'",
                                                         "symplectic_euler, velocity_verlet"]),
    ("bad scene kind", {"scene": {"kind": "pour"}}, ["scene.kind", "'pour'",
                                                     "print, slump, shear, particles, bed"]),
    ("missing scene.kind", {"scene": {"layers": 1}}, ["scene.kind", "missing", "print"]),
    ("missing scene", {}, ["scene.kind", "missing"]),
    ("dt negative", _with(solver__dt=-1e-6), ["solver.dt", "-1e-06", "'auto' or a number > 0"]),
    ("dt string", _with(solver__dt="fast"), ["solver.dt", "'fast'", "'auto'"]),
    ("duration 0", _with(solver__duration=0), ["solver.duration", "got 0", "> 0"]),
    ("safety > 1", _with(solver__safety=1.5), ["solver.safety", "1.5", "<= 1"]),
    ("history_slots 0", _with(solver__history_slots=0), ["solver.history_slots", "got 0",
                                                         "integer >= 1 and <= 256"]),
    ("history_slots 257", _with(solver__history_slots=257), ["solver.history_slots", "257", "'auto'"]),
    ("history_slots word", _with(solver__history_slots="many"), ["solver.history_slots", "many", "'auto'"]),
    ("coordination 0", _with(solver__coordination=0), ["solver.coordination", "got 0"]),
    ("check_dt not bool", _with(solver__check_dt="yes"), ["solver.check_dt", "'yes'",
                                                          "true or false"]),
    ("gravity 2", _with(solver__gravity=[0, -9.81]), ["solver.gravity", "[0, -9.81]",
                                                      "3 finite numbers"]),
    ("interval > duration", _with(output__interval=2.0, solver__duration=1.0),
     ["output.interval", "2.0", "<= solver.duration = 1"]),
    ("duplicate fields", _with(output__fields=["x", "v", "x"]), ["output.fields[2]", "'x'",
                                                                "duplicate"]),
    ("bad field", _with(output__fields=["x", "p"]), ["output.fields[1]", "'p'", "x, v, w, f, q"]),
    ("fields not list", _with(output__fields="x"), ["output.fields", "'x'", "list"]),
    ("layer too high", _with(scene__layer_height=0.03),
     ["scene.layer_height", "0.03", "nozzle_diameter * sqrt(extrusion_speed / nozzle_speed)",
      "0.02 m"]),
    ("nozzle too fast", _with(scene__nozzle_speed=2), ["scene.nozzle_speed", "got 2", "<= 1"]),
    ("layers 0", _with(scene__layers=0), ["scene.layers", "got 0", "integer >= 1"]),
    ("neg padding", _with(scene__substrate_padding=-0.001), ["scene.substrate_padding",
                                                            "-0.001", ">= 0"]),
    ("bad cone", {"scene": {"kind": "slump", "cone": "huge"}}, ["scene.cone", "'huge'",
                                                                "mini, abrams"]),
    ("shear periodic int", {"scene": {"kind": "shear", "periodic": 1}}, ["scene.periodic",
                                                                         "true or false"]),
    ("bed jitter 0.5", {"scene": {"kind": "bed", "jitter": 0.5}}, ["scene.jitter", "0.5",
                                                                   ">= 0 and < 0.5"]),
    ("bed particles 0", {"scene": {"kind": "bed", "particles": 0}}, ["scene.particles",
                                                                     "got 0"]),
    ("radius min > max", _with(material__aggregate_radius={"distribution": "uniform",
                                                           "min": 0.004, "max": 0.002}),
     ["material.aggregate_radius.min", "0.004", "<= material.aggregate_radius.max"]),
    ("radius bad dist", _with(material__aggregate_radius={"distribution": "normal",
                                                          "min": 0.001, "max": 0.002}),
     ["material.aggregate_radius.distribution", "'normal'", "constant, uniform, fuller"]),
    ("radius constant with min", _with(material__aggregate_radius={
        "distribution": "constant", "value": 0.002, "min": 0.001}),
     ["material.aggregate_radius.min", "unknown key", "value"]),
    ("radius negative", _with(material__aggregate_radius=-0.002),
     ["material.aggregate_radius", "-0.002", "> 0"]),
    ("missing particles file", lambda f: _particles(f + ".missing.npz", []),
     ["scene.file", ".missing.npz", "no such file"]),
    ("particles file not npz", lambda f: _particles(f[:-4] + ".csv", []),
     ["scene.file", ".csv", ".npz"]),
    ("particles file missing key", {"scene": {"kind": "particles"}}, ["scene.file", "missing"]),
    ("bad wall type", lambda f: _particles(f, [PLANE, {"type": "sphere"}]),
     ["scene.walls[1].type", "'sphere'", "plane, cylinder, cone, box"]),
    ("wall missing type", lambda f: _particles(f, [{"point": [0, 0, 0]}]),
     ["scene.walls[0].type", "missing"]),
    ("zero normal", lambda f: _particles(f, [dict(PLANE, normal=[0, 0, 0])]),
     ["scene.walls[0].normal", "[0, 0, 0]", "not all zero"]),
    ("box hi <= lo", lambda f: _particles(f, [{"type": "box", "lo": [0, 0, 0],
                                               "hi": [1, 0, 1]}]),
     ["scene.walls[0].hi", "[1, 0, 1]", "> scene.walls[0].lo", "y"]),
    ("cylinder radius 0", lambda f: _particles(f, [PLANE, {"type": "cylinder",
                                                           "point": [0, 0, 0], "radius": 0}]),
     ["scene.walls[1].radius", "got 0", "> 0"]),
    ("cylinder missing radius", lambda f: _particles(f, [{"type": "cylinder",
                                                          "point": [0, 0, 0]}]),
     ["scene.walls[0].radius", "missing"]),
    ("cone both radii 0", lambda f: _particles(f, [{"type": "cone", "point": [0, 0, 0],
                                                    "radius_bottom": 0, "radius_top": 0,
                                                    "height": 0.1}]),
     ["scene.walls[0].radius_top", "not both be 0"]),
    ("wall unknown key", lambda f: _particles(f, [dict(PLANE, radius=1)]),
     ["scene.walls[0].radius", "unknown key", "type plane", "normal"]),
    ("wall material unknown", lambda f: _particles(f, [dict(PLANE, material={"density": 1})]),
     ["scene.walls[0].material.density", "unknown key", "tau0"]),
    ("wall material neg", lambda f: _particles(f, [dict(PLANE, material={"tau0": -1})]),
     ["scene.walls[0].material.tau0", "-1", ">= 0"]),
    ("wall velocity nan", lambda f: _particles(f, [dict(PLANE, velocity=[0, float("nan"), 0])]),
     ["scene.walls[0].velocity", "nan", "finite"]),
    ("walls not list", lambda f: _particles(f, PLANE), ["scene.walls", "list"]),
    ("sweep unknown block", _with(sweep={"grd": {}}), ["sweep.grd", "unknown key", "grid"]),
    ("rest_strain negative", _with(material__rest_strain=-0.01), ["material.rest_strain", "-0.01", ">= 0"]),
    ("rest_strain not a number", _with(material__rest_strain="few"),
     ["material.rest_strain", "'few'", "must be a number >= 0"]),
    ("rest_strain null", _with(material__rest_strain=None), ["material.rest_strain", "None", "a number"]),
    ("wall rest_strain neg", lambda f: _particles(f, [dict(PLANE, material={"rest_strain": -1})]),
     ["scene.walls[0].material.rest_strain", "-1", ">= 0"]),
]


@pytest.mark.parametrize("cfg,substrings", [(c, s) for _, c, s in BAD],
                         ids=[i for i, _, _ in BAD])
def test_bad_config(npz, cfg, substrings):
    if callable(cfg):
        cfg = cfg(npz)
    with pytest.raises(InputError) as ei:
        validate_config(cfg)
    msg = str(ei.value)
    for s in substrings:
        assert s in msg, (s, msg)
    assert "\n" not in msg and msg.split(":")[0] == ei.value.key


def test_bad_table_is_big_enough():
    assert len(BAD) >= 25


# --- units lookup -----------------------------------------------------------------------------

def test_units_and_long_names():
    assert units_of("material.tau0") == "Pa"
    assert units_of("material.eta_inf") == "Pa s"
    assert units_of("material.n") == "1"
    assert units_of("scene.nozzle_speed") == "m s-1"
    assert units_of("scene.shear_rate") == "s-1"
    assert units_of("solver.dt") == "s"
    assert units_of("seed") == "1"
    assert long_name_of("material.tau0") == "shear yield stress"
    assert long_name_of("scene.layer_height") == "layer height"
    with pytest.raises(KeyError):
        units_of("material.tua0")


# --- the scenes hook --------------------------------------------------------------------------

def test_scene_hook_called(monkeypatch):
    seen = []

    def check_scene(cfg):
        seen.append(cfg["scene"]["kind"])
        if cfg["scene"]["layers"] > 5:
            raise InputError("scene.layers", cfg["scene"]["layers"], "must be <= 5 here")

    monkeypatch.setattr(validation_case, "check_scene", check_scene)
    validate_config(PRINT)
    assert seen == ["print"]
    with pytest.raises(InputError, match="scene.layers"):
        validate_config(_with(scene__layers=6))
