"""Periodic boundaries and Lees-Edwards sliding images in the engine (docs/periodic.md): the
neighbour list across every face against a NumPy brute-force minimum image, exact float64 wraps,
contact history across a face and through a wrap, momentum in a periodic box, and the affine
shear profile kept across the sliding z faces. Each on the CPU's and on CUDA's kernel choices."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import engine_config, engine_device, make_setup

MAT = dict(E_Nm=5e4, E_Na=1e8, alpha_a=0.25, beta=0.5, kappa0=100, sigma_t=2500, tau0=100, eta_inf=20, n=1.0,
           mu_a=None)
LOWER = np.array([-0.01, 0.002, -0.005])
LENGTH = np.array([0.03, 0.025, 0.035])
R_AGG, H_MORTAR = 1.5e-3, 1.0e-3


def _periodic_sim(device, x, *, v=None, axes=(True, True, True), shear_rate=None, lower=LOWER, length=LENGTH,
                  dt=2e-6, spin=True, integrator="symplectic_euler"):
    from warpdfc.run.simulation import Simulation

    wp_device, options = engine_device(device)
    setup = make_setup(x, R_AGG, H_MORTAR, v=v, spin=spin)
    setup.periodic, setup.box_lower, setup.box_length = tuple(axes), np.asarray(lower), np.asarray(length)
    setup.shear_rate = shear_rate
    cfg = engine_config(material=MAT, solver={"dt": dt, "check_dt": False, "gravity": [0, 0, 0], "viscous": "explicit",
                                              "integrator": integrator})
    return Simulation(cfg, device=wp_device, setup=setup, solver_options=options)


def _listed_pairs(sim) -> set:
    count = sim.state.neighbour_count.numpy()
    table = sim.state.neighbours.numpy()
    pairs = {(i, int(j)) for i in range(len(count)) for j in table[: count[i], i]}
    return {(min(i, j), max(i, j)) for i, j in pairs}


def _brute_force_pairs(x, reach, axes, shear_rate, t) -> set:
    """Pairs closer than `reach` by the minimum image, in float64, image by image over all 27
    (independent of `minimum_image_np`: the nearest of every translate, not a formula)."""
    off = 0.0
    if shear_rate:
        off = (shear_rate * LENGTH[2] * t) % LENGTH[0]
    best = np.full((len(x), len(x)), np.inf)
    for n in np.ndindex(3, 3, 3):
        n = np.array(n) - 1
        if any(n[a] != 0 and not axes[a] for a in range(3)):
            continue
        shift = n * LENGTH + np.array([n[2] * off, 0.0, 0.0])
        d = x[None, :, :] + shift - x[:, None, :]
        best = np.minimum(best, np.linalg.norm(d, axis=2))
    return {(i, j) for i, j in zip(*np.nonzero(best < reach)) if i < j}


@pytest.mark.parametrize("axes,shear_rate,t", [((True, True, True), None, 0.0), ((True, False, True), None, 0.0),
                                               ((True, True, True), 3.0, 0.123), ((True, True, True), -7.0, 0.9)])
def test_neighbour_list_across_every_face_equals_brute_force_minimum_image(device, axes, shear_rate, t):
    rng = np.random.default_rng(3)
    x = LOWER + rng.random((150, 3)) * LENGTH
    # one particle in each corner of the box: its neighbours lie across three faces, an edge and a corner
    corners = LOWER + np.array(list(np.ndindex(2, 2, 2))) * (LENGTH - 1e-4) + 5e-5
    x = np.vstack([x, corners])
    sim = _periodic_sim(device, x, axes=axes, shear_rate=shear_rate)
    sim.state.time.assign(np.array([t]))
    sim.solver._build_neighbours()
    reach = 2 * (R_AGG + H_MORTAR) + sim.solver.skin
    want = _brute_force_pairs(x, reach, axes, shear_rate, t)
    across = {(i, j) for i, j in want if np.linalg.norm(x[i] - x[j]) > reach}
    assert len(across) > 30  # many pairs are found only across a face
    assert {(i, j) for i, j in want if i >= 150} and {(i, j) for i, j in across if j >= 150}  # corners too
    assert _listed_pairs(sim) == want
    count = sim.state.neighbour_count.numpy()
    table = sim.state.neighbours.numpy()
    assert all(len(set(table[: count[i], i])) == count[i] for i in range(len(x)))  # no pair listed twice


def test_lees_edwards_needs_periodic_flow_and_gradient_axes():
    with pytest.raises(ValueError, match="Lees-Edwards"):
        _periodic_sim("cpu", LOWER + 0.5 * LENGTH, axes=(True, True, False), shear_rate=1.0)


def test_box_shorter_than_two_cells_is_refused():
    with pytest.raises(ValueError, match="periodic box length"):
        _periodic_sim("cpu", LOWER + 0.5 * LENGTH, length=np.array([0.01, 0.025, 0.035]))


def test_a_centre_crossing_a_face_comes_back_exactly_at_x_minus_length(device):
    dt = 2e-6
    x = np.array([LOWER + LENGTH - [1e-7, 0.4 * LENGTH[1], 0.5 * LENGTH[2]],  # leaves through +x
                  LOWER + [0.3 * LENGTH[0], 3e-8, 0.5 * LENGTH[2]],  # leaves through -y
                  LOWER + [0.6 * LENGTH[0], 0.7 * LENGTH[1], LENGTH[2] - 2e-7]])  # leaves through +z (sheared)
    v = np.array([[0.1, 0.0, 0.0], [0.0, -0.02, 0.0], [0.01, 0.0, 0.3]])
    rate = 5.0
    sim = _periodic_sim(device, x, v=v, shear_rate=rate, dt=dt)
    sim.state.time.assign(np.array([0.05]))
    sim.advance(1)
    got_x = sim.state.x.numpy()
    got_v = sim.state.v.numpy()
    # the step in float64 as the kernel takes it: x + float64(float32(v) float32(dt))
    step = (v.astype(np.float32) * np.float32(dt)).astype(np.float64)
    moved = x + step
    t_next = 0.05 + float(np.float32(dt))
    offset = rate * LENGTH[2] * t_next % LENGTH[0]
    assert got_x[0, 0] == moved[0, 0] - LENGTH[0] and np.all(got_x[0, 1:] == moved[0, 1:])
    assert got_x[1, 1] == moved[1, 1] + LENGTH[1]
    assert got_x[2, 2] == moved[2, 2] - LENGTH[2]
    assert got_x[2, 0] == moved[2, 0] - offset  # slid back by the image offset
    # remap v: the x velocity drops by rate Lz (float32)
    assert got_v[2, 0] == np.float32(np.float32(v[2, 0]) - np.float32(rate * LENGTH[2]))
    assert np.all(got_v[:2] == v[:2].astype(np.float32))
    assert np.all((got_x >= LOWER) & (got_x < LOWER + LENGTH))


GAP = 2 * R_AGG - 2e-5  # cores overlap: a hard contact that keeps tangential history (for ~9 steps)


def _sheared_pair(device, centre, *, drift, shear_rate=None, steps=8):
    """Two particles in hard contact (overlapping cores), sliding past each other along y and
    drifting together along `drift` (m/s): their tangential history, forces and positions."""
    gap = GAP
    x = np.array([centre - [0.5 * gap, 0, 0], centre + [0.5 * gap, 0, 0]])
    v = np.array([np.asarray(drift) - [0, 0.01, 0], np.asarray(drift) + [0, 0.01, 0]])
    sim = _periodic_sim(device, x, v=v, shear_rate=shear_rate, spin=False)
    sim.advance(steps)
    eps = sim.state.hist_eps.numpy()  # (K, N) vec3d
    stamp = sim.state.hist_stamp.numpy()
    # the slots in use at the last step (the half list keeps a pair's in its lower index only)
    live = [eps[stamp[:, i] == sim.solver.steps - 1, i] for i in range(2)]
    live = [slots for slots in live if len(slots) or not sim.solver.half_list]
    return live, sim.state.force.numpy().astype(np.float64), sim.state.x.numpy()


def sim_half_list(device) -> bool:
    """Whether the engine lists each pair once on this fixture device (its policy, with the
    fixture's choices: on a GPU the gather lists both)."""
    from warpdfc.engine.policy import policy_for

    name, choices = engine_device(device)
    return policy_for(name, **choices).half_list


def test_contact_history_survives_a_face_and_a_wrap(device):
    inside = LOWER + 0.5 * LENGTH
    # straddles the +x face, the leading particle 1.5e-7 m inside it: the drift (1e-7 m a step)
    # carries it across at the second step
    face = LOWER + np.array([LENGTH[0] - 0.5 * GAP - 1.5e-7, 0.5 * LENGTH[1], 0.5 * LENGTH[2]])
    drift = [0.05, 0.0, 0.0]
    hist_in, force_in, _ = _sheared_pair(device, inside, drift=drift)
    hist_face, force_face, x_face = _sheared_pair(device, face, drift=drift)
    assert x_face[1, 0] < LOWER[0] + 0.5 * LENGTH[0]  # the leading particle did wrap
    assert len(hist_in) == len(hist_face) == (1 if sim_half_list(device) else 2)
    for a, b in zip(hist_in, hist_face):
        assert len(a) == 1 and len(b) == 1  # one live slot each: the same contact all along
        assert np.linalg.norm(a[0]) > 1e-5  # a real tangential strain has built up
        np.testing.assert_allclose(b[0], a[0], rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(force_face, force_in, rtol=1e-4, atol=1e-6 * np.abs(force_in).max())


def test_lees_edwards_pair_across_the_z_face_sees_the_sliding_image(device):
    """A pair straddling the z face at the affine velocities of its heights slides exactly as an
    interior pair whose particles are given the same relative velocity."""
    rate = 50.0
    lz = LENGTH[2]
    gap = GAP
    centre_x, centre_y = LOWER[0] + 0.4 * LENGTH[0], LOWER[1] + 0.5 * LENGTH[1]
    # i just below the upper face, j just above the lower one: j's image sits gap above i
    top = LOWER[2] + lz - 0.5 * gap
    x_face = np.array([[centre_x, centre_y, top], [centre_x, centre_y, LOWER[2] + 0.5 * gap]])
    v_face = np.array([[rate * 0.5 * lz, 0, 0], [-rate * 0.5 * lz, 0, 0]]) + [0, 0, 0]
    mid = LOWER[2] + 0.5 * lz
    x_in = np.array([[centre_x, centre_y, mid - 0.5 * gap], [centre_x, centre_y, mid + 0.5 * gap]])
    v_in = np.array([[-0.5 * rate * gap, 0, 0], [0.5 * rate * gap, 0, 0]])
    v_face[1, 0] = v_face[0, 0] + rate * gap - rate * lz  # image velocity over i: rate gap, as inside
    results = []
    for x, v in ((x_in, v_in), (x_face, v_face)):
        sim = _periodic_sim(device, x, v=v, shear_rate=rate, spin=False)
        sim.advance(8)
        eps = sim.state.hist_eps.numpy()
        stamp = sim.state.hist_stamp.numpy()
        results.append((eps[stamp[:, 0] == sim.solver.steps - 1, 0], sim.state.force.numpy()[0],
                        sim.state.v.numpy().astype(np.float64)))
    (eps_in, f_in, vel_in), (eps_face, f_face, vel_face) = results
    assert len(eps_in) == 1 and len(eps_face) == 1 and np.linalg.norm(eps_in[0]) > 1e-4
    np.testing.assert_allclose(eps_face[0], eps_in[0], rtol=1e-4, atol=1e-8)
    np.testing.assert_allclose(f_face, f_in, rtol=1e-3, atol=1e-5 * np.abs(f_in).max())
    # relative velocities agree (the face pair's with the image's jump rate Lz)
    dv_in = vel_in[1] - vel_in[0]
    dv_face = vel_face[1] - vel_face[0] + [rate * lz, 0, 0]
    np.testing.assert_allclose(dv_face, dv_in, atol=1e-5)


def test_list_keeps_up_with_fast_sliding_images_past_resting_particles(device):
    """Particles at rest (a plug: nothing in their own motion asks for a rebuild) under a fast
    Lees-Edwards shear: the images across the z faces slide 14 um a step, past a particle
    diameter in the run, and every contact across the face must still be in the list."""
    rng = np.random.default_rng(9)
    x = np.empty((0, 3))
    while len(x) < 90:
        p = LOWER + rng.random(3) * LENGTH
        if len(x) == 0 or np.min(np.linalg.norm(_brute_image(x - p, 0.0, 0.0), axis=1)) > 3.4e-3:
            x = np.vstack([x, p])
    rate = 200.0
    sim = _periodic_sim(device, x, shear_rate=rate, dt=2e-6, spin=False)
    assert rate * LENGTH[2] * sim.solver.chunk * 2e-6 <= 0.25 * sim.solver.skin  # short chunks
    reach = 2 * (R_AGG + H_MORTAR)
    missed = across = 0
    for _ in range(4):
        sim.advance(100)
        t = float(sim.state.time.numpy()[0])
        xs = sim.state.x.numpy()
        want = _brute_force_pairs(xs, reach, (True, True, True), rate, t)
        listed = _listed_pairs(sim)
        missed += len(want - listed)
        across += sum(abs(xs[i, 2] - xs[j, 2]) > 0.5 * LENGTH[2] for i, j in want)
    assert across > 10
    assert missed == 0


def _brute_image(d, rate, t):
    from warpdfc.engine.periodic import minimum_image_np

    return minimum_image_np(d, LOWER, LENGTH, (True, True, True), rate, t)[0]


@pytest.mark.parametrize("integrator", ["symplectic_euler", "velocity_verlet"])
def test_momentum_is_conserved_in_a_periodic_box(device, integrator):
    from warpdfc.engine.periodic import minimum_image_np

    rng = np.random.default_rng(11)
    # mortar layers overlapping, cores apart (as the free cluster of test_engine_dynamics): the
    # contacts then change the velocities without float32 sums of stiff hard-contact forces
    x = np.empty((0, 3))
    while len(x) < 60:
        p = LOWER + rng.random(3) * LENGTH
        d, _ = minimum_image_np(x - p, LOWER, LENGTH, (True, True, True))
        if len(x) == 0 or np.linalg.norm(d, axis=1).min() > 4.6e-3:
            x = np.vstack([x, p])
    v = rng.normal(size=(len(x), 3)) * 0.05
    sim = _periodic_sim(device, x, v=v, integrator=integrator)
    m = sim.model.mass_np
    p0 = (m[:, None] * sim.state.v.numpy()).sum(0)
    sim.advance(3000)
    v1 = sim.state.v.numpy().astype(np.float64)
    assert np.abs(v1 - v).max() > 0.01  # contacts changed the velocities
    p1 = (m[:, None] * v1).sum(0)
    assert np.linalg.norm(p1 - p0) < 1e-5 * (m * np.linalg.norm(v, axis=1)).sum()
    xs = sim.state.x.numpy()
    assert np.all((xs >= LOWER) & (xs < LOWER + LENGTH))


@pytest.mark.parametrize("integrator", ["symplectic_euler", "velocity_verlet"])
def test_affine_shear_without_contacts_stays_affine_across_the_sliding_faces(device, integrator):
    """v_x = rate (z - z_mid) with no contacts: particles that leave through a z face come back
    through the other with their x velocity remapped by -+rate Lz, so their velocity relative to
    the affine profile is continuous across the face (remap v); those that stay keep the profile."""
    rate = 40.0
    rng = np.random.default_rng(4)
    n = 4
    x = LOWER + rng.random((n, 3)) * LENGTH
    x[:, 1] = LOWER[1] + (np.arange(n) + 0.5) * LENGTH[1] / n  # one lane along y each: never in contact
    z_mid = LOWER[2] + 0.5 * LENGTH[2]
    v = np.zeros((n, 3))
    v[:, 0] = rate * (x[:, 2] - z_mid)
    v[:, 2] = np.array([-1.0, 1.0, 1.0, -1.0])  # each crosses a z face at least once
    sim = _periodic_sim(device, x, v=v, shear_rate=rate, dt=2e-6, integrator=integrator)
    sim.advance(20000)
    xs = sim.state.x.numpy()
    vs = sim.state.v.numpy().astype(np.float64)
    unwrapped_z = x[:, 2] + v[:, 2] * sim.solver.time
    assert np.all((unwrapped_z < LOWER[2]) | (unwrapped_z > LOWER[2] + LENGTH[2]))  # every one went through
    # the streaming velocity v_x - rate (z - z_mid) goes on as along the unwrapped path: the jump of
    # v_x by -+rate Lz makes up for the jump of z by -+Lz
    streaming = vs[:, 0] - rate * (xs[:, 2] - z_mid)
    np.testing.assert_allclose(streaming, v[:, 0] - rate * (unwrapped_z - z_mid), atol=2e-6 * rate * LENGTH[2])
    assert np.all(np.abs(vs[:, 0] - v[:, 0]) > 0.9 * rate * LENGTH[2])  # each was remapped
    np.testing.assert_allclose(vs[:, 2], v[:, 2], atol=1e-7)


def _generated_source(kernel) -> str:
    """The C++ Warp generated for `kernel`'s module (beside its binary in the kernel cache)."""
    binary = next(iter(kernel.module.execs.values())).binary_path
    return Path(binary).with_name(Path(binary).parent.name + ".cpp").read_text()


def test_no_periodic_axis_compiles_none_of_it():
    from warpdfc.run.simulation import Simulation

    plain = Simulation(engine_config(material=MAT), device="cpu",
                       setup=make_setup(LOWER + 0.5 * LENGTH, R_AGG, H_MORTAR))
    sheared = _periodic_sim("cpu", LOWER + 0.5 * LENGTH, shear_rate=1.0)
    assert plain.model.features.periodic == 0 and not plain.model.features.lees_edwards
    assert sheared.model.features.periodic == 7 and sheared.model.features.lees_edwards
    for name, func in (("_neighbours", "image_query_point"), ("_pair", "minimum_image"),
                       ("_integrate", "wrap_into_box")):
        assert func in _generated_source(getattr(sheared.solver, name))  # the test can see the code
        source = _generated_source(getattr(plain.solver, name))
        assert not any(f in source for f in ("image_query_point", "minimum_image", "wrap_into_box", "shear_offset"))


def _periodic_particles_config(tmp_path, **periodic):
    """A `particles` config: a layer of particles on a floor, periodic along x and y, drifting
    along x fast enough to cross the x faces."""
    rng = np.random.default_rng(5)
    nx, ny = 6, 5
    spacing = 2 * R_AGG + H_MORTAR
    grid = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij"), -1).reshape(-1, 2)
    x = np.column_stack([(grid + 0.5) * spacing, np.full(len(grid), R_AGG + H_MORTAR)])
    x[:, :2] += rng.uniform(-0.05, 0.05, (len(x), 2)) * spacing
    x[:, 0] += 0.25 * spacing  # the last column 1 mm from the +x face
    v = np.zeros_like(x)
    v[:, 0] = 0.2
    np.savez(tmp_path / "layer.npz", x=x, r=np.full(len(x), R_AGG), v=v)
    box = {"axes": [True, True, False], "lower": [0.0, 0.0, -1.0], "length": [nx * spacing, ny * spacing, 3.0]}
    box.update(periodic)
    return {"name": "layer", "material": MAT, "output": {"interval": 0.01, "fields": ["x"]},
            "scene": {"kind": "particles", "file": str(tmp_path / "layer.npz"), "periodic": box,
                      "walls": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "padding": 0.001}]},
            "solver": {"duration": 0.02}}, box


def test_a_particles_scene_can_be_periodic_over_a_floor(tmp_path):
    from warpdfc.run.simulation import run_case
    from warpdfc.validation.sweep import validate_config

    cfg, box = _periodic_particles_config(tmp_path)
    result = run_case(validate_config(cfg), device="cpu")
    x = result.fields["x"][-1]
    lower, length = np.asarray(box["lower"]), np.asarray(box["length"])
    assert np.all((x[:, :2] >= lower[:2]) & (x[:, :2] < (lower + length)[:2]))  # wrapped along x and y
    # the layer drifted along x: the column that started 1 mm from the face came back through it
    start = result.fields["x"][0]
    assert np.sum(x[:, 0] < start[:, 0] - 0.5 * length[0]) >= 5


@pytest.mark.parametrize("change,fragment", [
    ({"shear_rate": 5.0}, "must have x and z periodic"),
    ({"length": [0.01, 0.0175, 3.0]}, "must exceed"),
    ({"lower": [0.005, 0.0, -1.0]}, "every centre must lie in the box"),
    ({"axes": [False, False, False]}, "at least one true"),
])
def test_bad_periodic_particles_keys_exit_2(tmp_path, capsys, change, fragment):
    import yaml

    from warpdfc.cli import main

    cfg, _ = _periodic_particles_config(tmp_path, **change)
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    assert main(["validate", str(tmp_path / "c.yaml")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: scene.periodic") and fragment in lines[0]


def test_gravity_along_a_periodic_axis_is_refused(tmp_path, capsys):
    import yaml

    from warpdfc.cli import main

    cfg, _ = _periodic_particles_config(tmp_path, axes=[True, True, True])
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    assert main(["validate", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: solver.gravity") and "periodic axis z" in err
