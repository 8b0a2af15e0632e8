"""Sweep expansion, case ids and the case table (pure Python, no Warp)."""
from __future__ import annotations

import copy

import pytest

from warpdfc.validation.sweep import load_config, validate_config
from warpdfc.errors import InputError
from warpdfc.validation.sweep import Case, case_id, case_table, expand_sweep, param_keys
from warpdfc.validation import case as validation_case


@pytest.fixture(autouse=True)
def _no_scene_checks(monkeypatch):
    """Test the sweep alone: no scene checks (`warpdfc.validation.case.check_scene`)."""
    monkeypatch.setattr(validation_case, "check_scene", lambda cfg: None)


def _cfg(sweep=None, **extra):
    cfg = {"name": "t", "scene": {"kind": "print"}, **extra}
    if sweep is not None:
        cfg["sweep"] = sweep
    return cfg


CONTRACT_SWEEP = {
    "grid": {"scene.nozzle_speed": [0.03, 0.05], "scene.layer_height": [0.01, 0.015]},
    "zip": {"material.tau0": [50, 400], "material.eta_inf": [10, 40]},
    "cases": [{"material.n": 0.8}, {"material.n": 1.2}],
}


def test_no_sweep_is_one_case():
    cases = expand_sweep(_cfg())
    assert len(cases) == 1 and isinstance(cases[0], Case)
    assert cases[0].params == {} and "sweep" not in cases[0].config
    assert cases[0].config == validate_config(_cfg())
    assert param_keys(cases) == []
    assert case_table(cases).splitlines()[0].strip() == "id"
    assert cases[0].id in case_table(cases)
    # an empty sweep is no sweep
    assert [c.id for c in expand_sweep(_cfg({}))] == [cases[0].id]
    assert [c.id for c in expand_sweep(_cfg({"grid": {}}))] == [cases[0].id]


def test_grid_product_and_order():
    cases = expand_sweep(_cfg({"grid": {"material.tau0": [50, 100, 200],
                                        "material.eta_inf": [10, 20]}}))
    assert len(cases) == 6
    assert [tuple(c.params.values()) for c in cases] == [
        (50.0, 10.0), (50.0, 20.0), (100.0, 10.0), (100.0, 20.0), (200.0, 10.0), (200.0, 20.0)]
    assert param_keys(cases) == ["material.tau0", "material.eta_inf"]
    for c in cases:
        assert c.config["material"]["tau0"] == c.params["material.tau0"]
        assert c.config["material"]["eta_inf"] == c.params["material.eta_inf"]
        assert "sweep" not in c.config and c.config["name"] == "t"


def test_zip():
    cases = expand_sweep(_cfg({"zip": {"material.tau0": [50, 400], "material.eta_inf": [10, 40]}}))
    assert [c.params for c in cases] == [{"material.tau0": 50.0, "material.eta_inf": 10.0},
                                         {"material.tau0": 400.0, "material.eta_inf": 40.0}]


def test_zip_length_mismatch():
    with pytest.raises(InputError) as ei:
        expand_sweep(_cfg({"zip": {"material.tau0": [50, 400], "material.eta_inf": [10, 20, 40]}}))
    msg = str(ei.value)
    assert msg.startswith("sweep.zip:") and "material.tau0: 2" in msg
    assert "material.eta_inf: 3" in msg and "same length" in msg


def test_cases_fill_missing_keys_with_base_values():
    cases = expand_sweep(_cfg({"cases": [{"material.n": 0.8}, {"material.tau0": 300}]}))
    assert param_keys(cases) == ["material.n", "material.tau0"]
    assert cases[0].params == {"material.n": 0.8, "material.tau0": 100.0}
    assert cases[1].params == {"material.n": 1.0, "material.tau0": 300.0}


def test_combined_product_contract_example():
    cases = expand_sweep(_cfg(CONTRACT_SWEEP))
    assert len(cases) == 16
    assert param_keys(cases) == ["scene.nozzle_speed", "scene.layer_height", "material.tau0",
                                 "material.eta_inf", "material.n"]
    # grid outermost, then zip, then cases
    first = [tuple(c.params.values()) for c in cases[:4]]
    assert first == [(0.03, 0.01, 50.0, 10.0, 0.8), (0.03, 0.01, 50.0, 10.0, 1.2),
                     (0.03, 0.01, 400.0, 40.0, 0.8), (0.03, 0.01, 400.0, 40.0, 1.2)]
    assert cases[-1].params == {"scene.nozzle_speed": 0.05, "scene.layer_height": 0.015,
                                "material.tau0": 400.0, "material.eta_inf": 40.0,
                                "material.n": 1.2}
    ids = [c.id for c in cases]
    assert len(set(ids)) == 16
    assert all(len(i) == 10 and int(i, 16) >= 0 for i in ids)


def test_load_config_validates_sweep(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("scene: {kind: print}\nsweep:\n  grid: {material.tau0: [50, -1]}\n")
    with pytest.raises(InputError) as ei:
        load_config(str(p))
    assert str(ei.value).startswith("sweep.grid.material.tau0[1]: got -1; must be a number >= 0")


def test_ids_stable_under_reordering():
    a = expand_sweep(_cfg(CONTRACT_SWEEP))
    reordered = {
        "cases": [{"material.n": 1.2}, {"material.n": 0.8}],
        "zip": {"material.eta_inf": [40, 10], "material.tau0": [400, 50]},
        "grid": {"scene.layer_height": [0.015, 0.01], "scene.nozzle_speed": [0.05, 0.03]},
    }
    b = expand_sweep(_cfg(reordered))
    assert {c.id for c in a} == {c.id for c in b}
    by_id = {c.id: c for c in b}
    for c in a:
        assert by_id[c.id].config == c.config
        assert by_id[c.id].params == {k: c.params[k] for k in by_id[c.id].params}
    # a sweep case equals the single run of the same config; the name does not count
    one = _cfg(name="other", material={"tau0": 50, "eta_inf": 10, "n": 0.8},
               scene={"kind": "print", "nozzle_speed": 0.03, "layer_height": 0.01})
    assert expand_sweep(one)[0].id == a[0].id
    # ints and floats resolve alike; key order in the file does not matter
    assert case_id(validate_config(_cfg(material={"tau0": 50, "n": 1}))) == \
        case_id(validate_config(_cfg(material={"n": 1.0, "tau0": 50.0})))
    # the case's own config expands to the same id
    assert expand_sweep(a[3].config)[0].id == a[3].id


def test_ids_change_with_physics_and_seed():
    base = expand_sweep(_cfg())[0].id
    assert expand_sweep(_cfg(seed=2))[0].id != base
    assert expand_sweep(_cfg(material={"tau0": 101}))[0].id != base
    assert expand_sweep(_cfg(device="cpu"))[0].id == base  # where it runs is not the case


def test_case_table():
    cases = expand_sweep(_cfg({"grid": {"material.tau0": [50, 400]},
                               "cases": [{"solver.dt": "auto"}, {"solver.dt": 1e-6}]}))
    lines = case_table(cases).splitlines()
    assert len(lines) == 5
    assert lines[0].split() == ["id", "material.tau0", "solver.dt"]
    for line, c in zip(lines[1:], cases):
        assert line.split()[0] == c.id
    assert lines[1].split()[1:] == ["50", "auto"]
    assert lines[4].split()[1:] == ["400", "1e-06"]
    # the columns line up
    col = lines[0].index("material.tau0")
    assert all(line[col:].split()[0] in ("material.tau0", "50", "400") for line in lines)


@pytest.mark.parametrize("sweep,substrings", [
    ({"grid": {"material.tua0": [1, 2]}}, ["sweep.grid.material.tua0", "unknown key", "tau0"]),
    ({"zip": {"solver.dtt": [1e-6]}}, ["sweep.zip.solver.dtt", "unknown key"]),
    ({"cases": [{"scene.cone": "mini"}]}, ["sweep.cases[0].scene.cone", "unknown key",
                                           "kind print"]),
    ({"grid": {"material.tau0": []}}, ["sweep.grid.material.tau0", "non-empty list"]),
    ({"grid": {"material.tau0": 50}}, ["sweep.grid.material.tau0", "got 50", "list"]),
    ({"zip": {"material.tau0": []}}, ["sweep.zip.material.tau0", "non-empty"]),
    ({"grid": {"material.tau0": [50, "x"]}}, ["sweep.grid.material.tau0[1]", "'x'", ">= 0"]),
    ({"zip": {"material.n": [1, 0]}}, ["sweep.zip.material.n[1]", "got 0", "> 0"]),
    ({"cases": [{"material.n": 1}, {"material.n": -1}]}, ["sweep.cases[1].material.n", "-1"]),
    ({"grid": {"material.tau0": [1, 2]}, "zip": {"material.tau0": [3, 4]}},
     ["sweep.zip.material.tau0", "already swept in sweep.grid"]),
    ({"grid": {"material.tau0": [1, 2]}, "cases": [{"material.tau0": 3}]},
     ["sweep.cases[0].material.tau0", "already swept in sweep.grid"]),
    ({"grid": {"material.tau0": [50, 50.0]}}, ["sweep", "same config", "every case must differ"]),
    ({"cases": [{}, {"material.tau0": 100}]}, ["sweep", "same config"]),
    ({"grid": {"name": ["a", "b"]}}, ["sweep.grid.name", "cannot be swept"]),
    ({"grid": {"scene.kind": ["print", "slump"]}}, ["sweep.grid.scene.kind", "cannot be swept"]),
    ({"grid": {"material": [{}]}}, ["sweep.grid.material", "leaf"]),
    ({"grid": {"material.aggregate_radius.min": [0.001]}},
     ["sweep.grid.material.aggregate_radius.min", "unknown key"]),
    ({"cases": {"material.n": 1}}, ["sweep.cases", "list"]),
    ({"cases": [3]}, ["sweep.cases[0]", "mapping"]),
    ({"grd": {}}, ["sweep.grd", "unknown key", "grid, zip, cases"]),
    ([1], ["sweep", "mapping"]),
    # valid values, invalid together: the message names the case
    ({"grid": {"scene.nozzle_speed": [0.05, 0.2], "scene.layer_height": [0.01, 0.015]}},
     ["scene.layer_height: got 0.015", "nozzle_diameter * sqrt", "sweep case 4 of 4",
      "scene.nozzle_speed=0.2", "scene.layer_height=0.015"]),
    ({"zip": {"solver.duration": [1.0, 0.01]}}, ["output.interval", "sweep case 2 of 2",
                                                 "solver.duration=0.01"]),
])
def test_bad_sweeps(sweep, substrings):
    with pytest.raises(InputError) as ei:
        expand_sweep(_cfg(sweep))
    msg = str(ei.value)
    for s in substrings:
        assert s in msg, (s, msg)
    assert "\n" not in msg
    # validate_config reports the same problem
    with pytest.raises(InputError) as ei2:
        validate_config(_cfg(copy.deepcopy(sweep)))
    assert str(ei2.value) == msg


def test_sweep_combination_can_fix_base_cross_check():
    # the base alone (layer 0.03 with the default speeds) is too high, but every case is fine
    cfg = _cfg({"grid": {"scene.extrusion_speed": [0.15, 0.2]}},
               scene={"kind": "print", "layer_height": 0.03})
    assert len(expand_sweep(validate_config(cfg))) == 2


def test_scene_hook_runs_per_case(monkeypatch):
    seen = []
    monkeypatch.setattr(validation_case, "check_scene", lambda cfg: seen.append(cfg["material"]["tau0"]))
    expand_sweep(_cfg({"grid": {"material.tau0": [50, 400]}}))
    assert seen == [50.0, 400.0]
