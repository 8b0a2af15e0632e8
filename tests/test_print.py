"""The ``print`` scene: geometry and bookkeeping (fast), then the independent checks of the model
page on small prints (CPU, slow): mass conservation of the deposited strand, the cross-section
``(pi D^2/4) U/V``, the width trends, and the stadium width of a squeezed strand.

The printed cases are small (a 16 mm nozzle, particles of 4 mm zero-stress diameter, an 80 mm
pass at 0.1 m/s, about 270 particles): a strand only two particles high. The tolerances are those
of the model page and the issue; what was measured is in ``docs/scenes-print.md``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from warpdfc.validation.sweep import validate_config
from warpdfc.errors import InputError
from warpdfc.scenes.printing import particles as print_particles, scene as print_scene
from warpdfc.scenes.printing.particles import batch_patterns, ring_pattern
from warpdfc.scenes.printing.plan import geometry, plan
from warpdfc.scenes.printing.sections import cut, cuts, sections, slab_fraction
from warpdfc.walls.base import WallKind, WallSpec

# a printable mortar at a coarse resolution (see docs/scenes-print.md): contact yield stress
# 300 Pa >= rho g t / sqrt(3) = 104 Pa (Roussel) for t = 8 mm, a stiff mortar so the column in
# the nozzle hardly compresses under the extrusion pressure, a low plastic viscosity (cheap step)
MATERIAL = {"aggregate_radius": 0.0015, "mortar_thickness": 0.001, "tau0": 300.0, "eta_inf": 5.0,
            "E_Nm": 5.0e5}
SCENE = {"kind": "print", "nozzle_diameter": 0.016, "nozzle_speed": 0.1, "extrusion_speed": 0.1,
         "layer_height": 0.008, "layers": 1, "path_length": 0.08, "stations": 4}


def print_config(duration=None, material=None, seed=1, **scene) -> dict:
    """A resolved print case; the duration is the print time unless given."""
    sc = {**SCENE, **scene}
    raw = {"seed": seed, "scene": sc, "material": {**MATERIAL, **(material or {})},
           "solver": {"duration": 10.0}, "output": {"interval": 0.04, "fields": ["x"]}}
    t_print = geometry(validate_config(raw)).T_ext
    raw["solver"]["duration"] = duration if duration is not None else t_print
    return validate_config(raw)


# ------------------------------------------------------------------------------ fast checks


@pytest.mark.parametrize("D,a", [(0.016, 0.004), (0.020, 0.004), (0.020, 0.0055), (0.030, 0.005)])
def test_batch_patterns_keep_the_zero_stress_distance(D, a):
    """Particles of a batch, and of two consecutive (nested) batches, are at least the
    zero-stress distance apart, and all sit at zero stress or farther from the bore wall."""
    rho_max = D / 2 - a / 2
    (A, B), s_z = batch_patterns(rho_max, a)
    for P in (A, B):
        d = np.linalg.norm(P[:, None] - P[None], axis=2) + np.eye(len(P)) * 1e9
        assert d.min() >= a * (1 - 1e-9)
        assert np.linalg.norm(P, axis=1).max() <= rho_max * (1 + 1e-9)
    A3 = np.column_stack([A, np.zeros(len(A))])
    B3 = np.column_stack([B, np.full(len(B), s_z)])
    assert np.linalg.norm(A3[:, None] - B3[None], axis=2).min() >= a * (1 - 1e-9)
    assert s_z < a  # the batches nest


def test_ring_pattern_fills_the_disc():
    pts = np.concatenate(ring_pattern(0.006, 0.004))
    assert len(pts) >= 9


def test_schedule_carries_the_flux_and_the_column_moves_at_the_mean_speed():
    """Batch k goes in when the flux has carried the batches before it; the piston's mean speed
    is the extrusion speed; masses are the concrete density times the volume represented."""
    cfg = print_config()
    scene = print_scene.NozzlePrint(cfg, np.random.default_rng(1))
    g, b = scene.g, scene.b
    first = scene.first_of
    vol_batch = np.array([b.volume[first[k]:first[k + 1]].sum() for k in range(len(first) - 1)])
    # batch n_prefill + k goes in once the top prefill batch and the k batches after it are out
    carried = np.cumsum(vol_batch[b.n_prefill - 1:])[:len(b.times)]
    np.testing.assert_allclose(g.Q * b.times, carried, rtol=1e-12)
    cycles = np.diff(np.append(b.cycle_start, b.cycle_start[-1] + b.s_z / b.speeds[-1]))
    assert np.sum(b.speeds * cycles) / np.sum(cycles) == pytest.approx(g.U, rel=0.02)
    R = b.r + g.h
    np.testing.assert_allclose(b.rho_s * 4 / 3 * math.pi * R**3, cfg["material"]["density"] * b.volume, rtol=1e-12)
    assert b.times[-1] < g.T_ext <= b.times[-1] + vol_batch[-1] / g.Q * (1 + 1e-9)


def test_build_prefills_the_bore_and_parks_the_rest():
    cfg = print_config()
    setup = print_scene.build(cfg, np.random.default_rng(1))
    scene = setup.scene
    g = scene.g
    act = setup.active
    assert setup.needs.insertion and not setup.needs.spin
    x = setup.x
    R = setup.outer_radius
    xa = x[act]
    # in the bore, above the tip, at least at zero stress from the wall and from each other
    assert (xa[:, 2] > g.t).all()
    assert (np.hypot(xa[:, 0], xa[:, 1]) <= g.rho_max + print_particles.JITTER * g.a * math.sqrt(2)).all()
    d = np.linalg.norm(xa[:, None] - xa[None], axis=2) + np.eye(len(xa))
    assert d.min() > 2 * g.r_max  # no hard contact
    # parked: far below the substrate, spread by more than two outer radii, outside the bounds
    xp = x[~act]
    assert (xp[:, 2] < setup.bounds[0][2] - 0.5).all()
    assert np.diff(np.sort(xp[:, 0])).min() > 2 * R.max()
    # walls: substrate, tube, piston
    kinds = [w.kind for w in setup.walls]
    assert kinds == [WallKind.PLANE, WallKind.CYLINDER, WallKind.PLANE]
    assert setup.walls[1].length > 0 and setup.walls[1].inside
    assert setup.events[0] == 0.0 and len(setup.events) > 10


def test_unequal_radii_carry_volume_as_their_masses():
    """With a Fuller grading the particles carry volume in proportion to their masses (R^3), the
    batches are spaced for the largest, and the bookkeeping still gives the flux."""
    grading = {"distribution": "fuller", "min": 0.001, "max": 0.0015}
    cfg = print_config(material={"aggregate_radius": grading})
    setup = print_scene.build(cfg, np.random.default_rng(3))
    scene = setup.scene
    b, g = scene.b, scene.g
    assert b.r.min() >= 0.001 and b.r.max() <= 0.0015 and np.ptp(b.r) > 0
    R3 = (b.r + g.h) ** 3
    np.testing.assert_allclose(b.volume / R3, b.volume[0] / R3[0], rtol=1e-12)
    xa = setup.x[setup.active]
    ra = b.r[setup.active]
    d = np.linalg.norm(xa[:, None] - xa[None], axis=2) + np.eye(len(xa))
    assert (d > ra[:, None] + ra[None]).all()  # no hard contact at the start
    total = b.volume[b.batch >= b.n_prefill - 1].sum() - b.volume[b.batch == b.batch.max()].sum()
    assert total == pytest.approx(g.Q * b.times[-1], rel=1e-9)


def test_plan_passes_rises_and_lift():
    cfg = print_config(layers=3)
    g = geometry(cfg)
    p = plan(g)
    tip, vel, seg = p.at(0.0)
    assert tip.tolist() == [0.0, 0.0, g.t] and vel[0] == g.V and seg.kind == "pass"
    tip, vel, seg = p.at(g.T_pass + 0.5 * g.T_rise)
    assert seg.kind == "rise" and tip[0] == pytest.approx(g.Lp) and tip[2] == pytest.approx(1.5 * g.t)
    tip, vel, seg = p.at(2 * g.T_pass + g.T_rise - 1e-9)
    assert seg.layer == 1 and tip[0] == pytest.approx(0.0, abs=1e-9) and tip[2] == pytest.approx(2 * g.t)
    tip, vel, seg = p.at(g.T_ext + 10.0)
    assert seg.kind == "rest" and tip[2] == pytest.approx(3 * g.t + g.D) and not seg.extruding


def test_sections_of_a_known_block():
    """A block of particles on a simple cubic lattice (each representing its lattice cell):
    area = cell volumes per length, width and height = the extent of the effective spheres."""
    class G:  # the parts of Geometry that `sections` reads
        layers, stations, slab, Re_max, a = 1, np.array([0.05]), 0.02, 0.002, 0.004

    s = 0.004
    ix, iy, iz = np.meshgrid(np.arange(40), np.arange(5), np.arange(2), indexing="ij")
    x = np.column_stack([ix.ravel() * s + 0.001, (iy.ravel() - 2) * s, 0.002 + iz.ravel() * s])
    Re = np.full(len(x), 0.002)
    vol = np.full(len(x), s**3)
    sec = sections(x, Re, vol, np.zeros(len(x), int), G)[(0, 0)]
    assert sec.area == pytest.approx(5 * 2 * s * s, rel=1e-9)  # 10 cells of s^3 per length s
    assert 4 * s < sec.width <= 5 * s + 1e-12  # 4 s between the outer centres + two chords
    assert 0.006 < sec.top <= 0.008 + 1e-12
    assert sec.height == sec.top


def test_cuts_of_many_planes_and_groups_equal_cut_plane_by_plane():
    """`cuts` (all planes and layers of the snapshots at once) gives exactly `cut`'s values: random
    strands with strays and equal lower edges, in three groups cut apart."""
    rng = np.random.default_rng(3)
    planes = np.linspace(0.0, 0.02, 7)
    for trial in range(40):
        n = int(rng.integers(0, 120))
        x = np.column_stack([rng.uniform(-0.004, 0.024, n), np.round(rng.normal(0.0, 0.01, n), 3 if trial % 2 else 9),
                             rng.uniform(0.0, 0.02, n)])
        Re = rng.uniform(0.001, 0.003, n)
        group = rng.integers(0, 3, n)
        width, top = cuts(x, Re, planes, 0.004, group, 3)
        assert width.shape == top.shape == (3, len(planes))
        for k in range(3):
            for j, p in enumerate(planes):
                want = cut(x[group == k], Re[group == k], p, 0.004)
                got = None if np.isnan(width[k, j]) else (width[k, j], top[k, j])
                assert got == want, (trial, k, j)
        w1, t1 = cuts(x, Re, planes, 0.004)
        assert [None if np.isnan(a) else (a, b) for a, b in zip(w1, t1)] == [cut(x, Re, p, 0.004) for p in planes]


def test_cut_and_slab_fraction():
    x = np.array([[0.0, 0.0, 0.0], [0.0, 0.1, 0.0]])
    Re = np.array([0.002, 0.002])
    w, top = cut(x, Re, 0.0, gap=0.004)  # the far particle is a stray, not part of the strand
    assert w == pytest.approx(0.004) and top == pytest.approx(0.002)
    assert cut(x, Re, 0.003, gap=0.004) is None
    edges = np.linspace(-0.003, 0.003, 7)
    parts = [slab_fraction(np.array([0.0004]), np.array([0.002]), lo, hi)[0] for lo, hi in zip(edges[:-1], edges[1:])]
    assert sum(parts) == pytest.approx(1.0, abs=1e-12)


def test_tube_pushes_outside_material_off():
    """A finite inside cylinder is a thin tube: the distance of a point outside it, or under its
    rim, is to the shell, never negative (material there is pushed off, not pulled in)."""
    tube = WallSpec(kind=WallKind.CYLINDER, origin=np.zeros(3), radius0=0.01, length=0.02, inside=True, padding=1e-3)
    pts = np.array([[0.005, 0, 0.01], [0.012, 0, 0.01], [0.01, 0, -0.003], [0.0, 0, -0.01]])
    d = tube.distance(pts)
    np.testing.assert_allclose(d, [0.005, 0.002, 0.003, math.hypot(0.01, 0.01)])
    infinite = WallSpec(kind=WallKind.CYLINDER, origin=np.zeros(3), radius0=0.01, inside=True)
    assert infinite.distance(pts[1:2])[0] == pytest.approx(-0.002)


@pytest.mark.parametrize("change,key", [
    ({"layer_height": 0.003}, "scene.layer_height"),
    ({"nozzle_diameter": 0.006, "layer_height": 0.004}, "scene.nozzle_diameter"),
    ({"path_length": 0.03}, "scene.path_length"),
])
def test_check_refuses_what_cannot_print(change, key):
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        print_config(**change)


def test_check_refuses_a_run_shorter_than_the_print():
    with pytest.raises(InputError, match=r"solver\.duration"):
        validate_config({"scene": SCENE, "material": MATERIAL, "solver": {"duration": 0.5}})


# ------------------------------------------------------------------------------ printing


_RUNS: dict = {}


def run(**scene):
    """Run a print case once per session (the checks below share them)."""
    from warpdfc.run.simulation import Simulation

    key = tuple(sorted(scene.items()))
    if key not in _RUNS:
        cfg = print_config(**scene)
        sim = Simulation(cfg, device="cpu")
        _RUNS[key] = (cfg, sim.run())
    return _RUNS[key]


@pytest.mark.slow
def test_deposited_volume_follows_the_flux():
    """Volume of concrete out of the nozzle vs the flux times time: within 3 % at the end of
    extrusion (the case's mass_residual), and the deposition rate over the second half of the pass
    within 5 % of the flux. The 5 % is the round-off scatter of that rate in this 266-particle
    strand: 13 runs differing only in float32 round-off (neighbour skin and chunk length) gave
    0.958 to 1.008 times the flux (docs/performance.md, CPU section)."""
    cfg, res = run()
    g = geometry(cfg)
    assert res.metrics["mass_residual"].value < 0.03
    t = res.times
    dep, ext = res.series["deposited_volume_t"].value, res.series["extruded_volume_t"].value
    half = np.argmin(np.abs(t - 0.5 * g.T_ext))
    rate = (dep[-1] - dep[half]) / (t[-1] - t[half])
    assert rate == pytest.approx(g.Q, rel=0.05)
    assert ext[-1] == pytest.approx(g.Q * g.T_ext) == res.metrics["extruded_volume"].value


@pytest.mark.slow
def test_area_ratio_is_one_at_steady_state():
    cfg, res = run()
    assert res.metrics["area_ratio"].value == pytest.approx(1.0, abs=0.15)
    assert res.metrics["torn"].value == 0.0 and res.metrics["collapsed"].value == 0.0


@pytest.mark.slow
def test_squeezed_strand_has_the_stadium_width():
    """t = 8 mm is half the free strand diameter D sqrt(U/V) = 16 mm: the strand is squeezed to
    the layer height and spreads to W ~ A/t + t (1 - pi/4) (26.8 mm here)."""
    cfg, res = run()
    g = geometry(cfg)
    assert g.t <= 0.5 * g.D * math.sqrt(g.U / g.V)
    W = res.metrics["strand_width"].value
    assert W == pytest.approx(g.A_th / g.t + g.t * (1 - math.pi / 4), rel=0.25)
    assert res.metrics["strand_height"].value == pytest.approx(g.t, rel=0.25)


@pytest.mark.slow
def test_width_falls_as_nozzle_speed_rises():
    """Same flux, faster nozzle: a smaller cross-section, a narrower strand."""
    _, base = run()
    _, fast = run(nozzle_speed=0.15)
    assert fast.metrics["area_ratio"].value == pytest.approx(1.0, abs=0.15)
    assert fast.metrics["strand_width"].value < base.metrics["strand_width"].value


@pytest.mark.slow
def test_width_falls_as_layer_height_rises():
    """Same speeds, higher layer: the strand is less squeezed and narrower."""
    _, base = run()
    _, tall = run(layer_height=0.012)
    assert tall.metrics["strand_width"].value < base.metrics["strand_width"].value
    assert tall.metrics["strand_height"].value > base.metrics["strand_height"].value


@pytest.mark.slow
def test_the_case_file_holds_layers_and_the_failure_mode(tmp_path):
    """The real print (the one-layer strand above, no extra run) written as `warpdfc run` writes
    it: each particle's layer and deposit time with units, the first layer's height loss over
    time, the failure mode (`none`: it stood) in the case file and in sweep.nc, the layer as point
    data of the VTK export (read back with meshio) and in the picture (`warpdfc draw`)."""
    meshio = pytest.importorskip("meshio")
    import xarray as xr

    from warpdfc import draw, export
    from warpdfc.study import output

    cfg, res = run()
    cases = tmp_path / "cases"
    cases.mkdir()
    output.write_netcdf(output.case_dataset(res, "p0", cfg, {}), cases / "p0.nc")
    with xr.open_dataset(cases / "p0.nc") as ds:
        layer, deposited = ds["layer"].values, ds["deposit_time"].values
        assert (ds["layer"].attrs["units"], ds["deposit_time"].attrs["units"]) == ("1", "s")
        assert ds["bottom_layer_loss_t"].dims == ("time",) and ds["bottom_layer_loss_t"].attrs["units"] == "m"
        assert str(ds["failure_mode"].values.item()) == "none" and "plastic_collapse" in ds["failure_mode"].long_name
        summary = output.case_summary(ds)
        x_end = ds["x"].values[-1]
    out = x_end[:, 2] < 0.5 * SCENE["layer_height"] + 0.003  # on the substrate, under the lifted nozzle
    assert set(np.unique(layer[out])) == {0} and np.isfinite(deposited[out]).all()
    assert (layer[np.isnan(x_end[:, 0])] == -1).all()  # never inserted: never deposited
    sweep = output.sweep_dataset(["p0", "p1"], {}, [summary, output.pending_summary()], {}, {})
    assert list(sweep["failure_mode"].values) == ["none", ""] and sweep["failure_mode"].attrs["units"] == "1"

    pvd = export.export_vtk(cases / "p0.nc", tmp_path / "vtk")
    last = [p for p in export.read_pvd(pvd) if p[1] == 0][-1][2]
    mesh = meshio.read(last)
    np.testing.assert_array_equal(mesh.point_data["layer"], layer[np.isfinite(x_end[:, 0])])

    fig, _ = draw.case_figure(cases / "p0.nc", frames=[-1], view="side")
    faces = fig.axes[0].collections[0].get_facecolors()[:, :3]
    grey = np.isclose(faces / faces.max(axis=1, keepdims=True), 1.0, atol=1e-6).all(axis=1)
    in_bore = np.isfinite(x_end[:, 0]) & ~(deposited <= res.times[-1] + 1e-3 * cfg["output"]["interval"])
    assert grey.sum() == in_bore.sum() and (~grey).sum() == np.sum(np.isfinite(x_end[:, 0]) & ~in_bore)
