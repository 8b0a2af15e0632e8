"""`World.clearance_lift` (device kernel) against an independent float64 NumPy computation."""
from __future__ import annotations

import numpy as np
import pytest

from test_deferred import _block_case, _print_case, assert_same_results
from warpdfc.scenes.base import ClearanceQuery
from warpdfc.run.simulation import Simulation


def numpy_clearance(x, active, r, new, r_new, gap, reach, lower=False):
    """The lift of `new` over the active particles (centres x, aggregate radii r): every pair."""
    sel = active & (x[:, 2] > new[:, 2].min() - reach)
    xn, rn = x[sel], r[sel]
    dx = new[:, 0, None] - xn[None, :, 0]
    dy = new[:, 1, None] - xn[None, :, 1]
    d2 = dx * dx + dy * dy
    L2 = (r_new[:, None] + rn[None, :] + gap) ** 2
    close = d2 < L2
    if not close.any():
        return 0.0
    lift = float(np.max((xn[None, :, 2] + np.sqrt(np.maximum(L2 - d2, 0.0)) - new[:, None, 2])[close]))
    return lift if lower else max(0.0, lift)


@pytest.fixture(scope="module")
def sim():
    s = Simulation([_print_case(0.4, 300.0), _print_case(0.5, 200.0)], device="cpu")
    s.advance(200)
    return s


@pytest.mark.parametrize("lower", [False, True])
def test_device_lift_equals_the_numpy_lift(sim, lower):
    rng = np.random.default_rng(3)
    lifts = []
    for world in sim.worlds:
        x, act, r = world.positions(), world.active_mask(), world.setup.aggregate_radius
        top = x[act, 2].max()
        for trial in range(40):
            centre = x[act][rng.integers(act.sum())]
            new = (centre + rng.normal(0.0, 0.003, (30, 3)) * np.array([1.0, 1.0, 0.3])
                   + np.array([0.0, 0.0, rng.uniform(-0.004, 0.015)]))
            r_new = rng.uniform(0.001, 0.002, 30)
            gap, reach = rng.uniform(0.0, 0.001), rng.uniform(0.001, 0.004)
            got = world.clearance_lift(new, r_new, gap, reach, lower=lower)
            want = numpy_clearance(x, act, r, new, r_new, gap, reach, lower)
            assert got == pytest.approx(want, rel=1e-12, abs=1e-15)
            lifts.append(want)
        # far above everything: nothing within reach
        assert world.clearance_lift(np.array([[0.0, 0.0, top + 1.0]]), [0.0015], 0.0005, 0.003, lower=lower) == 0.0
    lifts = np.array(lifts)
    assert (lifts > 0).sum() > 5 and (lifts == 0).sum() > 0  # both outcomes were compared
    if lower:
        assert (lifts < 0).sum() > 0


def test_the_lift_sees_the_worlds_own_host_writes(sim):
    """A particle just inserted by the host (not yet sent) counts; other worlds' do not."""
    world, other = sim.worlds
    world.positions()  # this chunk's host copy of x exists (activate updates it), as in a scene that reads x first
    act = world.active_mask()
    spare = int(np.flatnonzero(~act)[0])
    spot = np.array([[0.5, 0.5, 0.5]])  # empty space
    assert world.clearance_lift(spot, [0.0015], 0.0005, 0.003) == 0.0
    other.activate([int(np.flatnonzero(~other.active_mask())[0])], spot - np.array([[0.0, 0.0, 0.001]]))
    assert world.clearance_lift(spot, [0.0015], 0.0005, 0.003) == 0.0  # another world's particle
    world.activate([spare], spot - np.array([[0.0, 0.0, 0.001]]))
    lift = world.clearance_lift(spot, [0.0015], 0.0005, 0.003)
    r = world.setup.aggregate_radius[spare]
    assert lift == pytest.approx(-0.001 + (0.0015 + r + 0.0005), rel=1e-12)


def _random_queries(sim, rng, n):
    """n random (world, ClearanceQuery) pairs near the worlds' active particles, some empty."""
    out = []
    for i in range(n):
        world = sim.worlds[rng.integers(len(sim.worlds))]
        x, act = world.positions(), world.active_mask()
        k = 0 if i % 7 == 3 else int(rng.integers(1, 25))
        centre = x[act][rng.integers(act.sum())]
        new = (centre + rng.normal(0.0, 0.003, (k, 3)) * np.array([1.0, 1.0, 0.3])
               + np.array([0.0, 0.0, rng.uniform(-0.004, 0.015)]))
        out.append((world, ClearanceQuery(new, rng.uniform(0.001, 0.002, k), rng.uniform(0.0, 0.001),
                                          rng.uniform(0.001, 0.004), bool(rng.integers(2)))))
    return out


def test_many_queries_in_one_launch_equal_the_numpy_lifts(sim):
    """Queries of both worlds, of every size (none included), answered in one launch."""
    rng = np.random.default_rng(11)
    queries = _random_queries(sim, rng, 30)
    got = sim.clearance_lifts(queries)
    want = [numpy_clearance(w.positions(), w.active_mask(), w.setup.aggregate_radius, q.new, q.r_new, q.gap, q.reach,
                            q.lower) if len(q.new) else 0.0 for w, q in queries]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    assert sum(g > 0 for g in got) > 3 and sum(g == 0 for g in got) > 3 and any(len(q.new) == 0 for _, q in queries)
    # the same as each asked alone (a maximum: the order of the threads does not matter)
    assert got == [sim.clearance_lifts([pair])[0] for pair in queries]


def test_an_answer_ahead_is_used_only_for_the_same_question_and_state(sim):
    world = sim.worlds[0]
    x, act = world.positions(), world.active_mask()
    top = x[act][np.argmax(x[act, 2])]
    q = ClearanceQuery(top[None, :] + np.array([[0.0, 0.0, 0.002]]), np.array([0.0015]), 0.0005, 0.003)
    truth = world.clearance_lift(q.new, q.r_new, q.gap, q.reach)
    assert truth > 0
    world._answers = [(q, 123.0)]  # a planted answer shows whether it was taken
    assert world.clearance_lift(q.new, q.r_new, q.gap, q.reach) == 123.0 and world._answers == []
    world._answers = [(q, 123.0)]
    assert world.clearance_lift(q.new, q.r_new, q.gap + 1e-4, q.reach) != 123.0  # another question
    assert world._answers == []  # and the rest is dropped with it
    world._answers = [(q, 123.0)]
    spare = int(np.flatnonzero(~world.active_mask())[0])
    world.activate([spare], np.array([[5.0, 5.0, 5.0]]))  # its world was written since
    assert world.clearance_lift(q.new, q.r_new, q.gap, q.reach) == truth


def _block_cases():
    one = _block_case()
    return [one, {**one, "material": {**one["material"], "tau0": 200.0}}]


@pytest.mark.parametrize("make", [lambda: [_print_case(0.4, 300.0), _print_case(0.5, 200.0)], _block_cases],
                         ids=["nozzle print", "block print"])
def test_a_print_batch_asks_each_stops_clearances_in_one_launch(monkeypatch, make):
    """Two printing worlds: every insertion's clearance is answered ahead, all of a stop's in one
    launch, and the run equals one in which each event asks its own."""
    configs = make()
    launches = []
    real = Simulation.clearance_lifts
    monkeypatch.setattr(Simulation, "clearance_lifts", lambda self, qs: launches.append(len(qs)) or real(self, qs))
    plain = Simulation(configs, device="cpu")
    for world in plain.worlds:
        world.setup.event_queries = None
    want = plain.run_all()
    asked_alone, launches[:] = list(launches), []
    sim = Simulation(configs, device="cpu")
    got = sim.run_all()
    assert len(asked_alone) >= 4 and set(asked_alone) == {1}
    # the same questions, none asked twice (a fresh one would add to the sum), in fewer launches
    assert sum(launches) == len(asked_alone) and max(launches) == 2 and len(launches) < len(asked_alone)
    assert all(w._answers == [] for w in sim.worlds)
    for g, w in zip(got, want):
        assert_same_results(g, w)
