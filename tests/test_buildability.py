"""Buildability in the print scene (``scene.deposition: block``): the ready-made strand blocks,
the failure record, and Roussel's criteria on small walls (CPU). What these measured, and why the
thresholds are what they are: ``docs/buildability.md``.

The material: 3 mm aggregates in 1 mm of mortar (4 mm zero-stress diameter), a stiff mortar, a
low plastic viscosity and ``kappa0 = 1e5`` with implicit viscous stresses, so that a layer below
its yield stress creeps at ``sigma / eta0`` slowly enough to tell holding from failing.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from warpdfc.validation.sweep import validate_config
from warpdfc.errors import InputError
from warpdfc.scenes.printing import buildability, scene as print_scene
from warpdfc.physics.material import MaterialParams
from warpdfc.scenes.printing.buildability import creep_rate, failed, linear_build_up, roussel_layers
from warpdfc.scenes.printing.particles import block_planes
from warpdfc.scenes.printing.plan import geometry

RHO, G = 2300.0, 9.81
MATERIAL = {"density": RHO, "aggregate_radius": 0.0015, "mortar_thickness": 0.001, "E_Nm": 5.0e5, "tau0": 300.0,
            "eta_inf": 5.0, "kappa0": 1.0e5}
#: a 40 mm piece of the strand of a 16 mm nozzle at U = V, 8 mm layers: 90 particles a layer
WALL = {"kind": "print", "deposition": "block", "cycle_time": 0.3, "nozzle_diameter": 0.016, "nozzle_speed": 0.1,
        "extrusion_speed": 0.1, "layer_height": 0.008, "layers": 1, "path_length": 0.04, "stations": 2}
#: a column two particles wide (12 mm nozzle, 25 mm long): 24 particles a layer
COLUMN = {**WALL, "nozzle_diameter": 0.012, "path_length": 0.025, "stations": 1, "cycle_time": 0.2}


def block_config(scene=None, material=None, duration=None) -> dict:
    sc = {**WALL, **(scene or {})}
    raw = {"seed": 1, "scene": sc, "material": {**MATERIAL, **(material or {})},
           "solver": {"viscous": "implicit", "duration": duration or sc["layers"] * sc["cycle_time"]},
           "output": {"interval": 0.02, "fields": []}}
    return validate_config(raw)


def roussel_tau0(t: float) -> float:
    """Roussel's single-layer yield stress rho g t / sqrt(3), Pa."""
    return RHO * G * t / math.sqrt(3.0)


# ------------------------------------------------------------------------------ fast checks


@pytest.mark.parametrize("t", [0.008, 0.010, 0.012])
def test_blocks_start_at_rest_and_stack(t):
    """Every pair of particles in a block, and across two stacked blocks, is either at the
    zero-stress distance a or out of reach of each other's mortar (no bridge starts in tension
    or compression); every plane holds as many particles; the spheres stay inside the block."""
    a, Re, reach, Lp = 0.004, 0.002, 0.005, 0.04
    W = 0.016**2 * math.pi / 4 / t
    pts = []
    for k in range(2):
        planes = block_planes(Lp, W, t, Re, a, reach, k)
        assert len({len(p) for p in planes}) == 1 and len(planes[0]) > 0
        P = np.concatenate(planes) + np.array([0.0, 0.0, k * t])
        assert P[:, 0].min() >= Re - 1e-12 and P[:, 0].max() <= Lp - Re + 1e-12
        assert np.abs(P[:, 1]).max() <= W / 2 - Re + 1e-12
        pts.append(P)
    P = np.concatenate(pts)
    D = np.linalg.norm(P[:, None] - P[None], axis=2) + np.eye(len(P)) * reach
    touching = np.isclose(D, a, rtol=1e-9)
    assert (touching | (D >= reach * (1 - 1e-12))).all()
    contacts = touching.sum(1)
    assert contacts.min() >= 1 and contacts.mean() > 3  # held by its neighbours above and below
    planes = np.unique(np.round(P[:, 2], 12))
    np.testing.assert_allclose(np.diff(planes), t / (len(planes) // 2), rtol=1e-9)  # one spacing, t per layer


def test_a_block_weighs_the_strand_it_stands_for():
    """Each layer's mass is rho_c A L_p, A = (pi D^2/4) U/V: the stress under a layer is rho g t."""
    cfg = block_config({"layers": 3})
    setup = print_scene.build(cfg, np.random.default_rng(1))
    sc, g = setup.scene, geometry(cfg)
    mass = setup.density * 4.0 / 3.0 * math.pi * setup.outer_radius**3
    for k in range(3):
        assert mass[sc.b.layer == k].sum() == pytest.approx(RHO * g.A_th * g.Lp, rel=1e-12)
    assert g.A_th == pytest.approx(math.pi * 0.016**2 / 4)
    assert not setup.active.any() and setup.events == pytest.approx([0.0, 0.3, 0.6])
    assert [w.name for w in setup.walls] == ["substrate"]


def test_roussel_layers_and_the_failure_criterion():
    t = 0.008
    assert roussel_layers(600.0, 0.0, RHO, G, t, 0.3) == pytest.approx(math.sqrt(3) * 600 / (RHO * G * t))
    assert roussel_layers(600.0, 200.0, RHO, G, t, 0.3) == pytest.approx(
        math.sqrt(3) * 600 / (RHO * G * t - math.sqrt(3) * 200 * 0.3))
    assert roussel_layers(600.0, 400.0, RHO, G, t, 0.3) == math.inf  # strength grows faster than the load
    assert math.isnan(roussel_layers(600.0, float("nan"), RHO, G, t, 0.3))
    # the structural parameter at m = 0 is a linear build-up tau0 (1 + lambda0 + t / T)
    material = MaterialParams.from_config
    assert linear_build_up(material({"tau0": 600.0, "A_thix": 50.0, "thixotropy": {"T": 3.0, "m": 0.0, "beta_f": 10.0,
                                                                                   "lambda0": 0.5}})) == (900.0, 250.0)
    assert math.isnan(linear_build_up(material({"tau0": 600.0, "thixotropy": {"T": 3.0, "m": 1.0, "beta_f": 1.0}}))[1])
    assert linear_build_up(material({"tau0": 600.0, "A_thix": 0.0, "thixotropy": None})) == (600.0, 0.0)
    t_s = np.array([0.0, 0.1, 0.2, 0.3, 0.3])
    assert creep_rate(t_s, 2e-4 + 1e-3 * t_s, 0.25) == pytest.approx(1e-3)  # the last 0.25 s only
    assert math.isnan(creep_rate(np.array([0.3, 0.3]), np.array([1.0, 2.0]), 0.25))
    assert not failed(float("nan"), float("nan"), t)
    assert failed(1.01 * buildability.FAIL_BOTTOM * t, 0.0, t) and \
        not failed(0.99 * buildability.FAIL_BOTTOM * t, 0.0, t)
    assert failed(0.0, 1.01 * buildability.FAIL_TOP * t, t) and not failed(0.0, 0.99 * buildability.FAIL_TOP * t, t)


def test_fixed_window_rescoring():
    """experiments/buildability_cycles.py's fixed-window criterion on a made-up record (layers
    every 0.3 s, snapshots every 0.05 s): the third layer's top sinks steadily and passes
    FAIL_TOP t 0.25 s after its landing, the fourth's within 0.05 s. A 0.2 s window passes over
    the slow one; a window of the whole cycle catches it."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
    try:
        from buildability_cycles import rescored
    finally:
        sys.path.pop(0)
    t, t_c = 0.008, 0.3
    times = np.round(np.arange(0.0, 1.2001, 0.05), 10)
    laid = np.minimum(np.floor(times / t_c + 1e-9) + 1, 4)
    since = times - (laid - 1) * t_c
    top = np.where(laid == 3, 0.9 * t * since, 0.0) + np.where(laid == 4, 6.0 * t * since, 0.0)
    bottom = np.zeros_like(times)
    assert rescored(times, laid, top, bottom, t, t_c, 0.2) == (4.0, pytest.approx(0.95))
    assert rescored(times, laid, top, bottom, t, t_c, t_c) == (3.0, pytest.approx(0.85))
    assert rescored(times, laid, 0.5 * top, bottom, t, t_c, 0.2) == (4.0, pytest.approx(1.0))
    bottom[times >= 0.4] = 1.01 * buildability.FAIL_BOTTOM * t  # the bottom criterion needs no window
    assert rescored(times, laid, 0.0 * top, bottom, t, t_c, 0.2) == (2.0, pytest.approx(0.4))
    assert all(math.isnan(v) for v in rescored(times, laid, 0.0 * top, 0.0 * bottom, t, t_c, 0.2))


class _Frozen:
    """The one thing `Layers.classify` reads of a world: every centre now (m, (N, 3))."""

    def __init__(self, x):
        self.x = x

    def positions(self):
        return self.x


def _synthetic_wall(layers=6):
    """A BlockPrint of the narrow test wall with `layers` blocks stacked at their nominal
    heights, all laid, the highest just now (no simulation): its record and the centres."""
    cfg = block_config({"layers": layers}, duration=layers * WALL["cycle_time"])
    scene = print_scene.build(cfg, np.random.default_rng(1)).scene
    x = np.full((scene.n, 3), np.nan)
    for k in range(layers):
        sl = slice(scene.first_of[k], scene.first_of[k + 1])
        x[sl] = scene.b.x_rel[sl] + np.array([0.0, 0.0, k * scene.g.t])
        scene.layer[sl] = k
        scene.followed[k] = np.flatnonzero((scene.layer == k) & scene.over_stations(x))
        scene.z_laid[k] = float(np.mean(x[scene.followed[k], 2]))
    scene.cycle_start = (layers - 1, x.copy())
    return scene, x


def test_failure_modes_of_synthetic_walls():
    """Particle clouds of the test wall (6 layers of 8 mm, 24 mm wide), deformed by hand: squashed
    (the two lowest layers lose 40 % of their height and spread sideways, symmetric, plus a
    seeded 0.2 mm jitter) is a plastic collapse; turned over as a block by 3 degrees about the
    edge of its base (the top moves 2.5 mm sideways and barely sinks) is tilting; bent as a
    cantilever's first mode, 1 - cos(pi z / 2H) (the top 2.5 mm sideways, the layers' centres
    lagging the straight line by up to 0.16 of it), is buckling. The sway ratio and bow are what `failure_mode`
    reads; a wall the same in every layer shifted sideways (a slide on the bed) is no sway."""
    scene, x0 = _synthetic_wall()
    t, H = scene.g.t, 6 * scene.g.t
    rng = np.random.default_rng(3)
    z, y = x0[:, 2], x0[:, 1]

    squashed = x0.copy()
    low = z < 2 * t
    squashed[:, 2] = np.where(low, 0.6 * z, z - 0.8 * t)
    squashed[:, 1] = np.where(low, 1.5 * y, y)
    squashed += rng.normal(0.0, 2e-4, squashed.shape)
    mode, ratio, _ = scene.classify(_Frozen(squashed))
    assert mode == "plastic_collapse" and ratio < 0.2 * buildability.SWAY_RATIO

    theta = math.radians(3.0)
    pivot = np.array([0.5 * scene.g.A_th / t, 0.0])  # the base's edge at +y, z = 0
    tilted = x0.copy()
    dy, dz = y - pivot[0], z - pivot[1]
    tilted[:, 1] = pivot[0] + dy * math.cos(theta) + dz * math.sin(theta)
    tilted[:, 2] = pivot[1] - dy * math.sin(theta) + dz * math.cos(theta)
    mode, ratio, bow = scene.classify(_Frozen(tilted))
    assert mode == "tilting" and ratio > 5 * buildability.SWAY_RATIO and bow < 0.1 * buildability.BOW

    bent = x0.copy()
    bent[:, 1] += H * math.sin(theta) * (1 - np.cos(0.5 * math.pi * z / H))
    bent[:, 2] -= 0.05 * t * z / H  # and a little shortening
    mode, ratio, bow = scene.classify(_Frozen(bent))
    assert mode == "buckling" and ratio > buildability.SWAY_RATIO and bow > 2 * buildability.BOW

    slid = x0 + np.array([0.0, 0.003, -0.25 * t])
    assert scene.classify(_Frozen(slid))[0] == "plastic_collapse"
    assert buildability.failure_mode([0.0, 0.008], [0.0, 0.001], -1e-4)[:2] == ("tilting", math.inf)


@pytest.mark.parametrize("scene,key", [
    ({"deposition": "nozzle"}, "scene.cycle_time"),  # a nozzle's cycle time follows from its path
    ({"deposition": "brick"}, "scene.deposition"),
    ({"cycle_time": 0.0}, "scene.cycle_time"),
    ({"nozzle_diameter": 0.0075, "layer_height": 0.006}, "scene.nozzle_diameter"),  # no row fits the block
])
def test_block_inputs_are_checked(scene, key):
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        block_config(scene, duration=1.0)


def test_the_run_must_cover_every_cycle():
    with pytest.raises(InputError, match=r"solver\.duration.*layers \* cycle time"):
        block_config({"layers": 4}, duration=1.1)


def test_a_nozzle_print_reports_its_cycle_time():
    g = geometry(block_config({"deposition": "nozzle", "cycle_time": None, "path_length": 0.08}, duration=0.8))
    assert g.T_cycle == pytest.approx((0.08 + 0.008) / 0.1) and g.T_print == pytest.approx(0.8)


# ------------------------------------------------------------------------------ walls


def run_block(scene=None, material=None):
    from warpdfc.run.simulation import run_case

    return run_case(block_config(scene, material), device="cpu")


@pytest.mark.slow
@pytest.mark.parametrize("ratio,fails", [(0.3, True), (3.0, False)])
def test_single_layer_roussel(ratio, fails):
    """One 8 mm layer (Roussel: tau0 >= rho g t / sqrt(3) = 104 Pa) at rest for 0.3 s: at 0.3 times
    that yield stress it slumps (measured 6 % of t, then jams: three particle planes cannot flow
    far) and the record says it failed with one layer; at 3 times it holds (0.1 % of t: the
    elastic settling and the creep sigma / eta0)."""
    t = WALL["layer_height"]
    res = run_block(material={"tau0": ratio * roussel_tau0(t)})
    m = res.metrics
    loss = m["bottom_layer_loss"].value
    assert res.series["bottom_layer_loss_t"].units == "m" and m["cycle_time"].value == pytest.approx(0.3)
    if fails:
        assert loss > buildability.FAIL_BOTTOM * t and m["layers_at_failure"].value == 1
        assert m["failure_time"].value < 0.2
    else:
        assert loss < 0.01 * t and math.isnan(m["layers_at_failure"].value)
        assert abs(m["bottom_layer_creep_rate"].value) < 1e-3 * t / 0.3  # under 0.1 % of t a cycle


@pytest.mark.slow
def test_column_collapses_without_build_up():
    """Five layers of a narrow column at a contact yield stress of 3 x Roussel's single-layer
    value (n_max = 3.0 without build-up): it fails before the fourth layer lands (measured: with
    the second), and no layer is laid after the failure."""
    tau0 = 3.0 * roussel_tau0(COLUMN["layer_height"])
    res = run_block({**COLUMN, "layers": 5}, {"tau0": tau0})
    n = res.metrics["layers_at_failure"].value
    assert res.metrics["roussel_layers"].value == pytest.approx(3.0, rel=1e-3)
    assert 1 <= n <= 3
    assert res.metrics["layers_printed"].value == n
    assert res.series["layers_laid_t"].value[-1] == n
    drop = res.series["top_layer_drop_t"].value
    assert res.series["top_layer_drop_t"].units == "m"
    # stood until then
    assert np.nanmax(drop[res.times < 0.2 * (n - 1)]) < buildability.FAIL_TOP * COLUMN["layer_height"]


#: critical flow strain of the build-up runs: the low end of the "few percent" at which a cement
#: paste's colloidal network breaks (Roussel et al. 2012); docs/buildability.md says why
REST_STRAIN = 0.02


@pytest.mark.slow
def test_column_stands_with_build_up():
    """The column with A_thix = 5000 Pa/s (sqrt(3) A t_c = 1730 Pa, ten times the load of a
    layer, rho g t = 180 Pa: by Roussel it never fails) and a critical flow strain of 2 % stands
    its five layers (measured: its top sank 0.014 t at most in a cycle, its bottom layer lost
    0.9 %); with the reset at the first flowing step (rest_strain 0) the same build-up is erased
    by each landing and it fails with its second layer, as without build-up. (A_thix 1000 Pa/s
    with 2 %: fails with the third layer; 2000: the fourth; 3000: the fifth.)"""
    tau0 = 3.0 * roussel_tau0(COLUMN["layer_height"])
    material = {"tau0": tau0, "A_thix": 5000.0, "rest_strain": REST_STRAIN}
    res = run_block({**COLUMN, "layers": 5}, material)
    assert res.metrics["roussel_layers"].value == math.inf
    assert math.isnan(res.metrics["layers_at_failure"].value)
    assert np.nanmax(res.series["top_layer_drop_t"].value) < 0.25 * buildability.FAIL_TOP * COLUMN["layer_height"]
    old_rule = run_block({**COLUMN, "layers": 5}, {**material, "rest_strain": 0.0})
    assert old_rule.metrics["layers_at_failure"].value <= 3


@pytest.mark.slow
def test_column_carries_more_with_the_structural_parameter():
    """With the DFC authors' structural parameter (tau0 (1 + t / T) at rest, broken down by
    strain: exp(-beta_f gdot dt)) the build-up survives the landings, and the column of
    `test_column_collapses_without_build_up` carries one layer more (measured: 3 instead of 2;
    Roussel, with A = tau0 / T = 1040 Pa/s, says it never fails)."""
    tau0 = 3.0 * roussel_tau0(COLUMN["layer_height"])
    base = run_block({**COLUMN, "layers": 5}, {"tau0": tau0})
    thix = run_block({**COLUMN, "layers": 5}, {"tau0": tau0, "thixotropy": {"T": 0.3, "beta_f": 10.0}})
    assert thix.metrics["roussel_layers"].value == math.inf
    assert thix.metrics["layers_at_failure"].value > base.metrics["layers_at_failure"].value


@pytest.mark.slow
def test_map_script_draws_a_sweep(tmp_path):
    """experiments/buildability_map.py on a two-case sweep of one-layer columns: the table says
    which case Roussel has failing and what was measured, and the PNG is written."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import yaml

    root = Path(__file__).resolve().parents[1]
    cfg = {"name": "map-test", "seed": 1, "material": MATERIAL,
           "scene": {**COLUMN, "layers": 1}, "solver": {"viscous": "implicit", "duration": 0.2},
           "output": {"interval": 0.05, "fields": []}, "error": {"estimates": []},
           "sweep": {"grid": {"material.tau0": [0.3 * roussel_tau0(0.008), 2.5 * roussel_tau0(0.008)]}}}
    path = tmp_path / "map.yaml"
    path.write_text(yaml.safe_dump(cfg))
    env = {**os.environ, "PYTHONPATH": str(root)}
    run = subprocess.run([sys.executable, "-m", "warpdfc", "run", str(path), "--out", str(tmp_path / "r"), "--quiet",
                          "--device", "cpu"], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    png = tmp_path / "map.png"
    p = subprocess.run([sys.executable, str(root / "experiments" / "buildability_map.py"), str(tmp_path / "r"),
                        "--out", str(png)], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    rows = p.stdout.splitlines()[1:3]
    assert rows[0].split()[-3:] == ["1", "1", "1"]  # 0.3 x: Roussel and the run fail with the first layer
    assert rows[1].split()[-3:] == ["3", "stood", "1"]  # 2.5 x: n_max = 2.5
    assert png.stat().st_size > 10_000
