"""Deferred host work (`warpdfc.run.deferred`): snapshots and scene bookkeeping that run after the
next steps were launched give the values of running them at their stop, bit for bit.

In turn on the CPU, nothing would run while the device steps (the host runs the steps), so the
tests make the solver report "busy" after every other chunk of steps: queued work then runs
after the state has moved on, one piece at a time, and must read its own stop's copies. The
worker thread runs while the main thread is inside Warp's CPU kernels."""
from __future__ import annotations

import numpy as np
import pytest

from warpdfc.validation.sweep import validate_config
from warpdfc.run.simulation import Simulation


def _print_case(nozzle_speed, tau0, **scene):
    return validate_config({
        "name": "print-deferred", "seed": 1,
        "material": {"density": 2300, "aggregate_radius": 0.0015, "mortar_thickness": 0.001, "E_Nm": 5.0e5,
                     "tau0": tau0, "eta_inf": 5},
        "scene": {"kind": "print", "nozzle_diameter": 0.016, "nozzle_speed": nozzle_speed, "extrusion_speed": 0.4,
                  "layer_height": 0.008, "layers": 2, "path_length": 0.034, "stations": 1, **scene},
        "solver": {"duration": 0.2}, "output": {"interval": 0.02, "fields": ["x", "v"]},
    })


def _block_case():
    return validate_config({
        "seed": 1, "material": {"density": 2300, "aggregate_radius": 0.0015, "mortar_thickness": 0.001,
                                "E_Nm": 5.0e5, "tau0": 300.0, "eta_inf": 5.0},
        "scene": {"kind": "print", "deposition": "block", "cycle_time": 0.05, "nozzle_diameter": 0.012,
                  "nozzle_speed": 0.1, "extrusion_speed": 0.1, "layer_height": 0.008, "layers": 2,
                  "path_length": 0.025, "stations": 1},
        "solver": {"viscous": "implicit", "duration": 0.1}, "output": {"interval": 0.01, "fields": []},
    })


def _shear_case():
    rate = 40.0
    return validate_config({
        "scene": {"kind": "shear", "gap": 0.015, "length": 0.06, "width": 0.028, "steady_strain": 0.2,
                  "central_fraction": 0.33, "shear_rate": rate},
        "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.001, "sigma_t": 200.0, "tau0": 50.0,
                     "eta_inf": 4.0},
        "solver": {"duration": 0.4 / rate, "safety": 1.0, "gravity": [0.0, 0.0, 0.0]},
        "output": {"interval": 0.05 / rate, "fields": ["v"]},
    })


def _slump_case():
    return validate_config({
        "scene": {"kind": "slump", "cone": "mini", "lift_speed": 0.5, "settle_time": 0.02, "spread_time": 0.05},
        "material": {"aggregate_radius": 0.002, "mortar_thickness": 0.001, "eta_inf": 5.0, "sigma_t": 200.0,
                     "tau0": 100.0},
        "solver": {"duration": 0.21, "safety": 1.0}, "output": {"interval": 0.03, "fields": []},
    })


class EveryOtherChunk:
    """A `Solver.busy` stand-in: True after every other call, so queued work runs one piece
    after some advances, while later steps have changed the state."""

    def __init__(self):
        self.calls = 0
        self.said_busy = 0

    def __call__(self) -> bool:
        self.calls += 1
        busy = self.calls % 2 == 1
        self.said_busy += busy
        return busy


def _run(configs, *, defer, dt=None, threaded=False):
    if dt is not None:
        configs = [{**c, "solver": {**c["solver"], "dt": dt, "check_dt": False}} for c in configs]
    sim = Simulation(configs, device="cpu", defer_host_work=defer, deferred_threaded=threaded)
    busy = None
    if defer and not threaded:
        busy = sim.solver.busy = EveryOtherChunk()
    return sim, sim.run_all(), busy


def assert_same_results(got, want):
    from warpdfc.errors import CaseFailure

    if isinstance(want, CaseFailure):  # a world that failed fails the same way, at the same step
        assert isinstance(got, CaseFailure) and str(got) == str(want)
        return
    assert not isinstance(got, CaseFailure), got
    assert got.steps == want.steps
    assert got.fields.keys() == want.fields.keys()
    for k in got.fields:
        np.testing.assert_array_equal(got.fields[k], want.fields[k], err_msg=k)
    assert got.series.keys() == want.series.keys()
    for k in got.series:
        np.testing.assert_array_equal(got.series[k].value, want.series[k].value, err_msg=k)
    assert got.metrics.keys() == want.metrics.keys()
    for k in got.metrics:
        np.testing.assert_array_equal(got.metrics[k].value, want.metrics[k].value, err_msg=k)
    for k in got.walls:
        np.testing.assert_array_equal(got.walls[k], want.walls[k], err_msg=k)


@pytest.mark.parametrize("threaded", [False, True], ids=["in turn", "threaded"])
@pytest.mark.parametrize("make", [lambda: [_print_case(0.4, 300.0), _print_case(0.5, 200.0)],
                                  lambda: [_block_case()], lambda: [_shear_case()], lambda: [_slump_case()]],
                         ids=["nozzle print, 2 worlds", "block print", "shear", "slump"])
def test_deferred_work_gives_the_values_of_work_at_its_stop(make, threaded):
    configs = make()
    plain_sim, plain, _ = _run(configs, defer=False)
    sim, deferred, busy = _run(configs, defer=True, dt=plain_sim.dt, threaded=threaded)
    # the work did run late, on moved-on states (else this compares nothing)
    assert sim.timings["hidden"] > 0 and (threaded or busy.said_busy > 5)
    assert sim.deferred._worker is None  # the worker stopped with the run
    for got, want in zip(deferred, plain):
        assert_same_results(got, want)


def test_late_work_reads_the_copies_of_its_stop_not_the_live_state():
    """Queued work that ran after the steps reads its stop's positions and time."""
    sim = Simulation([_print_case(0.4, 300.0)], device="cpu", defer_host_work=True)
    world = sim.worlds[0]
    seen = []
    sim.advance(20)
    x_then, t_then = world.positions().copy(), sim.time
    world.later(lambda w: seen.append((w.positions().copy(), w.time, w.steps)))
    sim.advance(30)
    assert sim.steps == 50 and len(sim.deferred) == 1
    sim.deferred.drain()
    x, t, steps = seen[0]
    np.testing.assert_array_equal(x, x_then)
    assert t == t_then and steps == 20
    assert not np.array_equal(world.positions(), x_then)  # the state did move on


def test_late_work_that_reads_an_undeclared_array_is_an_error():
    sim = Simulation([_print_case(0.4, 300.0)], device="cpu", defer_host_work=True)
    sim.advance(5)
    sim.worlds[0].later(lambda w: w.velocities())
    sim.advance(5)
    with pytest.raises(RuntimeError, match="'v'.*did not declare"):
        sim.deferred.drain()


def test_late_work_may_not_change_the_state_or_the_walls():
    sim = Simulation([_print_case(0.4, 300.0)], device="cpu", defer_host_work=True)
    world = sim.worlds[0]
    sim.advance(5)
    world.later(lambda w: w.activate([0], np.zeros((1, 3))))
    world.later(lambda w: w.set_wall_velocity(0, np.zeros(3)))
    sim.advance(5)
    with pytest.raises(RuntimeError, match="must not write the state"):
        sim.deferred.run_next()
    with pytest.raises(RuntimeError, match="must not move a wall"):
        sim.deferred.run_next()


def test_a_simulation_stepped_by_hand_leaves_no_worker_thread():
    """The worker runs only inside run_all: stepped by hand, threaded work runs in turn, and
    Python's switch interval is left alone."""
    import sys
    import threading

    switch = sys.getswitchinterval()
    sim = Simulation([_print_case(0.4, 300.0)], device="cpu", defer_host_work=True, deferred_threaded=True)
    seen = []
    sim.advance(5)
    sim.worlds[0].later(lambda w: seen.append(w.steps))
    sim.advance(5)
    assert not sim.deferred.on_worker and sys.getswitchinterval() == pytest.approx(switch)
    assert not any(t.name == "warpdfc-deferred" for t in threading.enumerate())
    sim.deferred.drain()
    assert seen == [5]


def test_the_switch_interval_comes_back_after_overlapping_workers():
    """Two simulations' workers overlap in time: the interval is lowered while either runs and
    restored after the last."""
    import sys

    from warpdfc.run import deferred

    before = sys.getswitchinterval()
    deferred._lower_switch_interval()
    deferred._lower_switch_interval()
    assert sys.getswitchinterval() == pytest.approx(min(before, deferred.SWITCH_INTERVAL))
    deferred._restore_switch_interval()
    assert sys.getswitchinterval() == pytest.approx(min(before, deferred.SWITCH_INTERVAL))
    deferred._restore_switch_interval()
    assert sys.getswitchinterval() == pytest.approx(before)
