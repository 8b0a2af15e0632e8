"""The extreme-input matrix (``tests/extreme/*.yaml``, helper ``tests/extreme/matrix.py``): every
config either runs (no NaN, no particle escaping, kinetic energy within its physical budget, no
aggregate interpenetration deeper than ``MAX_INTERPENETRATION r``) or is refused before running
with one ``error:`` line naming the bound and what to change (``warpdfc/limits.py``), as its
header says (``# expect: ...``). A fast subset runs by default, the rest under ``-m slow``.

And the refusals are justified: forced past the limits, the refused configs fail in the way the
message says (guard trips, deep interpenetration, lost particles), or the limit is a plain fact
of the engine (float32 velocity increments, step counts, the radii the step is bounded for).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import reference_dfc as ref
from extreme import matrix

HERE = Path(__file__).resolve().parent / "extreme"
ALL = sorted(p.name for p in HERE.glob("*.yaml"))
#: Cheap configs (about a minute together on one core): every refusal, and a run of each kind.
FAST = [
    "bed_base.yaml", "dt_fixed_3x_bound.yaml", "e_na_1e11_long.yaml", "e_nm_1e7_e_na_1e6_eta_0.1.yaml",
    "eta_0.1.yaml", "eta_1e4_explicit.yaml", "eta_1e4_implicit.yaml", "h_r_0.05.yaml", "h_r_0.05_jitter_0.01.yaml",
    "n_2_wall_5ms.yaml", "overlap_aggregate_deep.yaml", "overlap_aggregate_slight.yaml", "overlap_mortar.yaml",
    "piston_2ms.yaml", "r_10mm.yaml", "ratio10_radius_mismatch.yaml", "soft_everything.yaml",
    "tau0_1e4_n_2_eta_1e4.yaml", "wall_3ms.yaml", "wall_5ms.yaml", "wall_1ms_eta_1e3.yaml",
    "wall_1ms_eta_1e3_implicit.yaml", "overlap_slight_e_na_1e11.yaml", "wall_3ms_e_na_1e6.yaml",
    "wall_0.5ms_e_na_1e6.yaml",
]
SLOW = [name for name in ALL if name not in FAST]


def _explain(o) -> str:
    return (f"{o.name}: expected {o.expect!r}, got {o.outcome} {o.message!r}; problems {o.problems}; "
            f"KE/budget {o.ke_ratio:.3g}, interpenetration {o.penetration:.3g} r, steps {o.steps}")


@pytest.mark.parametrize("name", FAST)
def test_extreme_matrix_fast(name):
    o = matrix.run_config(HERE / name)
    assert o.passed, _explain(o)


@pytest.mark.slow
@pytest.mark.parametrize("name", SLOW)
def test_extreme_matrix_slow(name):
    o = matrix.run_config(HERE / name)
    assert o.passed, _explain(o)


def test_the_matrix_spans_the_ranges_of_the_issue():
    from warpdfc.config.keys import aggregate_radius_range
    from warpdfc.validation.sweep import load_config

    assert len(ALL) >= 30
    assert set(FAST) <= set(ALL)
    rows = []
    with matrix._limits_off():
        for name in ALL:
            desc, expect = matrix.header(HERE / name)
            assert desc and expect.split()[0] in ("runs", "refused"), name
            try:
                cfg = load_config(HERE / name)
            except Exception:  # refused by the dt check itself: read the raw values
                cfg = load_config(HERE / name, ["solver.check_dt=false"])
            rows.append((name, cfg, expect))
    mats = [c["material"] for _, c, _ in rows]

    def span(key):
        values = [float(m[key]) for m in mats]
        return min(values), max(values)

    assert span("E_Na")[0] <= 1e6 and span("E_Na")[1] >= 1e11
    assert span("E_Nm")[0] <= 1e3 and span("E_Nm")[1] >= 1e7
    assert span("eta_inf")[0] <= 0.1 and span("eta_inf")[1] >= 1e4
    assert span("tau0")[0] == 0 and span("tau0")[1] >= 1e4
    assert span("n")[0] <= 0.2 and span("n")[1] >= 2
    radii = [aggregate_radius_range(m) for m in mats]
    h_over_r = [float(m["mortar_thickness"]) / lo for m, (lo, hi) in zip(mats, radii)]
    assert min(h_over_r) <= 0.05 + 1e-12 and max(h_over_r) >= 2
    assert min(lo for lo, _ in radii) <= 5e-4 and max(hi for _, hi in radii) >= 0.01
    assert max(hi / lo for lo, hi in radii) >= 10  # wide size ratios
    assert any(isinstance(m["aggregate_radius"], dict) and m["aggregate_radius"]["distribution"] == "uniform"
               for m in mats)
    scenes = [c["scene"] for _, c, _ in rows]
    assert max((s.get("nozzle_speed", 0) for s in scenes if s["kind"] == "print"), default=0) >= 0.5
    assert any("overlap" in name for name, _, _ in rows)
    assert any(np.linalg.norm(w.get("velocity") or [0, 0, 0]) >= 1 for s in scenes for w in s.get("walls") or [])
    kinds = {e.split()[0] for _, _, e in rows}
    assert kinds == {"runs", "refused"}


def test_refusals_are_one_error_line_through_the_cli(capsys):
    from warpdfc import cli

    refused = [n for n in FAST if matrix.header(HERE / n)[1].startswith("refused")]
    assert len(refused) >= 8
    for name in refused:
        key = matrix.header(HERE / name)[1].split()[1]
        assert cli.main(["validate", str(HERE / name)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"error: {key}"), (name, err)
        # it says what to change
        assert any(w in err[0] for w in ("set ", "lower", "shorten", "use ", "keep ", "raise", "move ", "must be",
                                         "start ")), err


# ----------------------------------------------------------------------------- the refusals are justified


@pytest.mark.parametrize("name,failure", [
    ("overlap_aggregate_deep.yaml", "runaway|left the domain|NaN"),       # thrown apart at > 50 m/s
    ("overlap_slight_e_na_1e11.yaml", "runaway|left the domain|NaN"),     # 5 % of r, but E_Na = 1e11 Pa
])
def test_refused_configs_forced_to_run_trip_the_guard(name, failure):
    import re

    o = matrix.run_config(HERE / name, limits=False)
    assert o.outcome == "failed" and re.search(failure, o.message), _explain(o)


@pytest.mark.parametrize("name", ["n_2_wall_5ms.yaml", "h_r_0.05.yaml", "wall_1ms_eta_1e3_implicit.yaml",
                                  "wall_3ms_e_na_1e6.yaml"])
def test_refused_configs_forced_to_run_interpenetrate(name):
    o = matrix.run_config(HERE / name, limits=False)
    assert o.outcome == "runs" and o.penetration > matrix.MAX_INTERPENETRATION, _explain(o)


def test_float32_floor_of_the_step_is_real():
    """A particle falling at speed V: below the floor of V, float32 rounds gravity's increment
    |g| dt (at 0.1 m/s and 1e-9 s it is 1.3 float32 spacings: rounded to 1, a quarter lost; at
    1 m/s and 1.5e-8 s, 1.2 spacings); just above the floor the error is within the 5 % the
    limit promises."""
    from conftest import engine_config, make_setup
    from warpdfc.validation.limits import float32_floor_dt
    from warpdfc.run.simulation import Simulation

    def gravity_error(v0, dt, n=2000):
        with matrix._limits_off():  # the limit itself would refuse the first step
            cfg = engine_config(solver={"dt": dt, "check_dt": False, "duration": n * dt},
                                output={"interval": n * dt})
        sim = Simulation(cfg, device="cpu", setup=make_setup([[0, 0, 1.0]], 2e-3, 1.5e-3, v=[[0, 0, -v0]]))
        sim.advance(n)
        dv = -(sim.world.velocities()[0, 2] + v0)
        return abs(dv - 9.81 * n * float(np.float32(dt))) / (9.81 * n * dt)

    for v0, below in ((0.1, 1e-9), (1.0, 1.46e-8)):
        floor = float32_floor_dt(9.81, v0)
        assert below < floor
        assert gravity_error(v0, below) > 0.15, v0
        assert gravity_error(v0, 1.2 * floor) < 0.05, v0
    # the matrix's wall at 1 m/s in an explicit eta_inf = 1e3 Pa s mortar runs below its floor
    from warpdfc.validation.sweep import load_config
    from warpdfc.physics.stability import choose_dt

    with matrix._limits_off():
        cfg = load_config(HERE / "wall_1ms_eta_1e3.yaml")
    assert choose_dt(cfg) < float32_floor_dt(9.81, 1.0)


def test_step_count_refusal_counts_right():
    from warpdfc.validation.sweep import load_config
    from warpdfc.physics.stability import choose_dt
    from warpdfc.scenes.registry import step_traits
    from warpdfc.validation.limits import MAX_STEPS

    with matrix._limits_off():
        cfg = load_config(HERE / "e_na_1e11_long.yaml")
    steps = cfg["solver"]["duration"] / choose_dt(cfg, **step_traits(cfg))
    assert steps > MAX_STEPS
    o = matrix.run_config(HERE / "e_na_1e11_long.yaml")
    assert f"{steps:.3g} steps" in o.message


def test_the_step_of_a_particle_file_is_made_for_its_smallest_particle():
    """``material.aggregate_radius`` (2 mm here) does not size a particles file's particles: the
    step follows the file's smallest (0.5 mm), as with the matching config."""
    from warpdfc.validation.sweep import load_config
    from warpdfc.scenes.registry import step_traits
    from warpdfc.physics.stability import choose_dt

    mismatch = load_config(HERE / "ratio10_radius_mismatch.yaml")
    right = load_config(HERE / "ratio10.yaml")
    assert step_traits(mismatch)["aggregate_radius"] == pytest.approx(0.0005)
    assert choose_dt(mismatch, **step_traits(mismatch)) == pytest.approx(choose_dt(right, **step_traits(right)))
    assert choose_dt(mismatch) > 5 * choose_dt(right)  # what the config's radius alone would give


# ----------------------------------------------------------------------------- the helper itself


def test_close_pairs_equals_brute_force():
    from warpdfc.validation.limits import close_pairs

    rng = np.random.default_rng(4)
    x = rng.uniform(-0.03, 0.02, (700, 3))
    i, j = close_pairs(x, 0.004)
    got = set(zip(i.tolist(), j.tolist()))
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    want = {(a, b) for a, b in zip(*np.nonzero(d < 0.004)) if a < b}
    assert got == want and len(want) > 100


def test_matrix_law_equals_the_oracle():
    """The energy budget integrates the model page's normal law: check it against the oracle."""
    mat = {"E_Nm": 5e4, "E_Na": 1e8, "sigma_t": 2500.0}
    oracle = ref.Material(E_Nm=5e4, E_Na=1e8, sigma_t=2500.0)
    ri, rj, hi, hj = 2e-3, 1.2e-3, 1.5e-3, 1.5e-3
    for L in np.linspace(0.6 * (ri + rj), ri + rj + hi + hj - 1e-6, 40):
        res = ref.pair(np.zeros(3), np.array([L, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                       ri, rj, hi, hj, oracle, np.zeros(3), 1e-6)
        assert matrix.pair_force(np.array([L]), ri, rj, hi, hj, mat)[0] == pytest.approx(res["F_i"][0], rel=1e-9,
                                                                                         abs=1e-12)
    r, h, p = 2e-3, 1.5e-3, 1e-3
    for L in np.linspace(0.5e-3, r + h + p - 1e-6, 40):
        res = ref.wall(np.zeros(3), np.zeros(3), np.zeros(3), r, h, oracle, L, (0.0, 0.0, -1.0), np.zeros(3), p,
                       np.zeros(3), 1.0)
        assert matrix.wall_force(np.array([L]), r, h, p, mat)[0] == pytest.approx(res["A"] * res["s_N"], rel=1e-9,
                                                                                  abs=1e-12)
    # the releasable energy is the integral of the force: compare with a fine trapezoid rule
    L = np.array([1.8 * r])
    e, well = matrix.pair_energy(L, np.array([r]), np.array([r]), np.array([h]), np.array([h]), mat)
    L0 = 2 * r + h
    grid = np.linspace(L[0], L0, 200001)
    f = matrix.pair_force(grid, r, r, h, h, mat)
    assert e[0] == pytest.approx(abs(np.trapezoid(f, grid)), rel=1e-6)
    grid = np.linspace(L0, 2 * (r + h), 200001)
    assert well[0] == pytest.approx(np.trapezoid(matrix.pair_force(grid, r, r, h, h, mat), grid), rel=1e-6)
