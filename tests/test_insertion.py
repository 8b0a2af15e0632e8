"""`World.clearance_lift` (device kernel) against an independent float64 NumPy computation."""
from __future__ import annotations

import numpy as np
import pytest

from test_deferred import _print_case
from warpdfc.simulation import Simulation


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
            new = centre + rng.normal(0.0, 0.003, (30, 3)) * np.array([1.0, 1.0, 0.3]) + np.array([0.0, 0.0, rng.uniform(-0.004, 0.015)])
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
    x, act = world.positions(), world.active_mask()
    spare = int(np.flatnonzero(~act)[0])
    spot = np.array([[0.5, 0.5, 0.5]])  # empty space
    assert world.clearance_lift(spot, [0.0015], 0.0005, 0.003) == 0.0
    other.activate([int(np.flatnonzero(~other.active_mask())[0])], spot - np.array([[0.0, 0.0, 0.001]]))
    assert world.clearance_lift(spot, [0.0015], 0.0005, 0.003) == 0.0  # another world's particle
    world.activate([spare], spot - np.array([[0.0, 0.0, 0.001]]))
    lift = world.clearance_lift(spot, [0.0015], 0.0005, 0.003)
    r = world.setup.aggregate_radius[spare]
    assert lift == pytest.approx(-0.001 + (0.0015 + r + 0.0005), rel=1e-12)
