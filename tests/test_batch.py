"""Several cases as one multi-world launch: each world equals its case run alone."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import engine_config


def _bed(tau0, eta_inf, n=60, dt=None):
    # explicit: worlds of one launch share the viscous treatment, which auto picks per material
    solver = {"duration": 0.004, "viscous": "explicit", **({"dt": dt} if dt else {})}
    cfg = engine_config(material={"tau0": tau0, "eta_inf": eta_inf}, solver=solver,
                        output={"interval": 0.002, "fields": ["x", "v"]})
    cfg["scene"] = {"kind": "bed", "particles": n, "lattice_spacing": None, "jitter": 0.05, "box_aspect": 1.0}
    return cfg


def test_each_world_of_a_batch_equals_its_case_run_alone():
    from warpdfc.run.simulation import Simulation

    configs = [_bed(50.0, 20.0), _bed(400.0, 40.0, n=45), _bed(0.0, 10.0)]
    batch = Simulation(configs, device="cpu")
    results = batch.run_all()
    assert len(results) == 3
    for cfg, got in zip(configs, results):
        alone = Simulation({**cfg, "solver": {**cfg["solver"], "dt": batch.dt, "check_dt": False}}, device="cpu").run()
        assert got.steps == alone.steps and got.dt == alone.dt
        np.testing.assert_allclose(got.fields["x"], alone.fields["x"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(got.fields["v"], alone.fields["v"], rtol=0, atol=1e-6)
        np.testing.assert_allclose(got.series["kinetic_energy"].value, alone.series["kinetic_energy"].value,
                                   rtol=1e-4, atol=1e-12)
    # the worlds did differ from each other (the test compares something)
    assert np.abs(results[0].fields["x"][-1] - results[2].fields["x"][-1]).max() > 1e-7


def test_a_failing_world_does_not_stop_the_others():
    from warpdfc.errors import CaseFailure
    from warpdfc.run.simulation import Simulation

    ok = _bed(100.0, 20.0)
    bad = _bed(100.0, 20.0)
    bad["material"] = {**bad["material"], "E_Nm": 2e6, "sigma_t": None}
    bad["solver"] = {**bad["solver"], "dt": 4e-4, "check_dt": False}
    ok["solver"] = {**ok["solver"], "dt": 4e-4, "check_dt": False}
    # soft and barely viscous: stable at 4e-4 s, where the stiff world blows up
    ok["material"] = {**ok["material"], "E_Nm": 1e3, "E_Na": 1e6, "kappa0": 1.0, "eta_inf": 1.0, "tau0": 1.0}
    sim = Simulation([ok, bad], device="cpu")
    first, second = sim.run_all()
    assert isinstance(second, CaseFailure)
    assert not isinstance(first, CaseFailure), first
    assert np.isfinite(first.fields["x"]).all()


def test_print_worlds_with_their_own_events_equal_their_cases_run_alone():
    """The print scene inserts particles and moves its nozzle and piston from the host at
    events; with two nozzle speeds the worlds have events at different steps. Every world's
    snapshots, series and metrics equal its case run alone (the writes and wall uploads of one
    world reach only its rows)."""
    from warpdfc.validation.sweep import validate_config
    from warpdfc.run.simulation import Simulation

    def case(nozzle_speed, tau0):
        return validate_config({
            "name": "print-batch", "seed": 1,
            "material": {"density": 2300, "aggregate_radius": 0.0015, "mortar_thickness": 0.001, "E_Nm": 5.0e5,
                         "tau0": tau0, "eta_inf": 5},
            "scene": {"kind": "print", "nozzle_diameter": 0.016, "nozzle_speed": nozzle_speed, "extrusion_speed": 0.4,
                      "layer_height": 0.008, "layers": 1, "path_length": 0.034, "stations": 1},
            "solver": {"duration": 0.09}, "output": {"interval": 0.015, "fields": ["x"]},
        })

    configs = [case(0.4, 300.0), case(0.5, 200.0)]
    batch = Simulation(configs, device="cpu")
    results = batch.run_all()
    times = [set(w.setup.events) for w in batch.worlds]
    assert times[0] != times[1]  # events at different steps in the two worlds
    for cfg, got in zip(configs, results):
        alone = Simulation({**cfg, "solver": {**cfg["solver"], "dt": batch.dt, "check_dt": False}}, device="cpu").run()
        assert got.steps == alone.steps
        np.testing.assert_allclose(got.fields["x"], alone.fields["x"], rtol=0, atol=1e-9)
        assert got.series.keys() == alone.series.keys()
        for k in got.series:
            np.testing.assert_allclose(got.series[k].value, alone.series[k].value, rtol=1e-6, atol=1e-12, err_msg=k)
        for k in got.metrics:
            np.testing.assert_allclose(got.metrics[k].value, alone.metrics[k].value, rtol=1e-6, atol=1e-12, err_msg=k)
    assert results[0].series["active_particles"].value[-1] > results[0].series["active_particles"].value[0]
    # the worlds differ (the comparison above compares something)
    assert results[0].metrics["strand_width"].value != results[1].metrics["strand_width"].value


@pytest.mark.parametrize("zero_shifts", [False, True])
def test_shifted_grid_lists_equal_the_grouped_grid_lists(zero_shifts):
    """Worlds of a batch in one neighbour grid: shifted apart by whole cells (the default) they
    get exactly the lists of Warp's grouped grid, and still do with every shift zero (all worlds
    then hash to the same cells: the shifts only spread the work, the world test keeps lists
    apart)."""
    from warpdfc.run.simulation import Simulation
    from warpdfc.engine.solver import Solver, world_shifts

    configs = [_bed(50.0, 20.0), _bed(400.0, 40.0, n=45), _bed(0.0, 10.0)]
    sim = Simulation(configs, device="cpu")
    assert sim.solver.shifted_worlds
    m, s = sim.model, sim.state
    lists = {}
    for shifted in (False, True):
        solver = Solver(m, s, extent=np.ones(3) * 0.02, shifted_worlds=shifted)
        if shifted and zero_shifts:
            solver._world_shift.zero_()
        solver._build_neighbours()
        count = s.neighbour_count.numpy()
        table = s.neighbours.numpy()
        lists[shifted] = [table[:count[i], i].tolist() for i in range(m.n_particles)]
    assert lists[True] == lists[False]
    world = m.world.numpy()
    assert sum(len(n) for n in lists[True]) > 3 * m.n_particles  # the beds are dense: lists are not empty
    assert all(world[j] == world[i] for i, n in enumerate(lists[True]) for j in n)
    # the shifts: world 0 unshifted, whole cells, all different
    shifts = world_shifts(64, (40, 30, 70), 0.01)
    assert np.all(shifts[0] == 0) and np.allclose(shifts / 0.01, np.round(shifts / 0.01))
    assert len({tuple(r) for r in np.round(shifts / 0.01).astype(int)}) == 64


def test_wall_uploads_rewrite_only_the_changed_worlds_rows():
    """`upload_walls` writes a changed world's rows from its specs (every field, float32 where
    the kernels read float32) and leaves the other worlds' device rows alone."""
    from warpdfc.engine.model import upload_walls
    from warpdfc.run.simulation import Simulation

    configs = [_bed(50.0, 20.0), _bed(400.0, 40.0, n=45)]
    sim = Simulation(configs, device="cpu")
    m = sim.model
    assert m.walls_per_world > 0
    before = m.walls.numpy().copy()
    spec = m.wall_specs[1][0]
    spec.origin = spec.origin + np.array([1e-3, 0.0, 2e-3])
    spec.velocity = np.array([0.1, 0.2, 0.3])
    spec.padding = 1.234e-3
    m.wall_specs[0][0].velocity = np.array([9.0, 9.0, 9.0])  # changed on the host, not uploaded
    upload_walls(m, [1])
    after = m.walls.numpy()
    row = after[m.walls_per_world]
    np.testing.assert_array_equal(row["origin"], spec.origin)
    np.testing.assert_array_equal(row["velocity"], np.float32([0.1, 0.2, 0.3]))
    assert row["padding"] == np.float32(1.234e-3) and row["material"] == 1 and row["slot"] == 0
    assert row["kind"] == int(spec.kind)
    np.testing.assert_array_equal(row["half"], np.asarray(spec.half, np.float32))
    # world 0's rows, and world 1's other walls, are as they were (field by field: the bytes that
    # pad the struct are not copied by every path)
    untouched = [k for k in range(len(after)) if k != m.walls_per_world]
    for name in after.dtype.names:
        np.testing.assert_array_equal(after[name][untouched], before[name][untouched])
    # the slots of a box's faces follow each other
    assert [int(r["slot"]) for r in after[:m.walls_per_world]] == list(
        np.cumsum([0] + [w.n_contacts for w in m.wall_specs[0]])[:-1])
