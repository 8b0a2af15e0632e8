"""Implicit viscous stresses (``solver.viscous: implicit``): stable at the elastic step however
viscous the mortar, with the steady states and creep rates of the explicit law."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import engine_config, make_setup


def _bed_config(eta_inf, viscous, **solver):
    cfg = engine_config(material={"eta_inf": eta_inf}, solver={"duration": 0.006, "viscous": viscous, **solver},
                        output={"interval": 0.003, "fields": ["x"]})
    cfg["scene"] = {"kind": "bed", "particles": 150, "lattice_spacing": None, "jitter": 0.05, "box_aspect": 1.0}
    return cfg


def test_time_step_does_not_shrink_with_viscosity_when_implicit():
    from warpdfc.physics.stability import choose_dt

    implicit = [choose_dt(_bed_config(eta, "implicit")) for eta in (10.0, 100.0, 1e3, 1e4)]
    explicit = [choose_dt(_bed_config(eta, "explicit")) for eta in (10.0, 100.0, 1e3, 1e4)]
    assert max(implicit) == pytest.approx(min(implicit))
    assert explicit[-1] < explicit[0] / 100  # the explicit viscous bound falls with 1/eta_inf
    assert implicit[0] > explicit[0]


def test_implicit_settling_matches_explicit():
    from warpdfc.run.simulation import Simulation

    explicit = Simulation(_bed_config(100.0, "explicit"), device="cpu").run()
    implicit = Simulation(_bed_config(100.0, "implicit"), device="cpu").run()
    assert implicit.dt > 10 * explicit.dt  # the point: far larger steps
    z_e, z_i = explicit.fields["x"][-1][:, 2], implicit.fields["x"][-1][:, 2]
    settled = explicit.fields["x"][0][:, 2].mean() - z_e.mean()
    assert settled > 1e-4  # the bed did settle noticeably
    assert abs(z_i.mean() - z_e.mean()) < 0.02 * settled
    assert np.abs(z_i - z_e).max() < 0.05 * settled
    ke_e, ke_i = explicit.series["kinetic_energy"].value, implicit.series["kinetic_energy"].value
    np.testing.assert_allclose(ke_i, ke_e, rtol=0.1, atol=1e-9)


def test_implicit_is_stable_for_very_viscous_mortar():
    from warpdfc.run.simulation import Simulation

    res = Simulation(_bed_config(1e4, "implicit"), device="cpu").run()  # eta0 = 1e6 Pa s
    assert np.isfinite(res.fields["x"]).all()
    assert res.series["kinetic_energy"].value[-1] < 1e-5


def test_creep_rate_equals_the_explicit_one():
    """A particle without spin dragged along a padded plane by a tilted gravity in a Newtonian
    mortar (tau0 = 0): its terminal slip velocity is set by the viscous stress alone, so the
    implicit treatment must give the explicit value."""
    from warpdfc.run.simulation import Simulation
    from warpdfc.walls.base import WallKind, WallSpec

    r, h, p = 2e-3, 1.5e-3, 1e-3
    plane = WallSpec(kind=WallKind.PLANE, origin=np.zeros(3), axis=np.array([0.0, 0.0, 1.0]), padding=p)
    speeds = {}
    for viscous in ("explicit", "implicit"):
        cfg = engine_config(material={"tau0": 0.0, "eta_inf": 50.0},
                            solver={"viscous": viscous, "gravity": [2.0, 0.0, -9.81], "duration": 0.05})
        setup = make_setup([[0, 0, 3.9e-3]], r, h, walls=[plane], spin=False)
        sim = Simulation(cfg, device="cpu", setup=setup)
        sim.advance(int(0.04 / sim.dt))
        v1 = sim.world.velocities()[0, 0]
        sim.advance(int(0.005 / sim.dt))
        v2 = sim.world.velocities()[0, 0]
        assert abs(v2 - v1) < 1e-3 * abs(v2)  # terminal
        speeds[viscous] = v2
    assert speeds["explicit"] > 1e-4
    assert speeds["implicit"] == pytest.approx(speeds["explicit"], rel=2e-3)


def test_implicit_viscous_with_velocity_verlet_is_refused():
    from warpdfc.errors import InputError

    with pytest.raises(InputError, match="solver.viscous"):
        engine_config(solver={"viscous": "implicit", "integrator": "velocity_verlet"})


def test_auto_takes_implicit_where_it_lengthens_the_step_and_bounds_what_viscosity_costs():
    """``solver.viscous: auto`` (the default): implicit exactly where the elastic step exceeds the
    explicit one by more than the threshold, so that a hundredfold viscosity costs at most that
    factor in steps; explicit with velocity Verlet."""
    from warpdfc.physics.stability import IMPLICIT_WHEN_VISCOUS_RULES_BY, bounds_for, choose_dt, viscous_treatment
    from warpdfc.scenes.registry import step_traits

    steps = {}
    for eta in (1.0, 10.0, 100.0, 1000.0):
        cfg = _bed_config(eta, "auto")
        traits = step_traits(cfg)
        explicit = bounds_for({**cfg, "solver": {**cfg["solver"], "viscous": "explicit"}}, **traits)
        lengthens = explicit["elastic"] / explicit["bound"] > IMPLICIT_WHEN_VISCOUS_RULES_BY
        assert viscous_treatment(cfg, **traits) == ("implicit" if lengthens else "explicit"), eta
        steps[eta] = cfg["solver"]["duration"] / choose_dt(cfg, **traits)
    assert viscous_treatment(_bed_config(1.0, "auto"), **step_traits(_bed_config(1.0, "auto"))) == "explicit"
    assert viscous_treatment(_bed_config(1000.0, "auto"), **step_traits(_bed_config(1000.0, "auto"))) == "implicit"
    for low, high in ((1.0, 100.0), (10.0, 1000.0)):
        assert steps[high] <= IMPLICIT_WHEN_VISCOUS_RULES_BY * steps[low] * 1.01, (low, high, steps)
    verlet = _bed_config(1000.0, "auto", integrator="velocity_verlet")
    assert viscous_treatment(verlet, **step_traits(verlet)) == "explicit"


def test_auto_keeps_the_step_the_neighbour_list_follows_a_moving_wall_at():
    """The implicit step of ``auto`` is the program's choice: a wall driven at 3 m/s that the
    elastic step would make too fast for the neighbour list (refused with viscous: implicit) runs
    at the longest step the list follows."""
    from pathlib import Path

    from warpdfc.errors import InputError
    from warpdfc.physics.stability import choose_dt, viscous_treatment
    from warpdfc.scenes.registry import step_traits
    from warpdfc.validation.sweep import load_config

    path = Path(__file__).parent / "extreme" / "wall_3ms.yaml"
    with pytest.raises(InputError, match=r"scene.walls\[1\].velocity"):
        load_config(str(path), ["solver.viscous=implicit"])
    cfg = load_config(str(path), ["solver.viscous=auto"])
    traits = step_traits(cfg)
    assert viscous_treatment(cfg, **traits) == "implicit"
    explicit = load_config(str(path))
    assert traits["speed_limited_dt"] >= choose_dt(cfg, **traits) > 3 * choose_dt(explicit, **step_traits(explicit))


@pytest.mark.parametrize("config", ["rheometer.yaml", "shear-flow-curve.yaml"])
def test_auto_stays_explicit_where_the_metrics_are_contact_forces(config):
    """A virial or a plate's traction is the sum of the contact forces, which the implicit
    treatment filters per particle afterwards: ``auto`` keeps such scenes explicit however
    viscous the mortar (``implicit`` can still be asked for)."""
    from pathlib import Path

    from warpdfc.physics.stability import viscous_treatment
    from warpdfc.scenes.registry import step_traits
    from warpdfc.validation.sweep import expand_sweep, load_config

    path = str(Path(__file__).parents[1] / "configs" / config)
    cfg = expand_sweep(load_config(path, ["material.eta_inf=200"]))[0].config
    assert step_traits(cfg)["measures_contact_forces"]
    assert viscous_treatment(cfg, **step_traits(cfg)) == "explicit"
    bed = _bed_config(200.0, "auto")
    assert viscous_treatment(bed, **step_traits(bed)) == "implicit"  # the same mortar elsewhere
