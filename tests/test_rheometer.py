"""The rheometer scene (warpdfc/scenes/rheometer.py, docs/rheometer.md): the scene's stress
(contact and kinetic parts) against a NumPy sum, a short run that gives a finite positive shear
stress, and the validation of its keys (the engine's virial itself: tests/test_virial.py)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_scene_stress_is_contact_virial_rate_plus_streaming_kinetic_part():
    """`RheometerCase.stress` against a direct NumPy sum: the contact part the virial's mean
    rate, the kinetic part with the velocities relative to the affine flow, over the volume."""
    from warpdfc.scenes.rheometer import RheometerCase
    from warpdfc.validation.sweep import validate_config

    cfg = validate_config({"name": "t", "scene": {"kind": "rheometer", "rate": 5.0, "cell": [0.03, 0.03, 0.03]},
                           "solver": {"duration": 0.5, "gravity": [0, 0, 0]}, "output": {"interval": 0.05}})
    case = RheometerCase(cfg, np.random.default_rng(1))
    rng = np.random.default_rng(2)
    n = len(case.x)
    virial0, virial1 = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    v = rng.normal(size=(n, 3))
    mass = rng.random(n)
    P = case.stress(0.1, 0.3, virial0, virial1, v, case.x, mass)
    u = v - np.outer(5.0 * case.x[:, 2], [1.0, 0.0, 0.0])
    kinetic = sum(mass[k] * np.outer(u[k], u[k]) for k in range(n))
    np.testing.assert_allclose(P, ((virial1 - virial0) / 0.2 + kinetic) / 0.03**3, rtol=1e-12)
    assert np.isclose(case.volume, 0.03**3) and n == 4 * 4**3  # four FCC cells a side at the default packing


def test_short_rheometer_run_gives_a_finite_positive_shear_stress():
    from warpdfc.run.simulation import run_case
    from warpdfc.validation.sweep import validate_config

    cfg = validate_config({
        "name": "t", "seed": 3,
        "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.0015, "tau0": 50, "eta_inf": 4, "sigma_t": 200},
        "scene": {"kind": "rheometer", "rate": 20.0, "cell": [0.024, 0.024, 0.024], "steady_strain": 0.5},
        "solver": {"duration": 0.05, "gravity": [0, 0, 0]}, "output": {"interval": 0.005, "fields": []}})
    result = run_case(cfg, device="cpu")
    m = {k: float(q.value) for k, q in result.metrics.items()}
    assert result.n_particles == 4 * 3**3
    assert np.isfinite(m["shear_stress"]) and m["shear_stress"] > 0
    assert m["steady_samples"] == 5
    assert np.isclose(m["apparent_viscosity"], m["shear_stress"] / 20.0)
    assert 0 < m["coordination"] <= 12.5 and 0 < m["packing_fraction"] < 0.74
    assert np.isfinite(m["normal_stress"]) and 0 < m["shear_stress_sem"] < m["shear_stress"]
    assert 0 < m["bulk_shear_rate"] < 2 * 20.0
    # constant volume (scene.normal_stress null) steps as before the barostat: these are this
    # case's results on the engine of commit 2e5561a, to the last bit (positions too, checked then)
    assert m["shear_stress"] == 376.3430896729754 and m["normal_stress"] == 1392.2454360460738
    assert m["coordination"] == 11.363863429275876 and "steady_cell_height" not in m


@pytest.mark.parametrize("key,value,fragment", [
    ("scene.cell", "[0.01,0.04,0.04]", "each length must exceed"),
    ("scene.cell", "[0.04,0.04]", "must be a list of 3 positive finite lengths"),
    ("scene.cell", "[0.04,-0.04,0.04]", "must be a list of 3 positive finite lengths"),
    ("scene.rate", "0", "must be a number > 0"),
    ("scene.packing_fraction", "0.8", "must be null"),
    ("scene.packing_fraction", "0.7", "can interpenetrate"),
    ("solver.gravity", "[0,0,-9.81]", "must be [0, 0, 0]"),
    ("scene.steady_strain", "10", None),  # longer than the run: solver.duration is named
    ("scene.normal_stress", "-100", "must be null (constant volume) or a number > 0"),
    ("scene.normal_stress", "0", "must be null (constant volume) or a number > 0"),
    ("scene.barostat_strain", "0", "must be a number > 0"),
])
def test_bad_rheometer_keys_exit_2_with_one_error_line(key, value, fragment, tmp_path, capsys):
    from warpdfc.cli import main

    assert main(["run", str(ROOT / "configs" / "rheometer.yaml"), "--out", str(tmp_path / "out"),
                 "--set", f"{key}={value}"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
    named = "solver.duration" if fragment is None else key
    assert named in lines[0] and (fragment is None or fragment in lines[0])
    assert not (tmp_path / "out").exists()  # nothing written


def _small_cell(rate, cell, seed=3):
    from warpdfc.validation.sweep import validate_config

    return validate_config({
        "name": "t", "seed": seed,
        "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.0015, "tau0": 50, "eta_inf": 4, "sigma_t": 200},
        "scene": {"kind": "rheometer", "rate": rate, "cell": cell, "steady_strain": 0.2},
        "solver": {"duration": 0.02, "dt": 4e-6, "gravity": [0, 0, 0]},
        "output": {"interval": 0.005, "fields": ["x"]}})


def test_rheometer_worlds_of_a_batch_equal_their_cases_run_alone():
    """Worlds of different rates and cells (each its own periodic box and Lees-Edwards rate)
    share one launch and one neighbour grid, and step as they do alone."""
    from warpdfc.run.simulation import Simulation

    configs = [_small_cell(20.0, [0.024, 0.024, 0.024]), _small_cell(40.0, [0.024, 0.032, 0.024])]
    results = Simulation(configs, device="cpu").run_all()
    for cfg, got in zip(configs, results):
        alone = Simulation(cfg, device="cpu").run()
        np.testing.assert_allclose(got.fields["x"], alone.fields["x"], rtol=0, atol=1e-9)
        assert got.metrics["shear_stress"].value == pytest.approx(alone.metrics["shear_stress"].value, rel=1e-6)
    assert results[0].metrics["shear_stress"].value != pytest.approx(results[1].metrics["shear_stress"].value,
                                                                       rel=0.05)


def test_barostat_drives_the_normal_stress_to_its_target_from_above_and_below():
    """The smallest cell (three FCC cells a side, 108 particles) at 40 1/s, whose normal stress
    at constant volume is about 1.4 kPa (at 20 1/s: the test above): prescribed 600 Pa the
    barostat lets the cell grow, 2500 Pa it squeezes it (after the start lattice's dilation
    peaks at 4 kPa near strain 0.5), and over strain 1-1.5 the mean P_zz is the target within
    three standard errors of the mean, each under 1 % of it (measured 601.6 +- 1.5 and
    2489 +- 6 Pa), the packing fraction the aggregate volume over the mean cell."""
    from warpdfc.run.simulation import Simulation
    from warpdfc.validation.sweep import validate_config

    def config(target):
        return validate_config({
            "name": "t", "seed": 3,
            "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.0015, "tau0": 50, "eta_inf": 4,
                         "sigma_t": 200},
            "scene": {"kind": "rheometer", "rate": 40.0, "cell": [0.024, 0.024, 0.024], "steady_strain": 1.0,
                      "normal_stress": target},
            "solver": {"duration": 0.0375, "gravity": [0, 0, 0]}, "output": {"interval": 0.00125, "fields": []}})

    low, high = Simulation([config(600.0), config(2500.0)], device="cpu").run_all()
    for result, target in ((low, 600.0), (high, 2500.0)):
        m = {k: float(q.value) for k, q in result.metrics.items()}
        assert m["steady_samples"] == 10 and m["normal_stress_target"] == target
        assert abs(m["normal_stress"] - target) < 3.0 * m["normal_stress_sem"], (m["normal_stress"], target)
        assert 0 < m["normal_stress_sem"] < 0.01 * target
        assert np.isclose(m["packing_fraction"],
                          108 * 4 / 3 * np.pi * 0.002**3 / (0.024**2 * m["steady_cell_height"]), rtol=0.01)
        assert m["shear_stress"] > 0
    grown = np.asarray(low.series["cell_height"].value, float)
    squeezed = np.asarray(high.series["cell_height"].value, float)
    assert grown[-1] > 1.1 * 0.024 and squeezed[-1] < 0.97 * 0.024
    assert high.metrics["packing_fraction"].value > 0.2618 > low.metrics["packing_fraction"].value
