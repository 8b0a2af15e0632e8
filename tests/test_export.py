"""``warpdfc export CASE.nc --vtk OUTDIR``: the .vtu snapshots read back (xml.etree and meshio)
with the right points and arrays, the .pvd lists every snapshot, walls as surfaces, bad input."""
from __future__ import annotations

import importlib.util
import types
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from test_runner import FAIL_TAU0, fake_run_case, write_config
from warpdfc import cli, export
from warpdfc.study import runner
from warpdfc.validation.sweep import load_config
from warpdfc.validation.sweep import expand_sweep

# the whole module reads the .vtu files back with meshio (warpdfc.export imports it only when it writes)
meshio = pytest.importorskip("meshio")

WALLS = [
    {"type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1], "velocity": [0, 0, 0.5]},
    {"type": "box", "lo": [0, 0, 0], "hi": [0.03, 0.03, 0.03]},
    {"type": "cylinder", "point": [0.015, 0.015, 0], "axis": [0, 0, 1], "radius": 0.02, "length": 0.04},
    {"type": "cone", "point": [0.015, 0.015, 0], "radius_bottom": 0.03, "radius_top": 0.02, "height": 0.04},
    {"type": "box", "lo": [-0.01, -0.01, -0.01], "hi": [0.05, 0.05, 0.05], "open_top": True},
]


def run_case_file(tmp_path: Path, cfg_edit=None, engine=fake_run_case, sweep=None) -> Path:
    """One case run by `engine` into tmp_path/out; its case file."""
    config = write_config(tmp_path, **(sweep or {}))
    if cfg_edit:
        cfg = yaml.safe_load(config.read_text())
        cfg_edit(cfg)
        config.write_text(yaml.safe_dump(cfg))
    cfg = load_config(str(config), [])
    cases = expand_sweep(cfg)
    runner.run_sweep(cfg, cases, tmp_path / "out", device="cpu", quiet=True, engine=engine)
    return tmp_path / "out" / "cases" / f"{cases[0].id}.nc"


def with_walls(cfg):
    cfg["scene"]["walls"] = WALLS


def xml_piece(path: Path):
    root = ET.parse(path).getroot()
    assert root.get("type") == "UnstructuredGrid"
    return root.find("UnstructuredGrid/Piece")


def test_one_vtu_per_snapshot_with_points_and_fields(tmp_path):
    case = run_case_file(tmp_path, with_walls)
    pvd = export.export_vtk(case, tmp_path / "vtk")
    with xr.open_dataset(case) as ds:
        x, v, times, cid = ds["x"].values, ds["v"].values, ds["time"].values, ds.attrs["case_id"]
    assert pvd == tmp_path / "vtk" / f"{cid}.pvd"
    listed = export.read_pvd(pvd)
    particles = [(t, p) for t, part, p in listed if part == 0]
    assert [t for t, _ in particles] == pytest.approx(list(times))
    assert len(particles) == len(times) == 3
    for k, (t, path) in enumerate(particles):
        keep = np.isfinite(x[k]).all(1)
        assert keep.sum() == (3 if k == 0 else 4)  # the fake engine inserts its last particle after t = 0
        piece = xml_piece(path)
        assert int(piece.get("NumberOfPoints")) == keep.sum()
        arrays = {a.get("Name"): a for a in piece.find("PointData")}
        assert set(arrays) == {"particle", "radius", "aggregate_radius", "mortar_thickness", "velocity"}
        assert arrays["velocity"].get("NumberOfComponents") == "3"
        mesh = meshio.read(path)
        np.testing.assert_array_equal(mesh.points, x[k][keep])
        np.testing.assert_array_equal(mesh.point_data["velocity"], v[k][keep])
        np.testing.assert_array_equal(mesh.point_data["particle"], np.flatnonzero(keep))
        np.testing.assert_allclose(mesh.point_data["radius"], 0.0015 + 0.001)  # r + h (h from the config)
        assert mesh.cells_dict["vertex"].shape == (keep.sum(), 1)
    assert sorted(p.name for p in (tmp_path / "vtk").iterdir()) == sorted({p.name for _, _, p in listed} | {pvd.name})


def test_walls_as_surfaces(tmp_path):
    case = run_case_file(tmp_path, with_walls)
    listed = export.read_pvd(export.export_vtk(case, tmp_path / "vtk"))
    walls = [(t, p) for t, part, p in listed if part == 1]
    assert len(walls) == 3 and len({p for _, p in walls}) == 3  # a moving wall: one file per snapshot
    with xr.open_dataset(case) as ds:
        x = ds["x"].values
    lo, hi = np.nanmin(x.reshape(-1, 3), 0), np.nanmax(x.reshape(-1, 3), 0)
    for t, path in walls:
        mesh = meshio.read(path)
        cells = [(block.type, conn) for block in mesh.cells for conn in block.data]  # in file order
        wall = np.concatenate(mesh.cell_data["wall"])
        assert len(cells) == len(wall)
        assert list(np.bincount(wall)) == [1, 6, 2 * export.SEGMENTS, 2 * export.SEGMENTS, 5]

        def of(w):
            return ([conn for (kind, conn), i in zip(cells, wall) if i == w],
                    {kind for (kind, _), i in zip(cells, wall) if i == w})

        pts = mesh.points
        # the plane, moving up at 0.5 m/s, as a quad that covers every particle's footprint
        (plane,), kinds = of(0)
        assert kinds == {"quad"}
        np.testing.assert_allclose(pts[plane][:, 2], 0.5 * t, atol=1e-12)
        assert (pts[plane][:, :2].min(0) <= lo[:2]).all() and (pts[plane][:, :2].max(0) >= hi[:2]).all()
        # boxes: 6 quads between lo and hi; the open-topped one has no face at hi[2]
        faces, kinds = of(1)
        corners = pts[np.unique(faces)]
        assert kinds == {"quad"} and len(corners) == 8
        np.testing.assert_allclose(corners.min(0), 0)
        np.testing.assert_allclose(corners.max(0), 0.03)
        faces, _ = of(4)
        assert not any(np.allclose(pts[f][:, 2], 0.05) for f in faces)
        assert sum(np.allclose(pts[f][:, 2], -0.01) for f in faces) == 1
        # cylinder and cone: triangulated, rings of the right radius at both ends
        for w, (r0, r1) in ((2, (0.02, 0.02)), (3, (0.03, 0.02))):
            tris, kinds = of(w)
            surface = pts[np.unique(tris)]
            assert kinds == {"triangle"}
            rho = np.hypot(surface[:, 0] - 0.015, surface[:, 1] - 0.015)
            bottom, top = np.isclose(surface[:, 2], 0), np.isclose(surface[:, 2], 0.04)
            assert bottom.sum() == top.sum() == export.SEGMENTS and (bottom | top).all()
            np.testing.assert_allclose(rho[bottom], r0)
            np.testing.assert_allclose(rho[top], r1)


def test_static_walls_are_one_file(tmp_path):
    case = run_case_file(tmp_path)  # test_runner's config: one fixed plane
    listed = export.read_pvd(export.export_vtk(case, tmp_path / "vtk"))
    walls = {p for _, part, p in listed if part == 1}
    assert len(walls) == 1 and len([1 for _, part, _ in listed if part == 1]) == 3
    mesh = meshio.read(walls.pop())
    assert [c.type for c in mesh.cells] == ["quad"] and np.allclose(mesh.points[:, 2], 0)
    np.testing.assert_allclose(mesh.cell_data["padding"][0], 0.001)  # null padding: the mortar thickness


def test_walls_of_a_built_in_scene(tmp_path):
    """The `bed` scene's open box, rebuilt from the case's config."""
    def bed(cfg):
        cfg["scene"] = {"kind": "bed", "particles": 8}
    case = run_case_file(tmp_path, bed)
    listed = export.read_pvd(export.export_vtk(case, tmp_path / "vtk"))
    mesh = meshio.read(next(p for _, part, p in listed if part == 1))
    assert [c.type for c in mesh.cells] == ["quad"] and len(mesh.cells[0].data) == 5


def test_a_scene_that_steers_its_walls_gets_none(tmp_path, monkeypatch, capsys):
    case = run_case_file(tmp_path)
    cfg = {"scene": {"kind": "slump"}}
    spec = types.SimpleNamespace(kind=types.SimpleNamespace(name="PLANE"), origin=np.zeros(3),
                                 axis=np.array([0, 0, 1.0]), velocity=np.zeros(3), padding=0.0, radius0=0.0,
                                 radius1=0.0, length=0.0, half=np.zeros(3), open_top=False)
    fake_setup = types.SimpleNamespace(walls_list=lambda: [spec], events=[0.1])
    import warpdfc.scenes.registry

    monkeypatch.setattr(warpdfc.scenes.registry, "build", lambda cfg: fake_setup)
    walls, note = export.walls_of(cfg)
    assert walls == [] and "moves its walls during the run" in note
    fake_setup.events = []
    walls, note = export.walls_of(cfg)
    assert len(walls) == 1 and note is None
    fake_setup.events = [0.1]
    with xr.open_dataset(case) as ds:
        text = ds.attrs["config"]
    monkeypatch.setattr(export, "_config", lambda ds: dict(yaml.safe_load(text), scene={"kind": "slump"}))
    listed = export.read_pvd(export.export_vtk(case, tmp_path / "vtk"))
    assert {part for _, part, _ in listed} == {0}
    assert "walls not exported" in capsys.readouterr().err


@pytest.mark.skipif(importlib.util.find_spec("warpdfc.run.simulation") is None, reason="no engine")
def test_a_real_case(tmp_path):
    case = run_case_file(tmp_path, engine=None)
    listed = export.read_pvd(export.export_vtk(case, tmp_path / "vtk"))
    with xr.open_dataset(case) as ds:
        r = ds["aggregate_radius"].values + ds["mortar_thickness"].values
        v = ds["v"].values
    for k, (t, part, path) in enumerate(p for p in listed if p[1] == 0):
        mesh = meshio.read(path)
        assert len(mesh.points) == 18
        np.testing.assert_allclose(mesh.point_data["radius"], r)
        np.testing.assert_array_equal(mesh.point_data["velocity"], v[k])
        assert {"mass", "aggregate_radius", "mortar_thickness"} <= set(mesh.point_data)


# --- the command ------------------------------------------------------------------------------

def test_cli_export(tmp_path, capsys):
    case = run_case_file(tmp_path)
    assert cli.main(["export", str(case), "--vtk", str(tmp_path / "vtk")]) == 0
    out = capsys.readouterr().out.strip()
    assert out.endswith(".pvd") and Path(out).is_file()


def one_error_line(err: str, *words):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_bad_input_exit_2(tmp_path, capsys):
    for sub in "abc":
        (tmp_path / sub).mkdir()
    good = run_case_file(tmp_path / "a")
    failed = run_case_file(tmp_path / "b", lambda cfg: cfg["material"].update(tau0=FAIL_TAU0))
    no_x = run_case_file(tmp_path / "c", lambda cfg: cfg["output"].update(fields=["v"]))
    text = tmp_path / "notes.nc"
    text.write_text("not netCDF")
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    capsys.readouterr()
    bad = [
        (tmp_path / "missing.nc", tmp_path / "vtk", ["missing.nc", "no such file"]),
        (text, tmp_path / "vtk", ["notes.nc", "netCDF"]),
        (good.parent.parent / "sweep.nc", tmp_path / "vtk", ["sweep.nc", "warpdfc case file"]),
        (failed, tmp_path / "vtk", ["finished case", "failed: CaseFailure"]),
        (no_x, tmp_path / "vtk", ["x in output.fields"]),
        (good, a_file, ["--vtk", "a directory"]),
    ]
    for case, out, words in bad:
        assert cli.main(["export", str(case), "--vtk", str(out)]) == 2, case
        one_error_line(capsys.readouterr().err, *words)
        assert not (tmp_path / "vtk").exists()
    assert cli.main(["export", str(good)]) == 2  # --vtk is required
    one_error_line(capsys.readouterr().err, "--vtk")


# --- walls recorded by the engine (wall_* variables) ------------------------------------------

def steering_engine(config, *, device, progress=None):
    """The fake engine plus recorded walls: a plane that moves down at 0.5 m/s and a box that
    stands still until the second snapshot, then jumps up (as a scene steers its walls)."""
    result = fake_run_case(config, device=device, progress=progress)
    t = np.asarray(result.times)
    v_plane = np.array([0.0, 0.0, -0.5])
    origin = np.zeros((len(t), 2, 3))
    origin[:, 0] = v_plane * t[:, None]
    origin[:, 1] = [0.015, 0.015, 0.015]
    origin[2:, 1, 2] += 0.01
    velocity = np.zeros_like(origin)
    velocity[:, 0] = v_plane
    result.walls = {"origin": origin, "velocity": velocity, "kind": ["plane", "box"],
                    "axis": np.array([[0, 0, 1.0], [0, 0, 1.0]]), "radius0": np.zeros(2), "radius1": np.zeros(2),
                    "length": np.zeros(2), "half": np.array([[0, 0, 0], [0.015, 0.015, 0.015]]),
                    "inside": np.array([True, True]), "open_top": np.array([False, True]),
                    "padding": np.array([0.001, 0.0])}
    return result


def test_recorded_walls_in_the_case_file(tmp_path):
    case = run_case_file(tmp_path, engine=steering_engine)
    with xr.open_dataset(case) as ds:
        assert ds["wall_origin"].dims == ds["wall_velocity"].dims == ("time", "wall", "xyz")
        assert ds["wall_axis"].dims == ("wall", "xyz") and ds["wall_radius0"].dims == ("wall",)
        assert list(ds["wall_kind"].values) == ["plane", "box"] and list(ds["wall"].values) == [0, 1]
        assert list(ds["wall_open_top"].values) == [0, 1]
        for name in [v for v in ds.variables if str(v).startswith("wall")]:
            assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
        np.testing.assert_allclose(ds["wall_origin"].values[:, 0, 2], -0.5 * ds["time"].values)
    (tmp_path / "plain").mkdir()
    plain = run_case_file(tmp_path / "plain")
    with xr.open_dataset(plain) as ds:  # the fake engine records no walls: no wall dimension
        assert "wall" not in ds.dims and "wall_origin" not in ds


def test_recorded_walls_are_exported_where_they_were(tmp_path):
    case = run_case_file(tmp_path, engine=steering_engine)
    listed = export.read_pvd(export.export_vtk(case, tmp_path / "vtk"))
    with xr.open_dataset(case) as ds:
        origin, velocity, times = ds["wall_origin"].values, ds["wall_velocity"].values, ds["time"].values
    walls = [(t, p) for t, part, p in listed if part == 1]
    assert [t for t, _ in walls] == pytest.approx(list(times)) and len({p for _, p in walls}) == len(times)
    for k, (t, path) in enumerate(walls):
        mesh = meshio.read(path)
        wall = np.concatenate(mesh.cell_data["wall"])
        assert list(np.bincount(wall)) == [1, 5]  # the plane's quad, the open box's 5 faces
        quads = mesh.cells_dict["quad"]
        plane = mesh.points[quads[wall == 0]].reshape(-1, 3)
        np.testing.assert_allclose(plane[:, 2], (origin[0, 0] + velocity[0, 0] * t)[2], atol=1e-12)
        box = mesh.points[np.unique(quads[wall == 1])]
        np.testing.assert_allclose(box.min(0), origin[k, 1] - 0.015, atol=1e-12)
        np.testing.assert_allclose(box.max(0), origin[k, 1] + 0.015, atol=1e-12)
        np.testing.assert_allclose(np.concatenate(mesh.cell_data["padding"])[wall == 0], 0.001)


def test_combine_cases_with_recorded_walls(tmp_path):
    case = run_case_file(tmp_path, engine=steering_engine, sweep={"grid": {"material.tau0": [50.0, 500.0]}})
    files = sorted(case.parent.glob("*.nc"))
    assert len(files) == 2
    ds = xr.combine_nested([xr.open_dataset(f) for f in files], concat_dim="case")
    assert ds["wall_origin"].dims == ("case", "time", "wall", "xyz")
    if importlib.util.find_spec("dask") is not None:
        with xr.open_mfdataset([str(f) for f in files], combine="nested", concat_dim="case") as mf:
            assert mf["wall_origin"].shape[:2] == (2, len(mf["time"]))


@pytest.mark.skipif(importlib.util.find_spec("warpdfc.run.simulation") is None, reason="no engine")
def test_a_real_case_with_a_moving_wall(tmp_path):
    """The engine records the plane under the particles, moving away at 0.5 m/s, where it is."""
    def moving_plane(cfg):
        cfg["scene"]["walls"][0]["velocity"] = [0, 0, -0.5]
    case = run_case_file(tmp_path, moving_plane, engine=None)
    with xr.open_dataset(case) as ds:
        t = ds["time"].values
        assert list(ds["wall_kind"].values) == ["plane"]
        np.testing.assert_allclose(ds["wall_origin"].values[:, 0], np.outer(t, [0, 0, -0.5]), atol=1e-12)
        np.testing.assert_allclose(ds["wall_velocity"].values[:, 0], np.tile([0, 0, -0.5], (len(t), 1)))
        np.testing.assert_allclose(ds["wall_padding"].values, 0.001)
    listed = export.read_pvd(export.export_vtk(case, tmp_path / "vtk"))
    walls = [(t, p) for t, part, p in listed if part == 1]
    assert len({p for _, p in walls}) == len(t)
    for tk, path in walls:
        np.testing.assert_allclose(meshio.read(path).points[:, 2], -0.5 * tk, atol=1e-12)
