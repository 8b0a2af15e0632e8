"""Engine dynamics: neighbour search, trajectories against the float64 NumPy integrator,
conservation laws, dissipation, static equilibrium, float64 positions, run-time guards."""
from __future__ import annotations

import numpy as np
import pytest

import reference_dfc as ref
from conftest import engine_config, make_setup

MAT = dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=2500, tau0=100, eta_inf=20, n=1.0,
           mu_a=None)


def _sim(setup, material=MAT, **solver):
    from warpdfc.run.simulation import Simulation

    # the paper's explicit scheme, whose pair forces are equal and opposite (the implicit
    # viscous treatment filters each particle's force: docs/stability.md, "The viscous treatment")
    cfg = engine_config(material=material, solver={"viscous": "explicit", **solver})
    return Simulation(cfg, device="cpu", setup=setup)


def _plane(point=(0, 0, 0), normal=(0, 0, 1), padding=1e-3, velocity=(0, 0, 0)):
    from warpdfc.walls.base import WallKind, WallSpec

    n = np.asarray(normal, float)
    return WallSpec(kind=WallKind.PLANE, origin=np.asarray(point, float), axis=n / np.linalg.norm(n),
                    padding=padding, velocity=np.asarray(velocity, float))


def test_neighbour_list_equals_brute_force_with_negative_coordinates():
    rng = np.random.default_rng(3)
    n = 600
    x = rng.uniform(-0.06, 0.01, (n, 3)) + np.array([-0.5, -1.2, -0.03])
    r = rng.uniform(1e-3, 4e-3, n)
    h = rng.uniform(0.5e-3, 2e-3, n)
    sim = _sim(make_setup(x, r, h), dt=1e-7, check_dt=False)
    sim.solver._build_neighbours()
    count = sim.state.neighbour_count.numpy()
    nbr = sim.state.neighbours.numpy()
    found = {(i, int(j)) for i in range(n) for j in nbr[: count[i], i]}
    if sim.solver.half_list:  # each pair listed once, by its lower index
        assert all(i < j for i, j in found)
        found |= {(j, i) for i, j in found}
    R = r + h
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    touching = {(i, j) for i, j in zip(*np.nonzero(d < R[:, None] + R[None, :])) if i != j}
    assert len(touching) > 500  # the test means something: many real contacts
    assert touching <= found  # no pair in contact is missed
    reach = R[:, None] + R[None, :] + sim.solver.skin
    assert found <= {(i, j) for i, j in zip(*np.nonzero(d < reach)) if i != j}  # and nothing spurious


def _compare_with_reference(x, v, w, r, h, planes, steps, dt, gravity=(0, 0, -9.81)):
    setup = make_setup(x, r, h, v=v, w=w, walls=[_plane(p.point, p.normal, p.padding, p.velocity) for p in planes])
    sim = _sim(setup, dt=dt, check_dt=False, gravity=list(gravity))
    expected = ref.integrate(x, v, w, r, h, 2300.0, ref.Material(**MAT), dt, steps, g=gravity, planes=planes,
                             record_every=steps // 10)
    got = [sim.world.positions().copy()]
    for _ in range(10):
        sim.advance(steps // 10)
        got.append(sim.world.positions().copy())
    R = np.asarray(r) + np.asarray(h)
    err = np.abs(np.array(got) - expected["x"]).max(axis=(0, 2)) / R
    return err, expected


def test_two_particles_colliding_follow_float64_reference():
    r, h = 2e-3, 1.5e-3
    x = np.array([[0.0, 0.0, 0.0], [7.1e-3, 1.0e-3, 0.0]])
    v = np.array([[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]])  # head-on with an offset: shear, spin, hard contact
    w = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, 0.0]])
    err, expected = _compare_with_reference(x, v, w, r, h, [], steps=20000, dt=5e-7, gravity=(0, 0, 0))
    assert np.all(err < 1e-3), err
    # they really collided: the relative velocity is mostly gone and the pair got spinning
    v_rel = expected["v"][-1, 1] - expected["v"][-1, 0]
    assert np.linalg.norm(v_rel) < 0.3 * 0.6
    assert np.abs(expected["w"][-1, 1]).max() > 1.0


def test_particle_settling_on_padded_plane_follows_float64_reference():
    r, h = 2e-3, 1.5e-3
    planes = [ref.Plane(point=(0, 0, 0), normal=(0, 0, 1), padding=1e-3)]
    x = np.array([[0.0, 0.0, r + h + 1e-3 + 0.5e-3]])
    err, expected = _compare_with_reference(x, [[0.02, 0, 0]], [[0, 0, 0]], r, h, planes, steps=20000, dt=5e-7)
    assert np.all(err < 1e-3), err
    assert expected["x"][-1, 0, 2] < x[0, 2] - 1e-4  # it did settle into the padding


def _cluster(seed=5, n=40):
    rng = np.random.default_rng(seed)
    pts = []
    while len(pts) < n:
        p = rng.uniform(-0.012, 0.012, 3)
        if all(np.linalg.norm(p - q) > 5.6e-3 for q in pts):
            pts.append(p)
    x = np.array(pts) + np.array([1.0, -2.0, 0.5])
    r = rng.uniform(1.8e-3, 2.2e-3, n)
    h = np.full(n, 1.5e-3)
    v = rng.normal(size=(n, 3)) * 0.05
    w = rng.normal(size=(n, 3)) * 5.0
    return x, r, h, v, w


def _momenta(sim):
    m = sim.model.mass_np
    j = sim.model.inertia_np
    x = sim.world.positions()
    v = sim.world.velocities()
    w = sim.state.w.numpy().astype(np.float64)
    p = (m[:, None] * v).sum(0)
    c = (m[:, None] * x).sum(0) / m.sum()
    L = (np.cross(x - c, m[:, None] * v) + j[:, None] * w).sum(0)
    return p, L


def test_isolated_cluster_conserves_linear_and_angular_momentum():
    x, r, h, v, w = _cluster()
    sim = _sim(make_setup(x, r, h, v=v, w=w), gravity=[0, 0, 0])
    p0, L0 = _momenta(sim)
    sim.advance(3000)
    p1, L1 = _momenta(sim)
    m = sim.model.mass_np
    p_scale = (m * np.linalg.norm(v, axis=1)).sum()
    L_scale = (m * np.linalg.norm(v, axis=1) * 0.02).sum() + (sim.model.inertia_np * np.linalg.norm(w, axis=1)).sum()
    # something happened: contacts changed the velocities a lot
    assert np.abs(sim.world.velocities() - v).max() > 0.01
    assert np.linalg.norm(p1 - p0) < 1e-5 * p_scale
    assert np.linalg.norm(L1 - L0) < 1e-5 * L_scale


def test_dissipation_never_negative_and_energy_balance_closes():
    x, r, h, v, w = _cluster(seed=8)
    sim = _sim(make_setup(x, r, h, v=v, w=w))
    dissipated = []
    for _ in range(20):
        sim.advance(200)
        e = sim.world.energies()
        dissipated.append(e["dissipated"])
    per_particle = sim.state.energy.numpy()[:, 0]
    assert (per_particle >= 0).all()
    assert dissipated[-1] > 0 and np.all(np.diff(dissipated) >= 0)
    residual, scale = sim.world.energy_residual()
    assert abs(residual) < 0.02 * scale


def test_resting_particle_reaches_static_equilibrium():
    r, h, p = 2e-3, 1.5e-3, 1e-3
    m = 2300 * 4 / 3 * np.pi * (r + h) ** 3
    gap = ref.static_equilibrium_gap(r, h, p, ref.Material(**MAT), m, 9.81)
    sim = _sim(make_setup([[0, 0, gap + 3e-4]], r, h, walls=[_plane(padding=p)]))
    for _ in range(30):
        sim.advance(5000)
        if abs(sim.world.velocities()[0, 2]) < 1e-6 and sim.time > 0.02:
            break
    z = sim.world.positions()[0, 2]
    assert abs(z - gap) < 1e-4 * (r + h), (z, gap)
    # and the force balance itself: A(L) s_N(L) = m g on the engine's own contact force
    sim.solver.compute_forces()
    assert sim.state.force.numpy()[0, 2] == pytest.approx(m * 9.81, rel=1e-3)


def test_float64_positions_do_not_freeze_slow_creep_far_from_origin():
    sim = _sim(make_setup([[1.0, 0.0, 0.0]], 2e-3, 1.5e-3, v=[[1e-3, 0, 0]]), dt=1e-6, gravity=[0, 0, 0],
               check_dt=False)
    sim.advance(10000)
    moved = sim.world.positions()[0, 0] - 1.0
    assert moved == pytest.approx(1e-5, rel=0.01)
    # in float32 the same update rounds away entirely at 1 m: this is why positions are float64
    assert np.float32(1.0) + np.float32(1e-9) == np.float32(1.0)


def test_speed_look_ahead_keeps_a_small_skin_fresh(monkeypatch):
    """The settling particle of test_convergence at its coarsest step (1.25e-4 s, up to 0.25 m/s)
    with the CPU's smaller skin and chunk (forced for one particle): asking for a rebuild when a
    particle's speed would take it past half the skin within two chunks keeps the list fresh;
    with the quarter-skin trigger alone the list goes stale and the guard stops the case."""
    import test_convergence as tc

    import warpdfc.engine.solver as solver
    from warpdfc.errors import CaseFailure

    monkeypatch.setattr(solver, "CPU_SMALL_SKIN_PARTICLES", 1)
    result = tc._settle(1.25e-4, "symplectic_euler", "explicit", 0.04, 1e-3)
    assert result.steps == 320
    monkeypatch.setattr(solver, "LOOK_AHEAD_CHUNKS", 0.0)
    with pytest.raises(CaseFailure, match="neighbour skin"):
        tc._settle(1.25e-4, "symplectic_euler", "explicit", 0.04, 1e-3)


def test_history_slot_overflow_stops_the_case_with_a_clear_reason():
    from warpdfc.errors import CaseFailure

    r, h = 2e-3, 1.5e-3
    # a particle pressed into two neighbours at once: two hard contacts, one slot
    x = np.array([[0, 0, 0], [3.9e-3, 0, 0], [-3.9e-3, 0, 0]], float)
    sim = _sim(make_setup(x, r, h), history_slots=1, gravity=[0, 0, 0])
    sim.advance(3)
    with pytest.raises(CaseFailure, match="history slots"):
        sim.world.check()


def test_nan_guard_trips_on_unstable_step():
    from warpdfc.errors import CaseFailure

    # a stiff mortar (E_Nm = 2 MPa, no tensile cap) at 500 times the elastic bound
    x, r, h, v, w = _cluster(seed=2, n=20)
    sim = _sim(make_setup(x.mean(0) + (x - x.mean(0)) * 0.85, r, h, v=v),
               material={**MAT, "E_Nm": 2e6, "sigma_t": None}, dt=5e-4, check_dt=False, gravity=[0, 0, 0])
    with pytest.raises(CaseFailure, match="NaN|runaway|left the domain") as failure:
        for _ in range(50):
            sim.advance(10)
            sim.world.check()
    assert 0 < failure.value.step <= 500


def test_fixed_dt_above_stable_bound_is_refused():
    from warpdfc.errors import InputError
    from warpdfc.physics.stability import bounds_for
    from warpdfc.scenes.registry import step_traits

    with pytest.raises(InputError, match=r"solver.dt: got 0.001; must be <= .* the stable bound"):
        engine_config(material=MAT, solver={"dt": 1e-3})  # config validation refuses it
    for viscous in ("explicit", "auto", "implicit"):
        cfg = engine_config(material=MAT, solver={"viscous": viscous})
        b = bounds_for(cfg, **step_traits(cfg))["bound"]
        engine_config(material=MAT, solver={"dt": 0.9 * b, "viscous": viscous})  # below the bound: accepted
        with pytest.raises(InputError, match="solver.dt"):
            engine_config(material=MAT, solver={"dt": 1.1 * b, "viscous": viscous})


def test_moving_wall_culling_misses_no_contact(monkeypatch):
    """Moving walls are culled per particle within a margin, and the list is rebuilt before a
    wall travels that far: a plate sweeping through resting particles (which alone would never
    ask for a rebuild) meets every one of them exactly as without culling."""
    import warpdfc.engine.solver as solver_mod

    r, h = 2e-3, 1.5e-3
    # far apart from each other, and all beyond the first near-wall masks: nothing moves until the plate comes
    x = np.array([[0.02 * k, 0.0, 0.007 + 0.0015 * k] for k in range(8)])

    def run(margin_skins):
        monkeypatch.setattr(solver_mod, "WALL_MARGIN_SKINS", margin_skins)
        plate = _plane(point=(0, 0, 0), normal=(0, 0, 1), padding=1e-3, velocity=(0, 0, 0.5))
        sim = _sim(make_setup(x, r, h, walls=[plate]), gravity=[0, 0, 0], dt=2e-7, check_dt=False)
        sim.advance(200000)  # 0.04 s: the plate travels 20 mm, ~30 skins
        return sim

    culled, every = run(1.0), run(0.0)
    assert culled.solver._wall_margin > 0 and every.solver._wall_margin == 0
    assert culled.solver.rebuilds > 10  # rebuilt for the wall's travel, not for the particles
    moved = culled.world.positions()[:, 2] - x[:, 2]
    assert np.all(moved > 1e-3)  # every particle was met and pushed
    np.testing.assert_array_equal(culled.world.positions(), every.world.positions())


def _short_print(interval: float) -> dict:
    """A one-layer print of 0.044 s (about 300 particles inserted from a moving nozzle and
    piston, many list builds), positions stored every `interval` s."""
    from warpdfc.validation.sweep import validate_config

    return validate_config({
        "name": "short-print", "seed": 1,
        "material": {"density": 2300, "aggregate_radius": 0.0015, "mortar_thickness": 0.001, "E_Nm": 5.0e5,
                     "tau0": 300.0, "eta_inf": 5},
        "scene": {"kind": "print", "nozzle_diameter": 0.016, "nozzle_speed": 0.8, "extrusion_speed": 0.8,
                  "layer_height": 0.008, "layers": 1, "path_length": 0.034, "stations": 1},
        "solver": {"duration": 0.044}, "output": {"interval": interval, "fields": ["x"]},
    })


@pytest.mark.parametrize("scene", ["box", "print"])
def test_wall_kernel_over_the_near_wall_list_equals_the_per_particle_kernel(scene):
    """The force kernels as CUDA runs them (a wall kernel of its own, `wp.log` strains), on the
    CPU: over the list of near-wall particles made at each list build (`compact_walls`, the CUDA
    default) the wall kernel gives exactly the forces of the kernel that visits every particle,
    and both agree with the CPU's choices (walls inside the pair kernel, series strains) to
    float32 round-off. A settling box (6 fixed faces) and a print (insertions, a moving nozzle
    and piston)."""
    from warpdfc.validation.sweep import validate_config
    from warpdfc.run.simulation import Simulation

    if scene == "box":
        cfg = validate_config({"name": "walls", "scene": {"kind": "bed", "particles": 300},
                               "solver": {"duration": 0.002}, "output": {"interval": 0.001, "fields": ["x"]}})
    else:
        cfg = _short_print(interval=0.022)
    cuda_path = {"walls_in_pair": False, "series_log": False}  # CUDA's choices, run on the CPU
    options = {"listed": cuda_path, "every": {**cuda_path, "compact_walls": False}, "in_pair": {}}
    # the forces of the initial state (walls touched: the box faces, the nozzle's bore and piston)
    forces = {}
    for name, o in options.items():
        sim = Simulation(cfg, device="cpu", solver_options=o)
        sim.solver.compute_forces()
        forces[name] = sim.state.force.numpy().astype(np.float64)
        if name == "listed":
            assert sim.solver._near_count.numpy()[0] > 0  # the list had particles in it
    scale = np.abs(forces["in_pair"]).max()
    np.testing.assert_array_equal(forces["listed"], forces["every"])
    np.testing.assert_allclose(forces["listed"], forces["in_pair"], rtol=0, atol=1e-5 * scale)
    # and over a run (insertions, moving walls, list builds): the two wall kernels step alike
    x = {name: Simulation(cfg, device="cpu", solver_options=options[name]).run().fields["x"]
         for name in ("listed", "every")}
    np.testing.assert_array_equal(x["listed"], x["every"])
    assert np.nanmax(np.abs(x["listed"][-1] - x["listed"][0])) > 1e-4  # the particles moved


@pytest.mark.parametrize("cuda_path", [False, True])
def test_prefetching_pair_kernel_steps_exactly_like_the_plain_one(cuda_path):
    """`pair_prefetch` only moves the next neighbour's loads ahead of the current contact's law:
    a print (insertions, moving walls, hard contacts) steps to the same positions, with the
    CPU's kernel choices and with CUDA's (walls in a kernel of their own, `wp.log` strains; the
    CPU keeps its half list)."""
    from warpdfc.run.simulation import Simulation

    cfg = _short_print(interval=0.022)
    base = {"walls_in_pair": False, "series_log": False} if cuda_path else {}
    x = {p: Simulation(cfg, device="cpu", solver_options={**base, "pair_prefetch": p}).run().fields["x"]
         for p in (False, True)}
    np.testing.assert_array_equal(x[True], x[False])
    assert np.nanmax(np.abs(x[True][-1] - x[True][0])) > 1e-4  # the particles moved


def test_step_kernels_are_loaded_before_the_run_clock_starts():
    """A case's `wall_time` leaves out kernel compilation: making the solver loads every kernel
    of the step (compiled or from the cache), so none is loaded during the run."""
    from warpdfc.validation.sweep import validate_config
    from warpdfc.run.simulation import Simulation

    cfg = validate_config({"name": "load", "scene": {"kind": "bed", "particles": 50},
                           "solver": {"duration": 1e-4}, "output": {"interval": 1e-4, "fields": []}})
    solver = Simulation(cfg, device="cpu").solver
    kernels = [k for k in (solver._pair, solver._wall, solver._integrate, solver._neighbours, solver._cull)
               if k is not None]
    assert len(kernels) >= 4
    assert all(k.module.execs for k in kernels)  # a loaded module has an executable per device


def test_flag_reads_overlapped_with_the_next_chunk_step_alike():
    """`Solver(overlap_flag_reads=True)`: the rebuild flag of a chunk is read while the next one
    runs, with chunks half as long, so a request still gets its list build within `window`
    steps. The lists stay complete and are summed in index order, so the runs are exactly those
    of the default: a plate sweeping through resting particles (builds for the wall's travel)
    and a print (insertions, moving nozzle and piston, builds for the particles' moves), and
    neither list went stale (the guard would have stopped the print)."""
    from warpdfc.run.simulation import Simulation

    r, h = 2e-3, 1.5e-3
    x = np.array([[0.02 * k, 0.0, 0.007 + 0.0015 * k] for k in range(8)])

    def plate(**options):
        wall = _plane(point=(0, 0, 0), normal=(0, 0, 1), padding=1e-3, velocity=(0, 0, 0.5))
        cfg = engine_config(material=MAT, solver={"dt": 2e-7, "check_dt": False, "gravity": [0, 0, 0]})
        sim = Simulation(cfg, device="cpu", setup=make_setup(x, r, h, walls=[wall]), solver_options=options)
        for _ in range(6):
            sim.advance(10003)  # stops off the chunk grid, as a run's snapshots and events fall
        return sim

    plain, overlapped = plate(), plate(overlap_flag_reads=True)
    assert overlapped.solver.chunk == plain.solver.chunk // 2 and overlapped.solver.window == plain.solver.chunk
    assert plain.solver.rebuilds > 5 and overlapped.solver.rebuilds >= plain.solver.rebuilds
    assert np.all(plain.world.positions()[:2, 2] - x[:2, 2] > 5e-4)  # the plate met them
    np.testing.assert_array_equal(overlapped.world.positions(), plain.world.positions())

    cfg = _short_print(interval=0.011)
    runs = [Simulation(cfg, device="cpu", solver_options=o) for o in ({}, {"overlap_flag_reads": True})]
    results = [sim.run() for sim in runs]
    assert runs[0].solver.rebuilds > 20
    np.testing.assert_array_equal(results[1].fields["x"], results[0].fields["x"])


@pytest.mark.parametrize("overlap", [False, True])
def test_list_kept_fresh_just_below_the_speed_limit(overlap):
    """Particles coasting at 0.9 times the speed the list guarantees (a quarter skin in `window`
    steps) never outrun it, with the flag read at once or while the next chunk runs: their
    requests (the look-ahead one, from half that speed on, comes first) get a build in time.
    With the flags never read the list goes stale (checked by hand)."""
    from warpdfc.run.simulation import Simulation

    r, h = 2e-3, 1.5e-3
    dt = 1e-6
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.05, 0.0]])
    probe = _sim(make_setup(x, r, h), gravity=[0, 0, 0], dt=dt, check_dt=False)
    v_max = probe.solver.skin / 4 / (probe.solver.window * dt)
    v = np.array([[0.9 * v_max, 0.0, 0.0], [0.0, 0.0, -0.9 * v_max]])
    cfg = engine_config(material=MAT, solver={"dt": dt, "check_dt": False, "gravity": [0, 0, 0]})
    sim = Simulation(cfg, device="cpu", setup=make_setup(x, r, h, v=v), solver_options={"overlap_flag_reads": overlap})
    for _ in range(40):
        sim.advance(97)
        assert not sim.solver.list_went_stale()
    assert sim.solver.rebuilds > 10
    assert abs(sim.world.positions()[0, 0] - 0.9 * v_max * dt * sim.steps) < 1e-9  # it coasted
